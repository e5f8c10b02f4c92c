"""Numerical inverse kinematics: damped least squares on Pinocchio's frame Jacobian.

Slower than :mod:`steadystep.kinematics.leg_ik` but needs no particular leg layout: it moves the joints that
support a frame (by default the leg the frame belongs to; the free-flyer base stays put) until the frame
reaches a target pose. The error is ``e = log6(T_target^-1 T_frame)`` (a twist in the frame, m and rad),
its Jacobian ``Jlog6(.) @ J_local``; each step solves ``(J J^T + damping I) y = e`` and moves
``dq = -J^T y``, then clips the joints to their limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from steadystep.core.errors import InvalidParameter, UnreachablePose

if TYPE_CHECKING:
    from steadystep.kinematics.biped import Biped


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


__all__ = ["solve_frame_ik", "supporting_joints"]
