"""The ``soc-rllib`` command line: parses arguments and calls into the package."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence


def _list_envs(args: argparse.Namespace) -> int:
    from soc_rllib.envs import MOVING_BANDITS, SPARSE_REACHER, THESIS_MINIGRID, env_names, make_env

    names = env_names() if args.all else [*THESIS_MINIGRID, MOVING_BANDITS, SPARSE_REACHER]
    for name in names:
        env = make_env(name)
        print(f"{name}\tobservation={env.observation_space}\taction={env.action_space}")
        env.close()
    return 0


def _analyze(args: argparse.Namespace) -> int:
    """Option analysis of an SOC/OC checkpoint (thesis Fig. 5-5): figures and a JSON file in --out."""
    from soc_rllib.analysis import analyze

    try:
        result = analyze(
            args.checkpoint,
            args.env,
            episodes=args.episodes,
            out=args.out,
            seed=args.seed,
            explore=args.explore,
            env_config=_mapping_argument("--env-config", args.env_config),
        )
    except (FileNotFoundError, ValueError) as error:
        print(f"soc-rllib analyze: error: {error}", file=sys.stderr)
        return 2
    stats = result["statistics"]
    usage = ", ".join(f"{u:.2f}" for u in stats["usage"])
    print(
        f"{result['algorithm']} checkpoint, {stats['num_episodes']} episodes, {stats['num_steps']} steps on {args.env}"
    )
    print(
        f"option usage [{usage}], mean duration {stats['mean_duration_steps']:.2f} steps, "
        f"termination rate {stats['termination_rate']:.3f} per step"
    )
    saliency = result["input_saliency"]
    if saliency is not None:
        shares = ", ".join(f"{name} {share:.2f}" for name, share in saliency["all_steps"]["share"].items())
        print(f"policy input gradient share: {shares}")
    for path in [*result["figures"].values(), result["json"]]:
        print(path)
    return 0


def _settings(args: argparse.Namespace) -> int:
    """Every training setting of SOC or OC: default, thesis value, allowed values and what it does."""
    from soc_rllib.algorithms.settings_reference import settings_reference, settings_table

    print(settings_reference() if args.algorithm is None else settings_table(args.algorithm), end="")
    return 0


def _mapping_argument(flag: str, text: str | None) -> dict | None:
    """A YAML mapping given on the command line; a ``ValueError`` naming ``flag`` otherwise."""
    if text is None:
        return None
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ValueError(f"{flag} is not valid YAML: {error}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag} must be a YAML mapping such as '{{num_goals: 5}}', got {text!r}")  # noqa: TRY004 (a usage error)
    return value


def _tune(args: argparse.Namespace) -> int:
    """Runs (or, with --dry-run, plans) an experiment file; errors in the file stop it before Ray starts."""
    from soc_rllib.experiments import SpecError, load_spec, plan, run_experiment
    from soc_rllib.experiments.runner import carry_over

    # Ray's workers on this machine import from the working directory; so does this process, so that an
    # environment's `modules` from the user's project import here as they will there.
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        if args.dry_run:
            spec = load_spec(args.file, smoke=args.smoke)
            print(plan(spec))
            if args.carry_from is not None:
                print(f"  carried over from {args.carry_from}: {carry_over(spec, args.carry_from).describe(spec)}")
            return 0
        summary = run_experiment(
            args.file,
            smoke=args.smoke,
            storage=args.storage,
            resume=args.resume,
            name=args.name,
            verbose=args.verbose,
            carry_from=args.carry_from,
        )
    except SpecError as error:
        print(f"soc-rllib tune: error: {error}", file=sys.stderr)
        return 2
    print(summary.report.markdown)
    print(f"experiment: {summary.experiment_dir}")
    if summary.num_errors:
        print(f"soc-rllib tune: {summary.num_errors} trial(s) failed; see the trial logs", file=sys.stderr)
        return 1
    return 0


def _report(args: argparse.Namespace) -> int:
    """Rebuilds the report of a finished or partial experiment directory."""
    from soc_rllib.experiments import build_report
    from soc_rllib.experiments.report import export_small_files
    from soc_rllib.experiments.storage import is_uri

    if args.copy_to is not None and is_uri(args.experiment_dir):
        print("soc-rllib report: error: --copy-to copies a local experiment directory", file=sys.stderr)
        return 2
    try:
        report = build_report(args.experiment_dir)
        if args.copy_to is not None:
            export_small_files(args.experiment_dir, args.copy_to)
    except (OSError, ValueError) as error:  # OSError: also an unreachable storage URI
        print(f"soc-rllib report: error: {error}", file=sys.stderr)
        return 2
    print(report.markdown)
    if args.copy_to is not None:
        print(f"small files (report, params, results; no checkpoints) copied to {args.copy_to}")
    return 0


def _schema(args: argparse.Namespace) -> int:
    """The experiment file's JSON Schema, for editors and validators."""
    import json

    from soc_rllib.experiments import json_schema

    print(json.dumps(json_schema(), indent=2))
    return 0


DESCRIPTION = (
    "State-Abstracted Option-Critic (SOC), OC and their baselines on Ray RLlib: run experiment files with Tune, "
    "report their V and AUC, analyse a checkpoint's options."
)


def build_parser() -> argparse.ArgumentParser:
    from soc_rllib.experiments.runner import DEFAULT_VERBOSE, VERBOSE_LEVELS

    parser = argparse.ArgumentParser(prog="soc-rllib", description=DESCRIPTION)
    commands = parser.add_subparsers(dest="command", required=True)
    envs = commands.add_parser("envs", help="list the registered environment names and their spaces")
    envs.add_argument("--all", action="store_true", help="every MiniGrid id too, not only the thesis domains")
    envs.set_defaults(handler=_list_envs)
    analyze = commands.add_parser(
        "analyze", help="option analysis of an SOC/OC checkpoint: trajectories, mechanisms, correlation, statistics"
    )
    analyze.add_argument("checkpoint", help="an SOC/OC Algorithm checkpoint (algo.save_to_path) or its RLModule")
    analyze.add_argument("--env", required=True, help="environment name (see `soc-rllib envs`)")
    analyze.add_argument("--episodes", type=int, default=5, help="episodes to run (default 5)")
    analyze.add_argument("--out", default="option_analysis", help="output directory (default ./option_analysis)")
    analyze.add_argument("--seed", type=int, default=0, help="env seed of the first episode (default 0)")
    analyze.add_argument("--explore", action="store_true", help="act as in training (sampled), not greedily")
    analyze.add_argument(
        "--env-config", help="the env's env_config as a YAML mapping, e.g. '{num_goals: 5, variant: authors}'"
    )
    analyze.set_defaults(handler=_analyze)
    settings = commands.add_parser(
        "settings", help="every training setting of SOC or OC: default, thesis value, allowed values, what it does"
    )
    settings.add_argument(
        "algorithm", nargs="?", choices=("SOC", "OC"), help="one table; without it, both (docs/settings.md)"
    )
    settings.set_defaults(handler=_settings)
    schema = commands.add_parser("schema", help="print the JSON Schema of experiment files (tune_configs/*/*.yaml)")
    schema.set_defaults(handler=_schema)
    tune = commands.add_parser("tune", help="run an experiment file (tune_configs/*/*.yaml) with Ray Tune, then report")
    tune.add_argument("file", help="the experiment's YAML file (schema: tune_configs/README.md)")
    tune.add_argument("--smoke", action="store_true", help="a few-minute version: the file's smoke: section")
    tune.add_argument(
        "--storage",
        help="where experiments are written: a local path (default ./results) or a URI Tune takes (s3://BUCKET/PREFIX, "
        "gs://..., any pyarrow filesystem)",
    )
    tune.add_argument("--name", help="experiment name (default: the file's name key)")
    tune.add_argument("--resume", action="store_true", help="continue an interrupted experiment of this name")
    tune.add_argument(
        "--carry-from",
        metavar="DIR",
        help="a new run keeps the complete trials of DIR, an earlier run of the same plan (or its collected copy), "
        "and runs only the others; an Optuna search keeps DIR's ended points and samples only the points left",
    )
    tune.add_argument(
        "--dry-run", action="store_true", help="check the file, print trials, env-step budget and estimated time"
    )
    tune.add_argument(
        "--verbose",
        type=int,
        choices=VERBOSE_LEVELS,
        default=DEFAULT_VERBOSE,
        help="0: only the report; 1: the plan and a line per trial per evaluation (default); 2: Tune's tables and logs",
    )
    tune.set_defaults(handler=_tune)
    report = commands.add_parser("report", help="rebuild the V/AUC report and curves of an experiment directory")
    report.add_argument("experiment_dir", help="the experiment directory, STORAGE/NAME (a local path or a URI)")
    report.add_argument(
        "--copy-to",
        metavar="DEST",
        help="also copy the report and every trial's params and results (no checkpoints) to DEST, small enough "
        "to commit; tune --carry-from DEST starts a new run from them",
    )
    report.set_defaults(handler=_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
