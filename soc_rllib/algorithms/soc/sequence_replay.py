"""SOC's replay: RLlib's episode replay buffer, cutting padded sequence batches itself.

The buffer stores, evicts and checkpoints RLlib ``SingleAgentEpisode`` objects
exactly as ``EpisodeReplayBuffer`` does. Only sampling differs: instead of
building an episode slice per sequence (and a learner connector then reading
the slices back), :meth:`SequenceEpisodeReplayBuffer.sample_sequences` copies
each sequence straight from the stored episodes' arrays into the ``[N, T]``
batch the Learner consumes, several times faster than RLlib's sampling plus
batching (``benchmarks/results/design_choices.md``).

Each sequence holds every observation including the one after its last step
(the bootstrap state: no separate NEXT_OBS pass), the option stored with each
step, the recurrent state the EnvRunner had before the first step and a loss
mask. The mask excludes padding and, for sequences that start mid-episode, the
first ``burn_in_length`` steps, whose only job is to refresh a stale stored state.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.utils.replay_buffers.episode_replay_buffer import EpisodeReplayBuffer

from soc_rllib.algorithms.soc.columns import LOSS_MASK, OPTION, OPTIONS, SEQUENCE_LENGTHS

StateDict = Mapping[str, np.ndarray]


@dataclass(frozen=True)
class _EpisodeColumns:
    """Views of one stored episode's arrays (no copies: the buffer's memory stays as it is)."""

    length: int
    t_started: int
    terminated: bool
    observations: np.ndarray  # [L + 1, ...]
    actions: np.ndarray  # [L, ...]
    rewards: np.ndarray  # [L]
    options: np.ndarray  # [L]
    states_after: dict[str, np.ndarray]  # the module state after each step, [L, ...]
    state_before_first: dict[str, np.ndarray] | None  # from the lookback, if the episode was cut

    @classmethod
    def of(cls, episode: SingleAgentEpisode) -> _EpisodeColumns:
        length = len(episode)
        state_before_first = None
        if episode.t_started > 0 and episode.extra_model_outputs[Columns.STATE_OUT].lookback > 0:
            state_before_first = episode.get_extra_model_outputs(Columns.STATE_OUT, -1, neg_index_as_lookback=True)
        return cls(
            length=length,
            t_started=episode.t_started,
            terminated=episode.is_terminated,
            observations=np.asarray(episode.get_observations(slice(0, length + 1))),
            actions=np.asarray(episode.get_actions()),
            rewards=np.asarray(episode.get_rewards()),
            options=np.asarray(episode.get_extra_model_outputs(OPTION)).reshape(length),
            states_after={k: np.asarray(v) for k, v in episode.get_extra_model_outputs(Columns.STATE_OUT).items()},
            state_before_first=state_before_first,
        )


RNG_STATE = "rng_state"
"""The sampling generator's state in :meth:`SequenceEpisodeReplayBuffer.get_state`: a restored run draws on."""


class SequenceEpisodeReplayBuffer(EpisodeReplayBuffer):
    """An ``EpisodeReplayBuffer`` that samples SOC's padded batch of sequences directly.

    Its draws come from a generator seeded with ``seed`` (SOC passes the config's ``seed``), so one seed gives
    one run; RLlib's buffer seeds its generator from the OS whatever the config says.
    """

    def __init__(self, *args, seed: int | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.rng = np.random.default_rng(seed)
        self._columns_cache: dict[str, _EpisodeColumns] = {}

    def add(self, episodes) -> None:
        super().add(episodes)
        # Forget evicted episodes; grown ones are refreshed when next sampled.
        for episode_id in [i for i in self._columns_cache if i not in self.episode_id_to_index]:
            del self._columns_cache[episode_id]

    def get_state(self) -> dict[str, Any]:
        return {**super().get_state(), RNG_STATE: self.rng.bit_generator.state}

    def set_state(self, state: dict[str, Any]) -> None:
        """Replaces the contents with ``state``'s (RLlib's version keeps the old episodes of a non-empty buffer).

        A state saved before the generator's was kept (older checkpoints) leaves the generator as it is.
        """
        self.episodes = deque()
        super().set_state(state)
        if RNG_STATE in state:
            self.rng.bit_generator.state = state[RNG_STATE]
        self._columns_cache.clear()

    def sample_sequences(
        self, num_sequences: int, sequence_length: int, burn_in_length: int, initial_state: StateDict
    ) -> dict[str, Any]:
        """``num_sequences`` sequences, each starting at a stored step drawn uniformly.

        A sequence runs for ``sequence_length`` steps or to the end of its episode,
        whichever comes first. ``initial_state`` is the module's state at an
        episode's start (numpy, no batch axis).
        """
        if not self._indices:
            raise ValueError("the replay buffer is empty: nothing to sample")
        draws = self.rng.integers(len(self._indices), size=num_sequences)
        starts = [self._indices[i] for i in draws]
        self.sampled_timesteps += num_sequences * sequence_length
        return self.cut_sequences(starts, sequence_length, burn_in_length, initial_state)

    def cut_sequences(
        self,
        starts: Sequence[tuple[int, int]],
        sequence_length: int,
        burn_in_length: int,
        initial_state: StateDict,
    ) -> dict[str, Any]:
        """The batch of sequences starting at ``starts``: ``(episode index, step)`` pairs as in ``_indices``.

        Returns numpy arrays ``[N, T, ...]`` (observations ``[N, T + 1, ...]``), the
        state before each sequence under ``Columns.STATE_IN`` (``[N, ...]`` per key)
        and the valid length of each sequence.
        """
        columns = [self._columns(self.episodes[index - self._num_episodes_evicted]) for index, _ in starts]
        first = columns[0]
        n, t = len(starts), sequence_length
        observations = np.zeros((n, t + 1, *first.observations.shape[1:]), dtype=first.observations.dtype)
        actions = np.zeros((n, t, *first.actions.shape[1:]), dtype=first.actions.dtype)
        rewards = np.zeros((n, t), dtype=np.float32)
        options = np.zeros((n, t), dtype=np.int64)
        terminated = np.zeros((n, t), dtype=bool)
        lengths = np.zeros(n, dtype=np.int64)
        warm_up = np.zeros(n, dtype=np.int64)
        state_in = {
            key: np.empty((n, *np.shape(value)), dtype=np.asarray(value).dtype) for key, value in initial_state.items()
        }

        for row, ((_, step), episode) in enumerate(zip(starts, columns)):
            end = min(step + t, episode.length)
            length = end - step
            observations[row, : length + 1] = episode.observations[step : end + 1]
            actions[row, :length] = episode.actions[step:end]
            rewards[row, :length] = episode.rewards[step:end]
            options[row, :length] = episode.options[step:end]
            terminated[row, length - 1] = episode.terminated and end == episode.length
            lengths[row] = length
            state, exact = self._state_before(episode, step, initial_state)
            warm_up[row] = 0 if exact else burn_in_length
            for key, value in state.items():
                state_in[key][row] = value

        steps = np.arange(t)[None, :]
        return {
            Columns.OBS: observations,
            Columns.ACTIONS: actions,
            Columns.REWARDS: rewards,
            Columns.TERMINATEDS: terminated,
            OPTIONS: options,
            LOSS_MASK: (steps < lengths[:, None]) & (steps >= warm_up[:, None]),
            SEQUENCE_LENGTHS: lengths,
            Columns.STATE_IN: state_in,
        }

    def _columns(self, episode: SingleAgentEpisode) -> _EpisodeColumns:
        cached = self._columns_cache.get(episode.id_)
        if cached is None or cached.length != len(episode):  # new, or grown by a later fragment
            cached = self._columns_cache[episode.id_] = _EpisodeColumns.of(episode)
        return cached

    @staticmethod
    def _state_before(episode: _EpisodeColumns, step: int, initial_state: StateDict) -> tuple[StateDict, bool]:
        """The module state before ``step`` and whether it is exact (no burn-in needed).

        At an episode's first step that is the initial state. Elsewhere it is what
        the EnvRunner emitted after the previous step, computed by an older policy:
        close, not exact. An episode stored from mid-way with no lookback state
        (which the EnvRunners never produce) starts from the initial state, warmed up.
        """
        if step > 0:
            return {key: value[step - 1] for key, value in episode.states_after.items()}, False
        if episode.t_started == 0:
            return initial_state, True
        if episode.state_before_first is not None:
            return episode.state_before_first, False
        return initial_state, False
