"""The peer row of the speed benchmark: robosuite's Wipe, run by ANOTHER interpreter (``python -m fpgym.tools.speed
--peer-python PATH``), since robosuite 1.5 needs MuJoCo 3 and fpgym MuJoCo 4.

This file imports nothing of fpgym: the benchmark runs it by path with the peer's interpreter, which needs only
``robosuite`` (``python -m venv peer && peer/bin/pip install robosuite==1.5.2``). It builds Wipe with a Panda
under robosuite's default composite controller (operational-space control of the arm, 20 Hz policy rate, 2 ms
physics), no rendering and no camera observations, and steps it with the zero action — the operational-space
controller holding the arm, computed at every physics step, as a classical controller in the loop — over
``--steps`` policy steps after a reset, timed in process CPU time, best of ``--repeats``. It prints one JSON
line: the real-time factor (simulated s per CPU s) and the versions.

    peer/bin/python fpgym/tools/peer_robosuite.py [--steps 200] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import logging
import time


def main() -> None:
    """Command-line entry point (prints the JSON line)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200, help="policy steps per timed run (20 Hz: 10 s)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    import mujoco
    import numpy as np
    import robosuite as suite

    env = suite.make(
        "Wipe",
        robots="Panda",
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        reward_shaping=True,
        hard_reset=False,
    )
    low, _ = env.action_spec
    zero = np.zeros_like(low)
    best = 0.0
    steps = 0
    for _ in range(args.repeats):
        env.reset()
        t0 = time.process_time()
        steps = 0
        for _ in range(args.steps):
            _, _, done, _ = env.step(zero)
            steps += 1
            if done:
                break
        best = max(best, steps / env.control_freq / (time.process_time() - t0))
    print(
        json.dumps(
            {
                "env": "robosuite Wipe (Panda, OSC, zero action)",
                "rtf": best,
                "steps": steps,
                "control_hz": float(env.control_freq),
                "timestep_s": float(env.sim.model.opt.timestep),
                "robosuite": suite.__version__,
                "mujoco": mujoco.__version__,
            }
        )
    )


if __name__ == "__main__":
    main()
