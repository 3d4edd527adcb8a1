"""State-Abstracted Option-Critic (SOC): config and training loop.

SOC learns options call-and-return: the policy over options is epsilon-greedy
on the twin inter-option critics, the intra-option policy of the active option
acts until its termination beta fires. With state abstraction (SOC) each
option's policy reads only the top-k of K recurrent independent mechanisms,
selected by a learned option->mechanism table; without it (OC, see
``soc_rllib.algorithms.oc``) one LSTM reads the full state.

Training is off-policy on RLlib's episode replay buffer (the subclass in
``sequence_replay.py`` cuts the batch): sequences of ``sequence_length`` steps
start from the recurrent state the EnvRunner stored, and a sequence that starts
mid-episode warms up for ``burn_in_length`` steps before it contributes to the
losses.
"""

from __future__ import annotations

import logging
import numbers
import time
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
import ray
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.connectors.learner import LearnerConnectorPipeline
from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.execution.rollout_ops import synchronous_parallel_sample
from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch
from ray.rllib.utils.annotations import override
from ray.rllib.utils.metrics import (
    ENV_RUNNER_RESULTS,
    ENV_RUNNER_SAMPLING_TIMER,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_STORED,
    NUM_EPISODES_STORED,
    REPLAY_BUFFER_ADD_DATA_TIMER,
    REPLAY_BUFFER_RESULTS,
    REPLAY_BUFFER_SAMPLE_TIMER,
    SYNCH_WORKER_WEIGHTS_TIMER,
    TIMERS,
    WEIGHTS_SEQ_NO,
)
from ray.rllib.utils.numpy import convert_to_numpy
from ray.rllib.utils.serialization import deserialize_type

from soc_rllib.algorithms.config_keywords import set_provided
from soc_rllib.algorithms.connectors import FlattenObservationsMixin
from soc_rllib.algorithms.network_settings import NETWORK_DEFAULTS, shared_model_config
from soc_rllib.algorithms.presets import library_default, preset
from soc_rllib.algorithms.reported_series import ReportedSeries
from soc_rllib.algorithms.soc.columns import (
    ALPHA_LOSS,
    DISCRIMINATOR_LOSS,
    INTEREST_LOSS,
    MARGIN_LOSS,
    MEAN_INTEREST,
    NUM_TRANSITIONS_TRAINED_LIFETIME,
    OPTION_STATE_INFORMATION,
    OPTION_STATS,
    REPLAY_RATIO,
    REWARD_SCALE,
    SEQUENCE_LENGTHS,
    active_mechanism_metric,
)
from soc_rllib.algorithms.soc.option_counts import OptionCounts, option_metric_names
from soc_rllib.algorithms.soc.return_scale import ReturnScale
from soc_rllib.algorithms.soc.sequence_replay import SequenceEpisodeReplayBuffer
from soc_rllib.algorithms.validation import (
    check_bool,
    check_discount_and_clipping,
    check_env,
    check_int,
    check_learning_rate,
    check_mechanisms,
    check_network_settings,
    check_number,
    check_positive_ints,
    fail,
)
from soc_rllib.envs import make_env, token_groups
from soc_rllib.models.rim import MECHANISM_INPUTS, MECHANISM_SELECTIONS
from soc_rllib.models.tokens import check_token_groups

logger = logging.getLogger(__name__)

SHARING_MODES = ("JointP", "SepV", "SepComm")
OPTION_SELECTIONS = ("epsilon_greedy", "boltzmann")
MERGED_TRAINING_KEYWORDS = frozenset({"sharing", "replay_buffer_config"})
"""``SOCConfig.training``'s keywords that are not set as they come (a tuple made, a dict merged)."""
MODULE_SETTINGS = (
    "num_options",
    "state_abstraction",
    "num_mechanisms",
    "top_k",
    "mechanism_selection",
    "mechanism_inputs",
    "mechanism_hidden_size",
    "value_size",
    "critic_hidden_size",
    "termination_hidden_size",
    "option_selection",
    "option_epsilon",
    "option_temperature",
    "alpha",
    "target_entropy",
    "termination_margin",
    "target_option_duration",
    "termination_bias_init",
    "option_diversity",
    "interest_functions",
    "init_seed",
    "fused_lstm",
)
"""The training settings the RLModule builds or acts from, passed to it through ``model_config``."""
OPTION_VALUES = ("max", "policy")

# Keys of SOC's part of its checkpoint state (beside RLlib's components).
REPLAY_BUFFER_STATE = "replay_buffer"
COUNTERS_STATE = "soc_counters"


class RejectEpisodes(ConnectorV2):
    """SOC's Learner trains on the sequence batches its replay buffer cuts, never on raw episodes.

    Without it, RLlib's default learner pipeline would take episodes and fail
    deep inside on SOC's recurrent state.
    """

    def __call__(self, **kwargs) -> Any:
        raise ValueError(
            "SOC's Learner takes the batches of SequenceEpisodeReplayBuffer.sample_sequences "
            "(learner_group.update(batch=...)), not episodes"
        )


def replay_buffer_class(replay_buffer_config: dict[str, Any]) -> type[SequenceEpisodeReplayBuffer] | None:
    """The buffer class that ``type`` names (a class or an import path, as RLlib writes either), if usable."""
    buffer_type = replay_buffer_config.get("type")
    resolved = deserialize_type(buffer_type) if isinstance(buffer_type, str) else buffer_type
    if isinstance(resolved, type) and issubclass(resolved, SequenceEpisodeReplayBuffer):
        return resolved
    return None


class SOCConfig(FlattenObservationsMixin, AlgorithmConfig):
    """Builds an SOC algorithm.

    Example::

        from soc_rllib import SOCConfig

        config = SOCConfig.from_preset("minigrid-doorkey").training(num_options=4)
        algo = config.build_algo()
        print(algo.train()["env_runners"].get("episode_return_mean"))
    """

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class or SOC)
        # Networks (thesis Table 5.2 defaults).
        self.num_options = 3
        self.state_abstraction = True
        self.num_mechanisms = 4
        self.top_k = 3
        self.mechanism_selection = "top_k"
        self.mechanism_inputs = "whole"
        self.token_size = 16
        self.token_groups = None
        self.mechanism_hidden_size = 6
        self.value_size = 32
        self.critic_hidden_size = 32
        self.encoder_hidden_size = NETWORK_DEFAULTS["encoder_hidden_size"]
        self.termination_hidden_size = NETWORK_DEFAULTS["termination_hidden_size"]
        self.comm_num_heads = NETWORK_DEFAULTS["comm_num_heads"]
        self.comm_key_size = NETWORK_DEFAULTS["comm_key_size"]
        # Screened on DoorKey-5x5: AUC 0.46 ± 0.28 against the loop's 0.47 ± 0.29 (benchmarks/results/soc_speed.md).
        self.fused_lstm = True
        self.sharing: tuple[str, ...] = ()
        # Losses. Settings in presets.DEPARTURES differ from the thesis; the reasons are measured there.
        self.gamma = library_default("gamma")
        self.lr = 5e-4
        self.actor_lr = None
        self.critic_lr = None
        self.termination_lr = None
        self.alpha_lr = None
        self.margin_lr = None
        self.discriminator_lr = None
        self.interest_lr = None
        self.selection_lr = None
        self.adam_epsilon = NETWORK_DEFAULTS["adam_epsilon"]
        self.alpha = 1e-3
        # A fixed alpha (thesis). A learned one ("auto") rose without bound on DoorKey-6x6 once the policy
        # was near-deterministic, until the soft values' entropy outweighed the goal (study section 3).
        self.target_entropy = None
        self.tau = library_default("tau")
        self.termination_margin = library_default("termination_margin")
        self.target_option_duration = None
        self.termination_prior_weight = 0.0
        self.termination_bias_init = None
        self.normalize_termination_advantage = False
        self.option_value = library_default("option_value")
        self.td_lambda = library_default("td_lambda")
        self.other_options_weight = 0.0
        # The thesis trains on the env's own rewards.
        self.normalize_rewards = False
        self.grad_clip = 10.0
        self.grad_clip_by = "global_norm"
        # Policy over options.
        self.option_selection = "epsilon_greedy"
        self.option_epsilon = 0.1
        self.option_temperature = 1.0
        self.option_diversity = 0.0
        self.option_diversity_centred = False
        self.interest_functions = False
        # Replay.
        self.replay_ratio = 32.0
        self.sequence_length = 20
        self.burn_in_length = 5
        # 64 sequences of 20 steps: per transition, larger batches cost less
        # (benchmarks/results/design_choices.md).
        self.train_batch_size_per_learner = 64 * 20
        self.num_steps_sampled_before_learning_starts = 1000
        self.replay_buffer_config = {"type": SequenceEpisodeReplayBuffer, "capacity": 100_000}
        self.reset_interval_env_steps = None
        self.init_seed = None
        # A resumed trial continues on the buffer it had, not on a fresh warm-up (README: checkpoint sizes).
        self.store_buffer_in_checkpoints = True
        # Sampling: 8 envs x 100 steps per request to the EnvRunner; shorter fragments
        # spend more of each iteration waiting on requests (benchmarks/results/design_choices.md).
        self.rollout_fragment_length = 100
        self.min_sample_timesteps_per_iteration = 1000
        self.min_time_s_per_iteration = None
        # One remote EnvRunner samples on another core while the Learner trains
        # (see SOC._sample_episodes); vectorised envs amortise its acting forward pass.
        self.num_env_runners = 1
        self.num_envs_per_env_runner = 8
        # How long train() waits for Ray to restore a failed remote EnvRunner before it raises.
        self.env_runner_restore_timeout_s = 300.0

    @classmethod
    def from_preset(cls, name: str) -> SOCConfig:
        """A config with a domain's settings (``soc_rllib.algorithms.presets``; ``DOMAIN-thesis``: the thesis's)."""
        settings = preset(name)
        env = settings.pop("env")
        return cls().environment(env).training(**settings)

    @override(AlgorithmConfig)
    def training(
        self,
        *,
        num_options: int = NotProvided,
        state_abstraction: bool = NotProvided,
        num_mechanisms: int = NotProvided,
        top_k: int = NotProvided,
        mechanism_selection: str = NotProvided,
        mechanism_inputs: str = NotProvided,
        token_size: int = NotProvided,
        token_groups: list[list[int]] | None = NotProvided,
        mechanism_hidden_size: int = NotProvided,
        value_size: int = NotProvided,
        critic_hidden_size: int = NotProvided,
        encoder_hidden_size: int = NotProvided,
        termination_hidden_size: int = NotProvided,
        comm_num_heads: int = NotProvided,
        comm_key_size: int = NotProvided,
        fused_lstm: bool = NotProvided,
        sharing: tuple[str, ...] | list[str] = NotProvided,
        actor_lr: float | None = NotProvided,
        critic_lr: float | None = NotProvided,
        termination_lr: float | None = NotProvided,
        alpha_lr: float | None = NotProvided,
        margin_lr: float | None = NotProvided,
        discriminator_lr: float | None = NotProvided,
        interest_lr: float | None = NotProvided,
        selection_lr: float | None = NotProvided,
        adam_epsilon: float = NotProvided,
        alpha: float = NotProvided,
        target_entropy: float | str | None = NotProvided,
        tau: float = NotProvided,
        termination_margin: float = NotProvided,
        target_option_duration: float | None = NotProvided,
        termination_prior_weight: float = NotProvided,
        termination_bias_init: float | None = NotProvided,
        normalize_termination_advantage: bool = NotProvided,
        option_value: str = NotProvided,
        td_lambda: float = NotProvided,
        other_options_weight: float = NotProvided,
        normalize_rewards: bool = NotProvided,
        option_selection: str = NotProvided,
        option_epsilon: float = NotProvided,
        option_temperature: float = NotProvided,
        option_diversity: float = NotProvided,
        option_diversity_centred: bool = NotProvided,
        interest_functions: bool = NotProvided,
        replay_ratio: float = NotProvided,
        sequence_length: int = NotProvided,
        burn_in_length: int = NotProvided,
        replay_buffer_config: dict[str, Any] = NotProvided,
        num_steps_sampled_before_learning_starts: int = NotProvided,
        store_buffer_in_checkpoints: bool = NotProvided,
        reset_interval_env_steps: int | None = NotProvided,
        init_seed: int | None = NotProvided,
        **kwargs,
    ) -> SOCConfig:
        """Sets SOC's training settings.

        Args:
            num_options: number of options |Omega|.
            state_abstraction: True for SOC (option-attention RIM core, beta on the
                factored state); False for OC (one LSTM, beta on the full state).
            num_mechanisms: independent mechanisms K (thesis "IM").
            top_k: mechanisms active per option (k_A <= K).
            mechanism_selection: "top_k" (thesis eq. 3.21: the option's k highest scores
                of softmax(W^P[omega]), a fixed set) or "sampled" (not in the thesis: k
                mechanisms drawn at every step from those scores, each active one
                reading its score renormalised over the k drawn). Under "top_k" training
                never changed which mechanisms an option reads (state_abstraction.md
                section 1); sampled, every mechanism is sometimes active and learns,
                though in a 100k screen W^P moved no further than under top_k (section 2).
            mechanism_inputs: "whole" (thesis eq. 3.21: every active mechanism reads all of
                W^V x, so the mask picks which cells update, not what the option sees) or
                "split" (not in the thesis: mechanism k reads only its k-th slice of W^V x, so an
                option and its beta see only the slices of the mechanisms it reads) or "tokens" (not
                in the thesis: the observation as a set of tokens, MiniGrid's cells or groups of a
                vector's features, and each mechanism its own attention over them and a null token,
                as in Goyal et al.'s input attention; an option sees only what its active mechanisms
                attend to).
            token_size: under "tokens", the features of each token.
            token_groups: under "tokens" with a vector observation, which features make up each
                token (a list of lists of feature indices, each feature in one group at most);
                None takes the env's own parts where it declares them (Moving Bandits: agent, each
                goal, mark, noise) and one token per feature elsewhere.
            mechanism_hidden_size: LSTM size of each mechanism (thesis "hidden size").
            value_size: size of each mechanism's share of the factored state W^V x.
            critic_hidden_size: LSTM size of each of the four critics.
            encoder_hidden_size: width of the intra-option policy's MLP encoder of
                vector observations (images go through a CNN of fixed channels).
            termination_hidden_size: LSTM size of the termination network beta.
            comm_num_heads: attention heads of the mechanisms' communication (eq. 3.22).
            comm_key_size: key and query size of each communication head.
            fused_lstm: True (default) runs the critics', beta's and OC's LSTMs as one
                ``torch.lstm`` call each (oneDNN's fused kernel on CPU); False as a loop of small ops
                per step, as the committed results before it ran. Equal to float rounding, not bit for
                bit; the option RIM is unchanged. Measured in soc_speed.md: an update 1.05x faster at
                64 sequences, 1.17x at 256, and the same AUC on DoorKey-5x5 over 4 seeds.
            sharing: ablations of thesis Fig. 5-9, any of "JointP" (one W^P row for
                all options), "SepV" (a W^V per option), "SepComm" (communication
                weights per option).
            actor_lr, critic_lr, termination_lr, alpha_lr, margin_lr, discriminator_lr, interest_lr:
                per-component learning rates; None takes ``lr``.
            selection_lr: None (thesis) trains W^P, the option-to-mechanism scores,
                with the actor; a number gives W^P an Adam optimiser of its own at
                that rate, and 0 freezes W^P at its random initialisation. Not in the
                thesis: with the actor's rate W^P moves too little to change an
                option's mechanisms (state_abstraction.md sections 1-2), and 0 is the
                ablation of training the selection at all.
            adam_epsilon: epsilon of every component's Adam optimiser.
            alpha: entropy temperature of the intra-option policies (the initial
                value when it is learned).
            target_entropy: None keeps ``alpha`` fixed (thesis); a number (nats) or
                "auto" learns one alpha per option so that each option's policy
                entropy tracks it (SAC's automatic temperature; "auto" is half the
                uniform policy's entropy for discrete actions, -dim(A) for continuous).
            tau: polyak coefficient of the target critics.
            termination_margin: xi of eq. 3.18, added to the termination advantage
                (the initial value of each option's xi when it is learned).
            target_option_duration: None keeps ``termination_margin`` fixed; a number
                of steps >= 1 learns one xi per option, a dual variable that rises
                while beta fires more often than once per that many steps and falls
                while less often (not in the thesis).
            termination_prior_weight: c >= 0 of a KL divergence of each state's
                Bernoulli(beta) from a Bernoulli(1 / target_option_duration) prior, added to
                beta's loss (not in the thesis). Eq. 3.18 alone pushes beta to 0 or 1 by
                the advantage's sign, so its mean swings; with c > 0 the optimum is
                ``sigmoid(logit(1/d) - (A + xi) / c)``, in between. 0 (default) turns it
                off; > 0 needs ``target_option_duration`` > 1.
            termination_bias_init: initial bias of beta's logits (None: PyTorch's
                default init, beta near 0.5); e.g. -2 starts options near beta 0.12.
            normalize_termination_advantage: divide beta's advantages by their
                standard deviation in the batch before adding the margin, so that
                ``termination_margin`` is in units of that spread (not in the thesis).
            option_value: V_psi(s') in the intra-option target and the termination
                advantage: "max" (eq. 3.13, the thesis) or "policy", the expectation
                under the policy over options that acts (eq. 3.15's E over pi_Omega).
            td_lambda: lambda of the intra-option critics' targets along each replayed
                sequence (Peng's Q(lambda)): 0 is the thesis's one-step target (eq.
                3.15); larger values carry sparse rewards back faster.
            other_options_weight: 0 (thesis) trains, at each replayed step, only the option
                that was in use; a weight in (0, 1] trains every other option from the same
                step too, with that weight beside the option in use's 1 (intra-option
                learning, Sutton, Precup and Singh 1999; Klissarov and Precup 2021 report
                option-critic learning from fewer env steps with it; not in the thesis): each
                option's intra-option critic at the action taken (a one-step target), its
                policy, its inter-option value and its beta. Exact for OC, whose heads and beta
                read one recurrent state; for SOC an approximation, as another option's head
                reads the state the option in use's mechanisms made. On OC with the DoorKey
                preset, weights 0.5 and 1 lowered AUC on DoorKey-5x5 (soc_speed.md).
            normalize_rewards: False (thesis) trains on the env's rewards; True divides every
                replayed reward by the running standard deviation of the env's discounted
                returns (``return_scale.ReturnScale``), so that alpha and the termination margin
                act at about the same strength whatever the rewards' scale (not in the thesis).
                The replay buffer, the evaluation and every reported return keep the env's own
                rewards; trials report the divisor as ``reward_scale``.
            option_selection: "epsilon_greedy" (thesis) or "boltzmann".
            option_epsilon: epsilon of the epsilon-greedy policy over options.
            option_temperature: temperature of the Boltzmann policy over options.
            option_diversity: lambda >= 0 of a reward for options that divide the state
                space (not in the thesis): a discriminator q(omega | s) learns which option
                is in use where, and each step's reward gains
                ``lambda (log q(omega_t | s_t) - log p(omega_t))``, p the options' share of
                the batch; its mean estimates I(omega; s). 0 (default) turns it off.
            option_diversity_centred: subtract the bonus's batch mean before it enters the
                rewards. Uncentred, the bonus pays lambda I(omega; s) >= 0 each step, which
                over gamma's horizon can outweigh the task's reward and make staying in the
                episode worth more than ending it; centred, it only ranks steps by how well
                the state names their option.
            interest_functions: learn an interest I(s, omega) in (0, 1) per option (Khetarpal
                et al. 2020; not in the thesis), a linear head on the first inter-option
                critic's features (detached), that reweights the policy over options:
                ``pi_I(omega | s) ~ I(s, omega) pi_Omega(omega | s)``, in acting (greedy acting
                takes pi_I's most likely option) and in V_psi under "policy". It is trained
                where the option in use ends to raise the value of the choice made there,
                so that an option can be kept out of the states where others do better.
            replay_ratio: trained transitions per sampled env step.
            sequence_length: steps per replayed sequence.
            burn_in_length: steps that only warm up the recurrent state of a
                sequence that starts mid-episode.
            replay_buffer_config: RLlib replay buffer config, merged into the default;
                ``type`` is the import path of ``SequenceEpisodeReplayBuffer`` or a
                subclass (``capacity`` in env steps).
            num_steps_sampled_before_learning_starts: env steps before the first update.
            store_buffer_in_checkpoints: write the replay buffer's episodes into every
                checkpoint (``save_to_path``), so that a restored algorithm replays what
                the original had; False keeps checkpoints small (networks, optimisers
                and counters only) and a restored algorithm refills an empty buffer.
            reset_interval_env_steps: None (default) never; a number of env steps: every
                time that many more have been sampled, the networks (critics and their
                targets, intra-option policy, termination, discriminator) start again from
                a fresh initialisation with fresh optimiser state, the replay buffer, a
                learned alpha or margin and a frozen W^P (``selection_lr: 0``) kept: the
                resets that let high replay ratios keep learning (Nikishin et al. 2022;
                D'Oro et al. 2023). Not in the thesis.
            init_seed: None (default): the networks' initial weights are drawn from the
                run's ``seed`` like everything else; an integer: they are drawn from it
                alone, while the environments, actions, options and replay still follow
                ``seed``, so that one run's initialisation can be tried on another run's
                environments (options_study.md: does the seed's initialisation decide
                whether SOC's options divide a task?). A network reset
                (``reset_interval_env_steps``) builds a fresh module, so it too starts
                from these weights.
        """
        keywords = dict(locals())
        super().training(**kwargs)
        set_provided(self, keywords, skip=MERGED_TRAINING_KEYWORDS)
        if sharing is not NotProvided:
            self.sharing = tuple(sharing)
        if replay_buffer_config is not NotProvided:
            self.replay_buffer_config = {**self.replay_buffer_config, **replay_buffer_config}
        return self

    @override(AlgorithmConfig)
    def fault_tolerance(self, *, env_runner_restore_timeout_s: float = NotProvided, **kwargs) -> SOCConfig:
        """RLlib's fault-tolerance settings, and how long SOC waits for a lost EnvRunner.

        Args:
            env_runner_restore_timeout_s: when every remote EnvRunner has failed,
                ``train()`` waits this long for Ray to restore one (``restart_failed_env_runners``),
                then raises instead of sampling nothing for ever (a restart limit,
                ``max_num_env_runner_restarts``, used up leaves them dead).
        """
        super().fault_tolerance(**kwargs)
        if env_runner_restore_timeout_s is not NotProvided:
            self.env_runner_restore_timeout_s = env_runner_restore_timeout_s
        return self

    def component_lr(self, component: str) -> float:
        """Learning rate of ``component`` (an optimizer's name: "actor", "critic", ..., "interest")."""
        specific = getattr(self, f"{component}_lr")
        return self.lr if specific is None else specific

    @override(AlgorithmConfig)
    def validate(self) -> None:
        super().validate()
        self._validate_soc()

    def _validate_soc(self) -> None:
        check_positive_ints(
            self,
            "num_options",
            "critic_hidden_size",
            "termination_hidden_size",
            "sequence_length",
            "train_batch_size_per_learner",
        )
        check_int(self, "num_steps_sampled_before_learning_starts", low=0)
        check_mechanisms(self)
        check_network_settings(self)
        unknown = [mode for mode in self.sharing if mode not in SHARING_MODES]
        if unknown:
            fail(self, f"unknown sharing mode {unknown[0]!r}; allowed: {', '.join(SHARING_MODES)}")
        if self.mechanism_inputs not in MECHANISM_INPUTS:
            fail(self, f"mechanism_inputs must be one of {', '.join(MECHANISM_INPUTS)}, got {self.mechanism_inputs!r}")
        if self.mechanism_inputs == "split" and self.value_size < self.num_mechanisms:
            fail(
                self,
                f"mechanism_inputs='split' gives each of the {self.num_mechanisms} mechanisms a slice of the "
                f"value_size={self.value_size} features of W^V x and needs value_size >= num_mechanisms",
            )
        self._validate_tokens()
        if self.mechanism_selection not in MECHANISM_SELECTIONS:
            fail(
                self,
                f"mechanism_selection must be one of {', '.join(MECHANISM_SELECTIONS)}, "
                f"got {self.mechanism_selection!r}",
            )
        rim_settings = {
            "sharing": self.sharing,
            "mechanism_selection": self.mechanism_selection != "top_k",
            "mechanism_inputs": self.mechanism_inputs != "whole",
            "selection_lr": self.selection_lr is not None,
        }
        for name, is_set in rim_settings.items():
            if is_set and not self.state_abstraction:
                fail(
                    self,
                    f"{name}={getattr(self, name)!r} configures the RIM core and needs state_abstraction=True "
                    "(OC has none)",
                )
        if self.option_selection not in OPTION_SELECTIONS:
            fail(self, f"option_selection must be one of {', '.join(OPTION_SELECTIONS)}, got {self.option_selection!r}")
        if self.option_value not in OPTION_VALUES:
            fail(self, f"option_value must be one of {', '.join(OPTION_VALUES)}, got {self.option_value!r}")
        check_discount_and_clipping(self)
        check_learning_rate(self, "lr")
        for component in ("actor", "critic", "termination", "alpha", "margin", "discriminator", "interest"):
            check_learning_rate(self, f"{component}_lr", none="take lr")
        check_number(self, "selection_lr", low=0, none="train W^P with the actor")
        check_number(self, "option_epsilon", low=0, high=1)
        check_number(self, "option_temperature", low=0, low_open=True)
        check_number(self, "tau", low=0, high=1, low_open=True)
        check_number(self, "alpha", low=0)
        check_number(self, "td_lambda", low=0, high=1)
        check_number(self, "other_options_weight", low=0, high=1)
        if self.other_options_weight > 0 and self.option_diversity > 0:
            fail(
                self,
                f"other_options_weight={self.other_options_weight} trains every option on each step's reward, "
                f"and option_diversity={self.option_diversity} pays a reward for the option in use only; use one",
            )
        check_number(self, "replay_ratio", low=0, low_open=True)
        check_number(self, "env_runner_restore_timeout_s", low=0, low_open=True)
        check_number(self, "termination_margin")
        check_number(self, "target_option_duration", low=1, none="keep termination_margin fixed")
        check_number(self, "termination_bias_init", none="keep PyTorch's initialisation")
        check_number(self, "termination_prior_weight", low=0)
        if self.termination_prior_weight > 0 and not (self.target_option_duration or 0) > 1:
            fail(
                self,
                f"termination_prior_weight={self.termination_prior_weight} draws beta towards 1 / "
                f"target_option_duration and needs target_option_duration > 1, got {self.target_option_duration!r}",
            )
        check_number(self, "option_diversity", low=0)
        if self.option_diversity > 0 and self.num_options < 2:
            fail(
                self, f"option_diversity={self.option_diversity} pays options for differing and needs num_options >= 2"
            )
        if self.target_entropy is not None:
            entropy = self.target_entropy
            if entropy != "auto" and not (isinstance(entropy, numbers.Real) and np.isfinite(entropy)):
                fail(self, f"target_entropy must be None, 'auto' or a finite number of nats, got {entropy!r}")
            if self.alpha <= 0:
                fail(self, f"a learned alpha (target_entropy={entropy!r}) needs alpha > 0 to start from")
        check_int(self, "burn_in_length", low=0, high="sequence_length", high_open=True)
        check_int(
            self,
            "replay_buffer_config['capacity']",
            low=1,
            unit="env steps",
            value=self.replay_buffer_config.get("capacity"),
        )
        if self.train_batch_size_per_learner < self.sequence_length:
            fail(
                self,
                f"train_batch_size_per_learner={self.train_batch_size_per_learner} must hold at least one "
                f"sequence of sequence_length={self.sequence_length} steps",
            )
        check_bool(self, "store_buffer_in_checkpoints")
        check_bool(self, "option_diversity_centred")
        check_bool(self, "normalize_rewards")
        check_bool(self, "fused_lstm")
        check_bool(self, "interest_functions")
        if self.interest_functions and self.num_options < 2:
            fail(self, "interest_functions choose between options and need num_options >= 2")
        if self.reset_interval_env_steps is not None:
            check_int(self, "reset_interval_env_steps", low=1, unit="env steps, or None never to reset")
        if self.init_seed is not None:
            check_int(self, "init_seed", low=0, unit="or None to draw the weights from seed")
        if replay_buffer_class(self.replay_buffer_config) is None:
            fail(
                self,
                "replay_buffer_config['type'] must be SequenceEpisodeReplayBuffer or a subclass (the class or its "
                f"import path; it cuts the replayed sequences), got {self.replay_buffer_config.get('type')!r}",
            )
        check_env(self)

    def _validate_tokens(self) -> None:
        check_positive_ints(self, "token_size")
        if self.token_groups is not None and self.mechanism_inputs != "tokens":
            fail(
                self,
                f"token_groups groups features into tokens and needs mechanism_inputs='tokens', got "
                f"{self.mechanism_inputs!r}",
            )
        if self.mechanism_inputs != "tokens":
            return
        if "SepV" in self.sharing:
            fail(
                self,
                "sharing 'SepV' gives each option a W^V of the whole input and does not combine with "
                "mechanism_inputs='tokens', where each mechanism reads its own tokens",
            )
        if self.token_groups is not None:
            space = self._observation_space_of_env()
            if space is not None and not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1):
                fail(self, f"token_groups group the features of a flat vector observation; {self.env}'s is {space}")
            # Without a space (an env class or creator) the indices are checked where the module is built.
            num_features = np.iinfo(np.int64).max if space is None else int(space.shape[0])
            try:
                check_token_groups(self.token_groups, num_features)
            except ValueError as error:
                fail(self, str(error))

    def _observation_space_of_env(self) -> gym.Space | None:
        """The observation space: the one set, a named env's (built once to read it), or None for an env class."""
        if self.observation_space is not None or not isinstance(self.env, str):
            return self.observation_space
        env = make_env(self.env, self.env_config)
        try:
            return env.observation_space
        finally:
            env.close()

    def model_token_groups(self) -> tuple[tuple[int, ...], ...] | None:
        """The token groups the module builds: ``token_groups``, or the env's own parts (None: one per feature)."""
        if self.mechanism_inputs != "tokens":
            return None
        if self.token_groups is not None:
            return tuple(tuple(int(i) for i in group) for group in self.token_groups)
        return token_groups(self.env, self.env_config) if isinstance(self.env, str) else None

    @property
    @override(AlgorithmConfig)
    def _model_config_auto_includes(self) -> dict[str, Any]:
        # The network's shape comes from the training settings: one source of truth.
        return super()._model_config_auto_includes | {
            **{name: getattr(self, name) for name in MODULE_SETTINGS},
            **shared_model_config(self),
            "sharing": tuple(self.sharing),
            "token_size": self.token_size,
            "token_groups": self.model_token_groups(),
        }

    @override(AlgorithmConfig)
    def get_default_rl_module_spec(self) -> RLModuleSpec:
        from soc_rllib.algorithms.soc.soc_rl_module import SOCTorchRLModule

        return RLModuleSpec(module_class=SOCTorchRLModule)

    def reported_series(self) -> ReportedSeries:
        """What its trials report beyond the common keys (``experiments.result_keys``)."""
        from soc_rllib.algorithms.soc import soc_learner

        names = list(soc_learner.LOGGED_METRICS)
        optimizers = list(soc_learner.COMPONENTS)
        if self.state_abstraction:
            names += [
                active_mechanism_metric(o, m) for o in range(self.num_options) for m in range(self.num_mechanisms)
            ]
        if self.target_entropy is not None:  # a learned temperature: its loss and optimizer
            names.append(ALPHA_LOSS)
            optimizers.append(soc_learner.ALPHA_COMPONENT)
        if self.target_option_duration is not None:  # a learned margin: its loss and optimizer
            names.append(MARGIN_LOSS)
            optimizers.append(soc_learner.MARGIN_COMPONENT)
        if self.option_diversity > 0:  # a discriminator: its loss, the information it measures, its optimizer
            names += [DISCRIMINATOR_LOSS, OPTION_STATE_INFORMATION]
            optimizers.append(soc_learner.DISCRIMINATOR_COMPONENT)
        if self.interest_functions:
            names += [INTEREST_LOSS, MEAN_INTEREST]
            optimizers.append(soc_learner.INTEREST_COMPONENT)
        return ReportedSeries(
            tuple(names),
            tuple(optimizers),
            option_metric_names(self.num_options),
            replay_buffer=True,
            algorithm_metrics=(REWARD_SCALE,) if self.normalize_rewards else (),
        )

    @override(AlgorithmConfig)
    def get_default_learner_class(self):
        from soc_rllib.algorithms.soc.soc_learner import SOCTorchLearner

        return SOCTorchLearner

    @override(AlgorithmConfig)
    def build_learner_connector(self, input_observation_space, input_action_space, device=None):
        return LearnerConnectorPipeline(
            connectors=[RejectEpisodes()],
            input_observation_space=input_observation_space,
            input_action_space=input_action_space,
        )


SAMPLE_TAG = "soc_sample"
RESTORE_POLL_S = 0.5
"""Pause between two looks for a restored EnvRunner, so that waiting for one does not spin a core."""


def train_batch(sequences: dict[str, Any]) -> MultiAgentBatch:
    """The Learner's batch of ``sample_sequences``' numpy arrays.

    Numpy, not tensors: the Learner (RLlib's ``_convert_batch_type``) copies
    every column, the recurrent state included, onto its own device, the GPU
    with ``num_gpus_per_learner``.
    """
    return MultiAgentBatch(
        {DEFAULT_MODULE_ID: SampleBatch(sequences)}, env_steps=int(sequences[SEQUENCE_LENGTHS].sum())
    )


def _sample_with_metrics(env_runner, module_state=None) -> tuple[list, dict]:
    """One fragment and the EnvRunner's metrics, sampled with ``module_state`` (an object ref) when given."""
    if module_state is not None:
        env_runner.set_state(ray.get(module_state))
    return env_runner.sample(), env_runner.get_metrics()


class SOC(Algorithm):
    """SOC's training loop: sample, store episodes, replay sequences at a fixed replay ratio."""

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> SOCConfig:
        return SOCConfig()

    @override(Algorithm)
    def setup(self, config: SOCConfig) -> None:
        super().setup(config)
        self._updates_owed = 0.0
        self._env_runners_lost_since: float | None = None
        self._transitions_trained = 0
        self._network_resets = 0
        self._option_counts_iteration = -1
        self._option_counts = OptionCounts.zeros(config.num_options)
        self._return_scale = ReturnScale(config.gamma) if config.normalize_rewards else None
        # Sequences that start an episode start from the module's initial state.
        results = self.learner_group.foreach_learner(
            lambda learner: convert_to_numpy(learner.module[DEFAULT_MODULE_ID].get_initial_state())
        )
        self._initial_state = next(iter(results)).get()

    @override(Algorithm)
    def _create_local_replay_buffer_if_necessary(self, config: SOCConfig) -> SequenceEpisodeReplayBuffer:
        # RLlib's version takes the type only as a string; SOC's config may hold the class.
        settings = {key: value for key, value in config.replay_buffer_config.items() if key != "type"}
        settings.setdefault("metrics_num_episodes_for_smoothing", config.metrics_num_episodes_for_smoothing)
        settings.setdefault("seed", config.seed)
        return replay_buffer_class(config.replay_buffer_config)(**settings)

    @override(Algorithm)
    def get_state(self, components=None, *, not_components=None, **kwargs) -> dict[str, Any]:
        """RLlib's state plus SOC's counters and, with ``store_buffer_in_checkpoints``, the replay buffer."""
        state = super().get_state(components, not_components=not_components, **kwargs)
        if self._check_component(COUNTERS_STATE, components, not_components):
            state[COUNTERS_STATE] = {
                "transitions_trained": self._transitions_trained,
                "updates_owed": self._updates_owed,
                "network_resets": self._network_resets,
            }
            if self._return_scale is not None:
                state[COUNTERS_STATE]["return_scale"] = self._return_scale.get_state()
        if self.config.store_buffer_in_checkpoints and self._check_component(
            REPLAY_BUFFER_STATE, components, not_components
        ):
            state[REPLAY_BUFFER_STATE] = self.local_replay_buffer.get_state()
        return state

    @override(Algorithm)
    def set_state(self, state: dict[str, Any]) -> None:
        super().set_state(state)
        if COUNTERS_STATE in state:
            self._transitions_trained = state[COUNTERS_STATE]["transitions_trained"]
            self._updates_owed = state[COUNTERS_STATE]["updates_owed"]
            self._network_resets = state[COUNTERS_STATE].get("network_resets", 0)
            if self._return_scale is not None and "return_scale" in state[COUNTERS_STATE]:
                self._return_scale.set_state(state[COUNTERS_STATE]["return_scale"])
        if REPLAY_BUFFER_STATE in state:
            self.local_replay_buffer.set_state(state[REPLAY_BUFFER_STATE])

    @override(Algorithm)
    def training_step(self) -> None:
        with self.metrics.log_time((TIMERS, ENV_RUNNER_SAMPLING_TIMER)):
            episodes, env_runner_results = self._sample_episodes()
        if not env_runner_results:  # the EnvRunners failed; train() restores them before the next training_step
            return
        self.metrics.aggregate(env_runner_results, key=ENV_RUNNER_RESULTS)
        with self.metrics.log_time((TIMERS, REPLAY_BUFFER_ADD_DATA_TIMER)):
            self.local_replay_buffer.add(episodes)
        buffer = self.local_replay_buffer
        self.metrics.log_value((REPLAY_BUFFER_RESULTS, NUM_ENV_STEPS_STORED), buffer.get_num_timesteps(), window=1)
        self.metrics.log_value((REPLAY_BUFFER_RESULTS, NUM_EPISODES_STORED), buffer.get_num_episodes(), window=1)
        self._log_option_statistics(episodes)
        if self._return_scale is not None:
            self._return_scale.update(episodes)

        sampled_lifetime = self.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0)
        if sampled_lifetime < self.config.num_steps_sampled_before_learning_starts:
            return
        reset = self._reset_networks_if_due(sampled_lifetime)
        sequence_length = self.config.sequence_length
        num_sequences = self.config.train_batch_size_per_learner // sequence_length
        transitions_per_update = num_sequences * sequence_length  # padding included
        self._updates_owed += sum(len(e) for e in episodes) * self.config.replay_ratio / transitions_per_update
        num_updates = int(self._updates_owed)
        self._updates_owed -= num_updates
        reward_scale = 1.0 if self._return_scale is None else self._return_scale.scale
        for update in range(num_updates):
            with self.metrics.log_time((TIMERS, REPLAY_BUFFER_SAMPLE_TIMER)):
                sequences = self.local_replay_buffer.sample_sequences(
                    num_sequences=num_sequences,
                    sequence_length=sequence_length,
                    burn_in_length=self.config.burn_in_length,
                    initial_state=self._initial_state,
                )
            if self._return_scale is not None:
                sequences[Columns.REWARDS] = sequences[Columns.REWARDS] / np.float32(reward_scale)
            # The Learner's metrics are reduced after the last update only: a reduce and its aggregation cost
            # about 3 ms, 5% of an update. Sums still add up over the updates; window-1 values are the last's.
            last = update == num_updates - 1
            with self.metrics.log_time((TIMERS, LEARNER_UPDATE_TIMER)):
                learner_results = self.learner_group.update(
                    batch=train_batch(sequences),
                    timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: sampled_lifetime},
                    _no_metrics_reduce=not last,
                )
            if last:
                self.metrics.aggregate(learner_results, key=LEARNER_RESULTS)
        self._transitions_trained += num_updates * transitions_per_update

        self.metrics.log_value(NUM_TRANSITIONS_TRAINED_LIFETIME, self._transitions_trained, window=1)
        self.metrics.log_value(REPLAY_RATIO, self._transitions_trained / max(sampled_lifetime, 1), window=1)
        if self._return_scale is not None:
            self.metrics.log_value(REWARD_SCALE, reward_scale, window=1)
        if num_updates or reset:
            with self.metrics.log_time((TIMERS, SYNCH_WORKER_WEIGHTS_TIMER)):
                self.env_runner_group.sync_weights(from_worker_or_learner_group=self.learner_group, inference_only=True)

    def _reset_networks_if_due(self, sampled_lifetime: int) -> bool:
        """Re-initialise the Learner's networks once per ``reset_interval_env_steps`` sampled; True if it did."""
        interval = self.config.reset_interval_env_steps
        if interval is None or sampled_lifetime // interval <= self._network_resets:
            return False
        self._network_resets = sampled_lifetime // interval
        self.learner_group.foreach_learner(lambda learner: learner.reset_networks())
        return True

    def _sample_episodes(self) -> tuple[list, list]:
        """One fragment per EnvRunner, and the EnvRunners' metrics.

        Remote EnvRunners are asked for their next fragment as soon as this one
        arrives, so they sample (in their own process, on another core) while this
        process trains; their policy is then one sync behind, which replay
        learning tolerates.

        A request dies with its EnvRunner. When none is left in flight, this
        returns nothing, and ``Algorithm.train`` restores the failed EnvRunners
        (``restart_failed_env_runners``) before the next ``training_step``, which
        asks them again; without restarts, or when none is back within
        ``env_runner_restore_timeout_s``, this raises.
        """
        group = self.env_runner_group
        if group.num_remote_env_runners() == 0:
            return synchronous_parallel_sample(
                worker_set=group,
                concat=True,
                sample_timeout_s=self.config.sample_timeout_s,
                _uses_new_env_runners=True,
                _return_metrics=True,
            )
        # Each request carries the Learner's weights as they are when it is sent. RLlib's sync_weights after an
        # update does not wait and drops a sync while the last is still in flight, so without this which
        # weights a fragment is sampled with would depend on timing, and one seed would not give one run.
        request = partial(_sample_with_metrics, module_state=ray.put(self._module_state()))
        # Every healthy EnvRunner without a request in flight (a restored one included) gets one.
        group.foreach_env_runner_async(request, tag=SAMPLE_TAG)
        ready = []
        while not ready:
            if group.num_in_flight_async_reqs(SAMPLE_TAG) == 0:
                if group.num_healthy_remote_workers() == 0:
                    self._wait_for_a_restored_env_runner()
                return [], []
            ready = group.fetch_ready_async_reqs(tags=SAMPLE_TAG, timeout_seconds=self.config.sample_timeout_s)
        self._env_runners_lost_since = None
        group.foreach_env_runner_async(request, tag=SAMPLE_TAG, remote_worker_ids=[actor_id for actor_id, _ in ready])
        episodes = [episode for _, (fragment, _) in ready for episode in fragment]
        return episodes, [metrics for _, (_, metrics) in ready]

    def _module_state(self) -> dict[str, Any]:
        """The Learner's module weights and their sequence number, as ``EnvRunner.set_state`` takes them."""
        state = self.learner_group.get_state(
            components=f"{COMPONENT_LEARNER}/{COMPONENT_RL_MODULE}", inference_only=True
        )
        return {key: state[COMPONENT_LEARNER][key] for key in (COMPONENT_RL_MODULE, WEIGHTS_SEQ_NO)}

    def _wait_for_a_restored_env_runner(self) -> None:
        """Raises when no remote EnvRunner is left and none comes back in time; else pauses before the next try."""
        name = type(self).__name__
        if not self.config.restart_failed_env_runners:
            raise RuntimeError(
                f"{name}: every remote EnvRunner has failed and restart_failed_env_runners is off: "
                "nothing left to sample with"
            )
        now = time.monotonic()
        self._env_runners_lost_since = self._env_runners_lost_since or now
        waited = now - self._env_runners_lost_since
        if waited > self.config.env_runner_restore_timeout_s:
            raise RuntimeError(
                f"{name}: every remote EnvRunner has failed and Ray restored none within "
                f"env_runner_restore_timeout_s={self.config.env_runner_restore_timeout_s:g} s (waited {waited:.0f} s); "
                f"a restart limit used up leaves them dead (max_num_env_runner_restarts="
                f"{self.config.max_num_env_runner_restarts}): nothing left to sample with"
            )
        time.sleep(RESTORE_POLL_S)

    def _log_option_statistics(self, episodes: list) -> None:
        """Option usage, mean option duration and termination rate over this iteration's samples."""
        if self._option_counts_iteration != self.iteration:  # a new train() call: restart the tally
            self._option_counts_iteration = self.iteration
            self._option_counts = OptionCounts.zeros(self.config.num_options)
        sampled = [e for e in episodes if len(e)]
        if not sampled:
            return

        def column(key: str) -> np.ndarray:
            return np.concatenate([np.asarray(e.get_extra_model_outputs(key)).reshape(-1) for e in sampled])

        self._option_counts += OptionCounts.of_steps(
            column("option"), column("option_switched"), column("beta_fired"), self.config.num_options
        )
        for name, value in self._option_counts.metrics().items():
            self.metrics.log_value((OPTION_STATS, name), value, window=1)
