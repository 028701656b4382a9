"""PNG figures of episodes, as in the papers' figures (matplotlib, extra ``viz``; imported lazily)."""

from __future__ import annotations

from typing import Any

import numpy as np


def _pyplot() -> Any:
    from fpgym.extras import require

    require("viz", "matplotlib", what="a PNG figure")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str) -> str:
    """Lays the figure out, writes it to ``path`` (120 dpi), closes it and returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def joint_series_figure(t: np.ndarray, values: np.ndarray, ylabel: str, path: str, title: str = "") -> str:
    """One line per joint over time (e.g. desired joint angles, joint errors); returns ``path``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for j in range(values.shape[1]):
        ax.plot(t, values[:, j], label=f"joint {j + 1}", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=7)
    return _save(fig, path)


def phase_changes(t: np.ndarray, phases: np.ndarray) -> list[tuple[float, str]]:
    """``(time, phase)`` at the start of every phase of an episode (the first included)."""
    out: list[tuple[float, str]] = []
    for tk, ph in zip(t, phases):
        if not out or out[-1][1] != ph:
            out.append((float(tk), str(ph)))
    return out


Panel = tuple[np.ndarray, np.ndarray, str] | tuple[np.ndarray, np.ndarray, str, list[str]]


def errors_figure(
    panels: list[Panel], path: str, title: str = "", phases: list[tuple[float, str]] | None = None
) -> str:
    """Stacked time series sharing the time axis: ``panels`` = [(t, y, ylabel[, line labels]), ...] (a 2-D ``y``
    draws one line per column: give its labels, or they are numbered), with the task's phase changes as
    labelled vertical lines; returns ``path``."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.3 * len(panels)), sharex=True, squeeze=False)
    for n, (ax, panel) in enumerate(zip(axes[:, 0], panels)):
        t, y, label = panel[0], np.asarray(panel[1]), panel[2]
        names = panel[3] if len(panel) > 3 else None  # type: ignore[misc]
        if y.ndim == 2:
            names = names or [f"{j + 1}" for j in range(y.shape[1])]
            for j in range(y.shape[1]):
                ax.plot(t, y[:, j], lw=1, label=names[j])
            ax.legend(ncol=min(6, y.shape[1]), fontsize=7, loc="best")
        else:
            ax.plot(t, y, lw=1)
        for tk, ph in phases or ():
            ax.axvline(tk, color="0.5", lw=0.8, ls=":")
            if n == 0:
                ax.annotate(
                    ph,
                    (tk, 1.0),
                    xycoords=("data", "axes fraction"),
                    fontsize=7,
                    rotation=90,
                    va="top",
                    ha="right",
                    color="0.35",
                )
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def episode_figure(traces: dict[str, np.ndarray], path: str, title: str = "") -> str:
    """Position error, the normal force against its target, the force error and the joint errors of one
    episode, with its phases marked."""
    t = traces["time_s"]
    joints = [f"joint {j + 1}" for j in range(np.asarray(traces["joint_err_deg"]).shape[1])]
    phases = phase_changes(t, traces["phase"]) if "phase" in traces else None
    return errors_figure(
        [
            (t, traces["pos_err_m"], "e1 (task frame) [m]"),
            (t, np.stack([traces["force_n"], traces["force_d_n"]], axis=1), "force [N]", ["F (true)", "F_d"]),
            (t, traces["force_err_n"], "e3 = F − F_d [N]"),
            (t, traces["joint_err_deg"], "joint error [deg]", joints),
        ],
        path,
        title,
        phases,
    )


def learning_curves_figure(
    curves: dict[str, list[dict[str, float]]],
    path: str,
    expert: float | None = None,
    key: str = "force_err_rms_n",
    ylabel: str = "e3 RMS of the training episodes [N]",
    title: str = "",
    xlabel: str = "policy steps",
) -> str:
    """Learning curves: per label (a method), one line per training run (its ``learning_curve.csv`` rows), the
    expert's level as a dashed line; returns ``path``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, runs) in enumerate(curves.items()):
        for j, rows in enumerate(runs):
            x = [r["timesteps"] for r in rows]
            y = [r[key] for r in rows]
            ax.plot(x, y, color=colors[k % len(colors)], lw=1.2, alpha=0.85, label=label if j == 0 else None)
    if expert is not None:
        ax.axhline(expert, color="k", ls="--", lw=1, label="expert alone")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, path)


def validation_curves_figure(
    curves: dict[str, list[list[dict[str, float]]]],
    path: str,
    title: str = "",
    xlabel: str = "policy steps (warm-ups included)",
) -> str:
    """Learning curves on validation episodes (``learning_curve.csv`` rows of :mod:`fpgym.learn.validation`): per
    label (a method, e.g. a recipe), one line per training run, e3 RMS above (log scale where it is positive) and
    success below; the first run's step-0 point (the base) dashed. Returns ``path``."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, height_ratios=(2, 1))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    positive = False
    base = None
    for k, (label, runs) in enumerate(curves.items()):
        for j, rows in enumerate(runs):
            x = [r["timesteps"] for r in rows]
            e3 = [r["force_err_rms_n"] for r in rows]
            positive |= any(np.isfinite(v) and v > 0 for v in e3)
            color = colors[k % len(colors)]
            top.plot(x, e3, color=color, lw=1.2, alpha=0.85, marker=".", label=label if j == 0 else None)
            bottom.plot(x, [r["success"] for r in rows], color=color, lw=1.2, alpha=0.85, marker=".")
            if base is None and rows:
                base = rows[0]
    if base is not None:
        if np.isfinite(base["force_err_rms_n"]) and base["force_err_rms_n"] > 0:
            top.axhline(base["force_err_rms_n"], color="k", ls="--", lw=1, label="base (step 0)")
        bottom.axhline(base["success"], color="k", ls="--", lw=1)
    if positive:
        top.set_yscale("log")
    top.set_ylabel("e3 RMS [N]")
    bottom.set_ylabel("success")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel(xlabel)
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
    top.legend(fontsize=8)
    if title:
        top.set_title(title, fontsize=9)
    return _save(fig, path)
