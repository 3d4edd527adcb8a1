"""``fused_lstm``: the critics', beta's and OC's LSTMs as one torch.lstm call each, the same networks otherwise."""

from __future__ import annotations

import pytest
import torch
from fast_config import fast_config
from ray.rllib.core.columns import Columns
from test_soc_learner import MINIGRID, random_batch, terms_of
from test_soc_module import act, batched_initial_state, build_module

from soc_rllib import OCConfig, SOCConfig
from soc_rllib.models.layers import GroupLSTMCell

LOSSES = ("inter_q_loss", "intra_q_loss", "policy_loss", "termination_loss")


def loop_and_fused_modules(config_cls):
    """Two modules with the same weights, one with the loop LSTMs and one with the fused ones."""
    torch.manual_seed(0)
    loop = build_module(config_cls, MINIGRID, fused_lstm=False)
    fused = build_module(config_cls, MINIGRID, fused_lstm=True)
    fused.load_state_dict(loop.state_dict())
    return loop, fused


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_a_fused_module_computes_the_losses_and_gradients_of_the_loop_module_with_its_weights(config_cls):
    loop, fused = loop_and_fused_modules(config_cls)
    for module in (loop, fused):
        module.make_target_networks()
    lstms = [m for m in fused.modules() if isinstance(m, GroupLSTMCell) and m.fused]
    # twin critic trunks (and their target copy), beta, and OC's core: SOC's RIM keeps its own recurrence
    assert len(lstms) == (3 if config_cls is SOCConfig else 4)
    batch = random_batch(loop)
    config = config_cls().environment(MINIGRID)
    terms = {name: terms_of(module, config, batch) for name, module in (("loop", loop), ("fused", fused))}
    for key in LOSSES:
        torch.testing.assert_close(terms["fused"][key], terms["loop"][key], rtol=1e-5, atol=1e-6)
    total = {name: sum(terms[name][key] for key in LOSSES) for name in terms}
    grads = {
        name: torch.autograd.grad(total[name], [p for p in module.parameters() if p.requires_grad], allow_unused=True)
        for name, module in (("loop", loop), ("fused", fused))
    }
    for a, b in zip(grads["loop"], grads["fused"], strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_acting_one_step_at_a_time_is_the_loop_modules_bit_for_bit(config_cls):
    """Acting unrolls one step per call, where the loop is the cheaper path: a fused module acts exactly as it."""
    loop, fused = loop_and_fused_modules(config_cls)
    obs = random_batch(loop)[Columns.OBS][:, 0]
    outputs = []
    for module in (loop, fused):
        torch.manual_seed(1)  # the same draws of options and actions
        out, _ = act(module, obs.numpy(), batched_initial_state(module, obs.shape[0]))
        outputs.append(out)
    assert outputs[0].keys() == outputs[1].keys() and Columns.ACTIONS in outputs[0]
    for key in outputs[0].keys() - {Columns.STATE_OUT}:
        assert torch.equal(torch.as_tensor(outputs[0][key]), torch.as_tensor(outputs[1][key])), key
    for name in outputs[0][Columns.STATE_OUT]:
        assert torch.equal(outputs[0][Columns.STATE_OUT][name], outputs[1][Columns.STATE_OUT][name])


def test_validate_refuses_a_setting_that_is_not_a_bool():
    with pytest.raises(ValueError, match="fused_lstm"):
        fast_config(fused_lstm="yes").validate()


@pytest.mark.parametrize("config_cls", [SOCConfig, OCConfig])
def test_a_fused_algorithm_trains_and_its_envrunner_acts_with_fused_lstms(ray_session, config_cls):
    algo = fast_config(config_cls, fused_lstm=True).build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        learner_module = algo.learner_group._learner.module["default_policy"]
        runner_module = algo.env_runner.module
        for module in (learner_module, runner_module):
            unfused = [m for m in module.modules() if isinstance(m, GroupLSTMCell) and not m.fused]
            assert unfused == ([module.policy.core.lstm] if config_cls is SOCConfig else [])  # the RIM's own
        losses = result["learners"]["default_policy"]
        assert all(torch.isfinite(torch.tensor(losses[key])) for key in LOSSES)
    finally:
        algo.stop()
