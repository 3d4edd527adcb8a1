"""benchmarks/reward_scale_rule.py: V in CartPole's units per row and scale, and the rule's verdict."""

from __future__ import annotations

import json

from benchmarks import reward_scale_rule
from soc_rllib.experiments import load_spec
from soc_rllib.experiments.runner import write_spec

BUDGET = 2000
PLAN = f"""name: scales
algorithms: [SOC, OC]
environments:
  - {{name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x1", env_config: {{scale: 1.0}}}}
  - {{name: "benchmarks.reward_scale:ScaledCartPole", label: "CartPole x100", env_config: {{scale: 100.0}}}}
seeds: [0, 1]
budget_env_steps: {BUDGET}
evaluation: {{interval_env_steps: 1000, episodes: 2}}
resources: {{num_env_runners: 0, max_concurrent_trials: 1}}
"""
# (row, scale, seed) -> final evaluation return in the env's own units; SOC learns at x1, not at x100.
FINAL = {
    ("SOC", 1, 0): 420.0,
    ("SOC", 1, 1): 460.0,
    ("SOC", 100, 0): 100.0 * 380.0,
    ("SOC", 100, 1): 100.0 * 10.0,
    ("OC", 1, 0): 20.0,
    ("OC", 1, 1): 40.0,
    ("OC", 100, 0): 100.0 * 30.0,
}  # OC's x100 seed 1 has not reached the budget


def collected(tmp_path):
    spec_path = tmp_path / "scales.yaml"
    spec_path.write_text(PLAN)
    directory = tmp_path / "scales"
    write_spec(load_spec(spec_path), str(directory))
    for number, ((row, scale, seed), final) in enumerate([*FINAL.items(), (("OC", 100, 1), 100.0 * 50.0)]):
        trial = directory / f"{row}_x{scale}_seed{seed}_{number:05d}"
        trial.mkdir()
        params = {"algorithm": row, "environment": f"CartPole x{scale}", "seed": seed}
        (trial / "params.json").write_text(json.dumps(params | {"run": {"grid_keys": [], "seeds": [0, 1]}}))
        reached = BUDGET if (row, scale, seed) in FINAL else BUDGET // 2
        lines = [{"env_steps": s, "eval_return": final, "auc_to_date": 0.0} for s in range(1000, reached + 1, 1000)]
        (trial / "result.json").write_text("".join(json.dumps(line) + "\n" for line in lines))
    return directory


def test_v_is_read_in_cartpoles_units_and_each_row_gets_the_rules_verdict(tmp_path):
    table = reward_scale_rule.rule_table([collected(tmp_path)])
    rows = {line.split(" | ")[0].strip("| "): line for line in table.splitlines()[2:]}
    # SOC: x1 440 ± 28.3, x100 195 ± 261.6: learns, but 195 < 440 - 28.3, so not scale-free.
    assert rows["SOC"] == "| SOC | 440.0 ± 28.3 | 195.0 ± 261.6 | learns CartPole; not scale-free |"
    # OC's x100 row has one complete seed of two: no verdict.
    assert rows["OC"] == "| OC | 30.0 ± 14.1 | 30.0 (1 of 2) | incomplete |"


def test_a_row_above_its_x1_mean_at_another_scale_is_scale_free():
    by_scale = {1.0: [300.0, 320.0], 100.0: [400.0, 420.0]}
    assert reward_scale_rule.verdict(by_scale, {1.0: 2, 100.0: 2}, 400.0) == "does not learn CartPole; scale-free"
