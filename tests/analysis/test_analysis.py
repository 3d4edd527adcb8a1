"""Option analysis (thesis Fig. 5-5) on checkpoints trained briefly here: figures, JSON, numbers, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from fast_config import fast_config
from ray.rllib.core.columns import Columns

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.soc.columns import OPTION
from soc_rllib.analysis import (
    CORRELATION_FIGURE,
    JSON_FILE,
    KEPT_JSON_FILE,
    MECHANISM_FIGURE,
    STATISTICS_FIGURE,
    SUBTASKS,
    TRAJECTORY_FIGURE,
    action_distributions,
    analyze,
    inspect_checkpoint,
    keep_numbers,
    load_module,
    option_calls,
    option_values,
    read_analysis,
    run_episodes,
    termination_advantages,
)
from soc_rllib.analysis.figures import mechanism_selection_figure
from soc_rllib.cli import main
from soc_rllib.envs import make_env

DOORKEY = "MiniGrid-DoorKey-6x6-v0"
EMPTY = "MiniGrid-Empty-5x5-v0"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def train_and_save(config_cls, env, iterations, path):
    algo = fast_config(config_cls, env).build_algo()
    try:
        results = [algo.train() for _ in range(iterations)]
        return Path(algo.save_to_path(path)), results
    finally:
        algo.stop()


@pytest.fixture(scope="module")
def soc_checkpoint(ray_session, tmp_path_factory):
    return train_and_save(SOCConfig, DOORKEY, 2, tmp_path_factory.mktemp("soc") / "checkpoint")


@pytest.fixture(scope="module")
def oc_checkpoint(ray_session, tmp_path_factory):
    return train_and_save(OCConfig, EMPTY, 1, tmp_path_factory.mktemp("oc") / "checkpoint")[0]


@pytest.fixture(scope="module")
def soc_analysis(soc_checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("soc_analysis")
    # Exploring: options switch and beta fires, so the statistics have something to count.
    result = analyze(soc_checkpoint[0], DOORKEY, episodes=3, out=out, seed=1, explore=True)
    return result, out


@pytest.fixture(scope="module")
def soc_module(soc_checkpoint):
    return load_module(inspect_checkpoint(soc_checkpoint[0]))


# ---------------------------------------------------------------- outputs


def test_every_figure_and_the_json_are_written(soc_analysis):
    result, out = soc_analysis
    names = (TRAJECTORY_FIGURE, MECHANISM_FIGURE, CORRELATION_FIGURE, STATISTICS_FIGURE)
    for name in names:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, name
    assert sorted(Path(p).name for p in result["figures"].values()) == sorted(names)
    written = json.loads((out / JSON_FILE).read_text())
    assert written["algorithm"] == "SOC" and written["num_options"] == 3 and written["episodes"] == 3
    assert written["statistics"] == json.loads(json.dumps(result["statistics"]))


def test_the_kept_numbers_are_the_json_gzipped_alone_and_the_same_bytes_each_time(soc_analysis, tmp_path):
    _, out = soc_analysis
    first = keep_numbers(out, tmp_path / "kept")
    assert first == tmp_path / "kept" / KEPT_JSON_FILE
    assert [path.name for path in first.parent.iterdir()] == [KEPT_JSON_FILE], "the figures are not kept"
    assert first.stat().st_size < (out / JSON_FILE).stat().st_size / 5
    assert read_analysis(first) == read_analysis(out / JSON_FILE) == json.loads((out / JSON_FILE).read_text())
    again = keep_numbers(out, tmp_path / "again")
    assert again.read_bytes() == first.read_bytes(), "no time stamp in the gzip header"


def test_usage_fractions_sum_to_one_and_match_the_recorded_options(soc_analysis):
    _, out = soc_analysis
    written = json.loads((out / JSON_FILE).read_text())
    usage = written["statistics"]["usage"]
    assert sum(usage) == pytest.approx(1.0)
    options = np.concatenate([e["steps"]["option"] for e in written["episode_details"]])
    assert len(options) == written["statistics"]["num_steps"] == sum(e["length"] for e in written["episode_details"])
    np.testing.assert_allclose(usage, np.bincount(options, minlength=3) / len(options))
    assert [p["usage"] for p in written["statistics"]["per_option"]] == pytest.approx(usage)


def _calls_by_hand(steps):
    """Option calls of one episode from its records, with a plain loop: (option, start, length, by beta)."""
    calls = []
    for t, (option, switched) in enumerate(zip(steps["option"], steps["option_switched"])):
        if t == 0 or switched:
            calls.append([option, t, 1, False])
            if t > 0 and steps["beta_fired"][t]:
                calls[-2][3] = True
        else:
            assert option == calls[-1][0], "the option changed without a switch"
            calls[-1][2] += 1
    return calls


def test_durations_are_the_lengths_between_recorded_option_switches(soc_analysis):
    result, _ = soc_analysis
    stats = result["statistics"]
    by_hand = [call for e in result["episode_details"] for call in _calls_by_hand(e["steps"])]
    lengths = np.array([length for _, _, length, _ in by_hand])
    assert len(by_hand) > 3 * 2, "exploring options must switch within episodes"
    assert lengths.sum() == stats["num_steps"]
    assert stats["duration"]["num_calls"] == len(by_hand)
    assert stats["mean_duration_steps"] == pytest.approx(lengths.mean())
    switches = sum(sum(e["steps"]["option_switched"]) for e in result["episode_details"])
    assert stats["mean_duration_steps"] == pytest.approx(stats["num_steps"] / switches), "training's definition"
    for o in range(3):
        mine = sorted(length for option, _, length, _ in by_hand if option == o)
        histogram = stats["per_option"][o]["duration"]["histogram"]
        assert sorted(int(k) for k, c in histogram.items() for _ in range(c)) == mine
    for episode in result["episode_details"]:
        calls = _calls_by_hand(episode["steps"])
        assert [(s["option"], s["start"], s["length"]) for s in episode["segments"]] == [tuple(c[:3]) for c in calls]
        assert all(s["end"] == s["start"] + s["length"] - 1 for s in episode["segments"])
        assert [s["ended_by"] == "beta" for s in episode["segments"]] == [c[3] for c in calls]
        assert episode["segments"][-1]["ended_by"] == "episode_end"
    fired = sum(sum(e["steps"]["beta_fired"]) for e in result["episode_details"])
    assert stats["termination_rate"] == pytest.approx(fired / stats["num_steps"])


def test_a_reselected_option_after_beta_fires_is_a_new_call():
    option = np.array([0, 0, 0, 1, 1, 2, 2])
    switched = np.array([1, 0, 1, 1, 0, 1, 0], dtype=bool)  # step 2: beta fired, option 0 picked again
    episode = np.array([0, 0, 0, 0, 0, 1, 1])  # step 5: a new episode
    fired = switched & (np.arange(7) != 0) & (np.arange(7) != 5)
    calls = option_calls(option, switched, fired, episode)
    assert calls["length"].tolist() == [2, 1, 2, 2]
    assert calls["option"].tolist() == [0, 0, 1, 2]
    assert calls["ended_by_beta"].tolist() == [True, True, False, False]
    assert calls["ended_by_episode_end"].tolist() == [False, False, True, True]


def test_doorkey_sub_tasks_are_counted_per_option(soc_analysis):
    result, _ = soc_analysis
    subtasks = result["statistics"]["subtasks"]
    assert subtasks["names"] == list(SUBTASKS)
    counts = np.zeros((3, len(SUBTASKS)), dtype=int)
    for episode in result["episode_details"]:
        assert episode["steps"]["subtask"][0] == "before_key", "every DoorKey episode starts without the key"
        for option, name in zip(episode["steps"]["option"], episode["steps"]["subtask"]):
            counts[option, SUBTASKS.index(name)] += 1
    assert subtasks["steps"] == counts.tolist()
    fractions = np.asarray(subtasks["fraction_of_option_steps"])
    used = counts.sum(axis=1) > 0
    np.testing.assert_allclose(fractions[used].sum(axis=1), 1.0)


def marked_mechanisms(fig) -> dict[int, list[int]]:
    """The mechanisms a :func:`mechanism_selection_figure` outlines as active, per option (from the patches' gids)."""
    marked: dict[int, list[int]] = {}
    for ax in fig.axes:
        for patch in ax.patches:
            gid = patch.get_gid() or ""
            if gid.startswith("active:"):
                _, option, mechanism = gid.split(":")
                marked.setdefault(int(option), []).append(int(mechanism))
    return {option: sorted(mechanisms) for option, mechanisms in sorted(marked.items())}


def test_heatmap_marks_exactly_the_modules_top_k_per_option(soc_analysis, soc_module):
    result, _ = soc_analysis
    scores, active = (t.detach().numpy() for t in soc_module.mechanism_selection())
    top_k = soc_module.model_config["top_k"]
    expected = {o: sorted(np.argsort(-scores[o])[:top_k].tolist()) for o in range(3)}
    selection = result["mechanism_selection"]
    assert {o: sorted(row) for o, row in enumerate(selection["active"])} == expected
    np.testing.assert_allclose(selection["scores"], torch.softmax(soc_module.policy.core.option_table, -1).detach())
    mask = np.zeros_like(active)
    for o, row in enumerate(selection["active"]):
        mask[o, row] = True
    fig = mechanism_selection_figure(np.asarray(selection["scores"]), mask)
    assert marked_mechanisms(fig) == expected
    assert fig.axes[0].get_title() and fig.axes[0].get_xlabel() and fig.axes[0].get_ylabel()


def test_option_correlation_is_a_correlation_matrix_with_its_measure(soc_analysis):
    result, _ = soc_analysis
    correlation = result["option_correlation"]
    matrix = np.array(correlation["matrix"], dtype=float)
    assert matrix.shape == (3, 3)
    np.testing.assert_allclose(matrix, matrix.T)
    np.testing.assert_allclose(np.diag(matrix), 1.0)
    assert (np.abs(matrix) <= 1.0).all()
    assert (
        "Pearson correlation" in correlation["measure"]
        and f"{result['statistics']['num_steps']} visited" in (correlation["measure"])
    )


def test_recorded_states_reproduce_the_actions_the_module_took(soc_module):
    """Greedy acting: the action is the argmax of the active option's reconstructed probabilities."""
    env = make_env(DOORKEY)
    rollout = run_episodes(soc_module, env, 1, seed=3, explore=False, doorkey=True)
    probs = action_distributions(soc_module, rollout)  # [O, N, A]
    assert probs.shape == (3, rollout.num_steps, 7)
    np.testing.assert_allclose(probs.sum(axis=-1), 1.0, rtol=1e-5)
    active = probs[rollout.option, np.arange(rollout.num_steps)]
    assert (active.argmax(axis=-1) == rollout.action).all()
    # The first step from the initial state is what the module alone outputs.
    state = {k: v.unsqueeze(0) for k, v in soc_module.get_initial_state().items()}
    obs = torch.as_tensor(rollout.obs[:1]).unsqueeze(1)
    out = soc_module.forward_inference({Columns.OBS: obs, Columns.STATE_IN: state})
    assert int(out[OPTION]) == rollout.option[0] and int(out[Columns.ACTIONS]) == rollout.action[0]


def test_recorded_critic_states_reproduce_the_options_the_module_picked(soc_module):
    """Greedy acting picks argmax Q_psi wherever it picks: the reconstructed values must agree there."""
    rollout = run_episodes(soc_module, make_env(DOORKEY), 2, seed=4, explore=False, doorkey=True)
    q = option_values(soc_module, rollout)
    assert q.shape == (rollout.num_steps, 3)
    picked = np.flatnonzero(rollout.option_switched)
    assert picked.size >= 2
    assert (q[picked].argmax(axis=-1) == rollout.option[picked]).all()


def test_the_termination_advantage_is_the_previous_option_s_value_less_v_under_pi_omega(soc_module):
    rollout = run_episodes(soc_module, make_env(DOORKEY), 2, seed=5, explore=True, doorkey=True)
    q, advantage = option_values(soc_module, rollout), termination_advantages(soc_module, rollout)
    starts = np.r_[0, np.flatnonzero(np.diff(rollout.episode)) + 1]
    assert np.isnan(advantage[starts]).all() and np.isfinite(np.delete(advantage, starts)).all()
    epsilon = soc_module.model_config["option_epsilon"]
    t = int(np.delete(np.arange(rollout.num_steps), starts)[0])
    probs = np.full(3, epsilon / 3)
    probs[q[t].argmax()] += 1 - epsilon  # epsilon-greedy, the library's default policy over options
    assert advantage[t] == pytest.approx(q[t, rollout.option[t - 1]] - probs @ q[t], rel=1e-5)


def test_training_logs_the_per_option_duration(soc_checkpoint):
    _, results = soc_checkpoint
    options = results[-1]["options"]
    usage = np.array([options[f"usage_option_{o}"] for o in range(3)])
    durations = np.array([options[f"mean_duration_option_{o}"] for o in range(3)])
    assert ((durations >= 1.0) | (usage == 0)).all()
    # Steps of all options over calls of all options: the per-option means weighted by calls.
    calls = np.divide(usage, durations, out=np.zeros(3), where=durations > 0)
    assert usage.sum() / calls.sum() == pytest.approx(options["mean_duration_steps"])


# ---------------------------------------------------------------- OC


def test_oc_checkpoint_has_no_heatmap_but_a_correlation(oc_checkpoint, tmp_path):
    result = analyze(oc_checkpoint, EMPTY, episodes=2, out=tmp_path, explore=True)
    assert result["algorithm"] == "OC" and result["mechanism_selection"] is None
    assert not (tmp_path / MECHANISM_FIGURE).exists()
    for name in (TRAJECTORY_FIGURE, CORRELATION_FIGURE, STATISTICS_FIGURE, JSON_FILE):
        assert (tmp_path / name).stat().st_size > 0, name
    matrix = np.array(result["option_correlation"]["matrix"], dtype=float)
    assert matrix.shape == (3, 3) and np.allclose(np.diag(matrix), 1.0)
    assert "subtasks" not in result["statistics"], "sub-tasks are DoorKey's"
    assert sum(result["statistics"]["usage"]) == pytest.approx(1.0)


# ---------------------------------------------------------------- bad input


def test_missing_or_non_checkpoint_paths_fail_clearly(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        analyze(tmp_path / "nowhere", DOORKEY, out=tmp_path / "out")
    with pytest.raises(ValueError, match="is not an RLlib Algorithm or RLModule checkpoint of SOC or OC"):
        analyze(tmp_path, DOORKEY, out=tmp_path / "out")
    assert not (tmp_path / "out").exists(), "nothing is written for bad input"


def test_a_checkpoint_of_another_algorithm_fails_clearly(tmp_path):
    from soc_rllib import A2CConfig

    spec = A2CConfig().environment(DOORKEY).get_rl_module_spec(env=make_env(DOORKEY))
    spec.build().save_to_path(tmp_path / "a2c")
    with pytest.raises(ValueError, match="holds a A2CTorchRLModule, not an SOC or OC module"):
        analyze(tmp_path / "a2c", DOORKEY, out=tmp_path / "out")


def test_an_algorithm_checkpoint_of_another_algorithm_fails_clearly(ray_session, tmp_path):
    """Recurrent SAC runs SOC's module with one option: the Algorithm's class tells it apart."""
    from soc_rllib import SACRecurrentConfig

    algo = fast_config(SACRecurrentConfig, EMPTY).build_algo()
    try:
        path = algo.save_to_path(tmp_path / "sac")
    finally:
        algo.stop()
    with pytest.raises(ValueError, match="is a SACRecurrent checkpoint, not an SOC or OC checkpoint"):
        analyze(path, EMPTY, out=tmp_path / "out")


def test_an_env_with_other_spaces_or_an_unknown_name_fails_clearly(soc_checkpoint, tmp_path):
    with pytest.raises(ValueError, match="'MovingBandits-v0' does not match the checkpoint: its observation space"):
        analyze(soc_checkpoint[0], "MovingBandits-v0", out=tmp_path / "out")
    with pytest.raises(ValueError, match="unknown environment 'NoSuchEnv-v0'"):
        analyze(soc_checkpoint[0], "NoSuchEnv-v0", out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- CLI


def test_cli_analyze_writes_the_outputs_and_reports_bad_input(soc_checkpoint, tmp_path, capsys):
    module_dir = soc_checkpoint[0] / "learner_group" / "learner" / "rl_module" / "default_policy"
    out = tmp_path / "cli"
    assert main(["analyze", str(module_dir), "--env", DOORKEY, "--episodes", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "SOC checkpoint, 1 episodes" in printed and str(out / JSON_FILE) in printed
    assert {p.name for p in out.iterdir()} == {
        TRAJECTORY_FIGURE,
        MECHANISM_FIGURE,
        CORRELATION_FIGURE,
        STATISTICS_FIGURE,
        JSON_FILE,
    }
    assert main(["analyze", str(tmp_path / "nowhere"), "--env", DOORKEY]) == 2
    assert "soc-rllib analyze: error: checkpoint" in capsys.readouterr().err


def test_cli_analyze_takes_a_checkpoint_path_relative_to_the_working_directory(soc_checkpoint, tmp_path, monkeypatch):
    algorithm_dir = soc_checkpoint[0]
    monkeypatch.chdir(algorithm_dir.parent)
    out = tmp_path / "relative"
    assert main(["analyze", algorithm_dir.name, "--env", DOORKEY, "--episodes", "1", "--out", str(out)]) == 0
    assert (out / JSON_FILE).is_file()
