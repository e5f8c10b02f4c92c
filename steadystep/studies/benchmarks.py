"""Speed figures of the whole stack, measured side by side in one run (``steadystep bench``).

These machines are noisy, so every comparison is a ratio of two measurements taken in alternation, each
the median of ``repeats`` rounds. Nothing here asserts a speed: it prints what it measures.
"""

from __future__ import annotations

import functools
import statistics
import time
from collections.abc import Callable

import numpy as np

from steadystep.gait.params import GaitParams
from steadystep.kinematics import LegGeometry, leg_forward, leg_inverse, load_biped
from steadystep.kinematics.biped import describe_robot
from steadystep.rl.cartpole_speed import collection_rates, update_cost
from steadystep.rl.config import DQNConfig
from steadystep.rl.q_network import QNetwork
from steadystep.sim.physics.world import PhysicsConfig
from steadystep.sim.task.env import UnevenWalkEnv

BENCH_KEYS = (
    "physics_steps_per_s",
    "loop_steps_per_s",
    "loop_vs_physics",
    "ik_placo_us",
    "ik_closed_form_us",
    "dqn_update_us",
    "torch_floor_us",
    "dqn_update_vs_floor",
    "train_env_steps_per_s",
    "sb3_env_steps_per_s",
    "train_vs_sb3",
    "workers_speedup",
)


def _median_pair(a: Callable[[], float], b: Callable[[], float], repeats: int) -> tuple[float, float]:
    """Alternate a() and b() ``repeats`` times; medians of each."""
    xs, ys = [], []
    for _ in range(repeats):
        xs.append(a())
        ys.append(b())
    return statistics.median(xs), statistics.median(ys)


def physics_and_loop(repeats: int = 3, n_steps: int = 4, robot: str = "biped") -> tuple[float, float]:
    """(bare PyBullet steps/s of the robot standing, physics steps/s of the full walking loop), on flat
    ground with the robot's default gait and physics settings.

    The loop is what training and evaluation run: the env's ``step`` (its default settings: no ankle
    stabilizer, the paper's decision at each step start, open loop) through the walk's one tick loop,
    with a Q-network forward per decision; its rate counts the physics steps the walk ran (the standing
    phase and the goal hold included) over the walk's wall time, its reset included. The bare rate
    steps the same world, at the same rate and solver settings, for as long as the plan.
    """
    env = _bench_env(robot, n_steps)
    session = env.session
    net = QNetwork(env.observation_space.shape[0], int(env.action_space.n), (64, 64))

    def bare() -> float:
        return _bare_rate(env)

    def loop() -> float:
        import torch

        t = time.perf_counter()
        obs, _ = env.reset(seed=0)
        done = False
        while not done:
            with torch.no_grad():
                net(torch.as_tensor(obs, dtype=torch.float32)).argmax()
            obs, _, terminated, truncated, _ = env.step(0)
            done = terminated or truncated
        elapsed = time.perf_counter() - t
        return len(session.tilt) * session.substeps / elapsed

    try:
        return _median_pair(bare, loop, repeats)
    finally:
        env.close()


REFERENCE_RATE = 9500.0
"""Bare physics steps/s of a normal-speed hour on the 2-core machines: wall times are quoted scaled to it."""


def physics_rate(repeats: int = 3) -> float:
    """:func:`physics_and_loop`'s bare physics rate alone (steps/s, the median of ``repeats``): our biped
    standing on flat ground, for as long as the bench walk's plan."""
    env = _bench_env()
    try:
        return statistics.median([_bare_rate(env) for _ in range(repeats)])
    finally:
        env.close()


def _bench_env(robot: str = "biped", n_steps: int = 4) -> UnevenWalkEnv:
    """The bench walk's env: ``robot`` on flat ground, ``n_steps`` steps and no extra ones."""
    return UnevenWalkEnv(robot=robot, terrain="flat", n_steps=n_steps, extra_steps=0)


def _bare_rate(env: UnevenWalkEnv) -> float:
    """Physics steps/s of ``env``'s world stepped bare from its reset, for as long as its plan."""
    session = env.session
    n_bare = session.generator.n_ticks * session.substeps
    env.reset(seed=0)
    t = time.perf_counter()
    session.world.step(n_bare)
    return n_bare / (time.perf_counter() - t)


def ik_costs(n: int = 2000, repeats: int = 3) -> tuple[float, float]:
    """(placo whole-body solve, closed-form leg IK) in microseconds per solve."""
    from steadystep.gait.generator import GaitGenerator

    gen = GaitGenerator(GaitParams(n_steps=1))
    s = gen.plan.sample(0.0)
    ik = gen.ik
    biped = load_biped()
    geom = LegGeometry.from_biped(biped, "left")
    rng = np.random.default_rng(0)
    targets = [
        leg_forward(geom, [0.0, 0.0, -0.5 + 0.1 * u, 1.0 + 0.1 * v, -0.5, 0.0])
        for u, v in rng.random((64, 2))
    ]
    wiggle = rng.normal(0, 1e-4, (64, 3))

    def placo_solve() -> float:
        t = time.perf_counter()
        for i in range(n):
            ik.solve(s.left_foot, s.right_foot, s.com + wiggle[i % 64], iterations=1)
        return (time.perf_counter() - t) / n * 1e6

    def closed_form() -> float:
        t = time.perf_counter()
        for i in range(n):
            leg_inverse(geom, targets[i % 64])
        return (time.perf_counter() - t) / n * 1e6

    return _median_pair(placo_solve, closed_form, repeats)


def training_rates(episodes: int = 6, n_steps: int = 3) -> tuple[float, float | None]:
    """(our DQN, SB3's DQN) env steps per second training on the same short walking env."""
    from steadystep.rl.trainer import train

    env_fn = functools.partial(UnevenWalkEnv, n_steps=n_steps)
    config = DQNConfig(learning_starts=4, checkpoint_every=0)
    t = time.perf_counter()
    result = train(env_fn, config, episodes=episodes, progress=False)
    ours = result.global_step / (time.perf_counter() - t)
    try:
        from stable_baselines3 import DQN
        from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

        from steadystep.studies.sb3 import sb3_kwargs
    except ImportError:
        return ours, None
    env = env_fn()
    model = DQN("MlpPolicy", env, seed=0, verbose=0, device="cpu", **sb3_kwargs(config))
    t = time.perf_counter()
    model.learn(total_timesteps=episodes * 100, callback=StopTrainingOnMaxEpisodes(episodes))
    sb3 = model.num_timesteps / (time.perf_counter() - t)
    env.close()
    return ours, sb3


def workers_speedup(episodes: int = 16, n_steps: int = 3, repeats: int = 3) -> float:
    """Episode collection on the walking env with 2 worker processes vs 1 (steps/s ratio): the same
    ``episodes`` walks of ``n_steps`` steps, both pools open, timed one after the other in each of
    ``repeats`` rounds; the median of the rounds' ratios."""
    env_fn = functools.partial(UnevenWalkEnv, n_steps=n_steps)
    probe = env_fn()  # the network takes the env's own state (the default one is not the paper's 2)
    try:
        net = QNetwork(probe.observation_space.shape[0], int(probe.action_space.n), (64, 64))
    finally:
        probe.close()
    pairs = collection_rates(env_fn, net, 2, 0.01, episodes=episodes, rounds=repeats)
    return statistics.median(two / one for one, two in pairs)


def robot_physics(robots: list[str], repeats: int = 3, say: Callable[[str], None] = lambda m: None) -> dict:
    """Per robot: bare PyBullet and walking-loop physics steps/s (medians of ``repeats`` rounds, each
    round measuring every robot in turn), the loop's real-time factor, and the loop's speed relative to
    the project biped's, always measured beside them."""
    described = {}
    for name in ["biped", *robots]:
        robot = describe_robot(name)
        described.setdefault(robot.key, (name, robot))
    rounds: dict = {key: [] for key in described}
    for i in range(repeats):
        for key, (name, _) in described.items():
            say(f"physics of {name} (round {i + 1} of {repeats})")
            rounds[key].append(physics_and_loop(1, robot=name))
    out: dict = {}
    for key, (_, robot) in described.items():
        bare = statistics.median(r[0] for r in rounds[key])
        loop = statistics.median(r[1] for r in rounds[key])
        out[robot.name] = {
            "physics_steps_per_s": round(bare, 1),
            "loop_steps_per_s": round(loop, 1),
            "loop_real_time_factor": round(loop / PhysicsConfig().replace(**robot.physics).physics_rate, 3),
        }
    reference = next(iter(out.values()))["loop_steps_per_s"]
    for figures in out.values():
        figures["loop_vs_biped"] = round(figures["loop_steps_per_s"] / reference, 3)
    return out


def run_benchmarks(repeats: int = 3, say: Callable[[str], None] = lambda m: None) -> dict:
    """Every figure of :data:`BENCH_KEYS`."""
    out: dict = {}
    say("physics vs. walking loop")
    out["physics_steps_per_s"], out["loop_steps_per_s"] = physics_and_loop(repeats)
    out["loop_vs_physics"] = out["loop_steps_per_s"] / out["physics_steps_per_s"]
    say("IK")
    out["ik_placo_us"], out["ik_closed_form_us"] = ik_costs(repeats=repeats)
    say("DQN update vs. torch floor")
    floor, update = update_cost()
    out["dqn_update_us"], out["torch_floor_us"] = update * 1e6, floor * 1e6
    out["dqn_update_vs_floor"] = update / floor
    say("training throughput: ours vs. Stable-Baselines3")
    out["train_env_steps_per_s"], out["sb3_env_steps_per_s"] = training_rates()
    sb3 = out["sb3_env_steps_per_s"]
    out["train_vs_sb3"] = out["train_env_steps_per_s"] / sb3 if sb3 else None
    say("episode collection: 2 workers vs. 1")
    out["workers_speedup"] = workers_speedup(repeats=repeats)
    return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in out.items()}
