"""Simulation layer: PyBullet world, uneven terrain, walking episodes and the Gymnasium environment.

Importing ``sim`` registers the Gymnasium id ``steadystep/UnevenWalk-v0``.
"""

from steadystep.sim.task.registration import ENV_ID, register_envs

register_envs()

__all__ = ["ENV_ID", "register_envs"]
