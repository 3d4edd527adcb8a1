"""What each option reads under ``mechanism_inputs="tokens"``: its mechanisms' attention over the observation.

An option's active mechanisms each attend over the tokens and a null token (``RIMCell.token_attention``); the
option reads their sum weighted by its scores (``softmax(W^P[omega])`` on its top-k). Its *reading* of a state is
that score-weighted attention, renormalised over the active mechanisms so that it sums to 1 over the tokens and
the null token. Averaged over the steps where the option was in use, it says which parts of the observation the
option sees, and how much it reads nothing (the null token).

Parts: an env that names its observation's parts (``observation_groups``, e.g. Moving Bandits: agent, true goal,
other goals, mark, noise) gets each token's reading credited to the part that holds the token's first feature at
that step; a MiniGrid view gets it per object type of the attended cell (MiniGrid's ``IDX_TO_OBJECT``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch

from soc_rllib.analysis.rollout import Rollout

NULL_TOKEN = "null"
READING_DEFINITION = (
    "per option, over the steps it was in use: the attention of its active mechanisms over the tokens and the "
    "null token, weighted by its scores softmax(W^P[omega]) renormalised over the active set (sums to 1); credited "
    "to the part of the observation each token holds"
)


def reads_tokens(module) -> bool:
    return getattr(module.policy, "reads_tokens", False)


def token_readings(module, rollout: Rollout, batch_size: int = 4096) -> np.ndarray:
    """``[N, J+1]``: the reading of the option in use at each recorded step (the null token last)."""
    core = module.policy.core
    rows = []
    with torch.no_grad():
        scores, mask = core.mechanism_selection()  # [O, K]
        weights = torch.where(mask, scores, 0.0)
        weights = weights / weights.sum(-1, keepdim=True)
        for start in range(0, rollout.num_steps, batch_size):
            stop = min(start + batch_size, rollout.num_steps)
            features = module.policy.encode(torch.as_tensor(rollout.obs[start:stop]))
            attention = core.token_attention(features)  # [n, K, J+1]
            option_weights = weights[torch.as_tensor(rollout.option[start:stop]).long()]  # [n, K]
            rows.append(torch.einsum("nk,nkj->nj", option_weights, attention).numpy())
    return np.concatenate(rows).astype(np.float64)


def minigrid_parts(module, observation: np.ndarray) -> list[str]:
    """The object type of each cell token of a MiniGrid view, in the tokenizer's order."""
    from minigrid.core.constants import IDX_TO_OBJECT

    cells = observation.reshape(module.policy.encoder.num_tokens, -1)
    return [IDX_TO_OBJECT.get(int(obj), str(int(obj))) for obj in cells[:, 0]]


def grouped_parts(module, observation_groups: Callable[[np.ndarray], Mapping[str, np.ndarray]]):
    """A function of one observation giving, per token, the named part that holds the token's first feature."""
    firsts = [group[0] for group in module.policy.encoder.groups]

    def parts(observation: np.ndarray) -> list[str]:
        owner = {int(i): name for name, indices in observation_groups(observation).items() for i in indices}
        return [owner.get(first, "other") for first in firsts]

    return parts


def reading_summary(
    readings: np.ndarray, rollout: Rollout, num_options: int, parts_of: Callable[[np.ndarray], list[str]]
) -> dict[str, Any]:
    """Per option, the mean share of its reading that falls on each part (and on the null token)."""
    parts = [parts_of(obs) for obs in rollout.obs]
    names = [*sorted({name for step in parts for name in step}), NULL_TOKEN]
    column = {name: index for index, name in enumerate(names)}
    per_step = np.zeros((len(readings), len(names)))
    for t, (row, step) in enumerate(zip(readings, parts, strict=True)):
        np.add.at(per_step[t], [column[name] for name in step], row[:-1])
        per_step[t, column[NULL_TOKEN]] += row[-1]
    options = {}
    for option in range(num_options):
        steps = rollout.option == option
        if steps.any():
            mean = per_step[steps].mean(axis=0)
            options[str(option)] = {"steps": int(steps.sum()), **{name: float(mean[i]) for i, name in enumerate(names)}}
        else:
            options[str(option)] = None
    return {"definition": READING_DEFINITION, "parts": names, "per_option": options}
