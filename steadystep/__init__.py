"""steadystep: steady biped walking on uneven ground.

One import package whose rooms are the repository's top-level folders (docs/architecture.md):
``steadystep.core`` (errors, settings, files), ``steadystep.urdf`` (robot files), ``steadystep.kinematics``
(Pinocchio model, IK), ``steadystep.gait`` (placo gait), ``steadystep.sim`` (PyBullet, the Gymnasium
env), ``steadystep.viewer`` (meshcat), ``steadystep.rl`` (a generic DQN), ``steadystep.studies``
and the command line (``steadystep.cli``).

Importing it registers the Gymnasium id ``steadystep/UnevenWalk-v0`` (it loads Gymnasium, not the
physics).
"""

from steadystep.sim.task.registration import ENV_ID, register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["ENV_ID", "__version__", "register_envs"]
