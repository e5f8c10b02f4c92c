"""Shared fixtures: the loaded robots (loading is cheap, but the tests share one Biped each), and what
an optional part of the stack missing means: a skip on a developer's machine, a failure in CI.

``.ci/run`` exports ``STEADYSTEP_CI=1``: there every optional extra (Stable-Baselines3, Ray) and the
headless Chromium are installed, so a test that would skip for want of one fails instead.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType
from typing import NoReturn

import pytest

from steadystep.kinematics import load_biped

IN_CI = os.environ.get("STEADYSTEP_CI") == "1"
"""True under ``.ci/run``: nothing a test needs may be missing there."""


def missing(reason: str) -> NoReturn:
    """Skip the test (or the module, at its top level) with ``reason``; under ``STEADYSTEP_CI=1`` fail
    it instead, because CI installs everything."""
    if IN_CI:
        pytest.fail(f"STEADYSTEP_CI=1 and {reason}", pytrace=False)
    pytest.skip(reason, allow_module_level=True)


def require(module: str, install: str) -> ModuleType:
    """The imported ``module``; when it is not installed, :func:`missing` with the ``install`` hint."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError:  # installed but broken is an error everywhere
        missing(f"{module} is not installed ({install})")


@pytest.fixture(scope="session")
def biped():
    """The project's 12-DoF biped."""
    return load_biped()


@pytest.fixture(scope="session")
def talos():
    """TALOS from example-robot-data (32 joints), for the code paths that must not assume our robot."""
    return load_biped("talos")


@pytest.fixture(scope="session")
def g1():
    """Unitree G1 from example-robot-data: a leg the closed-form IK cannot solve (pitch-roll-yaw hip)."""
    return load_biped("g1")


@pytest.fixture
def target_changes():
    """``walk(config, seed, steps)``: a walk of ``steps`` per-step decisions (no CoM shift) on ``seed``;
    returns (joint names, the joint targets sent less the gait's (ticks, joints) rad, each tick's plan
    time s, the walk's plan): what the in-step laws added to the gait's targets, and when."""

    def walk(config, seed: int, steps: int):
        import numpy as np

        from steadystep.sim.walk.session import WalkSession

        session = WalkSession(config)
        sent, planned, times = [], [], []
        command, run = session.world.command, session._run
        try:
            session.reset(seed)
            session.world.command = lambda q, qd: (sent.append(np.array(q)), command(q, qd))
            session._run = lambda traj: (planned.extend(traj.q), times.extend(traj.t), run(traj))
            for _ in range(steps):
                session.step((0.0, 0.0))
        finally:
            session.close()
        delta = np.array(sent) - np.array(planned)
        return session.generator.joint_names, delta, np.array(times), session.plan

    return walk
