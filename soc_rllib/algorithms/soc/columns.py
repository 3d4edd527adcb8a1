"""Names of the SOC family's columns and metrics, in one place.

The RLModule writes the per-step columns, the replay keeps them and cuts
sequence batches, the Learner reads them and reports its metrics, and the
analysis and the experiment runner read both: all import the names from here.
"""

# Per-step outputs of the RLModule, kept with every sampled step.
OPTION = "option"
"""The option in use at the step (also the module state's key of the option carried to the next step)."""
OPTION_SWITCHED = "option_switched"
"""A new option was picked at the step: the previous one ended, or the episode started."""
BETA_FIRED = "beta_fired"
"""The previous option's termination fired at the step (an episode's first step never fires)."""
BETA = "beta"
"""beta of the previous option at the step (1 where the episode starts)."""

# Columns of a replayed sequence batch.
OPTIONS = "options"
"""The option in use at each step of a sequence, ``[N, T]``."""
LOSS_MASK = "loss_mask"
"""True at the steps of a sequence that the losses train on (not burn-in, not padding)."""
SEQUENCE_LENGTHS = "sequence_lengths"
"""Steps of each sequence before its padding."""

# Outputs of the RLModule's training forward pass, read by the Learner.
CRITIC_HIDDEN = "critic_hidden"
TARGET_CRITIC_HIDDEN = "target_critic_hidden"
POLICY_OUT = "policy_out"
"""The policy head of the option in use at each step, ``[N, T, head]``."""
POLICY_OUT_EVERY_OPTION = "policy_out_every_option"
"""Every option's policy head on the same recurrent state, ``[N, T, O, head]`` (``other_options_weight``)."""
BETA_NEXT = "beta_next"

# The Learner's metrics.
INTER_Q_LOSS = "inter_q_loss"
INTRA_Q_LOSS = "intra_q_loss"
POLICY_LOSS = "policy_loss"
TERMINATION_LOSS = "termination_loss"
ALPHA_LOSS = "alpha_loss"
MARGIN_LOSS = "margin_loss"
DISCRIMINATOR_LOSS = "discriminator_loss"
INTEREST_LOSS = "interest_loss"
LOSS_NAMES = (
    INTER_Q_LOSS,
    INTRA_Q_LOSS,
    POLICY_LOSS,
    TERMINATION_LOSS,
    ALPHA_LOSS,
    MARGIN_LOSS,
    DISCRIMINATOR_LOSS,
    INTEREST_LOSS,
)
MEAN_INTER_Q = "mean_inter_q"
MEAN_INTRA_Q = "mean_intra_q"
POLICY_ENTROPY = "policy_entropy"
MEAN_BETA = "mean_beta"
ALPHA = "alpha"
"""The entropy temperature, mean over options (learned or fixed)."""
TERMINATION_MARGIN = "termination_margin"
"""The termination margin xi, mean over options (learned or fixed)."""
MEAN_INTEREST = "mean_interest"
"""With ``interest_functions``: I(s', omega) over the batch's next states and every option."""
OPTION_STATE_INFORMATION = "option_state_information"
"""With ``option_diversity``: the batch's estimate of I(option; state) in nats, the diversity bonus per unit scale."""

# Keys of the Algorithm's results.
NUM_TRANSITIONS_TRAINED_LIFETIME = "num_transitions_trained_lifetime"
REPLAY_RATIO = "replay_ratio"
REWARD_SCALE = "reward_scale"
"""With ``normalize_rewards``: what the replayed rewards were divided by in the last updates."""
OPTION_STATS = "options"
"""The option usage, duration and termination statistics of the training episodes, under these names:"""
OPTION_MEAN_DURATION = "mean_duration_steps"
"""Steps per option call, over every option."""
OPTION_TERMINATION_RATE = "termination_rate"
"""Beta firings per step."""


def active_mechanism_metric(option: int, mechanism: int) -> str:
    """The learner metric that is 1 when ``mechanism`` is among ``option``'s top-k (a report: the fraction of updates)."""
    return f"active_mechanisms/option_{option}/mechanism_{mechanism}"
