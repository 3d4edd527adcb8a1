"""Synchronous advantage actor-critic (A2C) with an LSTM or a RIM core: config and training loop.

The thesis's two non-option baselines (5.2): A2C, no abstraction, actor and
critic recurrent (``core="lstm"``), and A2C-RIM, state abstraction only, the
recurrent core made of recurrent independent mechanisms with Goyal et al.'s
standard selector (``core="rim"``). Each iteration samples one on-policy
rollout (``train_batch_size_per_learner`` env steps per Learner), takes one
gradient step on it, and sends the new weights to the EnvRunners, so every
update uses data of the policy being updated.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.connectors.learner import LearnerConnectorPipeline
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.execution.rollout_ops import synchronous_parallel_sample
from ray.rllib.utils.annotations import override
from ray.rllib.utils.metrics import (
    ENV_RUNNER_RESULTS,
    ENV_RUNNER_SAMPLING_TIMER,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    SYNCH_WORKER_WEIGHTS_TIMER,
    TIMERS,
)

from soc_rllib.algorithms.a2c.a2c_learner import MEAN_ADVANTAGE_KEY, MEAN_VALUE_KEY, A2CTorchLearner
from soc_rllib.algorithms.a2c.a2c_rl_module import CORES, A2CTorchRLModule
from soc_rllib.algorithms.a2c.rollout_batch import A2CRolloutBatcher
from soc_rllib.algorithms.config_keywords import set_provided
from soc_rllib.algorithms.connectors import FlattenObservationsMixin
from soc_rllib.algorithms.network_settings import NETWORK_DEFAULTS, shared_model_config
from soc_rllib.algorithms.presets import library_default, preset
from soc_rllib.algorithms.reported_series import ReportedSeries
from soc_rllib.algorithms.validation import (
    check_discount_and_clipping,
    check_env,
    check_learning_rate,
    check_mechanisms,
    check_network_settings,
    check_number,
    fail,
)

# The preset keys A2C uses (``num_options`` and ``alpha`` belong to the option learners).
PRESET_KEYS = ("lr", "gamma", "num_mechanisms", "top_k", "mechanism_hidden_size", "value_size")


class A2CConfig(FlattenObservationsMixin, AlgorithmConfig):
    """Builds an A2C (``core="lstm"``) or A2C-RIM (``core="rim"``) algorithm.

    Example::

        from soc_rllib import A2CConfig

        config = A2CConfig.from_preset("minigrid-doorkey").training(core="rim")
        algo = config.build_algo()
        print(algo.train()["env_runners"].get("episode_return_mean"))
    """

    def __init__(self, algo_class: type | None = None) -> None:
        super().__init__(algo_class=algo_class or A2C)
        # Network (thesis Table 5.2 defaults).
        self.core = "lstm"
        self.num_mechanisms = 4
        self.top_k = 3
        self.mechanism_hidden_size = 6
        self.value_size = 32
        # SOC's encoder width and communication attention: the baselines differ from SOC in the core alone.
        self.encoder_hidden_size = NETWORK_DEFAULTS["encoder_hidden_size"]
        self.comm_num_heads = NETWORK_DEFAULTS["comm_num_heads"]
        self.comm_key_size = NETWORK_DEFAULTS["comm_key_size"]
        # Losses: the usual A2C weights; lr as the thesis's MiniGrid tables, gamma the library's (as its presets).
        self.gamma = library_default("gamma")
        self.lr = 5e-4
        self.lambda_ = 0.95
        self.vf_loss_coeff = 0.5
        self.entropy_coeff = 0.01
        self.grad_clip = 0.5
        self.grad_clip_by = "global_norm"
        self.adam_epsilon = NETWORK_DEFAULTS["adam_epsilon"]
        # One rollout of the thesis's batch size per update.
        self.train_batch_size_per_learner = 100
        self.rollout_fragment_length = "auto"

    @classmethod
    def from_preset(cls, name: str) -> A2CConfig:
        """A config with the thesis's settings for a domain (``soc_rllib.algorithms.presets``)."""
        settings = preset(name)
        return cls().environment(settings["env"]).training(**{key: settings[key] for key in PRESET_KEYS})

    @override(AlgorithmConfig)
    def training(
        self,
        *,
        core: str = NotProvided,
        num_mechanisms: int = NotProvided,
        top_k: int = NotProvided,
        mechanism_hidden_size: int = NotProvided,
        value_size: int = NotProvided,
        encoder_hidden_size: int = NotProvided,
        comm_num_heads: int = NotProvided,
        comm_key_size: int = NotProvided,
        adam_epsilon: float = NotProvided,
        lambda_: float = NotProvided,
        vf_loss_coeff: float = NotProvided,
        entropy_coeff: float = NotProvided,
        **kwargs,
    ) -> A2CConfig:
        """Sets A2C's training settings (``gamma``, ``lr``, ``grad_clip`` etc. as in RLlib).

        Args:
            core: "lstm" (A2C) or "rim" (A2C-RIM).
            num_mechanisms: independent mechanisms K of the RIM core (thesis "IM");
                the LSTM core has ``num_mechanisms * mechanism_hidden_size`` units.
            top_k: mechanisms active per step (k_A <= K).
            mechanism_hidden_size: LSTM size of each mechanism (thesis "hidden size").
            value_size: size of the input value each mechanism reads.
            encoder_hidden_size: width of the MLP encoder of vector observations
                (images go through a CNN of fixed channels).
            comm_num_heads: attention heads of the RIM core's communication.
            comm_key_size: key and query size of each communication head.
            adam_epsilon: epsilon of the Adam optimiser.
            lambda_: GAE's lambda; 1.0 gives the n-step advantage of classic A2C.
            vf_loss_coeff: weight of the value loss.
            entropy_coeff: weight of the entropy bonus.
        """
        keywords = dict(locals())
        super().training(**kwargs)
        set_provided(self, keywords)
        return self

    @override(AlgorithmConfig)
    def validate(self) -> None:
        super().validate()
        self.validate_train_batch_size_vs_rollout_fragment_length()
        self._validate_a2c()

    def _validate_a2c(self) -> None:
        if self.core not in CORES:
            fail(self, f"core must be one of {', '.join(CORES)} (A2C or A2C-RIM), got {self.core!r}")
        check_mechanisms(self)
        check_network_settings(self)
        check_discount_and_clipping(self)
        check_learning_rate(self, "lr")
        check_number(self, "lambda_", low=0, high=1)
        check_number(self, "vf_loss_coeff", low=0)
        check_number(self, "entropy_coeff", low=0)
        if self.is_multi_agent:
            fail(self, "multi-agent setups are not supported: A2C trains one module on single-agent episodes")
        check_env(self)

    @property
    @override(AlgorithmConfig)
    def _model_config_auto_includes(self) -> dict[str, Any]:
        # The network's shape comes from the training settings: one source of truth.
        return super()._model_config_auto_includes | {
            "core": self.core,
            "num_mechanisms": self.num_mechanisms,
            "top_k": self.top_k,
            "mechanism_hidden_size": self.mechanism_hidden_size,
            "value_size": self.value_size,
            **shared_model_config(self),
        }

    @override(AlgorithmConfig)
    def get_default_rl_module_spec(self) -> RLModuleSpec:
        return RLModuleSpec(module_class=A2CTorchRLModule)

    def reported_series(self) -> ReportedSeries:
        """What its trials report beyond the common keys (``experiments.result_keys``)."""
        return ReportedSeries((POLICY_LOSS_KEY, VF_LOSS_KEY, ENTROPY_KEY, MEAN_ADVANTAGE_KEY, MEAN_VALUE_KEY))

    @override(AlgorithmConfig)
    def get_default_learner_class(self) -> type[A2CTorchLearner]:
        return A2CTorchLearner

    @override(AlgorithmConfig)
    def build_learner_connector(self, input_observation_space, input_action_space, device=None):
        # One row per episode chunk, so that the advantage recursion is exact (see rollout_batch.py).
        return LearnerConnectorPipeline(
            connectors=[A2CRolloutBatcher(device=device)],
            input_observation_space=input_observation_space,
            input_action_space=input_action_space,
        )


class A2C(Algorithm):
    """A2C's training loop: sample one on-policy rollout, one update, sync the weights."""

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> A2CConfig:
        return A2CConfig()

    @override(Algorithm)
    def training_step(self) -> None:
        with self.metrics.log_time((TIMERS, ENV_RUNNER_SAMPLING_TIMER)):
            episodes, env_runner_results = synchronous_parallel_sample(
                worker_set=self.env_runner_group,
                max_env_steps=self.config.total_train_batch_size,
                sample_timeout_s=self.config.sample_timeout_s,
                _uses_new_env_runners=True,
                _return_metrics=True,
            )
        self.metrics.aggregate(env_runner_results, key=ENV_RUNNER_RESULTS)
        if not episodes:
            return
        sampled_lifetime = self.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME))
        with self.metrics.log_time((TIMERS, LEARNER_UPDATE_TIMER)):
            learner_results = self.learner_group.update(
                episodes=episodes, timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: sampled_lifetime}
            )
        self.metrics.aggregate(learner_results, key=LEARNER_RESULTS)
        with self.metrics.log_time((TIMERS, SYNCH_WORKER_WEIGHTS_TIMER)):
            self.env_runner_group.sync_weights(from_worker_or_learner_group=self.learner_group, inference_only=True)
