"""SOC and OC on a GPU Learner, checked on a CPU-only machine.

Under ``torch.device("meta")`` a tensor created without an explicit device
lands on the meta device, and the first op that mixes it with the module's CPU
tensors raises. Code that passes here creates every tensor on the device of the
module or of its inputs, so on a CUDA Learner it creates them on the GPU.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME
from ray.rllib.utils.numpy import convert_to_numpy

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.algorithms.soc.columns import LOSS_NAMES, OPTION
from soc_rllib.algorithms.soc.sequence_replay import SequenceEpisodeReplayBuffer
from soc_rllib.algorithms.soc.soc import train_batch
from soc_rllib.envs import make_env

MINIGRID = "MiniGrid-Empty-5x5-v0"
REACHER = "SparseReacher-v0"
CASES = {
    "SOC": (SOCConfig, MINIGRID, {}),
    "OC": (OCConfig, MINIGRID, {}),
    # The branches the defaults (Q(lambda), V under epsilon-greedy pi_Omega, a fixed alpha) leave out.
    "SOC-thesis-targets": (SOCConfig, MINIGRID, {"td_lambda": 0.0, "option_value": "max"}),
    "SOC-learned-alpha": (
        SOCConfig,
        MINIGRID,
        {
            "target_entropy": "auto",
            "option_selection": "boltzmann",
            "normalize_termination_advantage": True,
            "sharing": ("SepV", "SepComm"),
        },
    ),
    "SOC-continuous": (SOCConfig, REACHER, {"target_entropy": "auto"}),
    "OC-continuous": (OCConfig, REACHER, {}),
}


def cpu_learner(case: str):
    config_cls, env_name, training = CASES[case]
    config = config_cls().environment(env_name).training(**training)
    return config.build_learner(env=make_env(env_name))


def stored_episode(module, length: int, terminated: bool, seed: int) -> SingleAgentEpisode:
    """An episode as the EnvRunner stores it: random observations and actions, valid options and states."""
    rng = np.random.default_rng(seed)
    obs_space, act_space = module.observation_space, module.action_space
    obs_space.seed(seed)
    act_space.seed(seed)
    initial = convert_to_numpy(module.get_initial_state())
    options = rng.integers(module.num_options, size=length)
    return SingleAgentEpisode(
        observations=[obs_space.sample() for _ in range(length + 1)],
        actions=[act_space.sample() for _ in range(length)],
        rewards=rng.random(length).tolist(),
        extra_model_outputs={
            OPTION: options.tolist(),
            Columns.STATE_OUT: [{**initial, OPTION: np.int64(option)} for option in options],
        },
        terminated=terminated,
        observation_space=obs_space,
        action_space=act_space,
        len_lookback_buffer=0,
    ).to_numpy()


def replayed_sequences(module) -> dict:
    """The numpy batch SOC's training step hands the Learner: padded, masked, from mid-episode starts too.

    16 sequences of 11 steps: enough images for the encoders' search for repeated ones.
    """
    buffer = SequenceEpisodeReplayBuffer(capacity=1000, seed=0)
    buffer.add([stored_episode(module, 7, terminated=True, seed=0), stored_episode(module, 30, False, seed=1)])
    return buffer.sample_sequences(16, 10, 2, convert_to_numpy(module.get_initial_state()))


@pytest.mark.parametrize("case", list(CASES))
def test_a_learner_update_creates_every_tensor_on_the_module_device(case):
    learner = cpu_learner(case)
    module = learner.module[DEFAULT_MODULE_ID]
    before = [p.detach().clone() for p in module.parameters()]
    batch = train_batch(replayed_sequences(module))
    with torch.device("meta"):
        results = learner.update(batch=batch, timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: 1000})
    losses = {name: stats.peek() for name, stats in results[DEFAULT_MODULE_ID].items() if name in LOSS_NAMES}
    assert len(losses) >= 4 and all(np.isfinite(value) for value in losses.values()), losses
    after = list(module.parameters())
    assert all(p.device.type == "cpu" for p in after)
    assert any(not torch.equal(b, a) for b, a in zip(before, after)), "the update moved no parameter"


@pytest.mark.parametrize("case", ["SOC", "OC", "SOC-continuous"])
def test_acting_and_the_initial_state_stay_on_the_module_device(case):
    module = cpu_learner(case).module[DEFAULT_MODULE_ID]
    env = make_env(CASES[case][1])
    obs = torch.as_tensor(np.stack([env.reset(seed=i)[0] for i in range(3)])).unsqueeze(1)
    with torch.device("meta"):
        initial = module.get_initial_state()
        assert {value.device.type for value in initial.values()} == {"cpu"}, "the initial state is on one device"
        state = {key: value.expand(3, *value.shape).clone() for key, value in initial.items()}
        for forward in (module.forward_exploration, module.forward_inference):
            with torch.no_grad():
                out = forward({Columns.OBS: obs, Columns.STATE_IN: state})
            assert out[Columns.ACTIONS].device.type == "cpu"


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_a_gpu_learner_without_cuda_is_refused_with_a_clear_error(config_cls, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    config = config_cls().environment(MINIGRID).learners(num_gpus_per_learner=1)
    config.validate()  # a CPU-only Tune driver validates GPU trials it does not run
    with pytest.raises(ValueError, match="num_gpus_per_learner=1 needs a CUDA device, and this process sees none"):
        config.build_learner(env=make_env(MINIGRID))


@pytest.mark.parametrize(
    "learners, bundles",
    [
        # The local Learner trains in the main process: its GPU joins that bundle (then the EnvRunner's).
        ({"num_gpus_per_learner": 1}, [{"CPU": 1, "GPU": 1}, {"CPU": 1}]),
        # A remote Learner gets a bundle of its own.
        ({"num_gpus_per_learner": 1, "num_learners": 1}, [{"CPU": 1}, {"CPU": 1}, {"GPU": 1}]),
        ({}, [{"CPU": 1}, {"CPU": 1}]),
    ],
)
def test_the_resource_request_holds_the_learners_gpu(learners, bundles, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)  # Tune's driver may have no GPU
    config = SOCConfig().environment(MINIGRID).learners(**learners)
    request = config.algo_class.default_resource_request(config)
    assert [{k: v for k, v in bundle.items() if v} for bundle in request.bundles] == bundles
