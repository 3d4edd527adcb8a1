"""The ``soc-rllib`` command line: parses arguments and calls into the package."""

from __future__ import annotations

import argparse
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="soc-rllib", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    envs = commands.add_parser("envs", help="list the registered environment names and their spaces")
    envs.add_argument("--all", action="store_true", help="every MiniGrid id too, not only the thesis domains")
    envs.set_defaults(handler=_list_envs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
