"""Robot description data: the project's 12-DoF biped as a URDF file.

This is the bottom layer of steadystep: it holds files, not behaviour. ``BIPED_URDF`` is the path of
the default robot; ``kinematics`` is the one place that loads it.
"""

from pathlib import Path

URDF_DIR = Path(__file__).resolve().parent
BIPED_URDF = URDF_DIR / "steadystep_biped.urdf"

__all__ = ["BIPED_URDF", "URDF_DIR"]
