"""Reproduce the IRB140 thesis' two experiments (``docs/position_force.md``, "Experiments").

* Force experiment, fpgym/Irb140Polish-v0: approach an unknown compliant surface at 15 mm/s average, detect
  contact, stabilise at 1.5 N, then move along y holding it. Per seed: contact time, impact peak, time to
  stabilise, the Task-phase force error (mean/RMS/max), the state-machine timeline; a figure like Fig. 4.
* Moment experiment, fpgym/Irb140Insert-v0 (turned into a peg-in-hole task): contact, regulate the moment about
  y_e with orientation accommodation, insert. Per seed: hole tilt, contact time, peak force and moment, the
  moment after contact (mean/RMS/max), inserted depth, the timeline — with the moment law on and off; a figure
  like Fig. 6 (moment, force, joint 5 target).

    python baselines/reproduce_irb140_thesis.py [--seeds 3] [--ablation-seeds 20] [--out results/irb140_thesis]

The moment ablation runs the insertion with and without the moment law over ``--ablation-seeds`` seeds and
reports the success rate and how often the contact threshold was crossed (the state machine left APPROACH).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import gymnasium as gym
import numpy as np

import fpgym
from fpgym.controllers.position_force import ContactState
from fpgym.extras import require_or_exit
from fpgym.tools.outputs import RESULTS, wrote
from fpgym.tools.plots import errors_figure
from fpgym.wrappers import Scorecard


def run(seed: int) -> tuple[dict, dict]:
    """One episode of the expert; returns the figures and the traces."""
    env = gym.make("fpgym/Irb140Polish-v0")
    base = env.unwrapped
    expert = fpgym.make_expert(env)
    obs, reset_info = env.reset(seed=seed)
    rows = []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        rows.append(
            (
                info["time_s"],
                info["force_n"],
                obs[8],
                base.plant.tcp_position()[2],
                info["progress_m"],
                expert.state.name,
            )
        )
        if terminated or truncated:
            break
    t, force, measured, z, progress = (np.array([r[k] for r in rows]) for k in range(5))
    states = [r[5] for r in rows]
    timeline = [(round(tt, 2), s.name) for tt, s in expert.fsm.history]
    t_contact = next(tt for tt, s in expert.fsm.history if s is ContactState.FORCE_STAB)
    t_task = next((tt for tt, s in expert.fsm.history if s is ContactState.TASK), np.nan)
    task = np.array([s == "TASK" for s in states])
    err = force[task] - base.task.force_n
    figures = {
        "seed": seed,
        "surface_offset_mm": 1e3 * reset_info["randomization"]["surface_offset_m"],
        "contact_time_s": t_contact,
        "impact_peak_n": float(force[t < t_task].max()) if np.isfinite(t_task) else float(force.max()),
        "time_to_stabilise_s": t_task - t_contact,
        "task_force_err_mean_n": float(err.mean()),
        "task_force_err_rms_n": float(np.sqrt(np.mean(err**2))),
        "task_force_err_max_n": float(np.abs(err).max()),
        "progress_mm": 1e3 * float(progress[-1]),
        "timeline": timeline,
        "completed": bool(terminated),
    }
    speed = np.gradient(progress, t)
    return figures, {"t": t, "force": force, "measured": measured, "z": z, "speed": speed}


def run_insert(seed: int, moment_law: bool = True) -> tuple[dict, dict]:
    """One insertion episode of the expert (optionally without the moment law)."""
    from fpgym.controllers.position_force import MomentLaw

    env = Scorecard(gym.make("fpgym/Irb140Insert-v0"))
    options = {} if moment_law else {"moment_law": MomentLaw(kp=0.0, ki=0.0, dt=env.unwrapped.control_dt)}
    expert = fpgym.make_expert(env, **options)
    obs, reset_info = env.reset(seed=seed)
    rows = []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        rows.append((info["time_s"], info["force_n"], info["moment_err_nm"], obs[4], info["insert_depth_m"]))
        if terminated or truncated:
            break
    t, force, moment, q5, depth = (np.array([r[k] for r in rows]) for k in range(5))
    contact = force > 0
    t_contact = float(t[contact][0]) if contact.any() else np.nan
    after = t >= t_contact if contact.any() else np.zeros_like(t, dtype=bool)
    figures = {
        "seed": seed,
        "moment_law": moment_law,
        "hole_tilt_deg": reset_info["randomization"]["hole_tilt_deg"],
        "contact_time_s": t_contact,
        "peak_force_n": float(force.max()),
        "moment_mean_nm": float(moment[after].mean()) if after.any() else np.nan,
        "moment_rms_nm": float(np.sqrt(np.mean(moment[after] ** 2))) if after.any() else np.nan,
        "moment_max_nm": float(np.abs(moment).max()),
        "depth_mm": 1e3 * float(depth[-1]),
        "success": bool(info["scorecard"]["success"]),
        "timeline": [(round(tt, 2), s.name) for tt, s in expert.fsm.history],
    }
    return figures, {"t": t, "force": force, "moment": moment, "q5": q5}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--ablation-seeds", type=int, default=20, help="insertion with/without the moment law")
    parser.add_argument("--out", default=os.path.join(RESULTS, "irb140_thesis"))
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    if not args.no_plots:  # before the episodes run
        require_or_exit("reproduce_irb140_thesis.py", "viz", "matplotlib", what="the plots (--no-plots skips them)")
    results, first = [], None
    print(
        "| seed | surface [mm] | contact [s] | impact peak [N] | stabilise [s] | Task F err mean / RMS / max [N] "
        "| travelled [mm] | timeline |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for seed in range(args.seeds):
        figures, traces = run(seed)
        first = first or {**traces, "timeline": figures["timeline"]}
        results.append(figures)
        print(
            f"| {seed} | {figures['surface_offset_mm']:+.2f} | {figures['contact_time_s']:.2f} | "
            f"{figures['impact_peak_n']:.2f} | {figures['time_to_stabilise_s']:.2f} | "
            f"{figures['task_force_err_mean_n']:+.3f} / {figures['task_force_err_rms_n']:.3f} / "
            f"{figures['task_force_err_max_n']:.3f} | {figures['progress_mm']:.1f} | "
            + " → ".join(f"{name} {tt}" for tt, name in figures["timeline"])
            + " |"
        )
    print(
        "\nthesis [TH]: contact at ≈ 6.93 s (approach from further away), peak at 7.17 s ignored, FS until 10.5 s, "
        "task from 11.4 s; 1.5 N held while moving along y"
    )
    print("\nmoment experiment (fpgym/Irb140Insert-v0): peg-in-hole, the hole's tilt about y unknown\n")
    print(
        "| seed | moment law | tilt [deg] | contact [s] | peak F [N] | μ_y after contact mean / RMS / max [N·m] "
        "| depth [mm] | success | timeline |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    inserts, first_insert = [], None
    for seed in range(args.seeds):
        for law in (True, False):
            figures, traces = run_insert(seed, law)
            if law and first_insert is None:
                first_insert = {**traces, "timeline": figures["timeline"]}
            inserts.append(figures)
            print(
                f"| {seed} | {'on' if law else 'off'} | {figures['hole_tilt_deg']:+.2f} | "
                f"{figures['contact_time_s']:.2f} | "
                f"{figures['peak_force_n']:.2f} | {figures['moment_mean_nm']:+.3f} / {figures['moment_rms_nm']:.3f} / "
                f"{figures['moment_max_nm']:.3f} | {figures['depth_mm']:.1f} | {figures['success']} | "
                + " → ".join(f"{name} {tt}" for tt, name in figures["timeline"])
                + " |"
            )
    ablation = {}
    if args.ablation_seeds > 0:
        print(f"\nmoment-law ablation (fpgym/Irb140Insert-v0, seeds 0–{args.ablation_seeds - 1}):\n")
        print("| moment law | inserted | contact threshold crossed |\n|---|---|---|")
        for law in (True, False):
            runs = [run_insert(seed, law)[0] for seed in range(args.ablation_seeds)]
            inserted = sum(r["success"] for r in runs)
            crossed = sum(len(r["timeline"]) > 1 for r in runs)
            ablation["on" if law else "off"] = {"inserted": inserted, "crossed": crossed, "seeds": len(runs)}
            print(f"| {'on' if law else 'off'} | {inserted}/{len(runs)} | {crossed}/{len(runs)} |")
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "results.json")
    with open(path, "w", encoding="utf-8") as f:
        json.dump({"force_experiment": results, "moment_experiment": inserts, "moment_ablation": ablation}, f, indent=2)
    print()
    wrote(path)
    if not args.no_plots and first is not None:
        path = errors_figure(
            [
                (
                    first["t"],
                    np.stack([first["force"], first["measured"]], axis=1),
                    "force along the tool [N]",
                    ["true", "wrist sensor"],
                ),
                (first["t"], first["z"], "probe height [m]"),
                (first["t"], 1e3 * first["speed"], "speed along y [mm/s]"),
            ],
            os.path.join(args.out, "fig4_force_experiment.png"),
            "fpgym/Irb140Polish-v0, position-based PI force control, seed 0 (dotted: the state machine)",
            phases=first["timeline"],
        )
        wrote(path)
        path = errors_figure(
            [
                (first_insert["t"], first_insert["moment"], "μ_y (true) [N·m]"),
                (first_insert["t"], first_insert["force"], "axial force (true) [N]"),
                (first_insert["t"], np.degrees(first_insert["q5"]), "joint 5 target [deg]"),
            ],
            os.path.join(args.out, "fig6_moment_experiment.png"),
            "fpgym/Irb140Insert-v0, PI moment law with quaternion accommodation, seed 0 (dotted: the state machine)",
            phases=first_insert["timeline"],
        )
        wrote(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
