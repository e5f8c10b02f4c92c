"""The atomic writer (steadystep.core.files) and every writer that uses it: a failure mid-write leaves
neither the file nor a temporary; a success leaves normal permissions."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from steadystep.core.files import atomic_path, atomic_write_bytes, atomic_write_text
from steadystep.gait.generator import plan_gait
from steadystep.gait.params import GaitParams


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_interrupted_writers_leave_neither_file_nor_temporary(tmp_path, monkeypatch):
    """Every output writer goes through a temporary file and os.replace; a failure mid-write (disk
    full, Ctrl-C) removes the temporary and leaves the destination as it was."""
    from steadystep.gait import generator, plotting
    from steadystep.studies import report, reproduce

    traj = plan_gait(GaitParams(n_steps=1))

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    (tmp_path / "old.npz").write_bytes(b"previous")
    with monkeypatch.context() as m:
        m.setattr(generator.np, "savez_compressed", boom)
        with pytest.raises(OSError):
            traj.save_npz(tmp_path / "old.npz")
        with pytest.raises(OSError):
            traj.save_npz(tmp_path / "new.npz")
    with monkeypatch.context() as m:
        m.setattr(generator.csv, "writer", boom)
        with pytest.raises(OSError):
            traj.save_csv(tmp_path / "q.csv")
    with monkeypatch.context() as m:
        m.setattr(reproduce.json, "dumps", boom)
        with pytest.raises(OSError):
            reproduce._write_json(tmp_path / "summary.json", {"a": 1})
    import matplotlib.figure

    with monkeypatch.context() as m:
        m.setattr(matplotlib.figure.Figure, "savefig", boom)
        with pytest.raises(OSError):
            plotting.plot_gait(traj, (0.1, 0.06), tmp_path / "gait.png")
        fig = matplotlib.figure.Figure()
        with pytest.raises(OSError):
            report._save(fig, tmp_path / "fig.png")
    assert _listing(tmp_path) == ["old.npz"] and (tmp_path / "old.npz").read_bytes() == b"previous"
    # and they do write when nothing fails
    assert np.load(traj.save_npz(tmp_path / "new.npz"))["q"].shape == traj.q.shape
    assert traj.save_csv(tmp_path / "q.csv").read_text().startswith("t_s,")


def test_atomic_files_get_the_permissions_of_a_new_file(tmp_path):
    """A temporary from tempfile.mkstemp is 0600; the written file must be what open() would make."""
    umask = os.umask(0o022)
    try:
        os.umask(umask)
        expected = 0o666 & ~umask
        for path in (
            atomic_write_bytes(tmp_path / "a.bin", b"x"),
            atomic_write_text(tmp_path / "b.txt", "y"),
        ):
            assert path.stat().st_mode & 0o777 == expected, oct(path.stat().st_mode)
        with open(tmp_path / "plain.txt", "w") as fh:
            fh.write("z")
        assert (tmp_path / "plain.txt").stat().st_mode & 0o777 == expected
    finally:
        os.umask(umask)


def test_atomic_path_replaces_only_on_success(tmp_path):
    target = tmp_path / "data.npz"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(target, ".npz") as tmp:
        np.savez(tmp, a=np.arange(3))
        raise RuntimeError("interrupted after the write, before the rename")
    assert target.read_bytes() == b"old" and _listing(tmp_path) == ["data.npz"]
    with atomic_path(target, ".npz") as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".npz")
        np.savez(tmp, a=np.arange(3))
    assert np.load(target)["a"].tolist() == [0, 1, 2] and _listing(tmp_path) == ["data.npz"]
