"""Physics: the PyBullet world (robot, servos, contacts), the terrain, the soles' load cells and the
record format of a walk. Imports no other part of ``sim``."""
