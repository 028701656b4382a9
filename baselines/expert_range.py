"""Does each expert hold over the range it is meant for? (fpgym.eval.expert_range)

The torque-split expert on fpgym/PumaPolish-v0 over lines and circles × 30–150 N × ζ 0.05–0.3 × 4–12 s, and the
IRB140 expert on its three ids at the corners of the train randomisation level; a cell holds when no contact is
lost and the force-error RMS is within 10 % of the target (and the episode succeeds).

    python baselines/expert_range.py [--skip-puma] [--skip-irb140] [--seeds 3]
"""

from __future__ import annotations

import argparse
import sys
import time

import fpgym
from fpgym.eval.contact_grid import markdown
from fpgym.eval.expert_range import irb140_grid, markdown_irb140, puma_grid
from fpgym.eval.runner import interface_kind


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--skip-puma", action="store_true")
    parser.add_argument("--skip-irb140", action="store_true")
    parser.add_argument("--seeds", type=int, default=3, help="IRB140: seeds per corner")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    if not args.skip_puma:
        rows = []
        for row in puma_grid():
            rows.append(row)
            print(
                f"{row['path']} {row['force_n']:g} N ζ {row['friction']:g} {row['duration_s']:g} s: "
                f"{'holds' if row['holds'] else 'FAILS'}",
                file=sys.stderr,
                flush=True,
            )
        print(markdown(rows))
        print(f"\nPUMA torque-split expert: {sum(r['holds'] for r in rows)}/{len(rows)} cells hold\n")
    if not args.skip_irb140:
        ids = [e for e in fpgym.registered_ids() if interface_kind(e) == "link"]  # the IRB140 ids
        rows = list(irb140_grid(ids, range(args.seeds)))
        print(markdown_irb140(rows))
        print(f"\nIRB140 expert: {sum(r['holds'] for r in rows)}/{len(rows)} episodes hold")
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
