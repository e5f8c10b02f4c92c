"""The recorded-episode format: one owner for the schema, for saving and for loading.

A record is an NPZ archive of the arrays in :data:`RECORD_ARRAYS` (SI units, world frame: x forward,
y left, z up), written by a walking session (:meth:`steadystep.sim.walk.session.WalkSession.save_record`,
through :class:`Recorder`) and read by the viewer (:mod:`steadystep.viewer`). :func:`load_record`
validates a file and raises :class:`~steadystep.core.errors.RecordError` naming the file and the array
at fault; :func:`make_record` builds one from arrays.

=================  =========  ===================================================================
array              shape      meaning
=================  =========  ===================================================================
t                  (N,)       time of each control tick (s)
joint_names        (J,)       the driven joints, in the order of q_joints
q_joints           (N, J)     measured joint angles (rad)
base_pos           (N, 3)     trunk position (m)
base_quat_xyzw     (N, 4)     trunk orientation (unit quaternion x, y, z, w)
roll, pitch        (N,)       trunk attitude (rad)
roll_rate, ...     (N,)       trunk roll and pitch rates (rad/s)
com, com_target    (N, 3)     measured and planned centre of mass (m)
left/right_foot    (N, 3)     sole centres (m)
contacts           (N, 2)     whether each sole (left, right) touches anything
foot_forces        (N, 2)     each sole's total normal contact force (N)
step_index         (N,)       the walking step running at each tick (-1 before the first)
actions            (S, 2)     each step's CoM shift (dx, dy) (m)
footsteps          (K, 4)     planned footprints: x, y, yaw, side (0 left, 1 right)
obstacles          (M, 6)     boxes: centre x, y, yaw, size x, size y, height (m, rad)
urdf               ()         the robot's URDF file
meta_json          ()         a JSON object: seed, terrain, the episode's summary
=================  =========  ===================================================================

Optional arrays (:data:`OPTIONAL_ARRAYS`; a walking session writes them since the fall diagnosis of
:mod:`steadystep.sim.walk.diagnosis`, and records without them still load, with None in their place):

=================  =========  ===================================================================
left/right_foot    (N, 3)     the plan's sole centres (m), before any stabilizer's sole offset
_plan
support_plan       (N,)       the plan's support: 0 both soles, 1 the left, 2 the right
foot_loads         (N, 2, 4)  the corner load cells (N) of each sole (left, right), in the order of
                              :data:`steadystep.sim.physics.sensors.CORNERS`
left/right_foot    (N, 4)     each sole's orientation (unit quaternion x, y, z, w)
_quat
sole_offsets       (N, 2)     the vertical offset (m) a stabilizer added to each sole's planned
                              height (left, right); zeros without one
=================  =========  ===================================================================
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from steadystep.core.errors import RecordError
from steadystep.core.files import atomic_path

RECORD_ARRAYS: dict[str, tuple[str, tuple]] = {
    "t": ("float", ("N",)),
    "joint_names": ("str", ("J",)),
    "q_joints": ("float", ("N", "J")),
    "base_pos": ("float", ("N", 3)),
    "base_quat_xyzw": ("float", ("N", 4)),
    "roll": ("float", ("N",)),
    "pitch": ("float", ("N",)),
    "roll_rate": ("float", ("N",)),
    "pitch_rate": ("float", ("N",)),
    "com": ("float", ("N", 3)),
    "com_target": ("float", ("N", 3)),
    "left_foot": ("float", ("N", 3)),
    "right_foot": ("float", ("N", 3)),
    "contacts": ("bool", ("N", 2)),
    "foot_forces": ("float", ("N", 2)),
    "step_index": ("int", ("N",)),
    "actions": ("float", ("S", 2)),
    "footsteps": ("float", ("K", 4)),
    "obstacles": ("float", ("M", 6)),
    "urdf": ("str", ()),
    "meta_json": ("str", ()),
}
"""name: (kind, shape); a shape entry is a number or a count: N samples, J joints (the length of
``joint_names``), S decisions, K footsteps, M obstacles."""
OPTIONAL_ARRAYS: dict[str, tuple[str, tuple]] = {
    "left_foot_plan": ("float", ("N", 3)),
    "right_foot_plan": ("float", ("N", 3)),
    "support_plan": ("int", ("N",)),
    "foot_loads": ("float", ("N", 2, 4)),
    "left_foot_quat": ("float", ("N", 4)),
    "right_foot_quat": ("float", ("N", 4)),
    "sole_offsets": ("float", ("N", 2)),
}
"""The arrays a record may hold beyond :data:`RECORD_ARRAYS` (same notation): what the fall diagnosis
reads. A record without them loads, with None in their place."""
SERIES = tuple(name for name, (_, shape) in RECORD_ARRAYS.items() if shape[:1] == ("N",))
"""The arrays with one row per control tick (what :class:`Recorder` collects)."""
_SCHEMA = {**RECORD_ARRAYS, **OPTIONAL_ARRAYS}
_ROW_NAMES = {"N": "samples", "J": "joints", "S": "decisions", "K": "footsteps", "M": "obstacles"}


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """A validated recorded episode (arrays as in ``RECORD_ARRAYS``). ``source`` names where it came
    from (the file, or "<arrays>") for error messages."""

    t: np.ndarray
    joint_names: tuple[str, ...]
    q_joints: np.ndarray
    base_pos: np.ndarray
    base_quat_xyzw: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    roll_rate: np.ndarray
    pitch_rate: np.ndarray
    com: np.ndarray
    com_target: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    contacts: np.ndarray
    foot_forces: np.ndarray
    step_index: np.ndarray
    actions: np.ndarray
    footsteps: np.ndarray
    obstacles: np.ndarray
    urdf: str
    meta_json: str
    source: str = "<arrays>"
    left_foot_plan: np.ndarray | None = None
    right_foot_plan: np.ndarray | None = None
    support_plan: np.ndarray | None = None
    foot_loads: np.ndarray | None = None
    left_foot_quat: np.ndarray | None = None
    right_foot_quat: np.ndarray | None = None
    sole_offsets: np.ndarray | None = None

    @property
    def meta(self) -> dict:
        return json.loads(self.meta_json)

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def shift_at(self, i: int) -> np.ndarray:
        """The CoM shift (dx, dy) of the step running at sample ``i`` (zero outside the decisions)."""
        k = int(self.step_index[i])
        if 0 <= k < len(self.actions):
            return self.actions[k]
        return np.zeros(2)

    def arrays(self) -> dict[str, np.ndarray]:
        """The record as NPZ arrays (the simulator's format)."""
        out = {}
        for name in RECORD_ARRAYS:
            value = getattr(self, name)
            out[name] = np.array(value) if not isinstance(value, np.ndarray) else value
        for name in OPTIONAL_ARRAYS:
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    def has(self, *names: str) -> bool:
        """The record holds every one of the optional arrays ``names`` (:data:`OPTIONAL_ARRAYS`)."""
        return all(getattr(self, name) is not None for name in names)


def _fail(source: str, message: str) -> RecordError:
    return RecordError(f"{source}: {message}")


def _check_array(source: str, name: str, value, rows: dict[str, int]) -> np.ndarray | str | tuple:
    kind, shape = _SCHEMA[name]
    arr = np.asarray(value)
    if kind == "str":
        if arr.dtype.kind == "S":
            arr = np.char.decode(arr, "utf-8")
        if arr.dtype.kind != "U":
            raise _fail(source, f"array '{name}' holds {arr.dtype} values, expected strings")
        if shape == ():
            if arr.size != 1:
                raise _fail(source, f"array '{name}' has shape {arr.shape}, expected a single string")
            return str(arr.reshape(()).item())
        if arr.ndim != 1 or arr.size == 0:
            raise _fail(source, f"array '{name}' has shape {arr.shape}, expected (joints,) with joints >= 1")
        return tuple(str(s) for s in arr)
    expected = tuple(rows.get(d, d) if isinstance(d, str) else d for d in shape)
    if shape[0] in ("S", "K", "M") and arr.size == 0:
        arr = arr.reshape((0, *shape[1:]))  # an empty list saved as shape (0,)
        expected = (0, *shape[1:])
    if shape[0] in ("S", "K", "M"):
        rows[shape[0]] = arr.shape[0] if arr.ndim == len(shape) else -1
        expected = (rows[shape[0]], *shape[1:])
    if arr.shape != expected:
        want = ", ".join(str(rows[d]) if d in ("N", "J") else str(d) for d in shape)
        want = f"({want},)" if len(shape) == 1 else f"({want})"
        hint = f" (N = {rows['N']} samples, the length of 't')" if "N" in shape and name != "t" else ""
        if shape[0] in ("S", "K", "M"):
            want = f"({_ROW_NAMES[shape[0]]}, {shape[1]})"
        raise _fail(source, f"array '{name}' has shape {arr.shape}, expected {want}{hint}")
    if kind == "float":
        if arr.dtype.kind not in "fiub":
            raise _fail(source, f"array '{name}' holds {arr.dtype} values, expected numbers")
        arr = arr.astype(float)
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0]) if arr.ndim else 0
            raise _fail(source, f"array '{name}' has a non-finite value (row {row})")
    elif kind == "bool":
        if arr.dtype.kind not in "biuf" or not np.isin(arr, (0, 1)).all():
            raise _fail(source, f"array '{name}' must hold booleans (or 0/1)")
        arr = arr.astype(bool)
    elif kind == "int":
        if arr.dtype.kind not in "iuf" or (arr.dtype.kind == "f" and not np.all(arr == np.round(arr))):
            raise _fail(source, f"array '{name}' must hold integers")
        arr = arr.astype(np.int64)
    return arr


def make_record(source: str = "<arrays>", **arrays) -> EpisodeRecord:
    """Validate arrays in the simulator's format (``RECORD_ARRAYS``) into an :class:`EpisodeRecord`.

    ``meta_json`` may be given as a dict; arrays not in the format are ignored. Raises RecordError naming
    ``source`` and the first missing or malformed array.
    """
    if isinstance(arrays.get("meta_json"), Mapping):
        arrays["meta_json"] = json.dumps(dict(arrays["meta_json"]))
    missing = [name for name in RECORD_ARRAYS if name not in arrays]
    if missing:
        raise _fail(source, f"missing array(s) {', '.join(repr(m) for m in missing)}")
    t = np.asarray(arrays["t"])
    if t.ndim != 1 or t.size == 0:
        raise _fail(source, f"array 't' has shape {t.shape}, expected (N,) with N >= 1")
    rows = {"N": t.shape[0]}
    names = _check_array(source, "joint_names", arrays["joint_names"], rows)
    rows["J"] = len(names)
    checked = {name: _check_array(source, name, arrays[name], rows) for name in RECORD_ARRAYS}
    for name in OPTIONAL_ARRAYS:
        if arrays.get(name) is not None:
            checked[name] = _check_array(source, name, arrays[name], rows)
    if np.any(np.diff(checked["t"]) <= 0):
        raise _fail(source, "array 't' must be strictly increasing")
    if len(set(names)) != len(names):
        raise _fail(source, "array 'joint_names' has repeated names")
    norms = np.linalg.norm(checked["base_quat_xyzw"], axis=1)
    if np.any(norms < 1e-6):
        raise _fail(source, f"array 'base_quat_xyzw' has a zero quaternion (row {int(np.argmin(norms))})")
    checked["base_quat_xyzw"] = checked["base_quat_xyzw"] / norms[:, None]
    try:
        meta = json.loads(checked["meta_json"])
    except json.JSONDecodeError as exc:
        raise _fail(source, f"array 'meta_json' is not JSON ({exc.msg})") from None
    if not isinstance(meta, dict):
        raise _fail(source, "array 'meta_json' must hold a JSON object")
    return EpisodeRecord(source=source, **checked)


def load_record(path: str | os.PathLike) -> EpisodeRecord:
    """Read and validate a recorded episode (NPZ). RecordError if the file is missing, is not an NPZ
    archive, or lacks an array or has one of the wrong shape (the message names file and array)."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise _fail(source, "no such file")
    if not path.is_file():
        raise _fail(source, "not a file")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise _fail(source, f"not an .npz archive ({type(exc).__name__})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise _fail(source, "not an .npz archive (a single .npy array)")
    arrays = {}
    with archive:
        for name in _SCHEMA:
            if name not in archive.files:
                continue
            try:
                arrays[name] = archive[name]
            except ValueError:
                raise _fail(
                    source, f"array '{name}' is stored as Python objects; save it as str/numbers"
                ) from None
            except Exception as exc:
                raise _fail(source, f"array '{name}' cannot be read ({type(exc).__name__})") from None
    return make_record(source=source, **arrays)


def save_record(record: EpisodeRecord | Mapping, path: str | os.PathLike) -> Path:
    """Write a record (or a mapping of its arrays, written as given) to an NPZ file atomically."""
    arrays = record.arrays() if isinstance(record, EpisodeRecord) else dict(record)
    path = Path(path)
    try:
        with atomic_path(path, ".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
    except OSError as exc:
        raise RecordError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return path


class Recorder:
    """Collects an episode's time series at the control rate (:data:`SERIES`), and the CoM shift of each
    decision; :meth:`arrays` gives them in the record's format."""

    def __init__(self) -> None:
        self.rows: dict[str, list] = {name: [] for name in (*SERIES, *OPTIONAL_ARRAYS)}
        self.actions: list[np.ndarray] = []

    def add(self, **values) -> None:
        """One tick's values, one per name of :data:`SERIES`."""
        for k, v in values.items():
            self.rows[k].append(v)

    def add_tick(
        self, world, t, base: tuple, roll: float, pitch: float, com_target, step_index, plan=None,
        sole_offsets=(0.0, 0.0),
    ) -> None:  # fmt: skip
        """One control tick of a walk: its time ``t`` (s), the trunk's ``base`` readings (position m,
        quaternion xyzw, linear m/s and angular rad/s velocity, world frame) and attitude (rad), the
        planned CoM (m) and step, and what ``world`` (a :class:`steadystep.sim.physics.world.World`)
        measures after the tick: its corner load cells and sole orientations too. ``plan``: the plan's
        (left sole centre, right sole centre, support code) at the tick (m, world), when known;
        ``sole_offsets``: the (left, right) height offsets (m) a stabilizer added to them."""
        pos, quat, _, ang = base
        feet = world.foot_positions()
        forces = world.foot_forces()
        rows = self.rows
        rows["foot_loads"].append(world.foot_loads())
        rows["left_foot_quat"].append(np.array(world.sole_state("left")[1]))
        rows["right_foot_quat"].append(np.array(world.sole_state("right")[1]))
        rows["sole_offsets"].append(np.array(sole_offsets, dtype=float))
        if plan is not None:
            rows["left_foot_plan"].append(np.array(plan[0], dtype=float))
            rows["right_foot_plan"].append(np.array(plan[1], dtype=float))
            rows["support_plan"].append(int(plan[2]))
        self.add(
            t=t,
            q_joints=world.joint_positions(),
            base_pos=np.array(pos),
            base_quat_xyzw=np.array(quat),
            roll=roll,
            pitch=pitch,
            roll_rate=np.float64(ang[0]),
            pitch_rate=np.float64(ang[1]),
            com=world.com(),
            com_target=com_target,
            left_foot=feet["left"],
            right_foot=feet["right"],
            contacts=forces > 1e-3,
            foot_forces=forces,
            step_index=step_index,
        )

    def __len__(self) -> int:
        return len(self.rows["t"])

    def truncate(self, samples: int, actions: list[np.ndarray]) -> None:
        """Back to its first ``samples`` ticks and the given decisions (a restored snapshot)."""
        for rows in self.rows.values():
            del rows[samples:]
        self.actions = [a.copy() for a in actions]

    def arrays(self) -> dict[str, np.ndarray]:
        """The record's arrays; an optional series goes in only when every tick has it."""
        n = len(self)
        out = {k: np.asarray(v) for k, v in self.rows.items() if k in SERIES or (v and len(v) == n)}
        out["actions"] = np.asarray(self.actions, dtype=float).reshape(-1, 2)
        return out
