"""Gymnasium registration of ``steadystep/UnevenWalk-v0``.

``gymnasium.make("steadystep.sim:steadystep/UnevenWalk-v0")`` imports ``steadystep.sim`` (Gymnasium's
``module:id`` form), whose ``__init__`` calls :func:`register_envs`; after ``import steadystep`` (or
``import steadystep.sim``), ``gymnasium.make("steadystep/UnevenWalk-v0")`` works too. Keyword arguments of
``make`` go to :class:`steadystep.sim.task.env.UnevenWalkEnv`. Importing this module loads Gymnasium, not
the physics.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "steadystep/UnevenWalk-v0"


def register_envs() -> None:
    if ENV_ID not in gymnasium.registry:
        # no max_episode_steps: the env truncates itself at the end of the course
        gymnasium.register(
            id=ENV_ID, entry_point="steadystep.sim.task.env:UnevenWalkEnv", disable_env_checker=False
        )
