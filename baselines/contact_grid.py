"""The contact-flicker grid: does the tool–workpiece contact ever drop for single physics steps under load?

Runs the torque-split expert on fpgym/PumaPolish-v0 over paths × forces × friction × durations and reports, per
cell, the contact drops of one or two 0.1 ms physics steps (flicker), the longest drop, real lifts (longer drops)
and the force-error RMS; read from MuJoCo's per-physics-step contact history (fpgym.eval.contact_grid).

    python baselines/contact_grid.py [--forces 30 60 100 150] [--set solimp="(0.7, 0.95, 0.001)"] [--markdown F]
"""

from __future__ import annotations

import argparse
import sys
import time

from fpgym.eval.contact_grid import grid, markdown
from fpgym.registration import command_line_kwargs
from fpgym.tools.outputs import prepare, wrote


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--paths", nargs="+", default=["line", "circle"])
    parser.add_argument("--forces", nargs="+", type=float, default=[30.0, 60.0, 100.0, 150.0])
    parser.add_argument("--frictions", nargs="+", type=float, default=[0.05, 0.12, 0.3])
    parser.add_argument("--durations", nargs="+", type=float, default=[2.0, 4.0, 6.0])
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="more env kwargs (Python literals)")
    parser.add_argument("--markdown", help="write the table here too")
    args = parser.parse_args(argv)
    try:
        kwargs = command_line_kwargs(args.set, ["fpgym/PumaPolish-v0"])
    except ValueError as e:
        parser.error(str(e))
    rows, t0 = [], time.perf_counter()
    for row in grid(args.paths, args.forces, args.frictions, args.durations, **kwargs):
        rows.append(row)
        print(
            f"{row['path']} {row['force_n']:g} N ζ {row['friction']:g} {row['duration_s']:g} s: "
            f"{row['flicker']} single-step drops, {row['lifts']} lifts",
            file=sys.stderr,
            flush=True,
        )
    table = markdown(rows)
    print(table)
    cells = len(rows)
    flicker = sum(r["flicker"] > 0 for r in rows)
    lifted = sum(r["lifts"] > 0 for r in rows)
    print(
        f"\n{cells} cells in {time.perf_counter() - t0:.0f} s: {flicker} with single-step drops, {lifted} with lifts "
        f"(> 2 physics steps){' ' + str(kwargs) if kwargs else ''}"
    )
    if args.markdown:
        with open(prepare(args.markdown), "w", encoding="utf-8") as f:
            f.write(table + "\n")
        wrote(args.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
