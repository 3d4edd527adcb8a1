"""``analyze``: run a trained SOC/OC module, then write the option-analysis figures and numbers."""

from __future__ import annotations

import gzip
import json
import shutil
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from soc_rllib.algorithms.soc.columns import BETA, BETA_FIRED, OPTION, OPTION_SWITCHED
from soc_rllib.analysis import figures, token_reading
from soc_rllib.analysis.checkpoint import check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.rollout import action_distributions, run_episodes, termination_advantages
from soc_rllib.analysis.saliency import group_saliency, policy_input_saliency
from soc_rllib.analysis.statistics import episode_segments, option_correlation, option_statistics

JSON_FILE = "option_analysis.json"
KEPT_JSON_FILE = JSON_FILE + ".gz"
"""What a results tree keeps of an analysis: its numbers gzipped (about 50x smaller than the JSON, which is
mostly per-step episode details), without the figures, which ``analyze`` redraws from the run's checkpoint."""
TRAJECTORY_FIGURE = "option_trajectory.png"
MECHANISM_FIGURE = "mechanism_selection.png"
CORRELATION_FIGURE = "option_correlation.png"
STATISTICS_FIGURE = "option_statistics.png"
SALIENCY_FIGURE = "input_saliency.png"
TOKEN_READING_FIGURE = "token_reading.png"
DPI = 120
DURATION_DEFINITION = (
    "steps of one option call: a call starts when an option is picked (episode start or beta fired, "
    "also when the same option is re-selected) and ends at the next beta firing or the episode end"
)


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
    only), ``option_correlation.png``, ``option_statistics.png``,
    ``input_saliency.png`` (envs with ``observation_groups``, discrete actions: see
    ``saliency``), ``token_reading.png`` (SOC with ``mechanism_inputs="tokens"`` on MiniGrid or an env with
    ``observation_groups``: see ``token_reading``) and ``option_analysis.json`` with every number. Returns the
    JSON's content.

    Raises:
        FileNotFoundError: ``checkpoint`` does not exist.
        ValueError: an unknown env name, a checkpoint that is not SOC/OC, or an env
            whose spaces differ from the checkpoint's.
    """
    from soc_rllib.envs import check_env_name

    check_env_name(env)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    info = inspect_checkpoint(checkpoint)
    module, rollout, observation_groups = _roll_out(info, env, env_config, episodes, seed, explore, trajectory_episodes)

    num_options = module.num_options
    stats = option_statistics(rollout, num_options)
    segments = episode_segments(rollout, num_options)
    correlation = option_correlation(action_distributions(module, rollout), module.discrete)
    advantages = termination_advantages(module, rollout)
    mechanisms = _mechanism_selection(module, info)
    saliency = None
    if observation_groups is not None and module.discrete:
        saliency = group_saliency(
            policy_input_saliency(module, rollout), rollout.obs, rollout.option, num_options, observation_groups
        )

    reading = _token_reading(module, rollout, observation_groups, env)

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = _write_figures(
        out, rollout, num_options, segments, stats, correlation, mechanisms, env, trajectory_episodes
    )
    if saliency is not None:
        _save(figures.saliency_figure(saliency, num_options), out / SALIENCY_FIGURE)
        written["input_saliency"] = SALIENCY_FIGURE
    if reading is not None:
        _save(figures.token_reading_figure(reading), out / TOKEN_READING_FIGURE)
        written["token_reading"] = TOKEN_READING_FIGURE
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
        "duration_definition": DURATION_DEFINITION,
        "statistics": stats,
        "mechanism_selection": mechanisms,
        "input_saliency": saliency,
        "token_reading": reading,
        "option_correlation": correlation,
        "episode_details": [
            _episode_detail(rollout, index, segments[index], advantages) for index in range(rollout.num_episodes)
        ],
        "figures": {name: str(out / file) for name, file in written.items()},
    }
    (out / JSON_FILE).write_text(json.dumps(result, indent=1))
    result["json"] = str(out / JSON_FILE)
    return result


def keep_numbers(analysis_dir: str | Path, to: str | Path) -> Path:
    """Copy the analysis in ``analysis_dir`` into ``to`` as ``KEPT_JSON_FILE``; returns its path.

    The gzip header carries no time stamp, so the same analysis gives the same bytes (no git churn).
    """
    target = Path(to) / KEPT_JSON_FILE
    target.parent.mkdir(parents=True, exist_ok=True)
    with (
        (Path(analysis_dir) / JSON_FILE).open("rb") as source,
        target.open("wb") as raw,
        gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as packed,
    ):
        shutil.copyfileobj(source, packed)
    return target


def read_analysis(path: str | Path) -> dict[str, Any]:
    """The numbers of an analysis from its ``JSON_FILE`` or a kept ``KEPT_JSON_FILE``."""
    path = Path(path)
    if path.name.endswith(".gz"):
        with gzip.open(path, "rt", encoding="utf-8") as handle:
            return json.load(handle)
    return json.loads(path.read_text(encoding="utf-8"))


def _token_reading(module, rollout, observation_groups, env: str) -> dict[str, Any] | None:
    """What each option's mechanisms attend to, by part (SOC with token inputs; None otherwise or without parts)."""
    if not token_reading.reads_tokens(module):
        return None
    if env.startswith("MiniGrid-"):
        parts_of = partial(token_reading.minigrid_parts, module)
    elif observation_groups is not None:
        parts_of = token_reading.grouped_parts(module, observation_groups)
    else:
        return None
    readings = token_reading.token_readings(module, rollout)
    return token_reading.reading_summary(readings, rollout, module.num_options, parts_of)


def _roll_out(info, env: str, env_config, episodes: int, seed: int, explore: bool, num_frames: int):
    """(the checkpoint's module, its rollout, the env's ``observation_groups`` or None) on a fresh ``env``."""
    from soc_rllib.algorithms.connectors import FlattenedObservations, takes_as_is
    from soc_rllib.envs import make_env

    environment = make_env(env, env_config)
    if not takes_as_is(environment.observation_space):  # the module was trained on the flattened observations
        environment = FlattenedObservations(environment)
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
            num_frames=num_frames,
        )
    finally:
        environment.close()
    # An env's parts index its own observations, not the flattened ones.
    flattened = isinstance(environment, FlattenedObservations)
    return module, rollout, None if flattened else getattr(environment.unwrapped, "observation_groups", None)


def _write_figures(
    out: Path, rollout, num_options: int, segments, stats, correlation, mechanisms, env: str, trajectory_episodes: int
) -> dict[str, str]:
    """Saves every figure into ``out``; returns {name: file name} of those written (no heatmap for OC)."""
    written = {"trajectory": TRAJECTORY_FIGURE, "correlation": CORRELATION_FIGURE, "statistics": STATISTICS_FIGURE}
    _save(figures.trajectory_figure(rollout, segments, num_options, env, trajectory_episodes), out / TRAJECTORY_FIGURE)
    _save(figures.correlation_figure(correlation["matrix"], correlation["measure"]), out / CORRELATION_FIGURE)
    _save(figures.statistics_figure(stats, num_options), out / STATISTICS_FIGURE)
    if mechanisms is not None:
        scores = np.asarray(mechanisms["scores"])
        _save(figures.mechanism_selection_figure(scores, _active_mask(mechanisms)), out / MECHANISM_FIGURE)
        written["mechanism_selection"] = MECHANISM_FIGURE
    return written


def _mechanism_selection(module, info) -> dict[str, Any] | None:
    """SOC's softmax(W^P) scores and top-k active mechanisms per option, as JSON; None for OC."""
    selection = module.mechanism_selection()
    if selection is None:
        return None
    scores, active = (t.detach().numpy() for t in selection)
    return {
        "scores": scores.astype(float).tolist(),
        "active": [np.flatnonzero(row).tolist() for row in active],
        "top_k": int(info.model_config["top_k"]),
        "num_mechanisms": int(scores.shape[1]),
    }


def _active_mask(mechanisms: dict[str, Any]) -> np.ndarray:
    """``[options, mechanisms]`` bool: True where the mechanism is active for the option."""
    mask = np.zeros((len(mechanisms["active"]), mechanisms["num_mechanisms"]), dtype=bool)
    for option, active in enumerate(mechanisms["active"]):
        mask[option, active] = True
    return mask


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


def _episode_detail(rollout, index: int, segments: list[dict[str, Any]], advantages: np.ndarray) -> dict[str, Any]:
    steps = rollout.episode_slice(index)
    detail = {
        "return": rollout.episode_return[index],
        "length": steps.stop - steps.start,
        "terminated": rollout.episode_terminated[index],
        "segments": segments,
        "steps": {
            OPTION: rollout.option[steps].tolist(),
            OPTION_SWITCHED: rollout.option_switched[steps].tolist(),
            BETA_FIRED: rollout.beta_fired[steps].tolist(),
            BETA: [round(float(b), 4) for b in rollout.beta[steps]],
            # A_psi(s_t, omega_{t-1}), what beta's loss reads; None at the episode's start
            "termination_advantage": [None if np.isnan(a) else round(float(a), 5) for a in advantages[steps]],
        },
    }
    if rollout.agent_pos is not None:
        detail["steps"]["agent_pos"] = rollout.agent_pos[steps].tolist()
        detail["final_pos"] = list(rollout.final_pos[index])
    if (rollout.subtask[steps] >= 0).any():
        from soc_rllib.analysis.rollout import SUBTASKS

        detail["steps"]["subtask"] = [SUBTASKS[s] for s in rollout.subtask[steps]]
    return detail
