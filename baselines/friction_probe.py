"""Is the tool–workpiece friction Coulomb? The sliding-block probe's curve and the friction along the expert's path.

(1) The probe (fpgym.plant.friction_probe): the scene's contact pair on a point mass standing for the arm's tool
(PUMA: 6 kg pressed with 100 N; IRB140: 1.5 kg with 1.5 N), dragged at constant speeds: the friction it carries
as a fraction of ζ·F_n, for the default contact and the earlier one (solreffriction 0.05 s, impratio 1), with
the speed from which each is Coulomb (within 5 %). (2) Along the default expert's episode on PumaPolish-v0: the
period-mean friction over ζ·F_n, binned by the tool's sliding speed; (3) on the same episode, per joint, the drives'
friction in the plant against the controller's model of it. Optionally a PNG of the curves.

    python baselines/friction_probe.py [--png docs/friction_probe.png] [--set impratio=1 solreffriction="(0.05, 1)"]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from fpgym.eval.contact_grid import drive_friction_mismatch, friction_along_path
from fpgym.extras import require_or_exit
from fpgym.plant.friction_probe import contact_of, coulomb_onset, friction_curve
from fpgym.plant.scene import ContactParams
from fpgym.registration import command_line_kwargs
from fpgym.tools.outputs import prepare, wrote

SPEEDS_MPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1)


def _contacts() -> dict[str, ContactParams]:
    """The surface ids' contact (PumaPolish-v0's spec file) and the earlier, creeping one."""
    import gymnasium as gym

    default = contact_of(gym.make("fpgym/PumaPolish-v0").unwrapped.model)
    return {
        "default": default,
        "earlier (solreffriction 0.05 s, impratio 1)": dataclasses.replace(
            default, solreffriction=(0.05, 1.0), impratio=1.0
        ),
    }


PROBES = {
    "PUMA (6 kg, 100 N, ζ 0.12)": dict(mass_kg=6.0, normal_force_n=100.0, friction=0.12),
    "IRB140 (1.5 kg, 1.5 N, ζ 0.1)": dict(mass_kg=1.5, normal_force_n=1.5, friction=0.1),
}


def probe_table() -> tuple[str, dict[str, list[float]]]:
    """The probe's curves as a Markdown table, and the curves by label."""
    head = "| contact | probe | " + " | ".join(f"{v * 1000:g}" for v in SPEEDS_MPS) + " | Coulomb from [mm/s] |"
    lines = [
        "Friction carried / (ζ·F_n) at a sliding speed [mm/s]:",
        "",
        head,
        "|---|---|" + "---|" * (len(SPEEDS_MPS) + 1),
    ]
    curves = {}
    for name, base in _contacts().items():
        for label, p in PROBES.items():
            contact = dataclasses.replace(base, friction=p["friction"])
            kw = dict(mass_kg=p["mass_kg"], normal_force_n=p["normal_force_n"])
            fractions = [r.coulomb_fraction for r in friction_curve(contact, SPEEDS_MPS, **kw)]
            curves[f"{name}, {label}"] = fractions
            onset = coulomb_onset(contact, **kw)
            lines.append(
                f"| {name} | {label} | " + " | ".join(f"{f:.3f}" for f in fractions) + f" | {onset * 1000:.2f} |"
            )
    return "\n".join(lines), curves


def path_table(env_kwargs: dict) -> str:
    """The friction along the default expert's PumaPolish-v0 episode, binned by sliding speed."""
    rows = friction_along_path("fpgym/PumaPolish-v0", **env_kwargs)
    lines = [
        f"Along fpgym/PumaPolish-v0's expert episode (seed 0) {env_kwargs or '(defaults)'}: |f_t| / (ζ·F_n) per "
        "control period in contact",
        "",
        "| sliding speed [mm/s] | periods | median | 5th percentile | within 5 % |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['low_mps'] * 1000:g}–{r['high_mps'] * 1000:g} | {r['periods']} | {r['median']:.3f} "
            f"| {r['p5']:.3f} | {r['within']:.1%} |"
        )
    return "\n".join(lines)


def drive_table(env_kwargs: dict) -> str:
    """Per joint: the plant's drive friction against the controller's model along the same episode."""
    m = drive_friction_mismatch("fpgym/PumaPolish-v0", **env_kwargs)
    lines = [
        "Drive friction along the same episode, per joint: MuJoCo's friction loss − the controller's "
        "Mdf·tanh(ω_d/0.1) model (joint side)",
        "",
        "| | " + " | ".join(f"joint {j + 1}" for j in range(6)) + " |",
        "|---|" + "---|" * 6,
    ]
    for key, label in (
        ("rms_nm", "difference RMS [N·m]"),
        ("max_nm", "difference max [N·m]"),
        ("max_speed", "largest motor speed [rad/s]"),
        ("slow_share", "share of steps below 0.3 rad/s"),
    ):
        lines.append(f"| {label} | " + " | ".join(f"{x:.3g}" for x in m[key]) + " |")
    return "\n".join(lines)


def plot(curves: dict[str, list[float]], path: str) -> None:
    """The probe's curves on a log speed axis (matplotlib, the viz extra)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for label, fractions in curves.items():
        ax.semilogx(np.array(SPEEDS_MPS) * 1000, fractions, "o-" if label.startswith("default") else "s--", label=label)
    ax.axvline(4.5, color="grey", lw=0.8, ls=":")
    ax.text(4.6, 0.05, "slowest planned\nspeed (PUMA)", fontsize=8, color="grey")
    ax.set_xlabel("sliding speed [mm/s]")
    ax.set_ylabel("friction / (ζ·F_n)")
    ax.set_ylim(0, 1.1)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Tool–workpiece friction vs sliding speed (fpgym.plant.friction_probe)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--png", help="write the probe's curves here")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="PumaPolish-v0 kwargs for the along-path table (Python literals)",
    )
    args = parser.parse_args(argv)
    try:
        env_kwargs = command_line_kwargs(args.set, ["fpgym/PumaPolish-v0"])
    except ValueError as e:
        parser.error(str(e))
    if args.png:  # before the probe runs
        require_or_exit("friction_probe.py", "viz", "matplotlib", what="--png")
    table, curves = probe_table()
    print(table + "\n")
    print(path_table(env_kwargs) + "\n")
    print(drive_table(env_kwargs))
    if args.png:
        plot(curves, prepare(args.png))
        wrote(args.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
