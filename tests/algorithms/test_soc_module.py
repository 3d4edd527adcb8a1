"""SOC's RLModule and sequence replay on their own: shapes, option execution, targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.network_settings import NETWORK_DEFAULTS
from soc_rllib.algorithms.soc.columns import (
    BETA,
    BETA_FIRED,
    LOSS_MASK,
    OPTION,
    OPTION_SWITCHED,
    OPTIONS,
    SEQUENCE_LENGTHS,
)
from soc_rllib.algorithms.soc.sequence_replay import SequenceEpisodeReplayBuffer
from soc_rllib.algorithms.soc.soc_rl_module import SOCTorchRLModule
from soc_rllib.envs import make_env

MINIGRID = "MiniGrid-Empty-5x5-v0"


def build_module(config_cls=SOCConfig, env_name=MINIGRID, **training) -> SOCTorchRLModule:
    config = config_cls().environment(env_name).training(**training)
    env = make_env(env_name)
    spec = RLModuleSpec(
        module_class=SOCTorchRLModule,
        observation_space=env.observation_space,
        action_space=env.action_space,
        model_config=config.model_config,
    )
    return spec.build()


def batched_initial_state(module, n):
    return {k: v.unsqueeze(0).expand(n, *v.shape).clone() for k, v in module.get_initial_state().items()}


def act(module, obs, state, explore=True):
    batch = {Columns.OBS: torch.as_tensor(obs).unsqueeze(1), Columns.STATE_IN: state}
    with torch.no_grad():
        out = module.forward_exploration(batch) if explore else module.forward_inference(batch)
    return out, out[Columns.STATE_OUT]


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_acting_records_no_autograd_graph_even_where_gradients_are_on(config_cls):
    module = build_module(config_cls, "MiniGrid-DoorKey-6x6-v0")
    batch = {Columns.OBS: torch.rand(3, 1, 7, 7, 3) * 10, Columns.STATE_IN: batched_initial_state(module, 3)}
    with torch.enable_grad():
        for out in (module.forward_exploration(batch), module.forward_inference(batch)):
            tensors = [out[Columns.ACTIONS], out[BETA], *out[Columns.STATE_OUT].values()]
            assert not any(tensor.requires_grad for tensor in tensors)


MODE_DEPENDENT_LAYERS = (torch.nn.modules.dropout._DropoutNd, torch.nn.modules.batchnorm._NormBase)


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_acting_without_rllibs_eval_round_trip_acts_as_rllibs_forward(config_cls):
    # Acting skips RLlib's eval()/train() around each call, which is right only while no layer reads the mode.
    module = build_module(config_cls, "MiniGrid-DoorKey-6x6-v0", fused_lstm=True)
    assert not [layer for layer in module.modules() if isinstance(layer, MODE_DEPENDENT_LAYERS)]
    batch = {Columns.OBS: torch.rand(4, 1, 7, 7, 3) * 10, Columns.STATE_IN: batched_initial_state(module, 4)}
    for ours, rllibs in (
        (module.forward_exploration, TorchRLModule.forward_exploration),
        (module.forward_inference, TorchRLModule.forward_inference),
    ):
        torch.manual_seed(3)
        out = ours(batch)
        torch.manual_seed(3)
        expected = rllibs(module, batch)
        assert module.training  # left as it was
        assert out.keys() == expected.keys()
        for key, value in expected.items():
            if isinstance(value, dict):
                assert all(torch.equal(out[key][name], part) for name, part in value.items()), key
            else:
                assert torch.equal(out[key], value), key


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_acting_shapes_and_state_round_trip(config_cls):
    module = build_module(config_cls)
    n = 5
    obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(n)])
    state = batched_initial_state(module, n)
    assert (state[OPTION] == -1).all()
    out, state_out = act(module, obs, state)
    assert out[Columns.ACTIONS].shape == (n, 1) and out[Columns.ACTIONS].dtype == torch.int64
    assert out[OPTION].shape == (n, 1) and ((0 <= out[OPTION]) & (out[OPTION] < 3)).all()
    assert out[OPTION_SWITCHED].all(), "the first step of an episode always picks an option"
    assert not out[BETA_FIRED].any(), "beta cannot fire before an option exists"
    assert set(state_out) == set(state)
    for key, value in state_out.items():
        assert value.shape == state[key].shape, key


@pytest.mark.parametrize("explore", [True, False])
def test_an_option_of_no_interest_is_never_chosen(explore):
    module = build_module(interest_functions=True, option_epsilon=1.0)  # pi_Omega uniform: interest alone decides
    with torch.no_grad():
        module.interest.weight.zero_()
        module.interest.bias.copy_(torch.tensor([-30.0, 30.0, -30.0]))
    _set_termination(module, 30.0)  # beta ~ 1: a new choice every step
    n = 32
    obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(n)])
    state = batched_initial_state(module, n)
    for _ in range(5):
        out, state = act(module, obs, state, explore=explore)
        assert (out[OPTION] == 1).all()


def _set_termination(module, logit: float) -> None:
    """Make beta ~= sigmoid(logit) for every option and state."""
    with torch.no_grad():
        module.termination.heads.weight.zero_()
        module.termination.heads.bias.fill_(logit)


def test_option_persists_while_beta_does_not_fire_and_switches_when_it_does():
    module = build_module(option_epsilon=1.0)  # a fresh option is uniformly random
    n, steps = 16, 12
    env_obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(n)])

    _set_termination(module, -30.0)  # beta ~ 0: options never end
    state = batched_initial_state(module, n)
    options = []
    for _ in range(steps):
        out, state = act(module, env_obs, state)
        options.append(out[OPTION][:, 0])
        assert not out[BETA_FIRED].any()
    options = torch.stack(options)
    assert (options == options[0]).all(), "an option must persist until beta fires"

    _set_termination(module, 30.0)  # beta ~ 1: every step ends the option and picks anew
    switched = []
    for _ in range(steps):
        out, state = act(module, env_obs, state)
        assert out[BETA_FIRED].all() and out[OPTION_SWITCHED].all()
        switched.append(out[OPTION][:, 0])
    assert len(torch.stack(switched).unique()) == 3, "with epsilon=1 new options are drawn uniformly"


def _set_inter_q(module, values) -> None:
    """Make both twins' Q_psi(s, .) equal ``values`` in every state."""
    with torch.no_grad():
        module.critics.inter_head.weight.zero_()
        module.critics.inter_head.bias.copy_(torch.tensor(values).expand_as(module.critics.inter_head.bias))


def first_options(module, n: int, explore: bool = True) -> torch.Tensor:
    """The options picked at the first step of ``n`` episodes from the same observation."""
    obs = np.repeat(make_env(MINIGRID).reset(seed=0)[0][None], n, axis=0)
    out, _ = act(module, obs, batched_initial_state(module, n), explore=explore)
    return out[OPTION][:, 0]


GREEDY_Q = [0.0, 1.0, 0.5]  # option 1 is the greedy one


@pytest.mark.parametrize("training", [{"option_epsilon": 0.0}, {"option_epsilon": 1.0}, {}])
def test_inference_picks_the_greedy_option_whatever_the_exploration(training):
    module = build_module(**training)
    _set_inter_q(module, GREEDY_Q)
    assert (first_options(module, 64, explore=False) == 1).all()


def test_exploring_epsilon_greedy_picks_the_greedy_option_with_epsilon_zero():
    module = build_module(option_epsilon=0.0)
    _set_inter_q(module, GREEDY_Q)
    assert (first_options(module, 64) == 1).all()


def test_exploring_boltzmann_at_a_low_temperature_picks_the_greedy_option():
    module = build_module(option_selection="boltzmann", option_temperature=1e-3)
    _set_inter_q(module, GREEDY_Q)
    # softmax([0, 1, 0.5] / 1e-3): the others have weight exp(-500) or less
    assert (first_options(module, 64) == 1).all()


def test_exploring_boltzmann_follows_the_softmax_of_the_option_values():
    module = build_module(option_selection="boltzmann", option_temperature=1.0)
    _set_inter_q(module, [0.0, float(np.log(3.0)), 0.0])
    torch.manual_seed(0)
    options = first_options(module, 3000)
    frequencies = torch.bincount(options, minlength=3) / len(options)
    # softmax([0, ln 3, 0]) = [1/5, 3/5, 1/5] (std ~ 0.009 with 3000 samples)
    assert torch.allclose(frequencies, torch.tensor([0.2, 0.6, 0.2]), atol=0.04), frequencies


def test_exploring_boltzmann_at_a_huge_temperature_is_near_uniform():
    module = build_module(option_selection="boltzmann", option_temperature=1e6)
    _set_inter_q(module, GREEDY_Q)
    torch.manual_seed(0)
    options = first_options(module, 3000)
    frequencies = torch.bincount(options, minlength=3) / len(options)
    assert torch.all((frequencies > 0.29) & (frequencies < 0.38)), frequencies


def test_inference_ends_an_option_where_beta_exceeds_one_half():
    module = build_module()
    n = 8
    obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(n)])
    _, state = act(module, obs, batched_initial_state(module, n), explore=False)
    _set_termination(module, 0.1)  # beta = sigmoid(0.1) ~ 0.525: ends every option
    out, state = act(module, obs, state, explore=False)
    assert out[BETA_FIRED].all() and out[OPTION_SWITCHED].all()
    _set_termination(module, -0.1)  # beta ~ 0.475: keeps every option
    out, _ = act(module, obs, state, explore=False)
    assert not out[BETA_FIRED].any() and not out[OPTION_SWITCHED].any()


def test_inference_is_greedy_over_options_and_actions():
    module = build_module()
    obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(4)])
    state = batched_initial_state(module, 4)
    first, _ = act(module, obs, state, explore=False)
    second, _ = act(module, obs, state, explore=False)
    assert torch.equal(first[Columns.ACTIONS], second[Columns.ACTIONS])
    assert torch.equal(first[OPTION], second[OPTION])


def test_continuous_actions_are_squashed_into_the_box():
    module = build_module(env_name="SparseReacher-v0")
    obs = np.stack([make_env("SparseReacher-v0").reset(seed=i)[0] for i in range(6)])
    out, _ = act(module, obs, batched_initial_state(module, 6))
    actions = out[Columns.ACTIONS]
    assert actions.shape == (6, 1, 2) and actions.dtype == torch.float32
    assert (actions.abs() < 1).all()


def test_network_settings_default_to_socs_sizes_and_reach_the_networks():
    default = build_module(env_name="SparseReacher-v0")  # vector observations: the MLP encoder
    assert default.policy.encoder.first.out_features == 64 and default.termination.hidden_size == 32
    assert (default.policy.core.comm_num_heads, default.policy.core.comm_key_size) == (1, 16)
    module = build_module(
        env_name="SparseReacher-v0",
        encoder_hidden_size=24,
        termination_hidden_size=12,
        comm_num_heads=2,
        comm_key_size=5,
    )
    assert module.policy.encoder.first.out_features == module.policy.encoder.second.out_features == 24
    assert module.termination.lstm.hidden_size == 12
    core = module.policy.core
    assert (core.comm_num_heads, core.comm_key_size) == (2, 5)
    assert core.comm_qkv.out_features == 2 * (2 * 5 + core.comm_value_size)
    assert module.get_initial_state()["beta_h"].shape == (1, 12)


def test_a_model_config_from_before_the_network_settings_builds_the_default_networks():
    config = SOCConfig().environment("SparseReacher-v0")
    env = make_env("SparseReacher-v0")
    older = {key: value for key, value in config.model_config.items() if key not in NETWORK_DEFAULTS}
    module = RLModuleSpec(
        module_class=SOCTorchRLModule,
        observation_space=env.observation_space,
        action_space=env.action_space,
        model_config=older,
    ).build()
    assert module.policy.encoder.first.out_features == 64 and module.termination.hidden_size == 32
    assert (module.policy.core.comm_num_heads, module.policy.core.comm_key_size) == (1, 16)


def test_squashed_gaussian_log_prob_matches_change_of_variables():
    dist_inputs = torch.tensor([[0.3, -0.2, -0.5, 0.1]])  # mean (0.3, -0.2), log_std (-0.5, 0.1)
    torch.manual_seed(0)
    actions, log_prob = SOCTorchRLModule.squashed_gaussian_sample(dist_inputs)
    pre_tanh = torch.atanh(actions)
    std = torch.tensor([-0.5, 0.1]).exp()
    expected = torch.distributions.Normal(torch.tensor([0.3, -0.2]), std).log_prob(pre_tanh[0]).sum()
    expected -= torch.log(1 - actions[0] ** 2 + 1e-6).sum()
    assert torch.allclose(log_prob[0], expected, atol=1e-5)


def recorded_episode(module, length, terminated=False, truncated=False, t_started=0, marker=0):
    """An episode as an EnvRunner returns it; observation t is filled with ``marker + t``, state_out i with i + 1."""
    initial = {k: v.numpy() for k, v in module.get_initial_state().items()}
    obs_space, act_space = module.observation_space, module.action_space
    episode = SingleAgentEpisode(
        observations=[np.full(obs_space.shape, marker + t, dtype=obs_space.dtype) for t in range(length + 1)],
        actions=[act_space.sample() for _ in range(length)],
        rewards=[float(i) for i in range(length)],
        extra_model_outputs={
            OPTION: [i % 3 for i in range(length)],
            Columns.STATE_OUT: [{k: v + i + 1 for k, v in initial.items()} for i in range(length)],
        },
        terminated=terminated,
        truncated=truncated,
        observation_space=obs_space,
        action_space=act_space,
        t_started=t_started,
        len_lookback_buffer=0,
    )
    return episode.to_numpy()


def numpy_initial_state(module):
    return {k: v.numpy() for k, v in module.get_initial_state().items()}


def test_replayed_sequences_are_padded_masked_and_mark_only_termination():
    module = build_module()
    buffer = SequenceEpisodeReplayBuffer(capacity=1000)
    buffer.add([recorded_episode(module, 3, terminated=True), recorded_episode(module, 5, truncated=True)])
    batch = buffer.cut_sequences([(0, 0), (1, 0)], 6, 2, numpy_initial_state(module))
    assert batch[Columns.OBS].shape == (2, 7, 7, 7, 3) and batch[Columns.OBS].dtype == np.uint8
    assert batch[Columns.OBS][0, :4, 0, 0, 0].tolist() == [0, 1, 2, 3] and not batch[Columns.OBS][0, 4:].any()
    assert batch[OPTIONS].tolist() == [[0, 1, 2, 0, 0, 0], [0, 1, 2, 0, 1, 0]]
    assert batch[SEQUENCE_LENGTHS].tolist() == [3, 5]
    # Termination is flagged on the last real step; a truncation is not a termination.
    assert batch[Columns.TERMINATEDS].tolist() == [[False, False, True, False, False, False], [False] * 6]
    # Sequences starting at t=0 need no burn-in: only padding is masked.
    assert batch[LOSS_MASK].tolist() == [[True] * 3 + [False] * 3, [True] * 5 + [False]]
    assert (batch[Columns.STATE_IN][OPTION] == -1).all()


def test_a_mid_episode_sequence_starts_from_the_stored_state_with_burn_in():
    module = build_module()
    initial = numpy_initial_state(module)
    buffer = SequenceEpisodeReplayBuffer(capacity=1000)
    buffer.add(recorded_episode(module, 8, terminated=True))
    batch = buffer.cut_sequences([(0, 3), (0, 6)], 5, 2, initial)
    # The state before step 3 is what the EnvRunner emitted after step 2.
    np.testing.assert_array_equal(batch[Columns.STATE_IN]["critic_h"][0], initial["critic_h"] + 3)
    assert batch[LOSS_MASK].tolist() == [[False, False, True, True, True], [False, False, False, False, False]]
    assert batch[Columns.OBS][0, :, 0, 0, 0].tolist() == [3, 4, 5, 6, 7, 8]
    # Steps 6 and 7 end the episode: the sequence is cut there, termination on its last step.
    assert batch[SEQUENCE_LENGTHS].tolist() == [5, 2]
    assert batch[Columns.TERMINATEDS][1].tolist() == [False, True, False, False, False]


def test_an_episode_stored_from_mid_way_starts_from_its_lookback_state():
    module = build_module()
    initial = numpy_initial_state(module)
    full = recorded_episode(module, 8)
    buffer = SequenceEpisodeReplayBuffer(capacity=1000)
    buffer.add(full.slice(slice(3, 8), len_lookback_buffer=1))  # its first fragment was never stored
    batch = buffer.cut_sequences([(0, 0)], 4, 2, initial)
    np.testing.assert_array_equal(batch[Columns.STATE_IN]["policy_c"][0], initial["policy_c"] + 3)
    assert batch[Columns.OBS][0, :, 0, 0, 0].tolist() == [3, 4, 5, 6, 7]
    assert batch[LOSS_MASK].tolist() == [[False, False, True, True]]


def test_sampling_draws_start_steps_uniformly_and_follows_growth_and_eviction():
    module = build_module()
    initial = numpy_initial_state(module)
    buffer = SequenceEpisodeReplayBuffer(capacity=30, seed=0)
    full = recorded_episode(module, 25, marker=0)
    ongoing = full.slice(slice(0, 10))
    buffer.add([recorded_episode(module, 10, marker=100, terminated=True), ongoing])
    starts = buffer.sample_sequences(4000, 3, 1, initial)[Columns.OBS][:, 0, 0, 0, 0]
    counts = np.bincount(starts, minlength=110)
    assert set(np.flatnonzero(counts)) == set(range(10)) | set(range(100, 110)), "every stored step, nothing else"
    assert counts.max() < 2 * counts[counts > 0].min(), "uniform over stored steps"

    # The ongoing episode grows by its next fragment: its new steps are sampled too.
    continuation = full.slice(slice(10, 25), len_lookback_buffer=1)
    buffer.add(continuation)
    starts = buffer.sample_sequences(4000, 3, 1, initial)[Columns.OBS][:, 0, 0, 0, 0]
    assert set(np.unique(starts)) == set(range(25)), "over capacity: the older, finished episode was evicted"
    assert buffer.get_num_episodes() == 1


def test_one_seed_draws_one_sequence_of_starts_and_the_state_carries_the_generator():
    module = build_module()
    initial = numpy_initial_state(module)
    episodes = [recorded_episode(module, 10, marker=0, terminated=True), recorded_episode(module, 10, marker=100)]

    def draw(buffer):
        return buffer.sample_sequences(50, 3, 1, initial)[Columns.OBS][:, 0, 0, 0, 0]

    buffers = [SequenceEpisodeReplayBuffer(capacity=100, seed=seed) for seed in (7, 7, 8)]
    for buffer in buffers:
        buffer.add(episodes)
    same, twin, other = (draw(buffer) for buffer in buffers)
    np.testing.assert_array_equal(same, twin)
    assert not np.array_equal(same, other), "another seed draws other starts"

    # A buffer restored from the state goes on drawing what the original draws next.
    restored = SequenceEpisodeReplayBuffer(capacity=100, seed=8)
    restored.set_state(buffers[0].get_state())
    np.testing.assert_array_equal(draw(restored), draw(buffers[0]))


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_init_seed_alone_decides_the_initial_weights_and_leaves_the_global_generator_alone(config_cls):
    def weights(global_seed, **training):
        torch.manual_seed(global_seed)
        module = build_module(config_cls, **training)
        after = torch.rand(3)  # what the run's own generator draws next
        return {k: v.clone() for k, v in module.state_dict().items()}, after

    seeded_a, after_a = weights(0, init_seed=7)
    seeded_b, after_b = weights(1, init_seed=7)
    assert all(torch.equal(seeded_a[k], seeded_b[k]) for k in seeded_a), "one init_seed, one set of weights"
    other, _ = weights(0, init_seed=8)
    assert any(not torch.equal(seeded_a[k], other[k]) for k in seeded_a)
    unseeded, after_unseeded = weights(0)
    assert any(not torch.equal(seeded_a[k], unseeded[k]) for k in seeded_a), "without it the run's seed draws them"
    # The weights' draws do not move the run's generator: what it draws next is what it would without a module.
    torch.manual_seed(0)
    np.testing.assert_array_equal(after_a, torch.rand(3))
    assert not torch.equal(after_a, after_b) and not torch.equal(after_a, after_unseeded)
    # A network reset builds a fresh module from the module's own spec (SOCTorchLearner.reset_networks): from init_seed.
    learners_module = build_module(config_cls, init_seed=7).as_multi_rl_module()
    fresh = MultiRLModuleSpec.from_module(learners_module).build()[DEFAULT_MODULE_ID]
    assert all(torch.equal(seeded_a[k], v) for k, v in fresh.state_dict().items())


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_beta_is_recurrent_and_starts_from_zeros(config_cls):
    module = build_module(config_cls)
    obs = np.stack([make_env(MINIGRID).reset(seed=i)[0] for i in range(3)])
    state = batched_initial_state(module, 3)
    assert not state["beta_h"].any() and not state["beta_c"].any()
    _out_1, state = act(module, obs, state)
    _out_2, state_2 = act(module, obs, state)
    assert state["beta_h"].abs().sum() > 0, "beta's LSTM state moves after a step"
    assert not torch.equal(state["beta_h"], state_2["beta_h"]), "and keeps moving on the same observation"


def test_training_beta_reads_the_previous_option_and_matches_acting():
    """beta(s_{t+1}, omega_t) from the training unroll equals what acting computed step by step."""
    module = build_module(option_epsilon=1.0)
    module.make_target_networks()
    n, steps = 2, 4
    env = make_env(MINIGRID)
    obs_seq = np.stack([np.stack([env.reset(seed=10 * i + t)[0] for t in range(steps + 1)]) for i in range(n)])
    state = batched_initial_state(module, n)
    initial = {k: v.clone() for k, v in state.items()}
    options, betas = [], []
    for t in range(steps + 1):
        batch = {Columns.OBS: torch.as_tensor(obs_seq[:, t]).unsqueeze(1), Columns.STATE_IN: state}
        with torch.no_grad():
            out = module.forward_exploration(batch)
        state = out[Columns.STATE_OUT]
        if t > 0:  # beta of the option in use at t-1, judged in s_t
            betas.append(out["beta"][:, 0])
        options.append(out[OPTION][:, 0])
    train_batch = {
        Columns.OBS: torch.as_tensor(obs_seq),
        Columns.STATE_IN: initial,
        OPTIONS: torch.stack(options[:steps], dim=1),
    }
    with torch.no_grad():
        fwd = module.forward_train(train_batch)
    beta_next = fwd["beta_next"].gather(-1, train_batch[OPTIONS].unsqueeze(-1)).squeeze(-1)
    assert torch.allclose(beta_next, torch.stack(betas, dim=1), atol=1e-6)
