"""What each option's intra-option policy reads: the gradient mass of log pi on each part of the observation.

The option-attention core selects mechanisms, not input features, so which inputs an
option depends on is measured rather than read off W^P: for every visited state
``s_t`` and the option in use ``omega_t``, the sensitivity of feature ``i`` is
``E_{a ~ pi(.|s_t, omega_t)} |d log pi(a | s_t, omega_t) / d x_i|``, one policy step
from the recurrent state the run carried. An env that names the parts of its
observation (``observation_groups``, e.g. Moving Bandits: agent, true goal, other
goals, the goal's mark, noise) gets the sensitivity summed per part.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch

from soc_rllib.analysis.rollout import Rollout

SALIENCY_DEFINITION = (
    "E_{a ~ pi(.|s, omega)} |d log pi(a | s, omega) / d x_i| for each observation feature x_i, on every visited "
    "state with the option in use, one policy step from the recurrent state the run carried; 'share' is a part's "
    "sum over its features divided by the sum over all features (steps pooled), 'per_feature' its mean per "
    "feature divided by the mean over all features (1 = read as much as the average feature)"
)


def policy_input_saliency(module, rollout: Rollout, batch_size: int = 1024) -> np.ndarray:
    """``[N, F]``: the sensitivity of the policy of the option in use at each recorded step to each feature.

    Discrete actions only; observations are flattened to ``F`` features.
    """
    if not module.discrete:
        raise ValueError("policy_input_saliency needs a discrete action space")
    rows = []
    for start in range(0, rollout.num_steps, batch_size):
        stop = min(start + batch_size, rollout.num_steps)
        obs = torch.as_tensor(rollout.obs[start:stop], dtype=torch.float32).requires_grad_(True)
        options = torch.as_tensor(rollout.option[start:stop]).unsqueeze(1)  # [n, 1]
        state = {key: torch.as_tensor(value[start:stop]) for key, value in rollout.policy_state.items()}
        logits, _ = module.policy.unroll(module.policy.encode(obs).unsqueeze(1), options, state)
        log_probs = torch.log_softmax(logits[:, 0], dim=-1)  # [n, A]; each row depends on its own step only
        probs = log_probs.detach().exp()
        sensitivity = torch.zeros_like(obs)
        for action in range(log_probs.shape[-1]):
            (grad,) = torch.autograd.grad(log_probs[:, action].sum(), obs, retain_graph=True)
            sensitivity += probs[:, action].reshape(-1, *[1] * (obs.dim() - 1)) * grad.abs()
        rows.append(sensitivity.reshape(stop - start, -1).numpy())
    return np.concatenate(rows).astype(np.float64)


def group_saliency(
    saliency: np.ndarray,
    observations: np.ndarray,
    options: np.ndarray,
    num_options: int,
    observation_groups: Callable[[np.ndarray], Mapping[str, np.ndarray]],
) -> dict[str, Any]:
    """Share and per-feature reading of each named part of the observation, over all steps and per option.

    ``observation_groups(obs)`` gives the feature indices of each part for one observation
    (parts may move between episodes: the true goal of a redrawn Moving Bandits episode).
    """
    names = list(observation_groups(observations[0]))
    sizes = np.zeros((len(saliency), len(names)))
    mass = np.zeros((len(saliency), len(names)))
    for t, (row, obs) in enumerate(zip(saliency, observations, strict=True)):
        for g, indices in enumerate(observation_groups(obs).values()):
            mass[t, g] = row[indices].sum()
            sizes[t, g] = len(indices)

    def summary(steps: np.ndarray) -> dict[str, Any] | None:
        if not steps.any():
            return None
        total = mass[steps].sum()
        mean_feature = total / sizes[steps].sum()
        return {
            "steps": int(steps.sum()),
            "share": {n: float(mass[steps, g].sum() / total) for g, n in enumerate(names)},
            "per_feature": {
                n: float(mass[steps, g].sum() / sizes[steps, g].sum() / mean_feature) for g, n in enumerate(names)
            },
        }

    return {
        "definition": SALIENCY_DEFINITION,
        "groups": names,
        "features_per_group": {n: int(sizes[0, g]) for g, n in enumerate(names)},
        "all_steps": summary(np.ones(len(saliency), dtype=bool)),
        "per_option": [summary(options == o) for o in range(num_options)],
    }
