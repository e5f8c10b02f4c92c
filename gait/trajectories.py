"""Elementary time profiles of the offline gait (paper, section 1).

Each profile maps a normalised phase ``tau`` in [0, 1] to a normalised displacement in [0, 1] with zero
velocity at both ends, so consecutive segments join without velocity jumps. Derivatives are with respect
to ``tau``; divide by the segment duration (s) to get per-second rates.
"""

from __future__ import annotations

import math


def cycloid(tau: float) -> float:
    """Compound-cycloid profile s(tau) = tau - sin(2 pi tau) / (2 pi): zero velocity and zero
    acceleration at both ends, used for the CoM transfers."""
    tau = min(max(tau, 0.0), 1.0)
    return tau - math.sin(2.0 * math.pi * tau) / (2.0 * math.pi)


def cycloid_rate(tau: float) -> float:
    """ds/dtau of :func:`cycloid`."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    return 1.0 - math.cos(2.0 * math.pi * tau)


def cycloid_accel(tau: float) -> float:
    """d2s/dtau2 of :func:`cycloid` (peak 2 pi at tau = 1/4)."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    return 2.0 * math.pi * math.sin(2.0 * math.pi * tau)


def cubic(tau: float) -> float:
    """Cubic polynomial 3 tau^2 - 2 tau^3 with zero velocity at both ends (swing-foot profiles)."""
    tau = min(max(tau, 0.0), 1.0)
    return tau * tau * (3.0 - 2.0 * tau)


def swing_height(tau: float, rise: float = 0.5) -> float:
    """Normalised swing-sole height: a cubic rise to 1 over the first ``rise`` share of the swing, a hold,
    and a mirrored cubic fall over the last ``rise`` share, so lift-off and touch-down have zero vertical
    velocity (``rise`` in (0, 0.5]; 0.5 peaks at mid-swing with no hold)."""
    if tau <= rise:
        return cubic(tau / rise)
    if tau >= 1.0 - rise:
        return cubic((1.0 - tau) / rise)
    return 1.0


def swing_progress(tau: float, delay: float = 0.0) -> float:
    """Normalised horizontal progress of the swing sole: still for the first and last ``delay`` share of
    the swing (the sole only lifts or lowers), a cubic in between (``delay`` in [0, 0.5))."""
    return cubic((tau - delay) / (1.0 - 2.0 * delay))
