"""``build_report``: load an experiment, summarise it, write its tables and figures."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from soc_rllib.experiments import storage
from soc_rllib.experiments.report.figures import write_figures
from soc_rllib.experiments.report.loading import (
    CHECKPOINT_GLOB,
    PARAMS_FILE,
    RESULT_FILE,
    SPEC_FILE,
    Experiment,
    load_experiment,
)
from soc_rllib.experiments.report.summary import GroupSummary, MetricRow, metric_rows, summarise
from soc_rllib.experiments.report.tables import (
    CSV_FILE,
    MARKDOWN_FILE,
    TRIALS_FILE,
    markdown,
    write_csv,
    write_trials_csv,
)


@dataclass
class Report:
    """What ``build_report`` made: the markdown text, the CSV rows, the seed counts, the files written."""

    markdown: str
    rows: list[MetricRow]
    groups: list[GroupSummary]
    paths: list[Path | str]
    """The files written (URIs when the report was written back to a URI)."""
    experiment: Experiment

    def row(self, environment: str, algorithm: str, metric: str) -> MetricRow:
        for row in self.rows:
            if (row.environment, row.algorithm, row.metric) == (environment, algorithm, metric):
                return row
        raise KeyError((environment, algorithm, metric))


def build_report(experiment_dir: str | Path, out_dir: str | Path | None = None) -> Report:
    """Load an experiment directory, compute V and AUC, write the report files, return a ``Report``.

    Writes ``report.md``, ``report.csv``, ``trials.csv``, ``curves_<environment>.png``
    per environment and, when the spec sets ``auc_versus``, ``auc_vs_<key>.png`` into
    ``out_dir`` (default: the experiment directory; created when missing).
    ``experiment_dir`` may be a URI (``s3://BUCKET/PREFIX/NAME``; see ``storage``):
    the report is built from a local copy of its small files, and written back
    there unless ``out_dir`` is given.
    """
    location = str(experiment_dir)
    if not storage.is_uri(location):
        return _build_report(load_experiment(experiment_dir), out_dir)
    with storage.local_mirror(location, (SPEC_FILE, PARAMS_FILE, RESULT_FILE), CHECKPOINT_GLOB) as mirror:
        experiment = replace(load_experiment(mirror), location=storage.display(location))
        report = _build_report(experiment, out_dir)
        if out_dir is None:
            report = replace(report, paths=storage.upload(report.paths, mirror, location))
    return report


def _build_report(experiment: Experiment, out_dir: str | Path | None) -> Report:
    target = Path(out_dir) if out_dir is not None else experiment.directory
    target.mkdir(parents=True, exist_ok=True)
    environments, algorithms, groups = summarise(experiment)
    rows = metric_rows(groups)
    figures = write_figures(experiment, environments, algorithms, groups, target)
    text = markdown(experiment, rows, groups, environments, algorithms, figures)
    md_path = target / MARKDOWN_FILE
    md_path.write_text(text, encoding="utf-8")
    csv_path = write_csv(rows, target / CSV_FILE)
    trials_path = write_trials_csv(experiment, groups, target / TRIALS_FILE)
    return Report(
        markdown=text,
        rows=rows,
        groups=groups,
        paths=[md_path, csv_path, trials_path, *figures],
        experiment=experiment,
    )
