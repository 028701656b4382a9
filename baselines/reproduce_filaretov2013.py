"""Reproduce the PUMA simulation of Filaretov & Zuev (2013), §6, on fpgym/PumaPolish-v0.

(a) position tracking only (no contact; the paper's mode 1) and (b) simultaneous force/position control at
100 N with dry friction ζ = 0.12 (mode 2), for every variant of the torque-split expert, on two plants:

* **default** — the env as registered: the drives' Coulomb friction is MuJoCo's joint friction loss (it sticks and
  creeps at low speed; the controller models it as Mdf·tanh(ω/0.1)), the surface friction is Coulomb;
* **as published** — the paper's assumption that the drive friction is known: the plant's drive friction is the
  controller's own smooth model (``drive_friction="smooth"``); and the same with a frictionless surface (ζ = 0).

Prints a table beside the paper's figures — with the force error also *while sliding* (where the plan moves
faster than its slowest planned speed: away from the stroke ends, where dry friction sticks and reverses) — and
writes PNG plots like the paper's Figs 11–15 (desired joint angles, desired external torques, joint errors,
external-torque errors, e1/e2/e3 over time) for the default expert on the default plant.

    python baselines/reproduce_filaretov2013.py [--out results/filaretov2013] [--set control_dt=0.0005]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np

import fpgym  # noqa: F401
from fpgym.eval.runner import rollout
from fpgym.extras import require_or_exit
from fpgym.registration import command_line_kwargs
from fpgym.tools.outputs import RESULTS, wrote
from fpgym.tools.plots import errors_figure, joint_series_figure, phase_changes

ENV = "fpgym/PumaPolish-v0"
PAPER = {
    "e1_max_m": 3.2e-4,
    "e2_max_m": 2.1e-4,
    "e3_max_n": 7e-2,
    "joint_err_max_deg": 0.018,
    "torque_err_max_nm": 0.0135,
}
VARIANTS = {"ours": "expert", "lq": "expert-lq", "paper": "expert-paper"}
PLANTS = {
    "default": {},
    "as published": {"drive_friction": "smooth"},
    "as published, ζ = 0": {"drive_friction": "smooth", "friction": 0.0},
}
"""The plants: env kwargs over the defaults (``docs/plant.md``, "Drive friction")."""
GEAR = 100.0  # ri of the paper's drives: motor-side torque = joint torque / ri


def _fmt(x: float) -> str:
    return "–" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.3g}"


def sliding_mask(trace: dict, spec: Any) -> np.ndarray:
    """The scored steps at which the plan (the task ``spec``) moves faster than its slowest planned speed (its
    10th percentile)."""
    speed = np.array([np.linalg.norm(spec.sample(float(t))[1]) for t in trace["time_s"]])
    scored = np.isin(trace["phase"], ("out", "back"))
    return scored & (speed > spec.slowest_planned_speed_mps)


def run(env_kwargs: dict, plants: tuple[str, ...] = tuple(PLANTS)) -> tuple[list[dict], dict]:
    """Runs every variant in both modes on each of ``plants``; returns the table rows and the default expert's
    traces on the default plant."""
    rows, traces = [], {}
    for plant in plants:
        kwargs = {**env_kwargs, **PLANTS[plant]}
        spec = gym.make(ENV, **kwargs).unwrapped.task.spec  # the plan every variant runs on this plant
        for name, policy in VARIANTS.items():
            free, tr_free = rollout(ENV, policy, 0, {**kwargs, "contact": False}, trace=True)
            force, tr_force = rollout(ENV, policy, 0, kwargs, trace=True)
            if name == "ours" and plant == "default":
                traces = {"free": tr_free, "force": tr_force}
            sliding = sliding_mask(tr_force, spec)
            e3 = np.abs(tr_force["force_err_n"][sliding])
            tau = np.abs(tr_force["torque_err_nm"][sliding])
            rows.append(
                {
                    "plant": plant,
                    "variant": name,
                    "e1_max_m": force["pos_err_max_m"],
                    "e2_max_m": free["pos_err_free_max_m"],
                    "e3_max_n": force["force_err_max_n"],
                    "e3_rms_n": force["force_err_rms_n"],
                    "e3_max_sliding_n": float(e3.max()) if e3.size else float("nan"),
                    "force_mean_err_n": force["force_mean_err_n"],
                    "joint_err_max_deg": force["joint_err_max_deg"],  # the scorecard's, as evaluate.py reports it
                    "torque_err_max_nm": force["torque_err_max_nm"],
                    "torque_err_max_sliding_nm": float(tau.max()) if tau.size else float("nan"),
                    "contact_loss_s": force["contact_loss_s"],
                    "diverged": bool(force["diverged"] or free["diverged"]),
                }
            )
    return rows, traces


def table(rows: list[dict]) -> str:
    """Markdown table beside the paper's figures."""
    head = (
        "| plant | variant | e1 max [m] | e2 max [m] | e3 max [N] | e3 RMS [N] | e3 max sliding [N] | mean F error [N] "
        "| joint err max [deg] | ext. torque err max [N·m] joint (motor) | … sliding, joint [N·m] "
        "| contact lost [s] | diverged |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines.append(
        f"| **paper [FZ] §6** | | ≤ {PAPER['e1_max_m']:g} | ≤ {PAPER['e2_max_m']:g} | ≤ {PAPER['e3_max_n']:g} | – | – "
        f"| – | ≤ {PAPER['joint_err_max_deg']:g} | ≤ {PAPER['torque_err_max_nm']:g} (side not stated) | – | – | – |"
    )
    for r in rows:
        lines.append(
            f"| {r['plant']} | {r['variant']} | {_fmt(r['e1_max_m'])} | {_fmt(r['e2_max_m'])} | {_fmt(r['e3_max_n'])} "
            f"| {_fmt(r['e3_rms_n'])} | {_fmt(r['e3_max_sliding_n'])} | {_fmt(r['force_mean_err_n'])} "
            f"| {_fmt(r['joint_err_max_deg'])} | {_fmt(r['torque_err_max_nm'])} "
            f"({_fmt(r['torque_err_max_nm'] / GEAR)}) "
            f"| {_fmt(r['torque_err_max_sliding_nm'])} | {_fmt(r['contact_loss_s'])} | {r['diverged']} |"
        )
    return "\n".join(lines)


def plots(traces: dict, out: str) -> list[str]:
    """PNG figures like [FZ] Figs 11–15; returns their paths."""
    force, free = traces["force"], traces["free"]
    t = force["time_s"]
    paths = [
        joint_series_figure(
            t,
            np.degrees(force["obs/q_d"]),
            "desired joint angles α_d [deg]",
            os.path.join(out, "fig11_desired_joint_angles.png"),
        ),
        joint_series_figure(
            t,
            force["obs/tau_ext_d"],
            "desired joint external torques n_d [N·m]",
            os.path.join(out, "fig12_desired_external_torques.png"),
        ),
        joint_series_figure(
            t, force["joint_err_deg"], "joint errors α − α_d [deg]", os.path.join(out, "fig13_joint_errors.png")
        ),
        joint_series_figure(
            t,
            force["torque_err_nm"],
            "external-torque errors n − n_d [N·m]",
            os.path.join(out, "fig14_torque_errors.png"),
        ),
        errors_figure(
            [
                (t, force["pos_err_m"], "e1 [m]\n(along the surface)"),
                (free["time_s"], free["pos_err_m"], "e2 [m]\n(position only)"),
                (t, force["force_err_n"], "e3 [N]\n(F − F_d)"),
            ],
            os.path.join(out, "fig15_e1_e2_e3.png"),
            "fpgym/PumaPolish-v0, torque-split expert (ours), 100 N, ζ = 0.12 (dotted: the task's phases)",
            phase_changes(t, force["phase"]),
        ),
    ]
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--out", default=os.path.join(RESULTS, "filaretov2013"), help="folder for the PNG plots and results.json"
    )
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="env kwargs (Python literals)")
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    try:
        env_kwargs = command_line_kwargs(args.set, [ENV])
    except ValueError as e:
        parser.error(str(e))
    if not args.no_plots:  # before the episodes run
        require_or_exit("reproduce_filaretov2013.py", "viz", "matplotlib", what="the plots (--no-plots skips them)")
    rows, traces = run(env_kwargs)
    print(
        f"{ENV} {env_kwargs or '(defaults)'}: (a) position only, (b) 100 N with ζ = 0.12; plants: "
        + "; ".join(f"{k} {v or '(the env as registered)'}" for k, v in PLANTS.items())
        + "\n"
    )
    print(table(rows))
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "results.json")
    with open(path, "w", encoding="utf-8") as f:
        json.dump({"env_kwargs": env_kwargs, "plants": PLANTS, "paper": PAPER, "rows": rows}, f, indent=2)
    print()
    wrote(path)
    if not args.no_plots:
        for path in plots(traces, args.out):
            wrote(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
