"""Which terrain seeds each use of the toolkit walks, so that no result is judged on a seed it was tuned,
trained or selected on.

=====================  ==================================================================
seeds                  used by
=====================  ==================================================================
s * 1000003 + k        training episode k of run seed s (:func:`steadystep.rl.episode.episode_seed`)
10000 ...              the unseen evaluation courses of ``eval`` and ``reproduce``
s + 5000               the reproduction's scenario course of run seed s
20000 ...              validation during training: the best policy is chosen on these
30000 ...              tuning the hand-made controllers' gains and the tasks' defaults (docs/regime.md)
=====================  ==================================================================
"""

EVAL_SEED = 10_000
"""First seed of the unseen evaluation courses (``eval``, ``reproduce``): the training seeds of run
seed s are ``s * 1000003 + episode``, far from these."""
SCENARIO_SEED_OFFSET = 5_000
"""The reproduction's scenario course of run seed s is terrain seed s + this."""
VALIDATION_SEED = 20_000
"""First seed of the validation courses: every run of every task validates on the same ones
(:mod:`steadystep.rl.validation`), which neither training nor the evaluations walk."""
TUNING_SEED = 30_000
"""First seed of the courses the hand-made controllers' gains and the tasks' defaults are tuned on."""
PAPER_TERRAIN_SEEDS = 0
"""Unseen seeds of ``reproduce``'s statistics at the paper's 3 mm obstacles (``--paper-terrain-seeds``).
None by default: 100 of them (open loop and DQN) add about 2 minutes to a run that must fit in 10."""
EPISODES_TICK = 150
"""Training episodes of ``reproduce``'s in-step DQN (``--episodes-tick``), which the 12-minute budget
of ``make demo`` holds beside the per-step DQN's 360 (docs/reproduction.md has its timing)."""
