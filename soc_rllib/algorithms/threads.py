"""Intra-op threads for the Learner's torch ops.

The networks here are tiny (mechanisms of 6 units, batches of a few hundred
steps): a second intra-op thread buys nothing and, when the other core is busy
(an EnvRunner, another trial), its spinning pool makes each op many times
slower (``benchmarks/results/design_choices.md``).
"""

from __future__ import annotations

import torch


def use_learner_threads(config) -> None:
    """One torch thread per CPU reserved for the Learner (``num_cpus_per_learner``; "auto" is 1)."""
    cpus = config.num_cpus_per_learner
    torch.set_num_threads(1 if cpus == "auto" else max(1, int(cpus)))
