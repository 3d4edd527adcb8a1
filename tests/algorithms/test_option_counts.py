"""Option usage, duration and termination rate (option_counts.py), the one definition training and analysis share."""

from __future__ import annotations

import numpy as np
import pytest

from soc_rllib.algorithms.soc.option_counts import OptionCounts, option_metric_names

# Two episodes of 5 and 3 steps: episode starts at 0 and 5, beta fires at 2 and 6; option 3 never acts.
OPTION = np.array([0, 0, 1, 1, 1, 2, 0, 0])
SWITCHED = np.array([1, 0, 1, 0, 0, 1, 1, 0], dtype=bool)
FIRED = np.array([0, 0, 1, 0, 0, 0, 1, 0], dtype=bool)


def test_metrics_of_a_tiny_record_by_hand():
    metrics = OptionCounts.of_steps(OPTION, SWITCHED, FIRED, num_options=4).metrics()
    assert list(metrics) == list(option_metric_names(4))
    assert metrics == pytest.approx(
        {
            # steps per option [4, 3, 1, 0] of 8
            "usage_option_0": 0.5,
            "usage_option_1": 0.375,
            "usage_option_2": 0.125,
            "usage_option_3": 0.0,
            # calls per option [2, 1, 1, 0]: steps / calls, 0 for the unused option
            "mean_duration_option_0": 2.0,
            "mean_duration_option_1": 3.0,
            "mean_duration_option_2": 1.0,
            "mean_duration_option_3": 0.0,
            # 8 steps / 4 calls; 2 firings / 8 steps
            "mean_duration_steps": 2.0,
            "termination_rate": 0.25,
        }
    )


def test_fragments_of_a_record_add_up_to_the_whole():
    # Step 3 continues option 1's call: the second fragment starts without a switch.
    first = OptionCounts.of_steps(OPTION[:3], SWITCHED[:3], FIRED[:3], num_options=4)
    second = OptionCounts.of_steps(OPTION[3:], SWITCHED[3:], FIRED[3:], num_options=4)
    tally = OptionCounts.zeros(4) + first + second
    whole = OptionCounts.of_steps(OPTION, SWITCHED, FIRED, num_options=4)
    assert tally.steps.tolist() == whole.steps.tolist() == [4, 3, 1, 0]
    assert tally.calls.tolist() == whole.calls.tolist() == [2, 1, 1, 0]
    assert tally.beta_firings == whole.beta_firings == 2
    assert tally.metrics() == whole.metrics()
