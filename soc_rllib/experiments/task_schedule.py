"""Changes of task during a trial: from a number of training episodes on, every env takes another env_config.

An environment entry's ``schedule`` (``schema.TaskChange``) lists the changes; a trial applies one after the
``train()`` call in which its lifetime count of training episodes reaches ``after_episodes``, so the change lands
at an iteration's end, a few episodes past the point (the results record where). Every EnvRunner, the remote
ones and the evaluation's included, rebuilds its envs with the new env_config (RLlib's ``make_env``), so
episodes in flight end there and the next ones start on the new task. A resumed trial re-applies the last
change it had made, which its checkpoint records, before it trains on.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_EPISODES_LIFETIME

__all__ = ["TaskSchedule", "set_env_config"]


def _rebuild_envs(env_runner, env_config: dict[str, Any]) -> None:
    # The config is frozen, its env_config dict is not: RLlib's make_env documents this way to change it.
    env_runner.config.env_config.clear()
    env_runner.config.env_config.update(env_config)
    if env_runner.env is not None:  # the local EnvRunner beside remote ones has no env
        env_runner.make_env()


def set_env_config(algo, env_config: dict[str, Any]) -> None:
    """Every EnvRunner of ``algo``, the evaluation's included, rebuilds its envs with ``env_config``."""
    for group in (algo.env_runner_group, algo.eval_env_runner_group):
        if group is not None:
            group.foreach_env_runner(lambda env_runner: _rebuild_envs(env_runner, env_config), local_env_runner=True)


class TaskSchedule:
    """Which of a trial's changes of task have been applied, and where (episodes and env steps at each)."""

    def __init__(self, changes: list[dict[str, Any]], applied: list[list[int]] | None = None) -> None:
        self.changes = changes
        self.applied = [list(point) for point in applied or []]

    @property
    def task(self) -> int:
        """The task being trained on: 0 before the first change, n after the n-th."""
        return len(self.applied)

    def restore(self, algo) -> None:
        """After a checkpoint's restore: the envs were built from the first task's env_config; back to this one."""
        if self.applied:
            set_env_config(algo, self.changes[self.task - 1]["env_config"])

    def advance(self, algo, result: dict[str, Any], env_steps: int) -> bool:
        """Applies the changes whose point the trial's training episodes have reached; True if any."""
        episodes = int(result[ENV_RUNNER_RESULTS].get(NUM_EPISODES_LIFETIME, 0))
        due = [change for change in self.changes[self.task :] if episodes >= change["after_episodes"]]
        if not due:
            return False
        set_env_config(algo, due[-1]["env_config"])  # several due at once: the last is the task from now on
        self.applied += [[episodes, env_steps] for _ in due]
        return True

    def state(self) -> list[list[int]]:
        """What a checkpoint keeps: ``[training episodes, env steps]`` at each change applied."""
        return self.applied
