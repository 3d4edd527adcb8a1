"""``analyze``: run a trained SOC/OC module, then write the option-analysis figures and numbers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from soc_rllib.analysis import figures
from soc_rllib.analysis.checkpoint import check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.rollout import action_distributions, run_episodes
from soc_rllib.analysis.statistics import episode_segments, option_correlation, option_statistics

JSON_FILE = "option_analysis.json"
TRAJECTORY_FIGURE = "option_trajectory.png"
MECHANISM_FIGURE = "mechanism_selection.png"
CORRELATION_FIGURE = "option_correlation.png"
STATISTICS_FIGURE = "option_statistics.png"
DPI = 120


def analyze(
    checkpoint: str | Path,
    env: str,
    episodes: int = 5,
    out: str | Path = "option_analysis",
    seed: int = 0,
    *,
    explore: bool = False,
    env_config: dict[str, Any] | None = None,
    trajectory_episodes: int = 3,
) -> dict[str, Any]:
    """Analyse the options of an SOC or OC checkpoint on ``env`` (thesis Fig. 5-5).

    Runs ``episodes`` episodes in this process (no Ray) with the checkpoint's RLModule,
    greedy unless ``explore``, the env reset with seeds ``seed, seed + 1, ...``, and
    writes into ``out``: ``option_trajectory.png``, ``mechanism_selection.png`` (SOC
    only), ``option_correlation.png``, ``option_statistics.png`` and
    ``option_analysis.json`` with every number. Returns the JSON's content.

    Raises:
        FileNotFoundError: ``checkpoint`` does not exist.
        ValueError: an unknown env name, a checkpoint that is not SOC/OC, or an env
            whose spaces differ from the checkpoint's.
    """
    from soc_rllib.envs import check_env_name, make_env

    check_env_name(env)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    info = inspect_checkpoint(checkpoint)
    environment = make_env(env, env_config)
    try:
        check_spaces(info, environment, env)
        module = load_module(info)
        rollout = run_episodes(
            module,
            environment,
            episodes,
            seed=seed,
            explore=explore,
            doorkey="DoorKey" in env,
            num_frames=trajectory_episodes,
        )
    finally:
        environment.close()

    num_options = module.num_options
    stats = option_statistics(rollout, num_options)
    segments = episode_segments(rollout, num_options)
    correlation = option_correlation(action_distributions(module, rollout), module.discrete)
    selection = module.mechanism_selection()
    mechanisms = None
    if selection is not None:
        scores, active = (t.detach().numpy() for t in selection)
        mechanisms = {
            "scores": scores.astype(float).tolist(),
            "active": [np.flatnonzero(row).tolist() for row in active],
            "top_k": int(info.model_config["top_k"]),
            "num_mechanisms": int(scores.shape[1]),
        }

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = {"trajectory": TRAJECTORY_FIGURE, "correlation": CORRELATION_FIGURE, "statistics": STATISTICS_FIGURE}
    _save(figures.trajectory_figure(rollout, segments, num_options, env, trajectory_episodes), out / TRAJECTORY_FIGURE)
    _save(figures.correlation_figure(correlation["matrix"], correlation["measure"]), out / CORRELATION_FIGURE)
    _save(figures.statistics_figure(stats, num_options), out / STATISTICS_FIGURE)
    if mechanisms is not None:
        active_mask = np.zeros_like(scores, dtype=bool)
        for option, row in enumerate(mechanisms["active"]):
            active_mask[option, row] = True
        _save(figures.mechanism_selection_figure(scores, active_mask), out / MECHANISM_FIGURE)
        written["mechanism_selection"] = MECHANISM_FIGURE

    result = {
        "checkpoint": str(info.path),
        "module_checkpoint": str(info.module_path),
        "algorithm": info.algorithm,
        "algorithm_class": info.algorithm_class,
        "env": env,
        "env_config": dict(env_config or {}),
        "episodes": episodes,
        "seed": seed,
        "explore": explore,
        "num_options": num_options,
        "duration_definition": (
            "steps of one option call: a call starts when an option is picked (episode start or beta fired, "
            "also when the same option is re-selected) and ends at the next beta firing or the episode end"
        ),
        "statistics": stats,
        "mechanism_selection": mechanisms,
        "option_correlation": correlation,
        "episode_details": [_episode_detail(rollout, index, segments[index]) for index in range(rollout.num_episodes)],
        "figures": {name: str(out / file) for name, file in written.items()},
    }
    (out / JSON_FILE).write_text(json.dumps(result, indent=1))
    result["json"] = str(out / JSON_FILE)
    return result


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


def _episode_detail(rollout, index: int, segments: list[dict[str, Any]]) -> dict[str, Any]:
    steps = rollout.episode_slice(index)
    detail = {
        "return": rollout.episode_return[index],
        "length": steps.stop - steps.start,
        "terminated": rollout.episode_terminated[index],
        "segments": segments,
        "steps": {
            "option": rollout.option[steps].tolist(),
            "option_switched": rollout.option_switched[steps].tolist(),
            "beta_fired": rollout.beta_fired[steps].tolist(),
            "beta": [round(float(b), 4) for b in rollout.beta[steps]],
        },
    }
    if rollout.agent_pos is not None:
        detail["steps"]["agent_pos"] = rollout.agent_pos[steps].tolist()
        detail["final_pos"] = list(rollout.final_pos[index])
    if (rollout.subtask[steps] >= 0).any():
        from soc_rllib.analysis.rollout import SUBTASKS

        detail["steps"]["subtask"] = [SUBTASKS[s] for s in rollout.subtask[steps]]
    return detail
