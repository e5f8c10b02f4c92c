"""steadystep: steady biped walking on uneven ground.

The importable layers are top-level packages (``urdf``, ``kinematics``, ``gait``, ``sim``, ``rl``), as the
design card lays the repository out; this package holds only the command-line interface on top of them.
"""

__version__ = "0.1.0"
