"""The speed benchmark suite over every registered id (see ``fpgym/tools/speed.py``; same as
``python -m fpgym.tools.speed``).

    python baselines/benchmark.py                                     # every id, defaults
    python baselines/benchmark.py --set timestep=0.0002 --set-for Puma --markdown bench.md
"""

import sys

from fpgym.tools.speed import main

if __name__ == "__main__":
    sys.exit(main())
