"""Numerical inverse kinematics: damped least squares, on a robot's frames or on one leg's chain.

Slower than the closed form of :mod:`steadystep.kinematics.leg_ik` but needs no particular leg layout.

:func:`solve_frame_ik` moves the joints that support a frame of a loaded robot (by default the leg the
frame belongs to; the free-flyer base stays put) until the frame reaches a target pose. The error is
``e = log6(T_target^-1 T_frame)`` (a twist in the frame, m and rad), its Jacobian ``Jlog6(.) @ J_local``;
each step solves ``(J J^T + damping I) y = e`` and moves ``dq = -J^T y``, then clips the joints to their
limits.

:func:`solve_chain_ik` does the same for a :class:`~steadystep.kinematics.leg_ik.LegChain` (six revolute
joints, no Pinocchio model), with the error in the trunk frame (position, and the rotation vector that
turns the sole onto the target) and the chain's geometric Jacobian: what ``leg_inverse`` uses for a leg
the closed form cannot solve.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from steadystep.core.errors import InvalidParameter, UnreachablePose

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped
    from steadystep.kinematics.leg_ik import LegChain

CHAIN_TOLERANCE = 1e-10
"""A chain solve has converged when the sole is this close to its target (m, and rad of rotation)."""
CHAIN_STARTS = 8
"""Starts a chain solve tries besides the caller's and the chain's own: drawn within the joint limits."""


def supporting_joints(biped: Biped, frame: str | int) -> list[str]:
    """Names of the actuated joints between the root and ``frame`` (base excluded)."""
    model = biped.model
    joint = model.frames[biped.frame_id(frame)].parentJoint
    return [model.names[j] for j in model.supports[joint] if j >= 2]


def solve_frame_ik(
    biped: Biped,
    q0: np.ndarray,
    frame: str | int,
    target: pin.SE3,
    *,
    relative_to: str | int | None = None,
    joints: Sequence[str] | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
    damping: float = 1e-10,
    max_step: float = 0.5,
) -> np.ndarray:
    """A configuration near ``q0`` where ``frame`` has the pose ``target``.

    Args:
        biped: the robot.
        q0: start configuration (nq); the base and the joints not in ``joints`` keep their values.
        frame: frame name or id (e.g. ``biped.foot_frame("left")``).
        target: desired pose of ``frame``, in the world, or in the frame ``relative_to`` (e.g.
            ``biped.trunk_frame``) taken at ``q0``.
        joints: joint names allowed to move; default :func:`supporting_joints`.
        tol: convergence threshold on ``|e|`` (m and rad mixed, as a twist).
        max_iter: iteration budget.
        damping: Levenberg damping added to ``J J^T``; small values give Gauss-Newton steps.
        max_step: largest joint step norm per iteration (rad).

    Raises:
        UnreachablePose: no convergence within ``max_iter`` (target out of reach or of joint limits);
            the message gives the remaining position and orientation errors.
    """
    model, data = biped.model, biped.data
    fid = biped.frame_id(frame)
    q = np.array(q0, dtype=float)
    if q.shape != (model.nq,):
        raise InvalidParameter("q0", q.shape, f"expected a configuration of size nq={model.nq}")
    if relative_to is not None:
        target = biped.frame_pose(q, relative_to) * target
    names = supporting_joints(biped, fid) if joints is None else list(joints)
    if not names:
        raise InvalidParameter("joints", names, "no actuated joint moves this frame")
    cols, idx_q = [], []
    for name in names:
        if not model.existJointName(name):
            raise InvalidParameter("joints", name, f"no such joint in {biped.name}")
        jmodel = model.joints[model.getJointId(name)]
        cols += range(jmodel.idx_v, jmodel.idx_v + jmodel.nv)
        idx_q += range(jmodel.idx_q, jmodel.idx_q + jmodel.nq)
    lower, upper = model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]
    target_inv = target.inverse()
    dq = np.zeros(model.nv)
    eye6 = np.eye(6)
    err = np.full(6, np.inf)
    for _ in range(max_iter):
        pin.forwardKinematics(model, data, q)
        current = pin.updateFramePlacement(model, data, fid)
        err_M = target_inv * current
        err = pin.log6(err_M).vector
        if float(err @ err) < tol * tol:
            return q
        J = pin.Jlog6(err_M) @ pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, cols]
        step = -J.T @ np.linalg.solve(J @ J.T + damping * eye6, err)
        norm = float(np.linalg.norm(step))
        if norm > max_step:
            step *= max_step / norm
        dq[:] = 0.0
        dq[cols] = step
        q = pin.integrate(model, q, dq)
        q[idx_q] = np.clip(q[idx_q], lower, upper)
    raise UnreachablePose(
        f"frame {model.frames[fid].name!r}: no convergence in {max_iter} iterations; remaining error "
        f"{np.linalg.norm(err[:3]):.3g} m, {np.linalg.norm(err[3:]):.3g} rad"
    )


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of the 3x3 rotation ``R``."""
    return np.asarray(pin.log3(R), dtype=float)


def _chain_error(chain: LegChain, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(error 6: position m and rotation vector rad, trunk frame; geometric Jacobian 6 x 6) at ``q``."""
    T, axes, origins = chain.frames(q)
    error = np.concatenate([target[:3, 3] - T[:3, 3], _rotation_vector(target[:3, :3] @ T[:3, :3].T)])
    J = np.vstack([np.cross(axes, T[:3, 3] - origins).T, axes.T])
    return error, J


def solve_chain_ik(
    chain: LegChain,
    target: np.ndarray,
    lower: Sequence[float],
    upper: Sequence[float],
    start: Sequence[float] | np.ndarray | None = None,
    *,
    max_iter: int = 50,
    max_step: float = 0.5,
) -> np.ndarray:
    """The six angles (rad, within [``lower``, ``upper``]) that put the chain's sole at ``target`` (4x4,
    trunk frame, m), to within :data:`CHAIN_TOLERANCE`.

    Levenberg-Marquardt steps ``dq = J^T (J J^T + damping I)^-1 e`` (at most ``max_step`` rad each,
    clipped to the limits; the damping shrinks after a step that lowers the error and grows after one
    that does not, which is then undone) from ``start``, then from ``chain.start`` (a bent knee), then
    from :data:`CHAIN_STARTS` angles drawn within the limits (a fixed seed: the same answer every call).

    Raises:
        UnreachablePose: no start converged within ``max_iter`` steps; the message gives the closest
            one's remaining position and rotation errors.
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    draws = np.random.default_rng(0).uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), (CHAIN_STARTS, 6))
    starts = ([] if start is None else [np.asarray(start, dtype=float)]) + [np.asarray(chain.start), *draws]
    closest = (np.inf, np.zeros(6))
    eye6 = np.eye(6)
    for first in starts:
        q = np.clip(first.astype(float), lo, hi)
        error, J = _chain_error(chain, q, target)
        size, damping = float(np.linalg.norm(error)), 1e-6
        for _ in range(max_iter):
            if size < CHAIN_TOLERANCE:
                return q
            step = J.T @ np.linalg.solve(J @ J.T + damping * eye6, error)
            norm = float(np.linalg.norm(step))
            if norm > max_step:
                step *= max_step / norm
            trial = np.clip(q + step, lo, hi)
            trial_error, trial_J = _chain_error(chain, trial, target)
            trial_size = float(np.linalg.norm(trial_error))
            if trial_size < size:
                q, error, J, size, damping = trial, trial_error, trial_J, trial_size, max(damping / 3, 1e-12)
            elif damping > 1e3:  # no step lowers the error: a joint limit or a local minimum holds it
                break
            else:
                damping *= 4
        if size < closest[0]:
            closest = (size, error)
    if closest[0] < CHAIN_TOLERANCE:
        return q
    error = closest[1]
    raise UnreachablePose(
        f"no solution within the joint limits from {len(starts)} starts of the numerical leg IK; the closest "
        f"leaves the sole {np.linalg.norm(error[:3]):.3g} m and {np.linalg.norm(error[3:]):.3g} rad from "
        "the target"
    )


__all__ = ["CHAIN_STARTS", "CHAIN_TOLERANCE", "solve_chain_ik", "solve_frame_ik", "supporting_joints"]
