"""Intra-op threads for the Learner's torch ops, set only in processes made for a Learner.

The networks here are tiny (mechanisms of 6 units, batches of a few hundred
steps): a second intra-op thread buys nothing and, when the other core is busy
(an EnvRunner, another trial), its spinning pool makes each op many times
slower (``benchmarks/results/design_choices.md``). ``torch.set_num_threads`` is
process-wide, so it is set where the process is ours: a Learner actor
(``num_learners > 0``) and a trial of the Tune runner. ``build_algo()`` in a
user's own process (``num_learners=0``: the Learner lives there) leaves that
process's threads alone; call :func:`set_learner_threads` there to get the same speed.
"""

from __future__ import annotations

import torch


def set_learner_threads(config) -> None:
    """One torch thread per CPU reserved for the Learner (``num_cpus_per_learner``; "auto" is 1), process-wide."""
    cpus = config.num_cpus_per_learner
    torch.set_num_threads(1 if cpus == "auto" else max(1, int(cpus)))


def set_threads_in_learner_actor(config) -> None:
    """:func:`set_learner_threads` when this Learner is an actor of its own; nothing in the user's process."""
    if config.num_learners > 0:
        set_learner_threads(config)
