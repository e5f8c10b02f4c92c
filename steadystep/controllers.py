"""Controllers by name: a picklable :class:`ControllerSpec` that a worker process turns into a callable
``act(observation, info) -> action`` and the env it walks on.

Kinds: ``open-loop`` (the gait alone), ``feedback`` (the per-step law of
:class:`steadystep.sim.control.feedback.FeedbackController`), ``constant`` (one of the 64 actions held all
walk), ``lookahead`` (the privileged reference of :mod:`steadystep.sim.walk.lookahead`), ``policy`` (a
``policy.pt``) and ``sb3`` (a Stable-Baselines3 model).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from steadystep.core.errors import CheckpointError
from steadystep.sim.task.env import UnevenWalkEnv
from steadystep.sim.task.env_config import EnvConfig

LEARNED_KINDS = ("policy", "sb3")
"""Controller kinds that were trained on their env, base controller included."""


@dataclass(frozen=True)
class ControllerSpec:
    """``kind`` is "open-loop", "feedback", "constant" (``action``), "lookahead", "policy" (``path`` of a
    policy.pt) or "sb3" (``path`` of a Stable-Baselines3 model trained on ``observation``)."""

    kind: str
    action: int = 0
    path: str = ""
    observation: str = "paper"
    """The observation an "sb3" model was trained on (policy files carry their own)."""
    algorithm: str = "dqn"
    """The algorithm of an "sb3" model: "dqn" or "ppo"."""

    @property
    def label(self) -> str:
        if self.kind == "constant":
            return f"constant action {self.action}"
        return self.kind

    def build(self, policy=None):
        """(act callable or None, observation mode). ``policy``: the policy file of a "policy" spec,
        already loaded from ``path`` (:func:`steadystep.rl.policy.load_policy`); None loads it here."""
        if self.kind == "open-loop":
            return None, "paper"
        if self.kind == "constant":
            from steadystep.sim.control.feedback import ConstantController

            constant = ConstantController(self.action)
            return constant.act, constant.observation
        if self.kind == "feedback":
            from steadystep.sim.control.feedback import FeedbackController

            controller = FeedbackController()
            return controller.act, controller.observation
        if self.kind == "lookahead":
            from steadystep.sim.walk.lookahead import LookaheadController

            return LookaheadController(), "paper"  # bound to the env by controller_env
        if self.kind == "policy":
            if policy is None:
                from steadystep.rl.policy import load_policy

                policy = load_policy(self.path)
            observation = policy_env_config(policy).observation if "env" in policy.metadata else "paper"
            return (lambda obs, info: policy.act(obs)), observation
        if self.kind == "sb3":
            from steadystep.studies.sb3 import load_sb3_policy

            act = load_sb3_policy(self.path, self.algorithm)
            return (lambda obs, info: act(obs)), self.observation
        raise ValueError(f"unknown controller kind {self.kind!r}")


def controller_env(spec: ControllerSpec, config: EnvConfig, *, policy=None, **env_options) -> tuple:
    """(controller, env): ``spec``'s controller and an :class:`~steadystep.sim.task.env.UnevenWalkEnv` of
    ``config`` with the observation the controller needs; a controller that plays the env's own
    simulation (the lookahead) comes bound to it. ``policy``: a "policy" spec's file, already loaded
    (:meth:`ControllerSpec.build`). ``env_options`` go to the env too (e.g. ``gui``).

    A baseline walks on the policy's terrain and robot, the ankle stabilizer included (low-level control,
    like the servo gains), but without its ``base_controller`` and deciding per step: the open loop is
    then the gait (and stabilizer) alone and a constant action a constant shift, not a residual over the
    feedback law, whatever the policy's decision mode."""
    controller, observation = spec.build(policy)
    changes = {"observation": observation}
    if spec.kind not in LEARNED_KINDS:
        changes["base_controller"] = "none"  # a residual policy's base law is part of it, not of the robot
        changes["decision"] = "step"  # the hand-made laws act per step (the zero action walks the same)
    env = UnevenWalkEnv(config.replace(**changes), **env_options)
    if hasattr(controller, "bind"):
        controller.bind(env)
    return controller, env


def policy_env_config(policy) -> EnvConfig:
    """The :class:`~steadystep.sim.task.env_config.EnvConfig` a policy file records (its metadata's ``env``
    table), validated: an error naming the file instead of a TypeError deep in the env."""
    env = policy.metadata.get("env", {})
    if not isinstance(env, dict):
        raise CheckpointError(policy.path, f"metadata 'env' is {env!r}, expected a table of env settings")
    return EnvConfig.from_dict(env, f"{policy.path} (metadata env)")


@contextlib.contextmanager
def fitted_env(config: EnvConfig, policies: Sequence = ()) -> Iterator[UnevenWalkEnv]:
    """The env of ``config`` with every policy of ``policies`` (None: none) checked against it
    (:func:`check_policy_fits`), closed on leaving the block: what a command builds first, so that bad
    terrain values and a policy that does not fit fail at once, before any walk."""
    env = UnevenWalkEnv(config)
    try:
        for policy in policies:
            if policy is not None:
                check_policy_fits(policy, env)
        yield env
    finally:
        env.close()


def check_policy_fits(policy, env) -> None:
    """CheckpointError unless the policy's network takes ``env``'s observation and gives its actions, and,
    for a policy deciding inside the step, unless ``env`` has the sensors (in the same order) and the
    heads it was trained with (two sets of heads or sensors can give networks of the same shape: the
    footstep head and the ankle head have nine values each)."""
    obs_dim, n_actions = math.prod(env.observation_space.shape), int(env.action_space.n)
    if (policy.obs_dim, policy.n_actions) != (obs_dim, n_actions):
        raise CheckpointError(
            policy.path,
            f"the policy takes {policy.obs_dim} observations and gives {policy.n_actions} actions; this env "
            f"has {obs_dim} and {n_actions} (a policy of another architecture or env)",
        )
    trained = policy_env_config(policy) if "env" in policy.metadata else None
    if trained is None or trained.decision != "tick":
        return
    for name, same in (("sensors", tuple.__eq__), ("heads", lambda a, b: set(a) == set(b))):
        theirs, ours = getattr(trained, name), getattr(env.config, name)
        if env.config.decision != "tick" or not same(tuple(theirs), tuple(ours)):
            raise CheckpointError(
                policy.path,
                f"the policy was trained with {name} {','.join(theirs)}; this env has "
                f"{','.join(ours) if env.config.decision == 'tick' else 'none (it decides per step)'}",
            )


def same_training(paths) -> list:
    """The policies of ``paths``, loaded; CheckpointError naming the file when one was trained on another
    task or env than the first (several policies are evaluated as runs of one task, on one env)."""
    from steadystep.rl.policy import load_policy

    policies = [load_policy(p) for p in paths]
    first = policies[0]
    reference = (first.metadata.get("task"), policy_env_config(first).to_dict())
    for policy in policies[1:]:
        task, env = policy.metadata.get("task"), policy_env_config(policy).to_dict()
        if task != reference[0]:
            raise CheckpointError(
                policy.path,
                f"trained on task {task!r}, {first.path} on {reference[0]!r}: evaluate them apart",
            )
        if env != reference[1]:
            differ = sorted(k for k in env if env[k] != reference[1].get(k))
            raise CheckpointError(
                policy.path,
                f"trained on another env than {first.path} ({', '.join(differ)} differ): evaluate them apart",
            )
    return policies
