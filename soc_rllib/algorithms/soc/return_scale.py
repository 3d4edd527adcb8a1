"""The running scale of an env's discounted returns, which ``normalize_rewards`` divides replayed rewards by.

SOC's fixed temperature and termination margin are sized for returns in [0, 1] (the thesis's sparse-reward
domains); on an env whose returns run to hundreds they stop mattering (``benchmarks/results/cartpole.md``).
Dividing each replayed reward by the standard deviation of the discounted return so far, per env step (the
reward scaling of Engstrom et al., 2020, "Implementation Matters in Deep Policy Gradients", as gymnasium's
``NormalizeReward`` wrapper does it), brings any env's returns near unit scale. Unlike that wrapper, the replay
buffer and every reported return keep the env's own rewards: only the Learner's batch is scaled, always by the
latest scale, so a transition replayed late is read on the same scale as a fresh one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.signal import lfilter


class ReturnScale:
    """Mean and variance (Chan et al.'s merge of Welford's sums) of the running discounted return of every step.

    The running return of an episode's step t is ``G_t = r_t + gamma G_{t-1}`` with ``G_{-1} = 0``, carried
    across the fragments an EnvRunner sends of one episode (matched by the episode's id) and dropped when the
    episode ends.
    """

    def __init__(self, gamma: float) -> None:
        self.gamma = float(gamma)
        self.count = 0
        self.mean = 0.0
        self.sum_squares = 0.0  # sum of squared deviations from the mean
        self._open_returns: dict[str, float] = {}

    @property
    def scale(self) -> float:
        """The returns' standard deviation; 1 until two returns differ (no scale is known before)."""
        variance = self.sum_squares / self.count if self.count else 0.0
        return float(np.sqrt(variance)) if variance > 0.0 else 1.0

    def update(self, episodes: list) -> None:
        """Add the running returns of the steps in ``episodes`` (SingleAgentEpisode fragments)."""
        for episode in episodes:
            rewards = np.asarray(episode.get_rewards(), dtype=np.float64)
            carried = self._open_returns.pop(episode.id_, 0.0)
            if len(rewards):
                returns, _ = lfilter([1.0], [1.0, -self.gamma], rewards, zi=[self.gamma * carried])
                self._add(returns)
                carried = float(returns[-1])
            if not episode.is_done:
                self._open_returns[episode.id_] = carried

    def _add(self, values: np.ndarray) -> None:
        count = len(values)
        mean = float(values.mean())
        total = self.count + count
        delta = mean - self.mean
        self.sum_squares += float(((values - mean) ** 2).sum()) + delta**2 * self.count * count / total
        self.mean += delta * count / total
        self.count = total

    def get_state(self) -> dict[str, Any]:
        """The statistics; an episode still open at a checkpoint is not carried (a restored trial resets its envs)."""
        return {"count": self.count, "mean": self.mean, "sum_squares": self.sum_squares}

    def set_state(self, state: dict[str, Any]) -> None:
        self.count, self.mean, self.sum_squares = state["count"], state["mean"], state["sum_squares"]
        self._open_returns = {}
