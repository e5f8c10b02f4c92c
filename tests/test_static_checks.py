"""Static checks over every room's source: atomic writers, weights-only loading, no paths in configs."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from steadystep.core.errors import ConfigError
from steadystep.rl.config import DQNConfig
from steadystep.sim.task.env_config import EnvConfig

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "urdf", "kinematics", "gait", "sim", "viewer", "rl", "steadystep")


def _call_name(func: ast.expr) -> str:
    if isinstance(func, ast.Attribute):
        if isinstance(func.value, ast.Name) and func.value.id == "os":
            return f"os.{func.attr}"
        return func.attr
    return getattr(func, "id", "")


def test_every_writer_in_the_package_is_atomic():
    """Static check: output files are written to a temporary and moved with os.replace. A module that
    writes (savez, savefig, write_text, open(..., "w"), torch.save) must also call os.replace or use one
    of the atomic helpers (rl.serialization, sim.viewer._atomic_output)."""
    writes = ("savez", "savez_compressed", "savefig", "write_text", "write_bytes", "save")
    atomic = {"os.replace", "atomic_write", "atomic_write_bytes", "atomic_torch_save", "_atomic_output",
              "atomic_path"}  # fmt: skip
    offenders = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "generate_biped.py":  # a developer script regenerating urdf/ (not run by users)
                continue
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for fn in ast.walk(tree):
                if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                calls = {_call_name(n.func) for n in ast.walk(fn) if isinstance(n, ast.Call)}
                opens_for_write = any(
                    isinstance(n, ast.Call)
                    and _call_name(n.func) == "open"
                    and any(
                        isinstance(a, ast.Constant) and str(a.value).startswith(("w", "a")) for a in n.args
                    )
                    for n in ast.walk(fn)
                )
                if (calls & set(writes) or opens_for_write) and not calls & atomic:
                    offenders.append(f"{path.relative_to(ROOT)}:{fn.lineno} {fn.name}")
    # reviewed exceptions: the atomic helpers' own bodies write the temporary; the training log appends
    # one flushed row per episode to metrics.csv (rewritten atomically from the checkpoint on resume)
    allowed = {"atomic_torch_save", "_atomic_output", "save_record", "export_static_html", "__init__"}
    offenders = [o for o in offenders if o.rsplit(" ", 1)[1] not in allowed]
    assert offenders == []


# --- security: no code from files, no paths from configs ---------------------------------------------------


def test_every_torch_load_is_weights_only():
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if (
                    isinstance(node, ast.Call)
                    and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "load"
                    and isinstance(node.func.value, ast.Name)
                    and node.func.value.id == "torch"
                ):
                    kw = {k.arg: k.value for k in node.keywords}
                    ok = isinstance(kw.get("weights_only"), ast.Constant) and kw["weights_only"].value is True
                    found.append((f"{path.relative_to(ROOT)}:{node.lineno}", ok))
    assert found, "expected torch.load in rl/serialization.py"
    assert [where for where, ok in found if not ok] == []


def test_no_config_field_is_a_path():
    """Nothing in a TOML config names a file: the run directory comes from --out only, and every string
    field of [dqn] and [env] is a choice from a fixed list, so no config value can point outside it."""
    for cls in (DQNConfig, EnvConfig):
        for f in dataclasses.fields(cls):
            assert not any(w in f.name for w in ("path", "dir", "file", "out")), f.name
            assert "Path" not in str(f.type), f.name
    escape = "../../outside"
    for field in ("loss", "worker_start_method"):
        with pytest.raises(ConfigError, match=field):
            DQNConfig().replace(**{field: escape})
    for field in ("terrain", "gait_preset", "observation", "reward", "stabilizer"):
        with pytest.raises(ConfigError, match=field):
            EnvConfig().replace(**{field: escape})


MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80
LONG_ON_PURPOSE = {
    "urdf/generate_biped.py:leg_links",  # a table of the leg's links, one row each
}
"""Functions that read better as one (a table), reviewed."""


def test_modules_and_functions_stay_short():
    """No source module over about 500 lines, no function over about 80 (docs/architecture.md)."""
    long_modules, long_functions = [], []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            text = path.read_text(encoding="utf-8")
            where = str(path.relative_to(ROOT))
            if text.count("\n") > MAX_MODULE_LINES:
                long_modules.append(f"{where}: {text.count(chr(10))} lines")
            for fn in ast.walk(ast.parse(text)):
                if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = fn.end_lineno - fn.lineno + 1
                    if length > MAX_FUNCTION_LINES and f"{where}:{fn.name}" not in LONG_ON_PURPOSE:
                        long_functions.append(f"{where}:{fn.name}: {length} lines")
    assert long_modules == [] and long_functions == []
