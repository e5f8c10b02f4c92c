"""Simulation layer, in four parts each importing only the ones before it: ``physics`` (PyBullet world,
uneven terrain, load cells, the record format), ``control`` (the in-step and per-step laws), ``walk``
(walking episodes) and ``task`` (the Gymnasium environment, its settings, observations and heads).

Importing ``steadystep.sim`` registers the Gymnasium id ``steadystep/UnevenWalk-v0``.
"""

from steadystep.sim.task.registration import ENV_ID, register_envs

register_envs()

__all__ = ["ENV_ID", "register_envs"]
