"""Experiments on the biped: controllers by name, their evaluation over many seeds in parallel, the
constant-action search, Stable-Baselines3's learners, sweeps, benchmarks and the paper's reproduction.

This room sits on top of every other (``sim`` for the walks, ``rl`` for the learner); the command line
in ``steadystep.commands`` is a thin layer over it.
"""
