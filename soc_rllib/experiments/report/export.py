"""``export_small_files``: the part of an experiment directory worth keeping in git."""

from __future__ import annotations

import shutil
from pathlib import Path

from soc_rllib.experiments.report.loading import PARAMS_FILE, RESULT_FILE, SPEC_FILE
from soc_rllib.experiments.report.tables import CSV_FILE, MARKDOWN_FILE, TRIALS_FILE

EXPORTED_REPORT_FILES = (MARKDOWN_FILE, CSV_FILE, TRIALS_FILE, SPEC_FILE)


def export_small_files(experiment_dir: str | Path, destination: str | Path) -> Path:
    """Copies the report, its figures and every trial's params and results (no checkpoints, no Tune state).

    ``load_experiment`` and ``build_report`` read the copy as they read the original (its checkpoint
    paths aside), so a committed copy rebuilds the same tables. Returns ``destination``.
    """
    source, destination = Path(experiment_dir), Path(destination)
    destination.mkdir(parents=True, exist_ok=True)
    for name in EXPORTED_REPORT_FILES:
        if (source / name).is_file():
            shutil.copy2(source / name, destination / name)
    for figure in source.glob("*.png"):
        shutil.copy2(figure, destination / figure.name)
    for params in source.rglob(PARAMS_FILE):
        trial_dir = params.parent
        if trial_dir == source:
            continue
        target = destination / "trials" / trial_dir.name
        target.mkdir(parents=True, exist_ok=True)
        for name in (PARAMS_FILE, RESULT_FILE):
            if (trial_dir / name).is_file():
                shutil.copy2(trial_dir / name, target / name)
    return destination
