"""``PointASHA``: successive halving that judges a sampled point by the mean over its seeds."""

from __future__ import annotations

import os
import signal
from types import SimpleNamespace

import pytest
from tiny_experiment import collected_search, search_plan

from soc_rllib.experiments import load_spec
from soc_rllib.experiments import result_keys as keys
from soc_rllib.experiments.point_asha import PointASHA, PointASHAState, point_of
from soc_rllib.experiments.runner import _new_tuner, carry_over, write_spec
from soc_rllib.experiments.trials import REPEAT_INDEX

CONTINUE, STOP = "CONTINUE", "STOP"


def scheduler(mode: str = "max", earlier=None) -> PointASHA:
    """Rungs at 10 and 30 env steps (grace 10, factor 3, budget 90), two seeds a point."""
    made = PointASHA("t", max_t=90, grace_period=10, reduction_factor=3, seeds_per_point=2, earlier=earlier)
    assert made.set_search_properties("m", mode)
    return made


def trial(lr: float, seed_index: int) -> SimpleNamespace:
    config = {"search": {"lr": lr}, REPEAT_INDEX: seed_index, "run": {"seeds": [100, 101]}}
    return SimpleNamespace(trial_id=f"{lr}_{seed_index}", config=config)


def report(asha: PointASHA, lr: float, seed_index: int, t: int, value: float) -> str:
    return asha.on_trial_result(None, trial(lr, seed_index), {"t": t, "m": value})


def test_a_point_is_judged_by_the_mean_over_its_seeds_once_all_have_reached_the_rung():
    asha = scheduler()
    assert report(asha, 0.1, 0, 10, 0.5) == CONTINUE
    assert asha.cutoff(10) is None, "one seed of the point is not the point"
    assert report(asha, 0.1, 1, 10, 0.7) == CONTINUE, "the first point judged passes"
    assert asha.cutoff(10) == pytest.approx(0.6)

    assert report(asha, 0.2, 0, 10, 0.1) == CONTINUE, "it waits for its other seed"
    assert report(asha, 0.2, 1, 10, 0.2) == STOP, "mean 0.15 below the cutoff 0.6"
    assert report(asha, 0.2, 0, 20, 0.3) == STOP, "the seed that went on is stopped with its point"

    # Alone, the 0.3 seed would fall below the rung's cutoff (0.15 + (0.6 - 0.15) * 2 / 3 = 0.45); the point's
    # mean does not.
    assert asha.cutoff(10) == pytest.approx(0.45)
    assert report(asha, 0.3, 1, 10, 0.3) == CONTINUE
    assert report(asha, 0.3, 0, 10, 0.9) == CONTINUE
    assert report(asha, 0.3, 1, 20, 0.4) == CONTINUE
    assert report(asha, 0.3, 1, 90, 0.9) == STOP, "the budget ends a trial"


def test_a_minimised_metric_cuts_the_high_points_and_a_point_with_no_finite_value_is_cut():
    asha = scheduler(mode="min")
    report(asha, 0.1, 0, 10, 1.0)
    report(asha, 0.1, 1, 10, 2.0)
    assert report(asha, 0.2, 0, 10, 1.0) == CONTINUE
    assert report(asha, 0.2, 1, 10, 3.0) == STOP, "mean 2.0 above the cutoff 1.5"
    report(asha, 0.3, 0, 10, float("nan"))
    assert report(asha, 0.3, 1, 10, float("nan")) == STOP


def test_a_trial_that_skips_a_rung_is_recorded_at_each_it_passed_and_the_earlier_points_set_the_cutoff():
    asha = scheduler(earlier={10: [0.8], 30: [0.9]})
    assert asha.cutoff(10) == pytest.approx(0.8) and asha.cutoff(30) == pytest.approx(0.9)
    report(asha, 0.1, 0, 40, 0.85)  # its first report is past both rungs (a restored trial)
    assert report(asha, 0.1, 1, 10, 0.85) == CONTINUE, "0.85 passes the carried 0.8 at the first rung"
    assert report(asha, 0.1, 1, 30, 0.85) == STOP, "and not the carried 0.9 at the second"


def test_the_seeds_of_a_point_share_its_key_and_a_missing_metric_or_mode_is_refused():
    assert point_of(trial(0.1, 0).config) == point_of(trial(0.1, 1).config) != point_of(trial(0.2, 0).config)
    assert point_of({"search": {"lr": 0.1}, "seed": 3}) == point_of({"search": {"lr": 0.1}, "seed": 4})
    bare = PointASHA("t", max_t=90, grace_period=10, reduction_factor=3, seeds_per_point=2)
    with pytest.raises(ValueError, match="metric and mode"):
        bare.on_trial_add(None, trial(0.1, 0))
    with pytest.raises(ValueError, match="reduction_factor"):
        PointASHA("t", max_t=90, grace_period=10, reduction_factor=1, seeds_per_point=2)


def test_with_one_seed_a_point_two_trials_that_draw_the_same_values_are_judged_apart():
    asha = PointASHA("t", max_t=90, grace_period=10, reduction_factor=3, seeds_per_point=1)
    assert asha.set_search_properties("m", "max")
    assert report(asha, 0.1, 0, 10, 0.9) == CONTINUE
    assert report(asha, 0.1, 1, 10, 0.1) == STOP, "the same lr on another seed, below the cutoff 0.9"
    assert report(asha, 0.1, 0, 20, 0.9) == CONTINUE, "the first trial is not stopped with the second"
    assert asha._judged[10] == pytest.approx([0.9, 0.1])


def test_a_carried_search_gives_the_scheduler_its_points_means_at_each_rung_they_reached(tmp_path):
    point_a, point_b = {"lr": 0.0002, "num_options": 2}, {"lr": 0.0005, "num_options": 3}
    spec_path, earlier = collected_search(
        tmp_path,
        samples=2,
        budget=4000,
        runs=[  # the AUC rises linearly to the last value, one evaluation every 1,000 env steps
            (point_a, 0, 4000, 0.8, False),
            (point_a, 1, 2000, 0.2, True),  # stopped at the 2,000 rung
            (point_b, 0, 4000, 0.4, False),
            (point_b, 1, 4000, 1.2, False),
        ],
    )
    asha = "  scheduler: {type: asha, grace_period_env_steps: 1000, reduction_factor: 2}\n"
    spec_path.write_text(search_plan(2, budget=4000) + asha)
    write_spec(load_spec(spec_path), str(earlier))  # the earlier search ran with the same scheduler
    spec_path.write_text(search_plan(3, budget=4000) + asha)
    spec = load_spec(spec_path)
    carried = carry_over(spec, earlier, resume=False)

    rungs = carried.rung_objectives(spec, [1000, 2000])
    assert sorted(rungs[1000]) == pytest.approx([(0.2 + 0.1) / 2, (0.1 + 0.3) / 2])
    assert sorted(rungs[2000]) == pytest.approx([(0.4 + 0.2) / 2, (0.2 + 0.6) / 2])
    assert carried.rung_objectives(spec, [3000])[3000] == pytest.approx([0.6]), "point a's seed 1 never got there"

    built = _new_tuner(spec, lambda config: None, str(tmp_path / "results"), verbose=0, carried=carried)
    made = built._local_tuner._tune_config.scheduler
    assert isinstance(made, PointASHA) and made._seeds_per_point == 2
    kept = [callback for callback in built._local_tuner._run_config.callbacks if isinstance(callback, PointASHAState)]
    assert len(kept) == 1 and kept[0].scheduler is made, "the scheduler's state is saved with the experiment's"
    assert made.cutoff(1000) == pytest.approx(0.15 + (0.2 - 0.15) / 2), "the carried points' median"


def test_through_tune_a_strong_point_keeps_its_weak_seed_and_a_weak_point_is_stopped(ray_session, tmp_path):
    from ray import tune

    # Per (point, seed index) the slope of a rising objective. Point 0.9 has one weak seed (0.1): Tune's ASHA,
    # judging trials alone, would stop it at the first rung (below the median of 0.45, 0.35, 0.9).
    slopes = {(0.4, 0): 0.45, (0.4, 1): 0.35, (0.9, 0): 0.9, (0.9, 1): 0.1, (0.1, 0): 0.1, (0.1, 1): 0.1}

    def rising(config):
        slope = slopes[(config["search"]["slope"], config[REPEAT_INDEX])]
        for step in range(1, 5):
            tune.report({keys.ENV_STEPS: step * 1000, keys.AUC_TO_DATE: slope * step})

    asha = PointASHA(keys.ENV_STEPS, max_t=4000, grace_period=1000, reduction_factor=2, seeds_per_point=2)
    tuner = tune.Tuner(
        rising,  # the grid runs the points in this order, each point's two seeds one after the other
        param_space={"search": {"slope": tune.grid_search([0.4, 0.9, 0.1])}, REPEAT_INDEX: tune.grid_search([0, 1])},
        tune_config=tune.TuneConfig(metric=keys.AUC_TO_DATE, mode="max", scheduler=asha, max_concurrent_trials=2),
        run_config=tune.RunConfig(name="point_asha", storage_path=str(tmp_path), verbose=0),
    )
    results = tuner.fit()
    assert not results.errors
    reached = {
        (result.config["search"]["slope"], result.config[REPEAT_INDEX]): result.metrics[keys.ENV_STEPS]
        for result in results
    }
    assert reached[(0.4, 0)] == reached[(0.4, 1)] == 4000, "the first point judged passes"
    assert reached[(0.9, 1)] == 4000, "the weak seed of a strong point is trained to the budget"
    assert min(reached[(0.1, 0)], reached[(0.1, 1)]) == 1000, "the weak point is stopped where it was judged"


def test_a_saved_state_is_taken_over_and_one_of_other_rungs_is_refused():
    asha = scheduler()
    report(asha, 0.1, 0, 10, 0.4)
    report(asha, 0.1, 1, 10, 0.6)  # point 0.1 judged at rung 10: 0.5
    report(asha, 0.2, 0, 10, 0.1)  # half of point 0.2
    resumed = scheduler()
    resumed.load_state(asha.state())
    assert resumed.cutoff(10) == pytest.approx(0.5)
    assert report(resumed, 0.2, 1, 10, 0.1) == STOP, "point 0.2's first seed counts after the resume"
    other = PointASHA("t", max_t=90, grace_period=30, reduction_factor=3, seeds_per_point=2)
    with pytest.raises(ValueError, match="rungs"):
        other.load_state(asha.state())


def test_through_tune_a_resumed_search_cuts_against_the_points_judged_before_the_stop(ray_session, tmp_path):
    from ray import tune

    # One trial at a time, in grid order: points 0.4 and 0.9 (both seeds) before the stop, point 0.1 after it.
    # Judged against them at the 1,000 rung (means 0.4 and 0.5), point 0.1 (mean 0.1) is stopped there; with
    # the empty rungs of a scheduler that lost its state, it would be the first point judged and go on.
    slopes = {(0.4, 0): 0.45, (0.4, 1): 0.35, (0.9, 0): 0.9, (0.9, 1): 0.1, (0.1, 0): 0.1, (0.1, 1): 0.1}
    stop_flag = tmp_path / "interrupt after four trials"
    stop_flag.touch()

    def rising(config):
        slope = slopes[(config["search"]["slope"], config[REPEAT_INDEX])]
        for step in range(1, 5):
            tune.report({keys.ENV_STEPS: step * 1000, keys.AUC_TO_DATE: slope * step})

    class InterruptAfterFourTrials(tune.Callback):
        """Interrupts the run as Ctrl-C does (Tune takes SIGUSR1 as it takes SIGINT) once four trials have ended."""

        def __init__(self):
            self.ended = 0

        def on_trial_complete(self, iteration, trials, trial, **info):
            self.ended += 1
            if self.ended == 4 and stop_flag.exists():
                os.kill(os.getpid(), signal.SIGUSR1)

    asha = PointASHA(keys.ENV_STEPS, max_t=4000, grace_period=1000, reduction_factor=2, seeds_per_point=2)
    tuner = tune.Tuner(
        rising,
        param_space={"search": {"slope": tune.grid_search([0.4, 0.9, 0.1])}, REPEAT_INDEX: tune.grid_search([0, 1])},
        tune_config=tune.TuneConfig(metric=keys.AUC_TO_DATE, mode="max", scheduler=asha, max_concurrent_trials=1),
        run_config=tune.RunConfig(
            name="point_asha_resume",
            storage_path=str(tmp_path),
            verbose=0,
            callbacks=[PointASHAState(asha), InterruptAfterFourTrials()],
        ),
    )
    before = {(result.config["search"]["slope"], result.config[REPEAT_INDEX]): result.metrics for result in tuner.fit()}
    assert not before.get((0.1, 1)), "the stop came before point 0.1's seed 1 reported"

    stop_flag.unlink()
    resumed = tune.Tuner.restore(str(tmp_path / "point_asha_resume"), rising, resume_unfinished=True)
    results = resumed.fit()
    assert not results.errors
    reached = {
        (result.config["search"]["slope"], result.config[REPEAT_INDEX]): result.metrics[keys.ENV_STEPS]
        for result in results
    }
    assert reached[(0.4, 0)] == reached[(0.4, 1)] == reached[(0.9, 0)] == reached[(0.9, 1)] == 4000
    assert reached[(0.1, 1)] == 1000, "the weak point is cut against the points judged before the stop"
