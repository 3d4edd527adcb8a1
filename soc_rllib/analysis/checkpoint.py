"""Find, check and restore the RLModule of an SOC or OC checkpoint, without Ray.

An Algorithm checkpoint (``algo.save_to_path()``) keeps the trained module under
``learner_group/learner/rl_module/default_policy``; a module saved on its own
(``module.save_to_path()``) or a MultiRLModule directory work too. Everything is
checked from the small ``class_and_ctor_args.pkl`` files before weights load, so a
wrong checkpoint or environment fails at once with a message that names the problem.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

CTOR_FILE = "class_and_ctor_args.pkl"
METADATA_FILE = "metadata.json"
ALGORITHM_METADATA_FILE = "rllib_checkpoint.json"
MODULE_ID = "default_policy"
MODULE_UNDER_ALGORITHM = Path("learner_group") / "learner" / "rl_module"


@dataclass(frozen=True)
class CheckpointInfo:
    """What a checkpoint holds, read without loading weights."""

    path: Path  # the checkpoint the user gave
    module_path: Path  # the RLModule checkpoint inside it
    algorithm: str  # "SOC" or "OC"
    algorithm_class: str | None  # the Algorithm's class name; None for a module-only checkpoint
    observation_space: gym.Space
    action_space: gym.Space
    model_config: dict[str, Any]


def _read_ctor(directory: Path) -> dict[str, Any]:
    with open(directory / CTOR_FILE, "rb") as file:
        return pickle.load(file)


def _is_module_checkpoint(directory: Path) -> bool:
    """An RLModule checkpoint: its metadata names ``module_state`` as the state file."""
    metadata = directory / METADATA_FILE
    if not (directory / CTOR_FILE).is_file() or not metadata.is_file():
        return False
    try:
        return json.loads(metadata.read_text()).get("state_file") == "module_state"
    except (OSError, ValueError):
        return False


def _find_module_dir(path: Path) -> Path | None:
    """The single-agent module checkpoint at, or inside, ``path``."""
    for candidate in (path / MODULE_UNDER_ALGORITHM / MODULE_ID, path / MODULE_ID, path):
        # A MultiRLModule directory is a module checkpoint too: its sub-module comes first.
        if _is_module_checkpoint(candidate):
            return candidate
    return None


def _algorithm_class(path: Path) -> type | None:
    if not (path / ALGORITHM_METADATA_FILE).is_file() or not (path / CTOR_FILE).is_file():
        return None
    return _read_ctor(path)["class"]


def inspect_checkpoint(checkpoint: str | Path) -> CheckpointInfo:
    """Check that ``checkpoint`` is an SOC or OC checkpoint and read its module's spaces and config.

    Raises:
        FileNotFoundError: the path does not exist.
        ValueError: it is no RLlib checkpoint, or one of another algorithm or module.
    """
    from soc_rllib.algorithms.sac_recurrent import SACRecurrent
    from soc_rllib.algorithms.soc import SOC
    from soc_rllib.algorithms.soc.soc_rl_module import SOCTorchRLModule

    path = Path(checkpoint).expanduser().resolve()  # RLlib reads checkpoints by absolute path (pyarrow URIs)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {str(path)!r} does not exist")
    if not path.is_dir():
        raise ValueError(f"checkpoint {str(path)!r} is a file; give the directory written by algo.save_to_path()")
    algo_class = _algorithm_class(path)
    if algo_class is not None and (not issubclass(algo_class, SOC) or issubclass(algo_class, SACRecurrent)):
        raise ValueError(
            f"checkpoint {str(path)!r} is a {algo_class.__name__} checkpoint, not an SOC or OC checkpoint; "
            "option analysis needs the options of SOC or OC"
        )
    module_dir = _find_module_dir(path)
    if module_dir is None:
        raise ValueError(
            f"{str(path)!r} is not an RLlib Algorithm or RLModule checkpoint of SOC or OC "
            f"(no {MODULE_UNDER_ALGORITHM / MODULE_ID} with {CTOR_FILE} inside)"
        )
    ctor = _read_ctor(module_dir)
    module_class = ctor["class"]
    if not issubclass(module_class, SOCTorchRLModule):
        raise ValueError(  # noqa: TRY004  (a bad checkpoint is a bad value, like every other input error)
            f"checkpoint {str(path)!r} holds a {module_class.__name__}, not an SOC or OC module "
            "(SOCTorchRLModule); option analysis needs the options of SOC or OC"
        )
    kwargs = ctor["ctor_args_and_kwargs"][1]
    model_config = dict(kwargs["model_config"])
    return CheckpointInfo(
        path=path,
        module_path=module_dir,
        algorithm="SOC" if model_config["state_abstraction"] else "OC",
        algorithm_class=None if algo_class is None else algo_class.__name__,
        observation_space=kwargs["observation_space"],
        action_space=kwargs["action_space"],
        model_config=model_config,
    )


def check_spaces(info: CheckpointInfo, env: gym.Env, env_name: str) -> None:
    """Raise ``ValueError`` when ``env``'s spaces differ from those the module was built for."""
    for what, trained, given in (
        ("observation", info.observation_space, env.observation_space),
        ("action", info.action_space, env.action_space),
    ):
        if trained != given:
            raise ValueError(
                f"environment {env_name!r} does not match the checkpoint: its {what} space is {given}, "
                f"the checkpoint's module was trained on {trained}"
            )


def load_module(info: CheckpointInfo):
    """Restore the checkpoint's SOC/OC RLModule in this process, in eval mode."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    module = RLModule.from_checkpoint(info.module_path)
    module.eval()
    return module
