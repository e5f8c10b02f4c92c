"""The bottom layer: the project's errors, value checks, settings tables, atomic file output, TOML
reading, and the process helpers (Ctrl-C in workers, C libraries' stderr).

It imports only the standard library, so every layer, the command line's ``--help`` included, can use
it without loading Pinocchio, placo, PyBullet or torch.
"""
