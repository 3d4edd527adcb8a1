"""The report of one experiment: a Table 5.6-style markdown table, a CSV, learning-curve figures.

``build_report(EXP)`` reads an experiment directory written by the runner:

* ``EXP/experiment_spec.json``: ``{"name", "budget_env_steps", "auc_versus",
  "trials": [TRIAL, ...]}`` listing every planned trial (``trial_key``,
  ``algorithm`` and ``environment`` labels, ``env``, ``env_config``, ``seed``,
  ``hyperparameters``), ``"resolved_settings"``: per trial key, the settings its
  preset and overrides give it (``trial_config.resolved_settings``), and
  ``"class_defaults"``: per algorithm, the config class's defaults they differ from;
* one Tune trial directory per run anywhere below ``EXP`` with ``params.json``
  (the trial's Tune config: its grid axes ``algorithm``, ``environment``, the
  grid keys and ``seed`` name its TRIAL, see ``spec.trial_key_of``; sampled
  ``search`` values make a row of their own) and ``result.json`` (JSON Lines,
  one evaluation point per line with the keys of ``result_keys``: ``env_steps``,
  ``eval_return``, ``throughput/env_steps_per_s``, ...), and the trial's
  ``checkpoint_*`` directories.

Runs are grouped by their label pair (algorithm, environment); a restarted
trial (several directories with the same trial key and labels) counts once,
with the directory that reached the most env steps. A run is *complete* when
its last ``env_steps`` >= the budget, *partial* when it reported but stopped
short, *without results* when its ``result.json`` is absent or holds no valid
line; a planned trial with no directory is *missing*. Malformed lines are
skipped and counted, directories without a readable ``params.json`` ignored.

V and AUC (see ``soc_rllib.experiments.metrics`` for the exact definitions
and units) are taken over the complete runs only, as mean ± sample std
(``ddof=1``); learning curves include partial runs up to where they got.

The best trial of a group is its complete run with the highest V (the last
evaluation return: Tune's ``metric``/``mode`` of the runner), named with its
latest checkpoint.

Outputs, in the experiment directory or ``out_dir``: ``report.md``,
``report.csv`` (long format), ``trials.csv`` (one row per run: V, AUC, env
steps/s, option duration, wall-clock, checkpoint), ``curves_<environment>.png``
per environment and, when the spec names ``auc_versus``, ``auc_vs_<key>.png``.

The modules, by job: ``loading`` (the directory), ``summary`` (groups, V and
AUC), ``tables`` (the markdown and CSV files), ``figures`` (the PNGs),
``build`` (``build_report``, which runs them in turn) and ``export``
(``export_small_files``: the files worth committing, without checkpoints).
"""

from soc_rllib.experiments.report.build import Report, build_report
from soc_rllib.experiments.report.export import EXPORTED_REPORT_FILES, export_small_files
from soc_rllib.experiments.report.figures import CURVE_POINTS, plot_auc_versus, plot_curves
from soc_rllib.experiments.report.loading import (
    CHECKPOINT_GLOB,
    COMPLETE,
    NO_RESULTS,
    PARAMS_FILE,
    PARTIAL,
    RESULT_FILE,
    SPEC_FILE,
    Experiment,
    TrialRun,
    load_experiment,
    mean_of_last,
    read_results,
    runs_by_point,
)
from soc_rllib.experiments.report.summary import (
    METRIC_AUC,
    METRIC_AUC_RAW,
    METRIC_V,
    METRICS,
    GroupSummary,
    MetricRow,
    metric_rows,
    run_metric,
    summarise,
)
from soc_rllib.experiments.report.tables import (
    CSV_COLUMNS,
    CSV_FILE,
    MARKDOWN_FILE,
    TRIAL_COLUMNS,
    TRIALS_FILE,
    format_cell,
    format_mean_std,
    format_table,
    write_csv,
    write_trials_csv,
)

__all__ = [
    "CHECKPOINT_GLOB",
    "COMPLETE",
    "CSV_COLUMNS",
    "CSV_FILE",
    "CURVE_POINTS",
    "EXPORTED_REPORT_FILES",
    "MARKDOWN_FILE",
    "METRICS",
    "METRIC_AUC",
    "METRIC_AUC_RAW",
    "METRIC_V",
    "NO_RESULTS",
    "PARAMS_FILE",
    "PARTIAL",
    "RESULT_FILE",
    "SPEC_FILE",
    "TRIALS_FILE",
    "TRIAL_COLUMNS",
    "Experiment",
    "GroupSummary",
    "MetricRow",
    "Report",
    "TrialRun",
    "build_report",
    "export_small_files",
    "format_cell",
    "format_mean_std",
    "format_table",
    "load_experiment",
    "mean_of_last",
    "metric_rows",
    "plot_auc_versus",
    "plot_curves",
    "read_results",
    "run_metric",
    "runs_by_point",
    "summarise",
    "write_csv",
    "write_trials_csv",
]
