"""Figures of an offline gait: CoM and feet from above and from the side (like the paper's Fig. of the
offline gait), plus the lateral CoM and swing heights against time. Metres in the data, millimetres on
the axes."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle

from steadystep.core.files import atomic_path
from steadystep.gait.generator import JointTrajectory

MM = 1000.0


def plot_gait(traj: JointTrajectory, foot_size: tuple[float, float], path: str | os.PathLike) -> Path:
    """Draw ``traj`` into a PNG at ``path`` (written atomically) and return the path."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    top, side, lateral, height = axes.ravel()
    length, width = foot_size
    for x, y, _yaw, s in traj.footsteps:
        colour = "tab:blue" if s == 0 else "tab:red"
        top.add_patch(
            Rectangle(
                ((x - length / 2) * MM, (y - width / 2) * MM),
                length * MM,
                width * MM,
                fill=False,
                ec=colour,
                alpha=0.6,
            )
        )
    top.plot(traj.com[:, 0] * MM, traj.com[:, 1] * MM, "k-", lw=2, label="CoM")
    top.plot(
        traj.left_foot[:, 0] * MM, traj.left_foot[:, 1] * MM, ".", color="tab:blue", ms=2, label="left sole"
    )
    top.plot(
        traj.right_foot[:, 0] * MM, traj.right_foot[:, 1] * MM, ".", color="tab:red", ms=2, label="right sole"
    )
    top.set(title="From above", xlabel="x forward [mm]", ylabel="y left [mm]", aspect="equal")
    top.legend(loc="upper left", fontsize=8)
    side.plot(traj.left_foot[:, 0] * MM, traj.left_foot[:, 2] * MM, color="tab:blue", label="left sole")
    side.plot(traj.right_foot[:, 0] * MM, traj.right_foot[:, 2] * MM, color="tab:red", label="right sole")
    side.set(title="From the side: swing soles", xlabel="x forward [mm]", ylabel="z [mm]")
    side.legend(fontsize=8)
    lateral.plot(traj.t, traj.com[:, 1] * MM, "k-", label="CoM y")
    lateral.plot(traj.t, traj.com[:, 0] * MM, "k--", label="CoM x")
    lateral.set(title="CoM against time", xlabel="t [s]", ylabel="position [mm]")
    lateral.legend(fontsize=8)
    height.plot(traj.t, traj.left_foot[:, 2] * MM, color="tab:blue", label="left sole z")
    height.plot(traj.t, traj.right_foot[:, 2] * MM, color="tab:red", label="right sole z")
    height.set(title="Swing heights against time", xlabel="t [s]", ylabel="z [mm]")
    height.legend(fontsize=8)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path, ".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path
