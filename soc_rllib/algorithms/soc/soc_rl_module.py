"""SOC's RLModule: the option-critic networks, acting call-and-return.

The current option and every recurrent state live in the module state, so
RLlib's EnvRunners carry them from step to step and reset them at episode
start with no special sampling code. At each step the module

1. evaluates beta(s_t, omega_{t-1}) and samples whether the option ends,
2. if it ended (or the episode just started: option -1) picks a new option
   epsilon-greedily (or by Boltzmann) on min(Q_psi1, Q_psi2)(s_t),
3. acts with the intra-option policy of the option in use.

It emits the option in use, whether a new one was picked and whether beta
fired, which the replay keeps with every step.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import gymnasium as gym
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, TargetNetworkAPI
from ray.rllib.core.rl_module.torch import TorchRLModule
from ray.rllib.utils.annotations import override

from soc_rllib.algorithms.network_settings import model_setting
from soc_rllib.algorithms.soc import policy_over_options as pi_omega
from soc_rllib.algorithms.soc.columns import (
    BETA,
    BETA_FIRED,
    BETA_NEXT,
    CRITIC_HIDDEN,
    OPTION,
    OPTION_SWITCHED,
    OPTIONS,
    POLICY_OUT,
    POLICY_OUT_EVERY_OPTION,
    TARGET_CRITIC_HIDDEN,
)
from soc_rllib.models.critics import RecurrentCriticEnsemble
from soc_rllib.models.option_networks import OptionPolicy, TerminationNetwork

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
NO_OPTION = -1
GREEDY_TERMINATION_THRESHOLD = 0.5
"""At inference an option ends where its beta exceeds this, instead of by a Bernoulli draw."""
# target_entropy="auto", discrete actions: this fraction of the uniform policy's entropy log |A|.
AUTO_ENTROPY_FRACTION = 0.5


def resolve_target_entropy(setting: float | str | None, action_space: gym.Space) -> float | None:
    """The target entropy in nats of a learned temperature, or None for a fixed alpha.

    ``"auto"``: ``AUTO_ENTROPY_FRACTION * log |A|`` for discrete actions, ``-dim(A)``
    for continuous ones (SAC's choice).
    """
    if setting is None:
        return None
    if setting == "auto":
        if isinstance(action_space, gym.spaces.Discrete):
            return AUTO_ENTROPY_FRACTION * math.log(int(action_space.n))
        return -float(action_space.shape[0])
    return float(setting)


class EntropyTemperature(torch.nn.Module):
    """A learned alpha per option, as log alpha (SAC's automatic entropy tuning)."""

    def __init__(self, num_options: int, initial_alpha: float) -> None:
        super().__init__()
        self.log_alpha = torch.nn.Parameter(torch.full((num_options,), math.log(initial_alpha)))


class TerminationMargins(torch.nn.Module):
    """A learned termination margin xi per option (a dual variable on the termination rate)."""

    def __init__(self, num_options: int, initial_margin: float) -> None:
        super().__init__()
        self.xi = torch.nn.Parameter(torch.full((num_options,), float(initial_margin)))


class SOCTorchRLModule(TorchRLModule, TargetNetworkAPI, InferenceOnlyAPI):
    """Twin inter- and intra-option critics, the intra-option policy and beta.

    ``model_config`` keys come from ``SOCConfig`` (``_model_config_auto_includes``).
    """

    @override(TorchRLModule)
    def setup(self) -> None:
        init_seed = self.model_config.get("init_seed")
        if init_seed is None:
            self._build_networks()
            return
        # The weights from init_seed alone; the global generator goes on as if nothing had been drawn.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(init_seed)
            self._build_networks()

    def _build_networks(self) -> None:
        cfg = self.model_config
        self.num_options = cfg["num_options"]
        self.discrete = isinstance(self.action_space, gym.spaces.Discrete)
        if not self.discrete and not (
            isinstance(self.action_space, gym.spaces.Box) and len(self.action_space.shape) == 1
        ):
            raise ValueError(f"SOC supports Discrete or 1-D Box actions, got {self.action_space}")
        # Checkpoints from before the setting existed lack it: they ran the loop, which their weights load into.
        fused_lstm = bool(cfg.get("fused_lstm", False))
        self.critics = RecurrentCriticEnsemble(
            self.observation_space, self.action_space, self.num_options, cfg["critic_hidden_size"], fused_lstm
        )
        self.policy = OptionPolicy(
            self.observation_space,
            self.action_space,
            num_options=self.num_options,
            state_abstraction=cfg["state_abstraction"],
            num_mechanisms=cfg["num_mechanisms"],
            top_k=cfg["top_k"],
            mechanism_hidden_size=cfg["mechanism_hidden_size"],
            value_size=cfg["value_size"],
            encoder_hidden_size=model_setting(cfg, "encoder_hidden_size"),
            comm_num_heads=model_setting(cfg, "comm_num_heads"),
            comm_key_size=model_setting(cfg, "comm_key_size"),
            sharing=tuple(cfg.get("sharing", ())),
            mechanism_selection=cfg.get("mechanism_selection", "top_k"),
            mechanism_inputs=cfg.get("mechanism_inputs", "whole"),
            # Only "tokens" reads these, and checkpoints from before it lack them.
            token_size=cfg.get("token_size"),
            token_groups=cfg.get("token_groups"),
            fused_lstm=fused_lstm,
        )
        self.termination = TerminationNetwork(
            self.policy.termination_input_size,
            self.num_options,
            hidden_size=model_setting(cfg, "termination_hidden_size"),
            bias_init=cfg.get("termination_bias_init"),
            fused_lstm=fused_lstm,
        )
        self.target_entropy = resolve_target_entropy(cfg.get("target_entropy"), self.action_space)
        if self.learns_alpha:
            self.temperature = EntropyTemperature(self.num_options, cfg["alpha"])
        self.target_option_duration = cfg.get("target_option_duration")
        if self.learns_margin:
            self.margins = TerminationMargins(self.num_options, cfg["termination_margin"])
        self.option_diversity = float(cfg.get("option_diversity") or 0.0)
        if self.learns_diversity and not self.inference_only:
            # q(omega | s) on the first critic trunk's features (detached by the Learner): which option is in use here.
            # Only the Learner trains and reads it, so EnvRunners' inference-only modules go without.
            self.discriminator = torch.nn.Linear(cfg["critic_hidden_size"], self.num_options)
        if cfg.get("interest_functions"):
            # I(s, omega) on the first critic trunk's features (detached): EnvRunners act with it too.
            self.interest = torch.nn.Linear(cfg["critic_hidden_size"], self.num_options)

    @property
    def learns_alpha(self) -> bool:
        return self.target_entropy is not None

    @property
    def learns_margin(self) -> bool:
        return self.target_option_duration is not None

    @property
    def learns_diversity(self) -> bool:
        return self.option_diversity > 0.0

    @property
    def learns_interest(self) -> bool:
        return hasattr(self, "interest")

    def option_probs(self, q_psi: torch.Tensor, critic_features: torch.Tensor) -> torch.Tensor:
        """The policy over options that acts, ``[*B, O]``: pi_Omega on ``q_psi``, reweighted by the interest in
        the state when it is learned (``critic_features [*B, H]``: the first critic trunk's, detached here)."""
        cfg = self.model_config
        interest = self.interest_of(critic_features) if self.learns_interest else None
        return pi_omega.policy_over_options_probs(
            q_psi, cfg["option_selection"], cfg["option_epsilon"], cfg["option_temperature"], interest
        )

    def interest_of(self, critic_features: torch.Tensor) -> torch.Tensor:
        """I(s, .) in (0, 1), ``[*B, O]``, from the first critic trunk's features (no gradient to the critic)."""
        return torch.sigmoid(self.interest(critic_features.detach()))

    def margin(self, fixed: float) -> torch.Tensor:
        """The termination margin xi of each option ``[O]``: learned, or ``fixed`` for all."""
        if self.learns_margin:
            return self.margins.xi
        return torch.full((self.num_options,), float(fixed), device=self.termination.heads.bias.device)

    def alpha(self, fixed: float) -> torch.Tensor:
        """The entropy temperature of each option ``[O]``: learned, or ``fixed`` for all."""
        if self.learns_alpha:
            return self.temperature.log_alpha.exp()
        return torch.full((self.num_options,), float(fixed), device=self.termination.heads.bias.device)

    # ------------------------------------------------------------------ state

    @override(TorchRLModule)
    def get_initial_state(self) -> dict[str, torch.Tensor]:
        critic, policy, beta = (
            self.critics.initial_state(),
            self.policy.initial_state(),
            self.termination.initial_state(),
        )
        return {
            # On the networks' device like the rest: a GPU module's state is all on the GPU.
            OPTION: critic["h"].new_full((), NO_OPTION, dtype=torch.int64),
            "critic_h": critic["h"],
            "critic_c": critic["c"],
            "policy_h": policy["h"],
            "policy_c": policy["c"],
            "beta_h": beta["h"],
            "beta_c": beta["c"],
        }

    # ------------------------------------------------------------------ acting

    @override(TorchRLModule)
    def forward_exploration(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        """RLlib's, less its ``eval()`` and ``train()`` over every submodule around each call.

        No layer here acts differently in eval mode (no dropout, no batch norm: tested), and the round trip
        over the module's 31 submodules took 0.18-0.23 ms of each 4-9 ms acting call of 8 envs.
        """
        return self._forward_exploration(batch, **kwargs)

    @override(TorchRLModule)
    def forward_inference(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        """RLlib's, less the same round trip as :meth:`forward_exploration`."""
        return self._forward_inference(batch, **kwargs)

    @override(TorchRLModule)
    def _forward_inference(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        return self._act(batch, explore=False)

    @override(TorchRLModule)
    def _forward_exploration(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        return self._act(batch, explore=True)

    @torch.no_grad()
    def _act(self, batch: dict[str, Any], explore: bool) -> dict[str, Any]:
        """One step of acting for every env: beta, the option (call-and-return), the action, the next state.

        No autograd graph, as in RLlib's own ``_forward_exploration``: nothing trains through acting, and the
        encoders take their faster no-gradient pooling.
        """
        obs = batch[Columns.OBS]  # [N, 1, ...]: RLlib adds a time axis for stateful modules
        state = batch[Columns.STATE_IN]
        hidden, critic_state = self.critics.unroll(obs, {"h": state["critic_h"], "c": state["critic_c"]})
        q_psi = self.critics.inter_q(hidden[:, :, 0]).min(dim=0).values  # [N, O]
        features = self.policy.encode(obs[:, 0])
        previous = state[OPTION].long()
        beta, beta_state = self.termination.unroll(
            self.policy.termination_input(features, previous).unsqueeze(1),
            {"h": state["beta_h"], "c": state["beta_c"]},
        )
        beta = beta[:, 0]  # [N, O]: beta(s_t, .) after the previous option
        episode_start = previous == NO_OPTION
        beta_previous = beta.gather(-1, previous.clamp(min=0).unsqueeze(-1)).squeeze(-1)
        if explore:
            ends = pi_omega.sample_termination(beta_previous)
        else:
            ends = beta_previous > GREEDY_TERMINATION_THRESHOLD
        fired = ends & ~episode_start
        switched = fired | episode_start
        chosen = self._select_options(q_psi, hidden[0, :, 0], explore)
        option = pi_omega.call_and_return_option(previous, fired, chosen, episode_start)

        dist_inputs, policy_state = self.policy.unroll(
            features.unsqueeze(1), option.unsqueeze(1), {"h": state["policy_h"], "c": state["policy_c"]}
        )
        actions = self._sample_actions(dist_inputs, explore)
        return {
            Columns.ACTIONS: actions,
            OPTION: option.unsqueeze(1),
            OPTION_SWITCHED: switched.unsqueeze(1),
            BETA_FIRED: fired.unsqueeze(1),
            BETA: torch.where(episode_start, torch.ones_like(beta_previous), beta_previous).unsqueeze(1),
            Columns.STATE_OUT: {
                OPTION: option,
                "critic_h": critic_state["h"],
                "critic_c": critic_state["c"],
                "policy_h": policy_state["h"],
                "policy_c": policy_state["c"],
                "beta_h": beta_state["h"],
                "beta_c": beta_state["c"],
            },
        }

    def _select_options(self, q_psi: torch.Tensor, critic_features: torch.Tensor, explore: bool) -> torch.Tensor:
        """The policy over options: a draw from it when exploring; at inference its most likely option, which
        without interest functions is the greedy one on ``q_psi``.

        It is the distribution whose expectation the Learner's ``option_value="policy"`` takes.
        """
        if not explore and not self.learns_interest:
            return q_psi.argmax(dim=-1)
        probs = self.option_probs(q_psi, critic_features)
        return pi_omega.sample_options(probs) if explore else probs.argmax(dim=-1)

    def _sample_actions(self, dist_inputs: torch.Tensor, explore: bool) -> torch.Tensor:
        if self.discrete:
            if explore:
                return torch.distributions.Categorical(logits=dist_inputs).sample()
            return dist_inputs.argmax(dim=-1)
        mean, _ = dist_inputs.chunk(2, dim=-1)
        if not explore:
            return torch.tanh(mean)
        actions, _ = self.squashed_gaussian_sample(dist_inputs)
        return actions

    @staticmethod
    def squashed_gaussian_sample(dist_inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reparameterised tanh-Gaussian sample and its log-density (eq. 3.17)."""
        mean, log_std = dist_inputs.chunk(2, dim=-1)
        std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp()
        pre_tanh = mean + std * torch.randn_like(mean)
        actions = torch.tanh(pre_tanh)
        log_prob = torch.distributions.Normal(mean, std).log_prob(pre_tanh)
        log_prob = log_prob - torch.log1p(-actions.pow(2) + 1e-6)
        return actions, log_prob.sum(dim=-1)

    # ------------------------------------------------------------------ training

    @override(TorchRLModule)
    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        """Unroll every network over sequences ``obs [N, T+1, ...]`` from the stored state."""
        obs = batch[Columns.OBS]
        state = batch[Columns.STATE_IN]
        n, steps_plus_one = obs.shape[:2]
        critic_state = {"h": state["critic_h"], "c": state["critic_c"]}
        critic_hidden, _ = self.critics.unroll(obs, critic_state)
        with torch.no_grad():
            target = self.forward_target(batch)
        features = self.policy.encode(obs.flatten(0, 1)).unflatten(0, (n, steps_plus_one))
        every_policy_out, _ = self.policy.unroll_every_head(
            features[:, :-1], batch[OPTIONS], {"h": state["policy_h"], "c": state["policy_c"]}
        )  # [N, T, O, head]
        index = batch[OPTIONS].long()[..., None, None].expand(*batch[OPTIONS].shape, 1, every_policy_out.shape[-1])
        # beta at step j reads the option in use before j: the stored one, then omega_0..omega_{T-1}.
        previous_options = torch.cat([state[OPTION].long().unsqueeze(1), batch[OPTIONS].long()], dim=1)
        beta, _ = self.termination.unroll(
            self.policy.termination_input(features, previous_options), {"h": state["beta_h"], "c": state["beta_c"]}
        )
        beta_next = beta[:, 1:]  # [N, T, O]: beta(s_{t+1}, .) after omega_t
        return {
            CRITIC_HIDDEN: critic_hidden,
            **target,
            POLICY_OUT: every_policy_out.gather(-2, index).squeeze(-2),
            POLICY_OUT_EVERY_OPTION: every_policy_out,
            BETA_NEXT: beta_next,
        }

    # ------------------------------------------------------------------ targets

    @property
    def target_critics(self) -> RecurrentCriticEnsemble:
        """The polyak-averaged copy of every critic, trunks and heads (built by the Learner)."""
        return self._target_critics

    @override(TargetNetworkAPI)
    def make_target_networks(self) -> None:
        self._target_critics = copy.deepcopy(self.critics)
        self._target_critics.requires_grad_(False)

    @override(TargetNetworkAPI)
    def get_target_network_pairs(self) -> list[tuple[torch.nn.Module, torch.nn.Module]]:
        return [(self.critics, self._target_critics)]

    @override(TargetNetworkAPI)
    def forward_target(self, batch: dict[str, Any]) -> dict[str, Any]:
        """The target critics' trunk over ``obs [N, T+1, ...]`` from the stored critic state (no gradient needed)."""
        state = batch[Columns.STATE_IN]
        hidden, _ = self._target_critics.unroll(batch[Columns.OBS], {"h": state["critic_h"], "c": state["critic_c"]})
        return {TARGET_CRITIC_HIDDEN: hidden}

    @override(InferenceOnlyAPI)
    def get_non_inference_attributes(self) -> list[str]:
        return ["_target_critics", "discriminator"]

    def mechanism_selection(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """softmax(W^P) per option and its top-k mask ``[O, K]`` (None for OC)."""
        if not self.model_config["state_abstraction"]:
            return None
        return self.policy.core.mechanism_selection()
