"""``steadystep view``: show an episode in the meshcat 3-D viewer, live or as a static HTML file.

Sources (exactly one):

* ``--record FILE.npz``: a recorded episode (the simulator's NPZ format);
* ``--gait``: the offline gait plan, kinematically (joint targets and planned CoM, no physics);
* ``--terrain KIND [--seed N] [--policy policy.pt]``: simulate an episode now, then show it.

Output: by default a meshcat server starts on 127.0.0.1 (its URL is printed first), the episode is
replayed once in real time (``--speed`` scales it) and the command exits; ``--hold`` keeps the server up
afterwards (Ctrl-C ends it) and ``--wait`` waits for a browser before replaying. With ``--html OUT.html``
no server starts: a self-contained page with the replay as an animation is written and the command exits.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from steadystep.commands.common import add_robot_option, non_negative_int
from steadystep.core.errors import InvalidParameter, SteadystepError


class ViewArgumentError(SteadystepError):
    """Options of ``steadystep view`` that do not go together."""


def add_parser(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "view",
        help="show an episode, the offline gait or a live run in the meshcat 3-D viewer",
        description=__doc__.splitlines()[0],
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--record", metavar="FILE.npz", help="replay a recorded episode")
    source.add_argument("--gait", action="store_true", help="show the offline gait plan kinematically")
    source.add_argument(
        "--terrain", metavar="KIND", help="simulate an episode on this terrain (flat, uneven), then show it"
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=None, help="terrain seed for --terrain (default 0)"
    )
    parser.add_argument("--policy", metavar="POLICY.pt", help="DQN policy for --terrain (default: no shift)")
    add_robot_option(parser, role="the robot of --gait and --terrain")
    parser.add_argument("--speed", type=float, default=1.0, help="replay speed factor (default 1: real time)")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per second drawn (default 30)")
    parser.add_argument(
        "--html", metavar="OUT.html", help="write a self-contained HTML replay instead of starting a server"
    )
    parser.add_argument(
        "--hold",
        nargs="?",
        type=float,
        const=math.inf,
        default=0.0,
        metavar="SECONDS",
        help="keep the server up after the replay (for SECONDS, or until Ctrl-C)",
    )
    parser.add_argument("--wait", action="store_true", help="wait for a browser to connect before replaying")
    parser.add_argument("--zmq-url", help="use a running meshcat server (e.g. tcp://127.0.0.1:6000)")
    parser.add_argument(
        "--host", default="127.0.0.1", help="loopback address the server listens on (default 127.0.0.1)"
    )
    parser.add_argument(
        "--no-follow", action="store_true", help="fixed camera instead of one following the robot"
    )
    parser.set_defaults(run=run)
    return parser


def _check_args(args) -> None:
    if args.terrain is None and (args.seed is not None or args.policy is not None):
        raise ViewArgumentError("--seed and --policy go with --terrain")
    if not (math.isfinite(args.speed) and args.speed > 0):
        raise InvalidParameter("--speed", args.speed, "must be a positive number")
    if not (math.isfinite(args.fps) and 0 < args.fps <= 240):
        raise InvalidParameter("--fps", args.fps, "must be in (0, 240]")
    if not (args.hold >= 0):
        raise InvalidParameter("--hold", args.hold, "must be >= 0 seconds")
    if args.html is not None:
        if Path(args.html).is_dir():
            raise ViewArgumentError(f"--html {args.html}: is a directory")
        live_only = (("--hold", args.hold > 0), ("--wait", args.wait), ("--zmq-url", args.zmq_url))
        extra = [opt for opt, given in live_only if given]
        if extra:
            raise ViewArgumentError(f"--html writes a file and starts no server: drop {', '.join(extra)}")


# --- the episode to show ------------------------------------------------------------------------------


def gait_record(params=None, robot=None):
    """The offline gait plan (:func:`steadystep.gait.generator.plan_gait`) of ``robot`` (default: the
    project's biped) as an episode record: joint targets, the IK trunk position (orientation:
    ``params.trunk_pitch`` about y), planned CoM as both measured and target CoM, planned soles and
    footsteps, zero CoM shifts, no obstacles, no rates or forces."""
    import numpy as np

    from steadystep.gait.generator import plan_gait
    from steadystep.gait.params import robot_gait
    from steadystep.kinematics import describe_robot
    from steadystep.sim.physics.record import make_record

    robot = robot or describe_robot()
    params = params or robot_gait(robot.gait, source=robot.source)
    traj = plan_gait(params, robot=robot)
    n = len(traj)
    pitch = float(params.trunk_pitch)
    quat = np.tile([0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)], (n, 1))
    support = np.asarray(traj.support)
    contacts = np.stack([support != 2, support != 1], axis=1)  # 0 both, 1 left, 2 right
    return make_record(
        source="<gait plan>",
        t=traj.t,
        joint_names=np.array(traj.joint_names),
        q_joints=traj.q,
        base_pos=traj.trunk,
        base_quat_xyzw=quat,
        roll=np.zeros(n),
        pitch=np.full(n, pitch),
        roll_rate=np.zeros(n),
        pitch_rate=np.zeros(n),
        com=traj.com,
        com_target=traj.com,
        left_foot=traj.left_foot,
        right_foot=traj.right_foot,
        contacts=contacts,
        foot_forces=np.zeros((n, 2)),
        step_index=traj.step,
        actions=np.zeros((params.n_steps, 2)),
        footsteps=traj.footsteps,
        obstacles=np.zeros((0, 6)),
        urdf=np.array(str(robot.urdf_path)),
        meta_json={
            "mode": "gait",
            "robot": robot.key,
            "n_steps": params.n_steps,
            "step_length": params.step_length,
        },
    )


def live_record(terrain: str, seed: int = 0, policy_path: str | None = None, robot: str | None = None):
    """Simulate one episode on ``terrain`` with ``seed``, open loop or with the policy (walked on its own
    env, as ``steadystep walk --policy`` does), and return its record."""
    from steadystep.controllers import (
        ControllerSpec,
        check_policy_fits,
        controller_env,
        policy_env_config,
    )
    from steadystep.sim.task.env_config import EnvConfig

    config, spec, policy = EnvConfig(), ControllerSpec("open-loop"), None
    if policy_path is not None:
        if not Path(policy_path).is_file():
            raise ViewArgumentError(f"--policy {policy_path}: no such file")
        from steadystep.rl.policy import load_policy

        policy = load_policy(policy_path)
        config, spec = policy_env_config(policy).for_evaluation(), ControllerSpec("policy", path=policy_path)
    changes = {"terrain": terrain} | ({"robot": robot} if robot else {})
    config = config.replace("--terrain", **changes)  # before the physics engine is imported

    from steadystep.sim.physics.record import load_record
    from steadystep.sim.task.rollout import run_episode

    controller, env = controller_env(spec, config)
    try:
        if policy is not None:
            check_policy_fits(policy, env)
        with tempfile.TemporaryDirectory(prefix="steadystep-view-") as tmp:
            path = Path(tmp) / f"{terrain}-seed{seed}.npz"
            meta = {"policy": Path(policy_path).name if policy_path else "none"}
            run_episode(env, controller, seed=seed, record=path, meta=meta)
            return load_record(path)
    finally:
        env.close()


def _source_record(args):
    from steadystep.sim.physics.record import load_record

    if args.record is not None:
        return load_record(args.record)
    if args.gait:
        from steadystep.kinematics import describe_robot

        return gait_record(robot=describe_robot(args.robot))
    return live_record(args.terrain, 0 if args.seed is None else args.seed, args.policy, args.robot)


# --- the command --------------------------------------------------------------------------------------


def run(args) -> int:
    _check_args(args)
    from steadystep.viewer import SceneViewer, export_static_html

    record = _source_record(args)
    follow = not args.no_follow
    if args.html is not None:
        out = export_static_html(record, args.html, fps=args.fps, follow=follow)
        print(f"wrote {out} ({record.duration:.1f} s replay; open it in a browser, no server needed)")
        return 0
    with SceneViewer.open(zmq_url=args.zmq_url, host=args.host, verbose=False) as viewer:
        print(f"meshcat viewer: {viewer.url}", flush=True)
        if args.wait:
            print("waiting for a browser to open that URL ...", flush=True)
            viewer.wait_for_browser()
        viewer.show_record(record, speed=args.speed, fps=args.fps, follow=follow)
        if args.hold > 0:
            forever = math.isinf(args.hold)
            until = "until Ctrl-C" if forever else f"for {args.hold:g} s"
            print(f"replay done; serving {until}", flush=True)
            deadline = time.monotonic() + args.hold
            try:
                while time.monotonic() < deadline:
                    time.sleep(min(0.5, max(0.0, deadline - time.monotonic())))
            except KeyboardInterrupt:
                pass
    return 0
