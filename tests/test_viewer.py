"""The meshcat viewer: record validation, static HTML export, the loopback-only server, the CLI.

The browser (headless Chromium) test is in test_viewer_browser.py.
"""

from __future__ import annotations

import base64
import contextlib
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import umsgpack

from steadystep.cli import main
from steadystep.core.errors import RecordError, ViewerError
from steadystep.sim.physics.record import RECORD_ARRAYS, load_record, make_record, save_record
from steadystep.viewer import export_static_html, record_to_animation, synthetic_record
from steadystep.viewer.scene import ARROW_GAIN, SceneViewer

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def record(biped):
    return synthetic_record(duration=1.0, rate=50.0, biped=biped)


@pytest.fixture()
def npz(record, tmp_path):
    return save_record(record, tmp_path / "episode.npz")


def html_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a page written by export_static_html, decoded."""
    m = re.search(r'<script type="application/json" id="steadystep-scene">(.*?)</script>', page, re.S)
    assert m, "no embedded scene"
    return [umsgpack.unpackb(base64.b64decode(b)) for b in json.loads(m.group(1))]


# --- records ------------------------------------------------------------------------------------------


def test_synthetic_record_has_the_format(record):
    assert record.n_samples == 51 and record.duration == pytest.approx(1.0)
    assert record.q_joints.shape == (51, 12) and len(record.joint_names) == 12
    assert (
        record.actions.shape == (2, 2)
        and record.footsteps.shape == (4, 4)
        and record.obstacles.shape == (2, 6)
    )
    assert record.contacts.dtype == bool and record.step_index.dtype == np.int64
    assert np.abs(record.left_foot[:, 2]).max() < 0.003  # soles on the ground (the trunk rolls a little)
    assert record.meta["terrain"] == "synthetic"
    assert np.allclose(record.shift_at(0), record.actions[0]) and np.allclose(
        record.shift_at(50), record.actions[1]
    )


def test_record_round_trips_through_npz(record, npz):
    back = load_record(npz)
    assert back.source == str(npz)
    for name in RECORD_ARRAYS:
        a, b = getattr(record, name), getattr(back, name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, name
    assert not [p for p in npz.parent.iterdir() if p.name.endswith(".tmp")]


def test_extra_arrays_are_ignored(record, tmp_path):
    arrays = record.arrays() | {"corner_forces": np.zeros((record.n_samples, 8))}
    path = save_record(arrays, tmp_path / "extra.npz")
    assert load_record(path).n_samples == record.n_samples


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (lambda a: a.pop("com_target"), "missing array(s) 'com_target'"),
        (
            lambda a: a.update(q_joints=a["q_joints"][:, :11]),
            "array 'q_joints' has shape (51, 11), expected (51, 12)",
        ),
        (lambda a: a.update(base_pos=a["base_pos"][:-1]), "array 'base_pos' has shape (50, 3)"),
        (
            lambda a: a.update(footsteps=np.zeros((4, 3))),
            "array 'footsteps' has shape (4, 3), expected (footsteps, 4)",
        ),
        (lambda a: a.update(roll=np.full(51, np.nan)), "array 'roll' has a non-finite value (row 0)"),
        (lambda a: a.update(meta_json=np.array("{oops")), "array 'meta_json' is not JSON"),
        (lambda a: a.update(t=a["t"][::-1].copy()), "array 't' must be strictly increasing"),
        (lambda a: a.update(joint_names=np.array(["a"] * 12)), "array 'joint_names' has repeated names"),
    ],
)
def test_bad_arrays_name_the_file_and_the_array(record, tmp_path, change, needle):
    arrays = record.arrays()
    change(arrays)
    path = save_record(arrays, tmp_path / "bad.npz")
    with pytest.raises(RecordError) as err:
        load_record(path)
    assert str(path) in str(err.value) and needle in str(err.value)


def test_unreadable_files(tmp_path):
    with pytest.raises(RecordError, match="no such file"):
        load_record(tmp_path / "nope.npz")
    text = tmp_path / "text.npz"
    text.write_text("not an archive")
    with pytest.raises(RecordError, match=r"text\.npz: not an \.npz archive"):
        load_record(text)
    single = tmp_path / "single.npz"
    with single.open("wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(RecordError, match=r"single \.npy array"):
        load_record(single)
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, joint_names=np.array(["x"], dtype=object))
    with pytest.raises(RecordError, match="array 'joint_names' is stored as Python objects"):
        load_record(pickled)


def test_joint_names_must_match_the_robot(record, biped):
    names = list(record.joint_names)
    names[0] = "left_hip_twist"
    bad = make_record(source="rec.npz", **(record.arrays() | {"joint_names": np.array(names)}))
    with pytest.raises(RecordError, match=r"rec\.npz: array 'joint_names' does not match .*left_hip_twist"):
        record_to_animation(bad, biped=biped)


def test_joint_order_of_the_record_is_followed(record, biped):
    """A record whose joints come in another order draws the same robot."""
    perm = np.arange(12)[::-1]
    arrays = record.arrays()
    arrays["joint_names"] = np.array(record.joint_names)[perm]
    arrays["q_joints"] = record.q_joints[:, perm]
    shuffled = make_record(**arrays)

    def robot_tracks(rec):
        anim = record_to_animation(rec, biped=biped)
        return {p.lower(): c.lower()["tracks"] for p, c in anim.clips.items() if "/robot/" in p.lower()}

    assert robot_tracks(shuffled) == robot_tracks(record)


# --- static HTML --------------------------------------------------------------------------------------


def test_static_html_holds_scene_and_animation(record, biped, tmp_path):
    out = export_static_html(record, tmp_path / "replay.html", fps=30, biped=biped)
    page = out.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in page
    # self-contained: no external scripts or stylesheets, the three.js bundle inlined
    assert not re.search(r"<script[^>]*\bsrc=", page) and not re.search(r"<link[^>]*\bhref=", page)
    assert len(page) > 500_000
    assert not [p for p in tmp_path.iterdir() if p.name != "replay.html"]  # no temporary file left

    commands = html_commands(page)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    geoms = [g.name for g in biped.visual_model.geometryObjects]
    assert {f"/meshcat/steadystep/robot/{g}" for g in geoms} <= objects
    assert {"/meshcat/steadystep/obstacles/box0", "/meshcat/steadystep/obstacles/box1"} <= objects
    assert {f"/meshcat/steadystep/footsteps/step{i}/fill" for i in range(4)} <= objects
    assert {
        "/meshcat/steadystep/ground",
        "/meshcat/steadystep/com",
        "/meshcat/steadystep/com_target",
    } <= objects
    assert {"/meshcat/steadystep/arrow/shaft", "/meshcat/steadystep/arrow/tip"} <= objects
    colours = {
        c["path"].rsplit("/", 1)[-1]: c["object"]["materials"][0]["color"]
        for c in commands
        if c["type"] == "set_object" and "/robot/" in c["path"]
    }
    assert colours["trunk_0"] == 0x3359B2  # the URDF's trunk material, rgba 0.2 0.35 0.7
    assert colours["left_thigh_0"] == 0xD98C26  # limb, 0.85 0.55 0.15

    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim and anim["options"]["play"] is True
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert {f"/meshcat/steadystep/robot/{g}" for g in geoms} <= set(clips)
    trunk = {t["name"]: t["keys"] for t in clips["/meshcat/steadystep/robot/trunk_0"]["tracks"]}
    assert set(trunk) == {".position", ".quaternion"}
    times = [k["time"] for k in trunk[".position"]]
    assert len(times) == 31 and times[0] == 0 and times[-1] == pytest.approx(30.0)  # frames at 30 fps
    # the trunk sways sideways in the world...
    ys = [k["value"][1] for k in trunk[".position"]]
    assert max(ys) - min(ys) == pytest.approx(2 * 0.012, abs=2e-3)
    # ... and the camera follows only its average (the root node moves the scene, not the robot)
    assert "/meshcat/steadystep" in clips


def test_arrow_is_scaled_by_the_shift(record, biped):
    anim = record_to_animation(record, fps=10, biped=biped)
    tracks = {
        p.lower(): {t["name"]: t["keys"] for t in c.lower()["tracks"]}
        for p, c in anim.clips.items()
        if "arrow" in p.lower()
    }
    shaft = tracks["/meshcat/steadystep/arrow/shaft"][".scale"]
    first, last = shaft[0]["value"][0], shaft[-1]["value"][0]
    assert first == pytest.approx(ARROW_GAIN * math.hypot(*record.actions[0]))
    assert last == pytest.approx(ARROW_GAIN * math.hypot(*record.actions[1]))
    yaw = tracks["/meshcat/steadystep/arrow"][".quaternion"]
    z, w = yaw[-1]["value"][2:]
    assert 2 * math.atan2(z, w) == pytest.approx(math.atan2(record.actions[1][1], record.actions[1][0]))


def test_export_failure_keeps_the_old_file(tmp_path):
    out = tmp_path / "replay.html"
    out.write_text("previous")
    with pytest.raises(RecordError):
        export_static_html(tmp_path / "missing.npz", out)
    assert out.read_text() == "previous" and sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"]


# --- the live server ----------------------------------------------------------------------------------


def listening(pid: int) -> list[tuple[str, int]]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return sorted((c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN)


def test_server_listens_on_loopback_only_and_stops(biped, record):
    me = psutil.Process()
    with SceneViewer.open(biped=biped, verbose=False) as live:
        pid = live.server_pid
        assert live.url.startswith("http://127.0.0.1:")
        sockets = listening(pid)
        assert len(sockets) >= 2  # ZeroMQ and the web/websocket server
        assert {ip for ip, _ in sockets} == {"127.0.0.1"}, sockets
        assert int(live.url.rsplit(":", 1)[1].split("/")[0]) in {port for _, port in sockets}
        # a second client can use the running server
        other = SceneViewer.open(zmq_url=live.server.zmq_url, biped=biped, verbose=False)
        assert other.url == live.url and other.server_pid is None
        other.show_configuration(biped.standing_q())
        other.close()
        assert psutil.pid_exists(pid)  # closing a client leaves the server alone
        # an offline trajectory of configurations (here: the 12 joint angles only), at 2x
        q = biped.standing_q()
        wall = live.show_trajectory([0.0, 0.2, 0.4], [q[7:], q[7:] * 0.5, q[7:]], speed=2.0)
        assert 0.18 <= wall <= 1.0
        # replay at 4x: sleeps to the wall clock
        start = time.monotonic()
        wall = live.show_record(record, speed=4.0)
        assert 0.2 <= wall <= 1.5 and time.monotonic() - start < 2.5
        page = live.static_html()  # meshcat's own export, through the server
        assert "MeshCat.Viewer" in page and len(page) > 500_000
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    assert pid not in [c.pid for c in me.children(recursive=True)]


def test_server_exits_when_its_parent_dies_without_cleanup(tmp_path):
    script = (
        "import os\nfrom steadystep.viewer.server import ViewerServer\n"
        "print(ViewerServer().pid, flush=True)\nos._exit(0)  # no atexit, as after a SIGKILL\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, cwd=ROOT, check=True
    )
    pid = int(proc.stdout.split()[-1])
    deadline = time.monotonic() + 10
    try:
        while psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
            assert time.monotonic() < deadline, f"orphaned meshcat server {pid} still running"
            time.sleep(0.1)
    finally:
        with contextlib.suppress(psutil.NoSuchProcess):
            server = psutil.Process(pid)
            if "steadystep.viewer.server" in " ".join(server.cmdline()):
                server.kill()  # the server this test started, by its pid


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.10", "::", "example.org"])
def test_non_loopback_hosts_are_refused(host):
    before = {c.pid for c in psutil.Process().children(recursive=True)}
    with pytest.raises(ViewerError, match="loopback"):
        SceneViewer.open(host=host, verbose=False)
    assert {c.pid for c in psutil.Process().children(recursive=True)} == before


# --- the command line ---------------------------------------------------------------------------------


def test_cli_missing_record_exits_2_with_one_line(tmp_path):
    out = tmp_path / "x.html"
    proc = subprocess.run(
        [sys.executable, "-m", "steadystep", "view", "--record", "missing.npz", "--html", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0] == "steadystep view: error: missing.npz: no such file"
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_bad_record_names_the_array(record, tmp_path, capsys):
    arrays = record.arrays()
    del arrays["obstacles"]
    bad = save_record(arrays, tmp_path / "bad.npz")
    out = tmp_path / "x.html"
    assert main(["view", "--record", str(bad), "--html", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"steadystep view: error: {bad}: missing array(s) 'obstacles'"]
    assert not out.exists()


def test_cli_writes_html(npz, tmp_path, capsys):
    out = tmp_path / "sub" / "replay.html"
    assert main(["view", "--record", str(npz), "--html", str(out), "--fps", "20"]) == 0
    assert out.is_file() and "wrote" in capsys.readouterr().out
    assert any(c["type"] == "set_animation" for c in html_commands(out.read_text(encoding="utf-8")))


def test_cli_replays_live_and_stops_its_server(npz, capsys):
    before = {c.pid for c in psutil.Process().children(recursive=True)}
    assert main(["view", "--record", str(npz), "--speed", "8"]) == 0
    assert "meshcat viewer: http://127.0.0.1:" in capsys.readouterr().out
    assert {c.pid for c in psutil.Process().children(recursive=True) if c.is_running()} <= before


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--gait", "--seed", "3"], "--seed and --policy go with --terrain"),
        (["--record", "x.npz", "--speed", "0"], "--speed=0.0: must be a positive number"),
        (["--record", "x.npz", "--html", "x.html", "--hold"], "--html writes a file and starts no server"),
        (["--record", "x.npz", "--host", "0.0.0.0"], "loopback"),
    ],
)
def test_cli_bad_options(argv, needle, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if "--host" in argv:
        save_record(synthetic_record(duration=0.2), tmp_path / "x.npz")
    assert main(["view", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_a_humanoids_walk_replays_with_its_meshes(robot, tmp_path, capsys):
    """``walk --record`` then ``view --record --html`` for a robot from example-robot-data: every visual
    geometry is drawn, as example-robot-data's mesh files, and animated; the camera stands back for the
    robot's size; the caption names the robot."""
    from steadystep.kinematics import load_biped

    walk, page = tmp_path / "walk.npz", tmp_path / "walk.html"
    argv = ["walk", "--robot", robot, "--terrain", "flat", "--steps", "2", "--record", str(walk)]
    assert main(argv) == 0
    assert main(["view", "--record", str(walk), "--html", str(page)]) == 0
    capsys.readouterr()
    text = page.read_text(encoding="utf-8")
    commands = html_commands(text)
    drawn = {c["path"]: c["object"] for c in commands if c["type"] == "set_object" and "/robot/" in c["path"]}
    humanoid = load_biped(robot)
    geoms = humanoid.visual_model.geometryObjects
    assert {f"/meshcat/steadystep/robot/{g.name}" for g in geoms} == set(drawn)
    meshes = [o for o in drawn.values() if o["geometries"][0]["type"] == "_meshfile"]
    assert len(meshes) >= 0.9 * len(geoms)  # the visual meshes, not stand-in boxes
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert set(drawn) <= {a["path"] for a in anim["animations"]}
    camera = next(c for c in commands if c["type"] == "set_property" and c["path"].startswith("/Cameras"))
    assert np.linalg.norm(camera["value"]) > 1.5  # metres: 0.6 for the 0.36 m biped
    assert f"robot {robot}" in text


def test_the_gait_of_talos_shows_in_html(tmp_path, capsys):
    page = tmp_path / "gait.html"
    assert main(["view", "--robot", "talos", "--gait", "--html", str(page)]) == 0
    capsys.readouterr()
    commands = html_commands(page.read_text(encoding="utf-8"))
    objects = [c["path"] for c in commands if c["type"] == "set_object"]
    assert sum("/robot/" in p for p in objects) > 30 and any("footsteps" in p for p in objects)
