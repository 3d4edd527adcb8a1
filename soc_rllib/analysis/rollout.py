"""Run episodes with a restored SOC/OC RLModule alone and record what every option did.

No Ray and no EnvRunner: the module acts in this process with batch size 1, its
state (the current option and every recurrent state) carried from step to step
exactly as an EnvRunner carries it, and reset at each episode start.

Per step ``t`` (state ``s_t``) the rollout keeps the option in use, whether a new
option was picked (``option_switched``) and whether beta fired, the action, the
reward, the observation and the policy's recurrent state before the step (so the
action distribution of every option on ``s_t`` can be evaluated afterwards, see
:func:`action_distributions`), and in MiniGrid the agent's cell and, in DoorKey,
the sub-task the agent is in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.core.columns import Columns

from soc_rllib.algorithms.soc import losses
from soc_rllib.algorithms.soc.columns import BETA, BETA_FIRED, OPTION, OPTION_SWITCHED

SUBTASKS = ("before_key", "key_held", "door_open")
"""DoorKey's sub-tasks: looking for the key, holding it (door still closed), the door open."""
NO_SUBTASK = -1
TILE_SIZE = 32  # pixels per MiniGrid cell in the rendered frames


@dataclass
class Rollout:
    """Recorded steps of several episodes, concatenated; ``episode[t]`` says whose step ``t`` is."""

    episode: np.ndarray  # [N] int
    option: np.ndarray  # [N] int
    option_switched: np.ndarray  # [N] bool: a new option was picked at s_t (episode start or beta fired)
    beta_fired: np.ndarray  # [N] bool: beta(s_t, omega_{t-1}) fired
    beta: np.ndarray  # [N] float: beta of the previous option at s_t (1 at an episode start)
    action: np.ndarray  # [N] or [N, A]
    reward: np.ndarray  # [N]
    obs: np.ndarray  # [N, *obs_shape]
    policy_state: dict[str, np.ndarray]  # policy_h / policy_c before each step, [N, ...]
    critic_state: dict[str, np.ndarray]  # critic_h / critic_c before each step, [N, twins, H]
    agent_pos: np.ndarray | None  # [N, 2] (x, y) MiniGrid cell at s_t, None outside MiniGrid
    subtask: np.ndarray  # [N] index into SUBTASKS, NO_SUBTASK outside DoorKey
    episode_return: list[float] = field(default_factory=list)
    episode_terminated: list[bool] = field(default_factory=list)
    final_pos: list[tuple[int, int]] = field(default_factory=list)  # the agent's cell after the last step
    frames: list[np.ndarray] = field(default_factory=list)  # the first frame of each of the first episodes
    grid_size: tuple[int, int] | None = None  # (width, height) in cells

    @property
    def num_steps(self) -> int:
        return len(self.option)

    @property
    def num_episodes(self) -> int:
        return len(self.episode_return)

    def episode_slice(self, index: int) -> slice:
        steps = np.flatnonzero(self.episode == index)
        return slice(int(steps[0]), int(steps[-1]) + 1)


def is_minigrid(env: gym.Env) -> bool:
    from minigrid.minigrid_env import MiniGridEnv

    return isinstance(env.unwrapped, MiniGridEnv)


def _door(env: gym.Env):
    for obj in env.unwrapped.grid.grid:
        if obj is not None and obj.type == "door":
            return obj
    return None


def _subtask(env: gym.Env, door) -> int:
    if door is not None and door.is_open:
        return SUBTASKS.index("door_open")
    carrying = env.unwrapped.carrying
    if carrying is not None and carrying.type == "key":
        return SUBTASKS.index("key_held")
    return SUBTASKS.index("before_key")


def render_frame(env: gym.Env) -> np.ndarray:
    """MiniGrid's rgb_array rendering of the whole grid (no agent-view highlight): ``[H, W, 3]`` uint8."""
    return env.unwrapped.get_frame(highlight=False, tile_size=TILE_SIZE)


def _batch(value) -> torch.Tensor:
    return torch.as_tensor(np.asarray(value)).unsqueeze(0)


STEP_KEYS = (
    "episode",
    OPTION,
    OPTION_SWITCHED,
    BETA_FIRED,
    BETA,
    "action",
    "reward",
    "obs",
    "pos",
    "subtask",
    "policy_h",
    "policy_c",
    "critic_h",
    "critic_c",
)
"""What ``run_episodes`` records per step before stacking it into a ``Rollout``."""


@torch.no_grad()
def run_episodes(
    module,
    env: gym.Env,
    episodes: int,
    *,
    seed: int = 0,
    explore: bool = False,
    doorkey: bool = False,
    num_frames: int = 3,
) -> Rollout:
    """Roll ``module`` out for ``episodes`` episodes in ``env`` (reset with seeds ``seed, seed + 1, ...``).

    Args:
        explore: ``forward_exploration`` (sampled actions, epsilon-greedy options,
            sampled beta) instead of ``forward_inference`` (greedy everywhere).
        doorkey: record DoorKey's sub-task of every step.
        num_frames: render the first frame of this many episodes (MiniGrid only).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    torch.manual_seed(seed)
    minigrid = is_minigrid(env)
    act = module.forward_exploration if explore else module.forward_inference
    steps: dict[str, list] = {key: [] for key in STEP_KEYS}
    per_episode = {"episode_return": [], "episode_terminated": [], "final_pos": [], "frames": []}
    grid_size = None
    for index in range(episodes):
        obs, _ = env.reset(seed=seed + index)
        state = {key: value.unsqueeze(0) for key, value in module.get_initial_state().items()}
        door = _door(env) if doorkey else None
        if minigrid:
            grid_size = (env.unwrapped.width, env.unwrapped.height)
            if index < num_frames:
                per_episode["frames"].append(render_frame(env))
        total, terminated = _play_episode(
            act, env, obs, state, index, steps, minigrid=minigrid, doorkey=doorkey, door=door
        )
        per_episode["episode_return"].append(total)
        per_episode["episode_terminated"].append(terminated)
        if minigrid:
            per_episode["final_pos"].append(tuple(int(v) for v in env.unwrapped.agent_pos))
    return _stack(steps, per_episode, minigrid=minigrid, grid_size=grid_size)


def _play_episode(
    act, env: gym.Env, obs, state: dict, index: int, steps: dict[str, list], *, minigrid: bool, doorkey: bool, door
) -> tuple[float, bool]:
    """Acts until episode ``index`` ends, appending every step to ``steps``; returns (its return, terminated)."""
    total, done, terminated = 0.0, False, False
    while not done:
        steps["episode"].append(index)
        steps["obs"].append(np.asarray(obs))
        steps["policy_h"].append(state["policy_h"][0].numpy().copy())
        steps["policy_c"].append(state["policy_c"][0].numpy().copy())
        steps["critic_h"].append(state["critic_h"][0].numpy().copy())
        steps["critic_c"].append(state["critic_c"][0].numpy().copy())
        if minigrid:
            steps["pos"].append(tuple(int(v) for v in env.unwrapped.agent_pos))
        steps["subtask"].append(_subtask(env, door) if doorkey else NO_SUBTASK)
        out = act({Columns.OBS: _batch(obs).unsqueeze(1), Columns.STATE_IN: state})
        state = out[Columns.STATE_OUT]
        for key in (OPTION, OPTION_SWITCHED, BETA_FIRED, BETA):
            steps[key].append(out[key].reshape(-1)[0].item())
        action = out[Columns.ACTIONS][0, 0].numpy()  # [N=1, T=1, ...]
        steps["action"].append(action)
        env_action = int(action) if isinstance(env.action_space, gym.spaces.Discrete) else action
        obs, reward, terminated, truncated, _ = env.step(env_action)
        steps["reward"].append(float(reward))
        total += float(reward)
        done = terminated or truncated
    return total, bool(terminated)


def _stack(
    steps: dict[str, list], per_episode: dict[str, list], *, minigrid: bool, grid_size: tuple[int, int] | None
) -> Rollout:
    return Rollout(
        episode=np.asarray(steps["episode"], dtype=np.int64),
        option=np.asarray(steps[OPTION], dtype=np.int64),
        option_switched=np.asarray(steps[OPTION_SWITCHED], dtype=bool),
        beta_fired=np.asarray(steps[BETA_FIRED], dtype=bool),
        beta=np.asarray(steps[BETA], dtype=np.float64),
        action=np.stack(steps["action"]),
        reward=np.asarray(steps["reward"], dtype=np.float64),
        obs=np.stack(steps["obs"]),
        policy_state={"h": np.stack(steps["policy_h"]), "c": np.stack(steps["policy_c"])},
        critic_state={"h": np.stack(steps["critic_h"]), "c": np.stack(steps["critic_c"])},
        agent_pos=np.asarray(steps["pos"], dtype=np.int64) if minigrid else None,
        subtask=np.asarray(steps["subtask"], dtype=np.int64),
        grid_size=grid_size,
        **per_episode,
    )


@torch.no_grad()
def option_values(module, rollout: Rollout, batch_size: int = 4096) -> np.ndarray:
    """Q_psi(s_t, omega) of every option on every visited state, the smaller twin as when acting: ``[N, O]``."""
    return _critic_step(module, rollout, batch_size)[0].numpy().astype(np.float64)


@torch.no_grad()
def _critic_step(module, rollout: Rollout, batch_size: int = 4096) -> tuple[torch.Tensor, torch.Tensor]:
    """(Q_psi ``[N, O]``, the first critic trunk's features ``[N, H]``) on every visited state.

    The critics step once on ``s_t`` from the critic state the run carried before ``t``.
    """
    values, features = [], []
    for start in range(0, rollout.num_steps, batch_size):
        stop = min(start + batch_size, rollout.num_steps)
        state = {key: torch.as_tensor(value[start:stop]) for key, value in rollout.critic_state.items()}
        hidden, _ = module.critics.unroll(torch.as_tensor(rollout.obs[start:stop]).unsqueeze(1), state)
        values.append(module.critics.inter_q(hidden[:, :, 0]).min(dim=0).values)
        features.append(hidden[0, :, 0])
    return torch.cat(values), torch.cat(features)


def termination_advantages(module, rollout: Rollout) -> np.ndarray:
    """``A_psi(s_t, omega_{t-1}) = Q_psi(s_t, omega_{t-1}) - V_psi(s_t)`` per step, NaN at an episode's start.

    The advantage beta's loss reads (before the margin), with V_psi the expectation under the policy over
    options that acts (``option_value="policy"``, the library's default; with its interest, where learned).
    """
    q, features = _critic_step(module, rollout)
    q = q.double()
    with torch.no_grad():
        probs = module.option_probs(q, features).double()
    value = losses.state_values(q, probs).numpy()
    previous = np.roll(rollout.option, 1)
    first = np.r_[True, rollout.episode[1:] != rollout.episode[:-1]]
    advantage = q.numpy()[np.arange(rollout.num_steps), previous] - value
    advantage[first] = np.nan
    return advantage


@torch.no_grad()
def action_distributions(module, rollout: Rollout, batch_size: int = 4096) -> np.ndarray:
    """What every option's intra-option policy would do on every visited state: ``[O, N, D]``.

    Option ``o`` acts one step on ``s_t`` from the policy's recurrent state before ``t``
    (the state the run carried). Discrete actions: the action probabilities
    ``pi(a | s_t, o)`` (``D = |A|``); continuous: the squashed Gaussian mean
    ``tanh(mu(s_t, o))`` (``D`` = action size). Entry ``[omega_t, t]`` is the
    distribution the module acted with at ``t``.
    """
    num_options = module.num_options
    outputs = []
    for start in range(0, rollout.num_steps, batch_size):
        stop = min(start + batch_size, rollout.num_steps)
        n = stop - start
        features = module.policy.encode(torch.as_tensor(rollout.obs[start:stop]))  # [n, F]
        features = features.repeat_interleave(num_options, dim=0).unsqueeze(1)  # [n*O, 1, F]
        options = torch.arange(num_options).repeat(n).unsqueeze(1)  # [n*O, 1]
        state = {
            key: torch.as_tensor(value[start:stop]).repeat_interleave(num_options, dim=0)
            for key, value in rollout.policy_state.items()
        }
        dist_inputs, _ = module.policy.unroll(features, options, state)
        dist_inputs = dist_inputs[:, 0].reshape(n, num_options, -1)
        if module.discrete:
            values = torch.softmax(dist_inputs, dim=-1)
        else:
            values = torch.tanh(dist_inputs.chunk(2, dim=-1)[0])
        outputs.append(values.transpose(0, 1).numpy())
    return np.concatenate(outputs, axis=1).astype(np.float64)
