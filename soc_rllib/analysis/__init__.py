"""Option analysis of trained SOC and OC checkpoints (thesis Fig. 5-5).

``analyze(checkpoint, env)`` runs the checkpoint's RLModule in this process (no
Ray) and writes the option trajectory, the mechanism selection per option (SOC),
the option correlation and option statistics as PNG figures and a JSON file;
``keep_numbers``/``read_analysis`` keep that JSON gzipped in a results tree and read either form.
The pieces are usable alone: ``inspect_checkpoint``/``load_module``
(``checkpoint``), ``run_episodes``/``action_distributions``/``option_values``/
``termination_advantages`` (``rollout``), the
numbers (``statistics``) and the figures (``figures``).
"""

from soc_rllib.analysis.checkpoint import CheckpointInfo, check_spaces, inspect_checkpoint, load_module
from soc_rllib.analysis.option_analysis import (
    CORRELATION_FIGURE,
    JSON_FILE,
    KEPT_JSON_FILE,
    MECHANISM_FIGURE,
    STATISTICS_FIGURE,
    TRAJECTORY_FIGURE,
    analyze,
    keep_numbers,
    read_analysis,
)
from soc_rllib.analysis.rollout import (
    SUBTASKS,
    Rollout,
    action_distributions,
    option_values,
    run_episodes,
    termination_advantages,
)
from soc_rllib.analysis.statistics import (
    episode_segments,
    option_calls,
    option_correlation,
    option_statistics,
    subtask_statistics,
)

__all__ = [
    "CORRELATION_FIGURE",
    "JSON_FILE",
    "KEPT_JSON_FILE",
    "MECHANISM_FIGURE",
    "STATISTICS_FIGURE",
    "SUBTASKS",
    "TRAJECTORY_FIGURE",
    "CheckpointInfo",
    "Rollout",
    "action_distributions",
    "analyze",
    "check_spaces",
    "episode_segments",
    "inspect_checkpoint",
    "keep_numbers",
    "load_module",
    "option_calls",
    "option_correlation",
    "option_statistics",
    "option_values",
    "read_analysis",
    "run_episodes",
    "subtask_statistics",
    "termination_advantages",
]
