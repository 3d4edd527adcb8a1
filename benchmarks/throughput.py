"""Training throughput on MiniGrid-DoorKey-6x6 on two cores: SOC, OC and baselines side by side.

Every off-policy row trains at the same replay ratio (trained transitions per
sampled env step) on SOC's default batch of sequences; the on-policy A2C rows
train on every sampled step once, PPO-LSTM (RLlib's PPO with its defaults) on
every step for its number of epochs (PPO-LSTM-MiniGrid: rl-starter-files' 4 epochs
of 2,048 steps, ``PPOLSTMMiniGridConfig``). Each algorithm runs with its own default
EnvRunner setup unless ``--env-runners`` overrides it. Each row builds its algorithm, warms up
past the first learning step, then times ``--iterations`` training iterations.
Writes ``benchmarks/results/throughput.md``.

    python benchmarks/throughput.py [--replay-ratio 32] [--iterations 6]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import ray
import torch
from ray.rllib.algorithms.dqn import DQNConfig

from soc_rllib import A2CConfig, OCConfig, PPOLSTMConfig, PPOLSTMMiniGridConfig, SOCConfig
from soc_rllib.algorithms.connectors import FloatObservationsMixin

ENV = "MiniGrid-DoorKey-6x6-v0"
SEQUENCE_LENGTH = SOCConfig().sequence_length
BATCH = SOCConfig().train_batch_size_per_learner  # SOC's default, used by every off-policy row
WARMUP_STEPS = 1000
STEPS_PER_ITERATION = 1000


class FloatObsDQNConfig(FloatObservationsMixin, DQNConfig):
    """RLlib's DQN reading the uint8 MiniGrid image as floats."""


def soc_like(config_cls, replay_ratio: float):
    return (
        config_cls()
        .environment(ENV)
        .training(replay_ratio=replay_ratio, num_steps_sampled_before_learning_starts=WARMUP_STEPS)
    )


def dqn_lstm(replay_ratio: float):
    return (
        FloatObsDQNConfig()
        .environment(ENV)
        # RLlib 2.61's stateful DQN fails with more than one env per runner (a time-rank squeeze error).
        .env_runners(num_envs_per_env_runner=1, rollout_fragment_length=SEQUENCE_LENGTH)
        .rl_module(
            model_config={
                "use_lstm": True,
                "max_seq_len": SEQUENCE_LENGTH,
                "lstm_cell_size": 32,
                "conv_filters": [[16, 2, 1], [32, 2, 1], [64, 2, 1]],
            }
        )
        .training(
            training_intensity=replay_ratio,
            train_batch_size_per_learner=BATCH,
            num_steps_sampled_before_learning_starts=WARMUP_STEPS,
            replay_buffer_config={"type": "EpisodeReplayBuffer", "capacity": 100_000},
        )
    )


def a2c(core: str):
    return A2CConfig().environment(ENV).training(core=core)


def transitions_trained(result: dict) -> float:
    """Lifetime trained transitions: SOC's own counter, else RLlib's learner counter."""
    if "num_transitions_trained_lifetime" in result:
        return result["num_transitions_trained_lifetime"]
    return result.get("learners", {}).get("__all_modules__", {}).get("num_env_steps_trained_lifetime", float("nan"))


def measure(config, iterations: int, env_runners: int | None) -> dict:
    config = config.reporting(min_sample_timesteps_per_iteration=STEPS_PER_ITERATION).debugging(seed=0)
    if env_runners is not None:
        config = config.env_runners(num_env_runners=env_runners)
    algo = config.build_algo()
    try:
        result = algo.train()
        while result["env_runners"]["num_env_steps_sampled_lifetime"] < WARMUP_STEPS + 2 * SEQUENCE_LENGTH:
            result = algo.train()
        start_sampled = result["env_runners"]["num_env_steps_sampled_lifetime"]
        start_trained = transitions_trained(result)
        start = time.perf_counter()
        for _ in range(iterations):
            result = algo.train()
        seconds = time.perf_counter() - start
        sampled = result["env_runners"]["num_env_steps_sampled_lifetime"] - start_sampled
        return {
            "steps_per_s": sampled / seconds,
            "seconds": seconds,
            "replay_ratio": (transitions_trained(result) - start_trained) / sampled,
        }
    finally:
        algo.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replay-ratio", type=float, default=32.0)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--rows", default="SOC,OC,DQN-LSTM,A2C,A2C-RIM,PPO-LSTM,PPO-LSTM-MiniGrid")
    parser.add_argument("--env-runners", type=int, default=None, help="override num_env_runners of every row")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "throughput.md")
    args = parser.parse_args()

    torch.set_num_threads(1)  # the same for every row; see soc_rllib/algorithms/threads.py
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    rows = {
        "SOC": lambda: soc_like(SOCConfig, args.replay_ratio),
        "OC": lambda: soc_like(OCConfig, args.replay_ratio),
        "DQN-LSTM": lambda: dqn_lstm(args.replay_ratio),
        "A2C": lambda: a2c("lstm"),
        "A2C-RIM": lambda: a2c("rim"),
        "PPO-LSTM": lambda: PPOLSTMConfig().environment(ENV),
        "PPO-LSTM-MiniGrid": lambda: PPOLSTMMiniGridConfig().environment(ENV),
    }
    results = {}
    for name in args.rows.split(","):
        results[name] = measure(rows[name](), args.iterations, args.env_runners)
        print(name, results[name], flush=True)

    lines = [
        f"# Training throughput on {ENV}",
        "",
        (
            f"Machine: {platform.processor() or platform.machine()}, 2 cores, torch {torch.__version__}, "
            "one torch thread, a local Ray instance with 2 CPUs (not Ray's local_mode). Off-policy rows: "
            f"replay ratio {args.replay_ratio} trained transitions per env step, batches of "
            f"{BATCH // SEQUENCE_LENGTH} sequences x {SEQUENCE_LENGTH} steps, {WARMUP_STEPS} warm-up steps; "
            f"{args.iterations} timed iterations of at least {STEPS_PER_ITERATION} env steps. A2C rows are on-policy "
            "(each step trained once); PPO-LSTM is RLlib's PPO with its own defaults, PPO-LSTM-MiniGrid "
            "with rl-starter-files' (PPOLSTMMiniGridConfig)."
        ),
        "",
        f"EnvRunners: {'each algorithm' + chr(39) + 's default' if args.env_runners is None else args.env_runners}.",
        "",
        "| algorithm | env steps/s | replay ratio in the timed window | timed seconds |",
        "|---|---|---|---|",
    ]
    for name, r in results.items():
        lines.append(f"| {name} | {r['steps_per_s']:.0f} | {r['replay_ratio']:.1f} | {r['seconds']:.1f} |")
    lines += [
        "",
        (
            "The replay ratio of RLlib's built-in rows is RLlib's own trained-steps counter over sampled steps; "
            "PPO's counts every epoch and the padded steps of its LSTM sequences."
        ),
    ]
    if "SOC" in results and "DQN-LSTM" in results:
        ratio = results["SOC"]["steps_per_s"] / results["DQN-LSTM"]["steps_per_s"]
        lines += ["", f"SOC / DQN-LSTM throughput ratio at equal replay ratio: {ratio:.2f}"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
