"""How a recorded walk fell, read from its record (:mod:`steadystep.sim.physics.record`).

:func:`fall_causes` finds the fall's onset, the first sample from which the trunk's |roll| or |pitch|
stays above :data:`ONSET_TILT` to the end, and says what carried the robot then: the sole that bore the
larger load, how high its centre stood (a sole centre above :data:`RAISED` stands on an obstacle or on
its edge), and whether in the second before the onset a sole took over half the weight while raised so
(it landed on an obstacle). Over many records, ``python -m steadystep.sim.physics.falls ep*.npz`` prints
the counts as one JSON object. Heights in m, times in s, forces in N.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence

import numpy as np

from steadystep.sim.physics.record import EpisodeRecord, load_record

ONSET_TILT = math.radians(5.0)
"""rad: a trunk tilted beyond this to the end of the walk is falling."""
RAISED = 1e-3
"""m: a loaded sole whose centre stands higher than this does not rest flat on the ground."""
LOOKBACK = 1.0
"""s before the onset searched for a landing on an obstacle."""


def fall_causes(record: EpisodeRecord) -> dict:
    """The onset of the fall of ``record`` and what carried the robot then (see the module docstring);
    ``{"fell": False}`` for a walk that did not fall."""
    tilt = np.maximum(np.abs(record.roll), np.abs(record.pitch))
    upright = np.flatnonzero(tilt <= ONSET_TILT)
    if not record.meta.get("fell", False) or len(upright) == len(tilt):
        return {"fell": False}
    onset = int(upright[-1]) + 1 if len(upright) else 0
    forces = record.foot_forces
    heights = np.stack([record.left_foot[:, 2], record.right_foot[:, 2]], axis=1)
    weight = float(np.median(forces[: max(1, onset)].sum(axis=1)))
    loaded = int(np.argmax(forces[onset]))
    window = (record.t >= record.t[onset] - LOOKBACK) & (record.t <= record.t[onset])
    landed = (forces[window] > 0.5 * weight) & (heights[window] > RAISED)
    return {
        "fell": True,
        "onset_s": float(record.t[onset]),
        "onset_step": int(record.step_index[onset]),
        "loaded_sole": ("left", "right")[loaded],
        "loaded_sole_height_m": float(heights[onset, loaded]),
        "raised_support": bool(heights[onset, loaded] > RAISED),
        "landed_on_obstacle": bool(landed.any()),
        "onset_tilt": "roll" if abs(record.roll[onset]) >= abs(record.pitch[onset]) else "pitch",
    }


def summarize(records: Sequence[EpisodeRecord]) -> dict:
    """Counts over ``records``: walks, falls, and how many falls had each cause."""
    causes = [fall_causes(r) for r in records]
    falls = [c for c in causes if c["fell"]]
    return {
        "walks": len(causes),
        "falls": len(falls),
        "raised_support": sum(c["raised_support"] for c in falls),
        "landed_on_obstacle": sum(c["landed_on_obstacle"] for c in falls),
        "onset_in_roll": sum(c["onset_tilt"] == "roll" for c in falls),
        "mean_onset_step": float(np.mean([c["onset_step"] for c in falls])) if falls else None,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Print :func:`summarize` of the record files ``argv`` as JSON."""
    paths = list(sys.argv[1:] if argv is None else argv)
    print(json.dumps(summarize([load_record(p) for p in paths]), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
