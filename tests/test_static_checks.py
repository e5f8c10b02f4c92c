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


ATOMIC_HELPERS = {"atomic_write", "atomic_write_bytes", "atomic_path", "atomic_torch_save"}
"""The functions that write through a temporary and os.replace (core.files, rl.serialization)."""


def _sources() -> list[Path]:
    return [path for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))]


def _defined_functions() -> set[str]:
    """The name of every function defined in the package's sources."""
    return {
        fn.name
        for path in _sources()
        for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
    }


def _non_atomic_writers(path: Path) -> list[str]:
    """``file:line function`` of each function of ``path`` that writes a file (savez, savefig,
    write_text, open(..., "w"), torch.save) without calling os.replace or an atomic helper."""
    writes = ("savez", "savez_compressed", "savefig", "write_text", "write_bytes", "save")
    atomic = {"os.replace", *ATOMIC_HELPERS}
    offenders = []
    for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        calls = {_call_name(n.func) for n in ast.walk(fn) if isinstance(n, ast.Call)}
        opens_for_write = any(
            isinstance(n, ast.Call)
            and _call_name(n.func) == "open"
            and any(isinstance(a, ast.Constant) and str(a.value).startswith(("w", "a")) for a in n.args)
            for n in ast.walk(fn)
        )
        if (calls & set(writes) or opens_for_write) and not calls & atomic:
            offenders.append(f"{path.relative_to(ROOT)}:{fn.lineno} {fn.name}")
    return offenders


def test_every_writer_in_the_package_is_atomic():
    """Static check: output files are written to a temporary and moved with os.replace: a function
    that writes must also call os.replace or one of the atomic helpers."""
    assert [o for path in _sources() for o in _non_atomic_writers(path)] == []


def test_the_atomic_helpers_the_check_trusts_exist():
    """A helper that no longer exists would let a new function of that name through unreviewed."""
    assert sorted(ATOMIC_HELPERS - _defined_functions()) == []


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
                    if length > MAX_FUNCTION_LINES:
                        long_functions.append(f"{where}:{fn.name}: {length} lines")
    assert long_modules == [] and long_functions == []


# --- what a missing optional part means -----------------------------------------------------------------


def test_a_missing_extra_skips_on_a_developer_machine_and_fails_in_ci(monkeypatch):
    import conftest

    assert conftest.require("json", "the standard library").dumps([]) == "[]"
    monkeypatch.setattr(conftest, "IN_CI", False)
    with pytest.raises(pytest.skip.Exception, match="no_such_module is not installed"):
        conftest.require("no_such_module", "pip install it")
    monkeypatch.setattr(conftest, "IN_CI", True)
    with pytest.raises(pytest.fail.Exception, match="STEADYSTEP_CI=1 and no_such_module is not installed"):
        conftest.require("no_such_module", "pip install it")


def test_no_test_skips_for_a_missing_module_but_through_conftest():
    """``pytest.importorskip`` and ``pytest.skip`` would skip in CI too: tests use conftest's
    ``require`` and ``missing``, which fail there (``STEADYSTEP_CI=1``)."""
    offenders = []
    for path in sorted((ROOT / "tests").glob("*.py")):
        if path.name == "conftest.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            func = node.func if isinstance(node, ast.Call) else None
            if (
                isinstance(func, ast.Attribute)
                and isinstance(func.value, ast.Name)
                and func.value.id == "pytest"
                and func.attr in ("importorskip", "skip")
            ):
                offenders.append(f"{path.name}:{node.lineno} pytest.{func.attr}")
    assert offenders == []


def test_settings_are_declared_through_the_settings_mechanism():
    """No hand-written ``validated()`` checks: a settings object derives from
    ``steadystep.core.settings.Settings`` and declares its fields with ``setting(...)``."""
    offenders = [
        f"{path.relative_to(ROOT)}:{fn.lineno}"
        for path in _sources()
        for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)) and fn.name == "validated"
    ]
    assert offenders == []
