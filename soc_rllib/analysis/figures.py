"""The option-analysis figures (thesis Fig. 5-5), drawn with matplotlib's Agg backend.

Each function returns a ``matplotlib.figure.Figure`` with an Agg canvas (no
pyplot, no display, and the process's matplotlib backend is left alone); option
``o`` has the same colour, :func:`categorical_color`, in every figure.
"""

from __future__ import annotations

import itertools
import textwrap
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from soc_rllib.analysis.rollout import SUBTASKS, TILE_SIZE, Rollout

ACTIVE_MARK_COLOR = "red"
SUBTASK_SHADES = ("#ffffff", "#fff2b3", "#d9f2d9")  # before key, key held, door open
MAX_ANNOTATED_CALLS = 14


def categorical_color(index: int):
    """Colour ``index`` of 20 distinct ones: tab10's, then tab20's light shades of them (repeating after 20).

    An item keeps its colour however many are drawn: an option in every option
    figure, an algorithm in every report figure.
    """
    if index % 20 < 10:
        return matplotlib.colormaps["tab10"](index % 10)
    return matplotlib.colormaps["tab20"](2 * (index % 10) + 1)


def agg_figure(**kwargs) -> Figure:
    """A ``Figure`` (constrained layout unless ``layout`` says otherwise) drawn by an Agg canvas of its own."""
    fig = Figure(**{"layout": "constrained", **kwargs})
    FigureCanvasAgg(fig)
    return fig


def option_handles(num_options: int) -> list[Patch]:
    return [Patch(color=categorical_color(o), label=f"option {o}") for o in range(num_options)]


# ---------------------------------------------------------------- option trajectory


def _draw_path(ax, rollout: Rollout, index: int, segments: list[dict[str, Any]], num_options: int) -> None:
    steps = rollout.episode_slice(index)
    cells = np.vstack([rollout.agent_pos[steps], np.asarray(rollout.final_pos[index])[None]]).astype(float)
    options = rollout.option[steps]
    # Offset each option's line inside the cell, so that paths of different options stay apart.
    offsets = (options - (num_options - 1) / 2) * (0.5 / max(num_options, 1))
    start = (cells[:-1] + 0.5 + offsets[:, None]) * TILE_SIZE
    stop = (cells[1:] + 0.5 + offsets[:, None]) * TILE_SIZE
    moved = (cells[1:] != cells[:-1]).any(axis=1)
    lines = np.stack([start, stop], axis=1)[moved]
    colors = [categorical_color(int(o)) for o in options[moved]]
    ax.add_collection(LineCollection(lines, colors=colors, linewidths=3, alpha=0.9, zorder=3))
    annotate = len(segments) <= MAX_ANNOTATED_CALLS
    for segment in segments:
        x, y = (cells[segment["start"]] + 0.5 + offsets[segment["start"]]) * TILE_SIZE
        ax.plot(x, y, "o", color=categorical_color(segment["option"]), markeredgecolor="white", markersize=8, zorder=4)
        if annotate:
            ax.annotate(
                str(segment["start"]),
                (x, y),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=7,
                color="white",
                fontweight="bold",
                zorder=5,
                bbox={"boxstyle": "round,pad=0.1", "fc": categorical_color(segment["option"]), "alpha": 0.8, "lw": 0},
            )
    end_x, end_y = (cells[-1] + 0.5) * TILE_SIZE
    ax.plot(end_x, end_y, "X", color="black", markeredgecolor="white", markersize=11, zorder=4)


def _draw_timeline(ax, rollout: Rollout, index: int, segments: list[dict[str, Any]], num_options: int) -> None:
    steps = rollout.episode_slice(index)
    length = steps.stop - steps.start
    subtask = rollout.subtask[steps]
    if (subtask >= 0).any():
        change = np.flatnonzero(np.diff(subtask)) + 1
        bounds = np.concatenate([[0], change, [length]])
        for left, right in itertools.pairwise(bounds):
            ax.axvspan(left - 0.5, right - 0.5, color=SUBTASK_SHADES[subtask[left]], zorder=0)
    for segment in segments:
        ax.broken_barh(
            [(segment["start"] - 0.5, segment["length"])],
            (segment["option"] - 0.4, 0.8),
            facecolors=categorical_color(segment["option"]),
            edgecolors="black",
            linewidth=0.5,
            zorder=2,
        )
    # Beta firings: a tick on top of the lane of the option that ended (the one in use before).
    fired = np.flatnonzero(rollout.beta_fired[steps])
    ended = rollout.option[steps][np.maximum(fired - 1, 0)]
    ax.plot(fired - 0.5, ended + 0.45, linestyle="", marker="v", color="black", markersize=3, zorder=3)
    ax.set_xlim(-0.5, length - 0.5)
    ax.set_ylim(-0.5, num_options - 0.4)
    ax.set_yticks(range(num_options))
    ax.set_xlabel("step")
    ax.set_ylabel("option")


def trajectory_figure(
    rollout: Rollout, segments: list[list[dict[str, Any]]], num_options: int, env_name: str, max_episodes: int = 3
) -> Figure:
    """Per episode: the first rendered frame with the agent's path in the colour of the option in
    use (a dot and its step where each option call starts, X where the episode ends), and below it
    the option timeline (bars from the step each call starts to the step it ends; dotted: beta fired)."""
    frames = rollout.frames if rollout.agent_pos is not None else []
    shown = min(rollout.num_episodes, max_episodes)
    rows = 2 if frames else 1
    fig = agg_figure(figsize=(4.6 * shown, 6.4 if frames else 2.8))
    grid = fig.add_gridspec(rows, shown, height_ratios=[4, 1.4] if frames else [1])
    for index in range(shown):
        title = (
            f"episode {index}: {len(segments[index])} option calls, {steps_of(rollout, index)} steps, "
            f"return {rollout.episode_return[index]:.2f}"
        )
        if frames and index < len(frames):
            ax = fig.add_subplot(grid[0, index])
            ax.imshow(frames[index])
            _draw_path(ax, rollout, index, segments[index], num_options)
            width, height = rollout.grid_size
            ax.set_xticks((np.arange(width) + 0.5) * TILE_SIZE, range(width), fontsize=7)
            ax.set_yticks((np.arange(height) + 0.5) * TILE_SIZE, range(height), fontsize=7)
            ax.set_xlabel("x (cell)")
            ax.set_ylabel("y (cell)")
            ax.set_title(textwrap.fill(title, 64), fontsize=9)
            timeline = fig.add_subplot(grid[1, index])
        else:
            timeline = fig.add_subplot(grid[0, index])
            timeline.set_title(textwrap.fill(title, 64), fontsize=9)
        _draw_timeline(timeline, rollout, index, segments[index], num_options)
    handles: list[Any] = option_handles(num_options)
    if frames:
        handles += [
            Line2D([], [], marker="o", color="grey", linestyle="", label="option call starts (step)"),
            Line2D([], [], marker="X", color="black", linestyle="", markersize=9, label="episode ends"),
        ]
    handles.append(Line2D([], [], color="black", linestyle="", marker="v", markersize=5, label="beta fired"))
    if (rollout.subtask >= 0).any():
        handles += [
            Patch(facecolor=shade, edgecolor="grey", label=name.replace("_", " "))
            for shade, name in zip(SUBTASK_SHADES, SUBTASKS)
        ]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 6), fontsize=8)
    fig.suptitle(f"Option trajectory in {env_name}: the agent's path coloured by the option in use")
    return fig


def steps_of(rollout: Rollout, index: int) -> int:
    steps = rollout.episode_slice(index)
    return steps.stop - steps.start


# ---------------------------------------------------------------- mechanism selection


def mechanism_selection_figure(scores: np.ndarray, active: np.ndarray) -> Figure:
    """Heatmap of softmax(W^P) (options x mechanisms); the top-k active mechanisms are outlined.

    Each outline is a ``Rectangle`` with ``gid`` ``"active:{option}:{mechanism}"``.
    """
    scores, active = np.asarray(scores, dtype=float), np.asarray(active, dtype=bool)
    num_options, num_mechanisms = scores.shape
    top_k = int(active.sum(axis=1).max())
    fig = agg_figure(figsize=(1.3 * num_mechanisms + 3.2, 0.8 * num_options + 2.2))
    ax = fig.add_subplot()
    image = ax.imshow(scores, cmap="viridis", vmin=0.0, vmax=max(float(scores.max()), 1e-9), aspect="auto")
    for o in range(num_options):
        for k in range(num_mechanisms):
            value = scores[o, k]
            color = "black" if value > 0.6 * scores.max() else "white"
            ax.text(k, o, f"{value:.2f}", ha="center", va="center", color=color, fontsize=9)
            if active[o, k]:
                ax.add_patch(
                    Rectangle(
                        (k - 0.45, o - 0.45),
                        0.9,
                        0.9,
                        fill=False,
                        edgecolor=ACTIVE_MARK_COLOR,
                        linewidth=2.5,
                        gid=f"active:{o}:{k}",
                    )
                )
    ax.set_xticks(range(num_mechanisms), [f"M{k}" for k in range(num_mechanisms)])
    ax.set_yticks(range(num_options), [f"option {o}" for o in range(num_options)])
    for o, label in enumerate(ax.get_yticklabels()):
        label.set_color(categorical_color(o))
        label.set_fontweight("bold")
    ax.set_xlabel("independent mechanism")
    ax.set_ylabel("option")
    fig.colorbar(image, ax=ax, label="softmax(W^P) score")
    ax.legend(
        handles=[Patch(fill=False, edgecolor=ACTIVE_MARK_COLOR, linewidth=2.5, label=f"active (top-{top_k})")],
        loc="upper left",
        bbox_to_anchor=(0.0, -0.18),
        fontsize=8,
        frameon=False,
    )
    ax.set_title("Mechanism selection per option")
    return fig


# ---------------------------------------------------------------- option correlation


def correlation_figure(matrix: list[list[float | None]], measure: str) -> Figure:
    """The options' correlation matrix, the measure written under the title."""
    values = np.array([[np.nan if v is None else v for v in row] for row in matrix], dtype=float)
    num_options = len(values)
    fig = agg_figure(figsize=(1.1 * num_options + 3.4, 1.0 * num_options + 2.4))
    ax = fig.add_subplot()
    image = ax.imshow(values, cmap="coolwarm", vmin=-1.0, vmax=1.0)
    for i in range(num_options):
        for j in range(num_options):
            text = "n/a" if np.isnan(values[i, j]) else f"{values[i, j]:.2f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=10)
    labels = [f"option {o}" for o in range(num_options)]
    ax.set_xticks(range(num_options), labels)
    ax.set_yticks(range(num_options), labels)
    for axis_labels in (ax.get_xticklabels(), ax.get_yticklabels()):
        for o, label in enumerate(axis_labels):
            label.set_color(categorical_color(o))
            label.set_fontweight("bold")
    ax.set_xlabel("option")
    ax.set_ylabel("option")
    fig.colorbar(image, ax=ax, label="correlation")
    ax.set_title("Option correlation\n" + textwrap.fill(measure, 52), fontsize=9)
    return fig


# ---------------------------------------------------------------- statistics


def statistics_figure(stats: dict[str, Any], num_options: int) -> Figure:
    """Usage, duration distribution, termination rate and (DoorKey) sub-tasks per option."""
    fig = agg_figure(figsize=(11, 7.5))
    axes = fig.subplots(2, 2)
    colors = [categorical_color(o) for o in range(num_options)]
    labels = [f"option {o}" for o in range(num_options)]
    per_option = stats["per_option"]

    ax = axes[0, 0]
    ax.bar(labels, stats["usage"], color=colors)
    ax.set_ylim(0, 1)
    ax.set_ylabel("fraction of steps")
    ax.set_title(f"Usage ({stats['num_steps']} steps, {stats['num_episodes']} episodes)")

    ax = axes[0, 1]
    longest = max((p["duration"]["max"] or 0) for p in per_option)
    bins = np.arange(1, longest + 2) - 0.5 if longest else np.arange(3) - 0.5
    lengths = [
        np.repeat([int(k) for k in p["duration"]["histogram"]], list(p["duration"]["histogram"].values()))
        for p in per_option
    ]
    ax.hist(lengths, bins=bins, color=colors, label=labels, histtype="bar", stacked=False)
    ax.set_xlabel("duration of an option call (steps)")
    ax.set_ylabel("number of calls")
    ax.set_title(f"Duration: mean {stats['mean_duration_steps']:.2f} steps over {stats['duration']['num_calls']} calls")
    ax.legend(fontsize=8)

    ax = axes[1, 0]
    rates = [np.nan if p["termination_rate"] is None else p["termination_rate"] for p in per_option]
    ax.bar(labels, rates, color=colors)
    ax.axhline(stats["termination_rate"], color="black", linestyle="--", label="all steps")
    ax.set_ylim(0, 1)
    ax.set_ylabel("beta firings per step of the option")
    ax.set_title(f"Termination rate (overall {stats['termination_rate']:.2f} per step)")
    ax.legend(fontsize=8)

    ax = axes[1, 1]
    subtasks = stats.get("subtasks")
    if subtasks is None:
        means = [np.nan if p["duration"]["mean"] is None else p["duration"]["mean"] for p in per_option]
        stds = [0.0 if p["duration"]["std"] is None else p["duration"]["std"] for p in per_option]
        ax.bar(labels, means, yerr=stds, color=colors, capsize=4)
        ax.set_ylabel("mean duration (steps), +- std")
        ax.set_title("Mean duration per option (sub-tasks: DoorKey only)")
    else:
        fractions = np.asarray(subtasks["fraction_of_option_steps"])
        width = 0.8 / num_options
        x = np.arange(len(subtasks["names"]))
        for o in range(num_options):
            ax.bar(x + (o - (num_options - 1) / 2) * width, fractions[o], width, color=colors[o], label=labels[o])
        ax.set_xticks(x, [name.replace("_", " ") for name in subtasks["names"]])
        ax.set_ylim(0, 1)
        ax.set_xlabel("DoorKey sub-task")
        ax.set_ylabel("fraction of the option's steps")
        ax.set_title("Sub-task each option is active in")
        ax.legend(fontsize=8)
    fig.suptitle("Option statistics")
    return fig


# ---------------------------------------------------------------- input saliency


def saliency_figure(saliency: dict[str, Any], num_options: int) -> Figure:
    """Per part of the observation: its share of the policy's input gradient, all steps and per option."""
    fig = agg_figure(figsize=(9, 4.5))
    axes = fig.subplots(1, 2)
    names = saliency["groups"]
    rows = [("all steps", saliency["all_steps"], "black")] + [
        (f"option {o}", s, categorical_color(o)) for o, s in enumerate(saliency["per_option"]) if s is not None
    ]
    width = 0.8 / len(rows)
    x = np.arange(len(names))
    for ax, key, label in (
        (axes[0], "share", "share of the gradient mass"),
        (axes[1], "per_feature", "per feature, relative to the mean feature"),
    ):
        for r, (row_label, summary, color) in enumerate(rows):
            values = [summary[key][n] for n in names]
            ax.bar(x + (r - (len(rows) - 1) / 2) * width, values, width, color=color, label=row_label)
        ticks = [f"{n.replace('_', ' ')}\n({saliency['features_per_group'][n]})" for n in names]
        ax.set_xticks(x, ticks, fontsize=8)
        ax.set_ylabel(label)
    axes[0].set_ylim(0, 1)
    axes[1].axhline(1.0, color="grey", linestyle="--", linewidth=0.8)
    axes[0].legend(fontsize=8)
    fig.suptitle("What the intra-option policy reads: E_a |d log pi(a|s, option) / d x| (features per part)")
    return fig


def token_reading_figure(reading: dict[str, Any]) -> Figure:
    """Per option, the share of its reading on each part of the observation (``token_reading``)."""
    names = reading["parts"]
    rows = [(int(o), summary) for o, summary in reading["per_option"].items() if summary is not None]
    fig = agg_figure(figsize=(max(6, 0.7 * len(names) + 2), 4))
    ax = fig.subplots()
    width = 0.8 / max(len(rows), 1)
    x = np.arange(len(names))
    for r, (option, summary) in enumerate(rows):
        values = [summary[name] for name in names]
        ax.bar(
            x + (r - (len(rows) - 1) / 2) * width,
            values,
            width,
            color=categorical_color(option),
            label=f"option {option}",
        )
    ax.set_xticks(x, [name.replace("_", " ") for name in names], fontsize=8, rotation=30)
    ax.set_ylabel("share of the option's attention")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    fig.suptitle("What each option reads: its active mechanisms' attention over the tokens, by part")
    fig.tight_layout()
    return fig
