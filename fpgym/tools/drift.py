"""What a dependency release would move: ``python -m fpgym.tools.drift [--lift mujoco | --with mujoco==X]``.

The expert's pinned scorecards (:mod:`fpgym.tools.pins`) hold for the engine they were written with
(``pyproject.toml`` names the verified range). Before a new MuJoCo (or NumPy, numba, Pinocchio) release is let
in, this tool shows what it changes, as a report instead of a red CI on an unrelated change:

1. it builds a candidate virtual environment (``--venv``; a fresh one under the system's temporary folder by
   default) and installs this checkout into it with the **newest versions its constraints allow**, or with the
   upper bounds of ``--lift`` packages removed, or with ``--with`` requirements added (``--with mujoco==4.2.0``);
2. it runs every pinned episode there (:data:`fpgym.tools.pins.CASES`) and compares it with the pin file;
3. with ``--seeds N`` (default 3) it also runs a grid of episodes, every id × level × policy (the expert and the
   privileged controller) × seed, both here and in the candidate, and tabulates per cell how many episodes are
   bit-identical, the mean force error (e3 RMS) and the success rate on both sides.

Exit status: 0 when nothing moved, 1 when a pinned figure or a grid episode moved, 2 on a usage or install error.
The tool itself installs nothing into the running environment. ``measure`` (the grid, written as JSON) and
``report`` (two such files compared) are its two halves, for use by hand:

    python -m fpgym.tools.drift measure --out here.json --seeds 3
    /path/to/other/venv/bin/python -m fpgym.tools.drift measure --out there.json --seeds 3
    python -m fpgym.tools.drift report here.json there.json

docs/versioning.md, "Engine versions", says what was found for MuJoCo 4.2 and what was decided.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fpgym.randomization import LEVELS
from fpgym.tools import pins

_SOURCE = Path(__file__).resolve().parents[2]
REPO = _SOURCE if (_SOURCE / "pyproject.toml").is_file() else Path.cwd()
"""The checkout the candidate environment installs: this module's source tree (an editable install or a checkout),
else the current folder (fpgym installed from the repository into site-packages, run from its root)."""
GRID_POLICIES = ("expert", "privileged")
"""The policies of the grid: the paper's controller and the controller given the episode's ground truth."""
GRID_LEVELS = LEVELS
"""The grid's levels: every id's own of these (``none``, ``train``, ``test`` on ``-v0``; ``none``, ``train``,
``ood-near``, ``ood-far`` on ``-v1``)."""
GRID_FIGURES = ("force_err_rms_n", "pos_err_max_m", "success", "return")
"""The figures the grid's table shows per cell (every scorecard figure counts for "bit-identical")."""
FORMAT = "fpgym-drift-1"


def platform_line(record: dict[str, str]) -> str:
    """``mujoco 4.1.0, numpy 2.4.6, numba 0.68.1, pin 4.1.0`` of a :func:`fpgym.tools.pins.platform_record`."""
    return ", ".join(f"{key} {record.get(key, '?')}" for key in pins.PLATFORM_KEYS if key != "machine")


def _episode(job: tuple[str, str, int, str]) -> tuple[str, dict[str, Any]]:
    env_id, policy, seed, level = job
    from fpgym.eval.runner import rollout

    row, _ = rollout(env_id, policy, seed, {"randomize": level})
    return "|".join((env_id, level, policy, str(seed))), {
        k: pins._plain(v) for k, v in sorted(row.items()) if k not in pins.CASE_KEYS
    }


def grid_jobs(
    env_ids: Sequence[str], levels: Sequence[str], policies: Sequence[str], seeds: int
) -> list[tuple[str, str, int, str]]:
    """Every ``(env_id, policy, seed, level)`` of the grid, seeds ``0 .. seeds-1``, at each id's own of ``levels``
    (:func:`fpgym.registration.levels_of`)."""
    from fpgym.registration import levels_of

    return [
        (env_id, policy, seed, level)
        for env_id in env_ids
        for level in levels
        if level in levels_of(env_id)
        for policy in policies
        for seed in range(seeds)
    ]


def measure(
    env_ids: Sequence[str] | None = None,
    levels: Sequence[str] = GRID_LEVELS,
    policies: Sequence[str] = GRID_POLICIES,
    seeds: int = 3,
    workers: int = 1,
) -> dict[str, Any]:
    """The pinned cases of every id and the grid's episodes, measured in this process (and its workers).

    Returns:
        ``{"format", "platform", "pins": {id: measure_id(id)}, "grid": {"id|level|policy|seed": figures}}``.
    """
    import fpgym

    ids = list(env_ids or fpgym.registered_ids())
    jobs = grid_jobs(ids, levels, policies, seeds)
    if workers > 1 and jobs:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            grid = dict(pool.map(_episode, jobs, chunksize=1))
    else:
        grid = dict(map(_episode, jobs))
    return {
        "format": FORMAT,
        "platform": pins.platform_record(),
        "pins": {env_id: pins.measure_id(env_id) for env_id in ids},
        "grid": grid,
    }


def read(path: Path) -> dict[str, Any]:
    """A file :func:`measure` wrote (``measure --out``).

    Raises:
        ValueError: not such a file, in one line.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable drift measurement ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("grid"), dict):
        raise ValueError(f"{path}: not a drift measurement (format {FORMAT!r} expected)")
    return data


def _mean(values: list[float]) -> float:
    finite = [v for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return sum(finite) / len(finite) if finite else math.nan


def _change(a: float, b: float) -> str:
    """``b`` against ``a`` in per cent, signed (``+0.0%`` when equal)."""
    return "+0.0%" if a == b else f"{(b - a) / max(abs(a), 1e-12):+.1%}"


def grid_rows(here: dict[str, Any], there: dict[str, Any]) -> list[dict[str, Any]]:
    """Per id × level × policy of the grid both hold: episodes, how many are bit-identical (every figure of the
    scorecard), and the means of :data:`GRID_FIGURES` on both sides."""
    cells: dict[tuple[str, str, str], list[str]] = {}
    for key in sorted(set(here["grid"]) & set(there["grid"])):
        env_id, level, policy, _ = key.split("|")
        cells.setdefault((env_id, level, policy), []).append(key)
    rows = []
    for (env_id, level, policy), keys in cells.items():
        a, b = [here["grid"][k] for k in keys], [there["grid"][k] for k in keys]
        row = {
            "env": env_id,
            "level": level,
            "policy": policy,
            "episodes": len(keys),
            "identical": sum(x == y for x, y in zip(a, b)),
        }
        for name in GRID_FIGURES:
            row[f"{name}_here"] = _mean([float(x[name]) for x in a if x.get(name) is not None])
            row[f"{name}_there"] = _mean([float(y[name]) for y in b if y.get(name) is not None])
        rows.append(row)
    return rows


def pin_changes(measured: dict[str, Any], pin_data: dict[str, Any]) -> dict[str, list[str]]:
    """Per pinned id of ``measured``: its figures that moved against the pin file (``name pinned -> measured``),
    at the tolerance for the platform ``measured`` was taken on (:func:`fpgym.tools.pins.tolerance`)."""
    rel_tol, abs_tol = pins.tolerance(pin_data, measured.get("platform"))
    out = {}
    for env_id, cases in sorted(measured.get("pins", {}).items()):
        pinned = {(c["seed"], c["level"]): c["figures"] for c in pin_data["pins"].get(env_id, {}).get("cases", [])}
        moved = []
        for case in cases:
            key = (case["seed"], case["level"])
            if key not in pinned:
                moved.append(f"seed {key[0]} at {key[1]!r} is not pinned")
                continue
            moved += pins.differences(pinned[key], case["figures"], rel_tol, abs_tol)
        out[env_id] = moved
    return out


def _g(x: float) -> str:
    return "nan" if isinstance(x, float) and math.isnan(x) else f"{x:.4g}"


def report(here: dict[str, Any], there: dict[str, Any], pin_data: dict[str, Any]) -> tuple[str, bool]:
    """The report in Markdown, and whether anything moved (a pinned figure in the candidate, or a grid episode)."""
    changes = pin_changes(there, pin_data)
    rows = grid_rows(here, there)
    lines = [
        f"- here: {platform_line(here['platform'])}",
        f"- candidate: {platform_line(there['platform'])}",
        f"- pins written with: {platform_line(pin_data.get('platform', {}))}",
    ]
    mismatch = pins.engine_problem(pin_data, there["platform"], who="the candidate")
    if mismatch:
        lines.append(f"- {mismatch}")
    lines += ["", "## The pinned episodes in the candidate", ""]
    for env_id, moved in changes.items():
        shown = "; ".join(moved[: pins.SHOWN]) + (
            f" and {len(moved) - pins.SHOWN} more" if len(moved) > pins.SHOWN else ""
        )
        lines.append(f"- {env_id}: " + (f"MOVED ({shown})" if moved else "as pinned"))
    if rows:
        lines += [
            "",
            "## The grid: here vs candidate (means over the seeds)",
            "",
            "| env | level | policy | bit-identical | e3 RMS [N] here | candidate | change | success here | "
            "candidate |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            change = _change(r["force_err_rms_n_here"], r["force_err_rms_n_there"])
            lines.append(
                f"| {r['env']} | {r['level']} | {r['policy']} | {r['identical']}/{r['episodes']} | "
                f"{_g(r['force_err_rms_n_here'])} | {_g(r['force_err_rms_n_there'])} | {change} | "
                f"{_g(r['success_here'])} | {_g(r['success_there'])} |"
            )
    moved_any = any(changes.values()) or any(r["identical"] < r["episodes"] for r in rows)
    return "\n".join(lines), moved_any


def _requirement_name(req: str) -> str:
    return re.split(r"[\s<>=!~;\[]", req.strip(), maxsplit=1)[0].lower().replace("_", "-")


def candidate_requirements(
    dependencies: Sequence[str], lift: Sequence[str] = (), extra: Sequence[str] = ()
) -> list[str]:
    """The project's dependencies for the candidate: a ``lift`` package loses its version bounds (pip then takes
    its newest release), an ``extra`` requirement replaces the project's own for its package."""
    lifted = {name.lower().replace("_", "-") for name in lift}
    replaced = {_requirement_name(r): r for r in extra}
    out = []
    for req in dependencies:
        name = _requirement_name(req)
        marker = req.split(";", 1)[1].strip() if ";" in req else ""
        if name in replaced:
            continue
        out.append(name + (f"; {marker}" if marker else "") if name in lifted else req)
    return out + list(replaced.values())


def project_dependencies(root: Path = REPO) -> list[str]:
    """``[project] dependencies`` of the checkout's ``pyproject.toml``."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    try:
        with open(root / "pyproject.toml", "rb") as f:
            return list(tomllib.load(f)["project"]["dependencies"])
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(
            f"{root}: no readable pyproject.toml with [project] dependencies ({type(exc).__name__}): "
            f"run the drift check from the repository's root"
        ) from None


def build_candidate(venv: Path, requirements: Sequence[str], root: Path = REPO) -> Path:
    """A virtual environment at ``venv`` with ``requirements`` (upgraded to their newest allowed releases) and this
    checkout installed without its dependencies; returns its Python.

    Raises:
        RuntimeError: the environment could not be made or installed, with pip's last line.
    """
    python = venv / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    steps = [
        [str(python), "-m", "pip", "install", "-q", "--upgrade", "--upgrade-strategy", "eager", *requirements],
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--force-reinstall", str(root)],
    ]
    for cmd in steps:
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
            raise RuntimeError(f"pip failed in {venv}: {last}")
    return python


def _measure_args(args: argparse.Namespace) -> list[str]:
    out = [
        "--seeds",
        str(args.seeds),
        "--workers",
        str(args.workers),
        "--levels",
        *args.levels,
        "--policies",
        *args.policies,
    ]
    return out + (["--env", *args.env] if args.env else [])


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (module docstring)."""
    parser = argparse.ArgumentParser(
        prog="python -m fpgym.tools.drift", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command")

    def grid_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--seeds", type=int, default=3, help="grid seeds per id × level × policy (0: pins only)")
        p.add_argument("--levels", nargs="+", default=list(GRID_LEVELS), choices=GRID_LEVELS)
        p.add_argument("--policies", nargs="+", default=list(GRID_POLICIES))
        p.add_argument("--env", nargs="+", metavar="ID", help="only these ids (default: every registered id)")
        p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="episode processes")

    grid_options(parser)
    parser.add_argument(
        "--lift",
        nargs="*",
        default=[],
        metavar="PACKAGE",
        help="drop these dependencies' version bounds in the candidate (e.g. mujoco)",
    )
    parser.add_argument(
        "--with",
        dest="extra",
        nargs="*",
        default=[],
        metavar="REQUIREMENT",
        help="requirements that replace the project's own in the candidate (e.g. mujoco==4.2.0)",
    )
    parser.add_argument("--venv", type=Path, default=None, help="the candidate environment (made if missing)")
    parser.add_argument("--file", type=Path, default=pins.PIN_FILE, help="the pin file")
    parser.add_argument("--out", type=Path, default=None, help="also write the report here (Markdown)")
    m = sub.add_parser("measure", help="measure the pins and the grid here; write JSON")
    grid_options(m)
    m.add_argument("--out", type=Path, required=True)
    r = sub.add_parser("report", help="compare two measurements (here, candidate)")
    r.add_argument("here", type=Path)
    r.add_argument("there", type=Path)
    r.add_argument("--file", type=Path, default=pins.PIN_FILE, help="the pin file")
    args = parser.parse_args(argv)
    if args.command == "measure":
        data = measure(args.env, args.levels, args.policies, args.seeds, args.workers)
        args.out.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        print(f"wrote {args.out}")
        return 0
    try:
        pin_data = pins.read_pins(args.file)
        if args.command == "report":
            text, moved = report(read(args.here), read(args.there), pin_data)
            print(text)
            return 1 if moved else 0
        with tempfile.TemporaryDirectory(prefix="fpgym-drift-") as tmp:
            venv = args.venv or Path(tmp) / "venv"
            reqs = candidate_requirements(project_dependencies(), args.lift, args.extra)
            print(f"candidate environment {venv}: {' '.join(reqs)}", file=sys.stderr)
            python = build_candidate(venv, reqs)
            there_file, here_file = Path(tmp) / "candidate.json", Path(tmp) / "here.json"
            done = subprocess.run(
                [str(python), "-m", "fpgym.tools.drift", "measure", "--out", str(there_file), *_measure_args(args)],
                cwd=tmp,
                capture_output=True,
                text=True,
            )
            if done.returncode != 0:
                raise RuntimeError(
                    f"the candidate's measurement failed: {(done.stderr.strip().splitlines() or ['?'])[-1]}"
                )
            here = measure(args.env, args.levels, args.policies, args.seeds, args.workers)
            here_file.write_text(json.dumps(here, allow_nan=False), encoding="utf-8")
            text, moved = report(here, read(there_file), pin_data)
    except (ValueError, RuntimeError, OSError, subprocess.CalledProcessError) as exc:
        print(f"drift: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n", encoding="utf-8")
        print(f"wrote {args.out}", file=sys.stderr)
    return 1 if moved else 0


if __name__ == "__main__":
    sys.exit(main())
