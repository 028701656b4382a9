"""Render frames of the envs and an episode plot for the README (headless: MUJOCO_GL=egl).

    MUJOCO_GL=egl python baselines/render_frames.py --out docs

Without --out the frames go to results/frames; each file written is named on a line ``wrote PATH``. It needs the viz
extra (Pillow, matplotlib): without it, one line naming the extra before anything is rendered.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402

import fpgym  # noqa: E402
from fpgym.eval.runner import rollout  # noqa: E402
from fpgym.extras import require_or_exit  # noqa: E402
from fpgym.tools.outputs import RESULTS, wrote  # noqa: E402
from fpgym.tools.plots import episode_figure  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    """Writes ``<id>_<camera>.png`` for every registered id during an expert episode (PUMA 1.5 s in, IRB140 8 s
    in: in contact, moving), and one episode plot."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--out",
        default=os.path.join(RESULTS, "frames"),
        help="folder of the PNGs (default results/frames; the README's images: --out docs)",
    )
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args(argv)
    require_or_exit("render_frames.py", "viz", "matplotlib", what="render_frames.py")  # Pillow comes with it
    from PIL import Image

    os.makedirs(args.out, exist_ok=True)
    for env_id in fpgym.registered_ids():
        for camera in ("overview", "closeup"):
            env = gym.make(env_id, render_mode="rgb_array", camera=camera, width=args.width, height=args.height)
            expert = fpgym.make_expert(env)
            obs, _ = env.reset(seed=0)
            t_frame = 1.5 if env.unwrapped.task.timed else 8.0  # in contact and moving: planned / found by the expert
            while True:
                obs, _, terminated, truncated, info = env.step(expert(obs))
                if terminated or truncated or info["time_s"] >= t_frame:
                    break
            path = os.path.join(args.out, f"{env_id.split('/')[-1]}_{camera}.png")
            Image.fromarray(env.render()).save(path)
            env.close()
            wrote(path)
    _, traces = rollout("fpgym/PumaPolish-v0", "expert", 0, trace=True)
    wrote(
        episode_figure(
            traces,
            os.path.join(args.out, "PumaPolish-v0_expert_episode.png"),
            "fpgym/PumaPolish-v0 · torque-split expert · 100 N, ζ = 0.12",
        )
    )


if __name__ == "__main__":
    main()
