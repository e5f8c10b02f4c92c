"""The one exception module: every error is a SteadystepError and prints on one line."""

from __future__ import annotations

from steadystep.core.errors import (
    CheckpointError,
    ConfigError,
    GaitError,
    InvalidParameter,
    RecordError,
    RunDirError,
    SteadystepError,
)


def test_every_steadystep_error_is_one_line():
    """The CLI prints str(exc) on one line: the error classes must not add line breaks of their own."""
    for exc in (
        InvalidParameter("x", float("nan"), "must be finite"),
        ConfigError("a.toml", "f", [1, 2], "bad"),
        CheckpointError("p.pt", "truncated"),
        RunDirError("runs/x", "holds a run"),
        RecordError("r.npz: missing array(s) 't'"),
        GaitError("unreachable"),
    ):
        assert isinstance(exc, SteadystepError) and "\n" not in str(exc)
