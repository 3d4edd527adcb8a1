"""Changes of task during a trial (an environment's ``schedule``): refusals, every EnvRunner, results, resume."""

from __future__ import annotations

import json

import pytest
from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_EPISODES_LIFETIME
from tiny_experiment import read_results

from soc_rllib import OCConfig
from soc_rllib.experiments import load_spec, run_experiment
from soc_rllib.experiments.evaluation import counted_evaluation
from soc_rllib.experiments.spec import SpecError
from soc_rllib.experiments.task_schedule import TaskSchedule

FAST = {"num_steps_sampled_before_learning_starts": 100, "train_batch_size_per_learner": 80, "replay_ratio": 1.0}


def four_rooms_file(schedule: str, env_config: str = "{max_steps: 100}", env: str = "FourRooms-v0") -> str:
    return f"""
name: four_rooms_change
algorithms: [OC]
environments:
  - name: {env}
    env_config: {env_config}
    schedule: {schedule}
seeds: [0]
budget_env_steps: 3000
evaluation: {{interval_env_steps: 1000, episodes: 2}}
training: {{num_steps_sampled_before_learning_starts: 100, train_batch_size_per_learner: 80, replay_ratio: 1}}
resources: {{num_env_runners: 1, num_envs_per_env_runner: 2}}
"""


@pytest.mark.parametrize(
    ("schedule", "message"),
    [
        ("[{after_episodes: 30, env_config: {goal: [0, 0]}}]", r"schedule\[0\].env_config: FourRooms-v0 refuses it"),
        ("[{after_episodes: 30, env_config: {colour: red}}]", "unknown env_config key 'colour'"),
        ("[{after_episodes: 30, env_config: {}}]", "must name at least one env_config key"),
        ("[{after_episodes: 0, env_config: {goal: [1, 1]}}]", r"schedule\[0\].after_episodes: must be an integer >= 1"),
        ("[{after: 30, env_config: {goal: [1, 1]}}]", "unknown key 'after'; allowed: after_episodes, env_config"),
        (
            "[{after_episodes: 30, env_config: {goal: [1, 1]}}, {after_episodes: 30, env_config: {goal: [2, 2]}}]",
            r"after_episodes must rise from one change to the next, got \[30, 30\]",
        ),
        ("{after_episodes: 30}", "schedule: must be a list"),
    ],
)
def test_a_malformed_schedule_is_refused_in_one_line_before_ray(tmp_path, schedule, message):
    path = tmp_path / "change.yaml"
    path.write_text(four_rooms_file(schedule))
    with pytest.raises(SpecError, match=message) as refusal:
        load_spec(path)
    assert "\n" not in str(refusal.value)


def test_a_change_that_would_change_the_spaces_is_refused(tmp_path):
    path = tmp_path / "change.yaml"
    path.write_text(
        four_rooms_file("[{after_episodes: 5, env_config: {num_goals: 5}}]", "{num_goals: 2}", "MovingBandits-v0")
    )
    with pytest.raises(SpecError, match="a change of task must keep the networks' spaces"):
        load_spec(path)


def test_the_plan_names_each_change_with_its_whole_env_config(tmp_path):
    path = tmp_path / "change.yaml"
    path.write_text(four_rooms_file("[{after_episodes: 30, env_config: {goal: [10, 10]}}]"))
    spec = load_spec(path)
    assert spec.trials[0].env_schedule == [{"after_episodes": 30, "env_config": {"max_steps": 100, "goal": [10, 10]}}]


def goals(algo) -> list[tuple[int, int]]:
    """The goal of every env of every EnvRunner of ``algo``: the remote ones, the local one, the evaluation's."""

    def of(env_runner):
        if env_runner.env is None:  # the local EnvRunner beside a remote one samples nothing
            return []
        return [env.unwrapped.goal for env in env_runner.env.unwrapped.envs]

    found = []
    for group in (algo.env_runner_group, algo.eval_env_runner_group):
        for envs in group.foreach_env_runner(of, local_env_runner=True):
            found += envs
    return found


def test_every_env_runner_and_the_evaluation_change_task_and_a_restored_algorithm_changes_back(ray_session, tmp_path):
    config = (
        OCConfig()
        .environment("FourRooms-v0", env_config={"max_steps": 50})
        .training(**FAST)
        .env_runners(num_env_runners=1, num_envs_per_env_runner=2, rollout_fragment_length=50)
        .reporting(min_sample_timesteps_per_iteration=100)
        .debugging(seed=0)
    )
    changes = [{"after_episodes": 3, "env_config": {"max_steps": 50, "goal": [10, 10]}}]
    algo = counted_evaluation(config, 2).build_algo()
    try:
        schedule = TaskSchedule(changes)
        assert set(goals(algo)) == {(7, 9)} and len(goals(algo)) == 2 + 2
        assert not schedule.advance(algo, {ENV_RUNNER_RESULTS: {NUM_EPISODES_LIFETIME: 2}}, 100)
        result = algo.train()
        while result[ENV_RUNNER_RESULTS][NUM_EPISODES_LIFETIME] < 3:
            result = algo.train()
        assert schedule.advance(algo, result, 200) and schedule.task == 1
        assert set(goals(algo)) == {(10, 10)}, "every EnvRunner, remote, local and evaluation"
        assert not schedule.advance(algo, result, 300) and len(schedule.state()) == 1
        algo.train()
        episodes = algo.metrics.peek((ENV_RUNNER_RESULTS, NUM_EPISODES_LIFETIME))
        path = algo.save_to_path(tmp_path / "changed")
    finally:
        algo.stop()
    restored = counted_evaluation(config, 2).build_algo()
    try:
        restored.restore_from_path(path)
        assert set(goals(restored)) == {(7, 9)}, "built from the file's env_config"
        TaskSchedule(changes, schedule.state()).restore(restored)
        assert set(goals(restored)) == {(10, 10)}
        assert restored.metrics.peek((ENV_RUNNER_RESULTS, NUM_EPISODES_LIFETIME)) == episodes, "the count goes on"
    finally:
        restored.stop()


def test_a_trial_reports_its_task_and_where_it_changed(ray_session, tmp_path):
    path = tmp_path / "change.yaml"
    path.write_text(four_rooms_file("[{after_episodes: 20, env_config: {goal: [10, 10]}}]"))
    summary = run_experiment(path, storage=tmp_path / "results", verbose=0)
    assert summary.num_errors == 0
    (lines,) = read_results(tmp_path / "results" / "four_rooms_change").values()
    tasks = [line["task"] for line in lines]
    assert tasks[0] == 0 and tasks[-1] == 1 and tasks == sorted(tasks)
    assert all(1 <= line["train_episode_len"] <= 100 for line in lines)
    changed_at = lines[-1]["task_changed_at_episodes"]
    assert changed_at >= 20 and all(line["episodes"] < 20 for line in lines if line["task"] == 0)
    *_, last = sorted((tmp_path / "results" / "four_rooms_change").glob("*/checkpoint_*/runner_state.json"))
    assert json.loads(last.read_text())["task_changes"][0][0] == changed_at
