"""The expert's pinned scorecards, per id and version: ``python -m fpgym.tools.pins [--write | --repin ID ...]``.

An id's version (``-vN``) is bumped on any change to its dynamics, reward, observation or success rule
(docs/versioning.md). To hold every id to it, :data:`PIN_FILE` keeps, per registered id (version included), the
scorecard and the return of its expert (:func:`fpgym.make_expert`, in :class:`fpgym.wrappers.Scorecard`, as the
evaluation runs it: :func:`fpgym.eval.runner.rollout`) in the episodes of :data:`CASES`;
``tests/tools/test_version_pins.py``
recomputes them and fails on a figure that moved beyond :data:`REL_TOL` / :data:`ABS_TOL`, or on an id without a pin.

* ``python -m fpgym.tools.pins`` — recompute every pin and compare (exit status 1 on a difference or a missing pin);
* ``--write`` — pin the ids that have none (a new id, or a bumped version) and drop the pins of ids no longer
  registered; an existing pin is never changed by it;
* ``--repin ID [ID ...]`` (or ``all``) — recompute and overwrite those ids' pins: for a change that is none of the
  above (justify it in CHANGELOG.md); a change that is one bumps the id's version instead.

The tolerance: an episode on one machine is deterministic (bit for bit, :mod:`fpgym.eval.runner`), so the pins are
compared nearly exactly — relative 1e-9, absolute 1e-12 (figures of µm and µN·m are far above it). That leaves room
for the last-bit rounding of a reordered sum in the scorecard, but for no change of behaviour: a changed gain,
weight, friction or physics step moves the figures by 1e-6 or more (a one-bit change of the state grows through
thousands of contact steps). Another CPU, or other MuJoCo, NumPy, numba or Pinocchio builds, may round otherwise:
the file records the platform it was written on, and on any other (:func:`same_platform`) the figures are compared
to :data:`PORTABLE_REL_TOL` / :data:`PORTABLE_ABS_TOL` instead — loose enough for another machine's rounding, tight
enough for a changed gain or friction (the IRB140 friction ×1.05 of the tests moves three of its figures by 1.2e-4
to 1.2e-2 relative) — and a failure names both platforms.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import platform
import sys
from pathlib import Path
from typing import Any

REL_TOL = 1e-9
ABS_TOL = 1e-12
PORTABLE_REL_TOL = 1e-4
PORTABLE_ABS_TOL = 1e-9
"""The tolerance on a platform other than the pins' (another CPU architecture or library build)."""
PLATFORM_KEYS = ("machine", "mujoco", "numpy", "numba", "pin")
"""What must match for the exact tolerance (:func:`same_platform`)."""
CASES: tuple[tuple[int, str], ...] = ((0, "test"),)
"""The episodes pinned per ``-v0`` id: ``(seed, randomisation level)``. One whole episode at the protocol's reporting
level (:data:`fpgym.eval.protocol.REPORT_LEVEL`): its draws exercise the id's randomisation ranges too."""


def cases(env_id: str) -> tuple[tuple[int, str], ...]:
    """The episodes pinned for an id: seed 0 at its headline level (:func:`fpgym.registration.headline_level`:
    :data:`CASES` on ``-v0``, ``train`` on ``-v1``)."""
    from fpgym.registration import headline_level

    return tuple((seed, headline_level(env_id)) for seed, _ in CASES)


PIN_PATH = Path("tests") / "pins" / "expert_scorecards.json"
"""Where the pins live, in the repository (not shipped in the wheel)."""
_SOURCE_PINS = Path(__file__).resolve().parents[2] / PIN_PATH
PIN_FILE = _SOURCE_PINS if _SOURCE_PINS.exists() else Path.cwd() / PIN_PATH
"""The pin file: the source tree's (an editable install or a checkout), else the current folder's
``tests/pins/expert_scorecards.json`` (fpgym installed from the repository into site-packages, run from its root);
``--file`` names another."""
CASE_KEYS = ("env", "policy", "seed", "randomize")
"""A rollout row's keys that name the episode rather than measure it (not pinned)."""
SHOWN = 4
"""How many changed figures a message names."""


def _plain(value: Any) -> Any:
    """A figure as strict JSON: bools and ints as they are, numbers as floats, NaN as ``null``, ±inf as strings."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    if isinstance(value, int) or type(value).__name__.startswith("int"):
        return int(value)
    if isinstance(value, str):
        return value
    number = float(value)
    if math.isnan(number):
        return None
    return number if math.isfinite(number) else str(number)  # strict JSON: "inf" / "-inf"


def measure(env_id: str, seed: int, level: str) -> dict[str, Any]:
    """The expert's scorecard and return of one episode of ``env_id`` (seed, level), as pinned."""
    from fpgym.eval.runner import rollout

    row, _ = rollout(env_id, "expert", int(seed), {"randomize": level})
    return {key: _plain(value) for key, value in sorted(row.items()) if key not in CASE_KEYS}


def measure_id(env_id: str) -> list[dict[str, Any]]:
    """Every case of one id (:func:`cases`): ``[{"seed", "level", "figures"}, ...]``."""
    return [{"seed": seed, "level": level, "figures": measure(env_id, seed, level)} for seed, level in cases(env_id)]


def _same(pinned: Any, measured: Any, rel_tol: float, abs_tol: float) -> bool:
    if pinned is None or measured is None:
        return pinned is None and measured is None
    if isinstance(pinned, (bool, str)) or isinstance(measured, (bool, str)):
        return type(pinned) is type(measured) and pinned == measured
    return math.isclose(float(pinned), float(measured), rel_tol=rel_tol, abs_tol=abs_tol)


def same_platform(pins: dict[str, Any], platform: dict[str, Any] | None = None) -> bool:
    """Whether ``platform`` (default: this process's) is the one the pins were written on (:data:`PLATFORM_KEYS`)."""
    here, there = platform or platform_record(), pins.get("platform", {})
    return all(here.get(key) == there.get(key) for key in PLATFORM_KEYS)


def tolerance(pins: dict[str, Any], platform: dict[str, Any] | None = None) -> tuple[float, float]:
    """``(rel, abs)``: :data:`REL_TOL` / :data:`ABS_TOL` on the pins' own platform, else the portable ones."""
    return (REL_TOL, ABS_TOL) if same_platform(pins, platform) else (PORTABLE_REL_TOL, PORTABLE_ABS_TOL)


def differences(
    pinned: dict[str, Any], measured: dict[str, Any], rel_tol: float = REL_TOL, abs_tol: float = ABS_TOL
) -> list[str]:
    """The figures that differ beyond the tolerance, each as ``name pinned -> measured``."""
    out = []
    for key in sorted(set(pinned) | set(measured)):
        if key not in measured:
            out.append(f"{key} {pinned[key]!r} -> (no longer measured)")
        elif key not in pinned:
            out.append(f"{key} (not pinned) -> {measured[key]!r}")
        elif not _same(pinned[key], measured[key], rel_tol, abs_tol):
            out.append(f"{key} {pinned[key]!r} -> {measured[key]!r}")
    return out


def bump_hint(env_id: str) -> str:
    """How to bump an id's version, or to re-pin it, in one sentence."""
    from fpgym.registration import split_version
    from fpgym.resources import load_specs

    name, version = split_version(env_id)
    file = next((spec["file"] for spec in load_specs() if spec["id"] == env_id), f"{name.split('/')[-1]}.toml")
    bumped = f"{name}-v{version + 1}"
    return (
        f"a change to its dynamics, reward, observation or success rule bumps its version: rename envs/{file} "
        f'to envs/{bumped.split("/")[-1]}.toml with id = "{bumped}", then pin it with '
        f"`python -m fpgym.tools.pins --write`; a change that is none of these: re-pin it with "
        f"`python -m fpgym.tools.pins --repin {env_id}` and justify that in CHANGELOG.md (docs/versioning.md)"
    )


def platform_record() -> dict[str, str]:
    """Where pins are written (a failure on another platform may be its rounding, not a change)."""
    out = {
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "python": platform.python_version(),
    }
    for name in ("mujoco", "numpy", "numba", "pin", "gymnasium"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def read_pins(path: Path = PIN_FILE) -> dict[str, Any]:
    """The pin file (an empty one when it does not exist).

    Raises:
        ValueError: a file that is not a pin file, in one line.
    """
    if not path.exists():
        return {"pins": {}}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable pin file ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("pins"), dict):
        raise ValueError(f"{path}: not a pin file (no 'pins' object)")
    return data


def engine(record: dict[str, Any]) -> str:
    """The MuJoCo version of a :func:`platform_record` (``"?"`` if it has none)."""
    return str(record.get("mujoco", "?"))


def engine_minor(version: str) -> str:
    """``"4.1"`` of ``"4.1.0"``: the pins hold across patch releases of one minor version (compared loosely)."""
    return ".".join(version.split(".")[:2])


def engine_problem(
    pins: dict[str, Any], platform: dict[str, Any] | None = None, who: str = "this environment"
) -> str | None:
    """One line when ``platform`` (default: this process's; ``who`` names it) runs another MuJoCo minor version than
    the pins were written with, naming both and what to do; ``None`` when they match.

    The engine is the one dependency whose minor releases have moved pinned figures (MuJoCo 4.2 moves the insertion
    ids' episodes: docs/versioning.md, "Engine versions"); ``pyproject.toml`` allows only the verified minor.
    """
    here, there = engine(platform or platform_record()), engine(pins.get("platform", {}))
    if engine_minor(here) == engine_minor(there):
        return None
    minor = engine_minor(there)
    major, _, low = minor.partition(".")
    upper = f"{major}.{int(low) + 1}" if low.isdigit() else "?"
    return (
        f"{who} runs MuJoCo {here}, but the pins were written with MuJoCo {there}: the pinned figures hold for "
        f'MuJoCo {minor}.x only (pyproject.toml). Install it (`pip install "mujoco>={minor},<{upper}"`), or, to '
        f"adopt {engine_minor(here)}, report what it moves with "
        f"`python -m fpgym.tools.drift --with mujoco=={here}` "
        f'and follow docs/versioning.md, "Engine versions"'
    )


def check_id(
    env_id: str,
    pins: dict[str, Any],
    measured: list[dict[str, Any]] | None = None,
    platform: dict[str, Any] | None = None,
) -> list[str]:
    """What is wrong with one id's pin, one line each (empty: it holds).

    Args:
        env_id: a registered id.
        pins: :func:`read_pins`'s dict.
        measured: :func:`measure_id`'s cases, if measured already.
        platform: where ``measured`` was measured (:func:`platform_record`; default: this process).
    """
    entry = pins["pins"].get(env_id)
    if entry is None:
        return [f"{env_id} has no pinned expert scorecard: pin it with `python -m fpgym.tools.pins --write`"]
    cases = {(c["seed"], c["level"]): c["figures"] for c in entry.get("cases", [])}
    platform = platform or platform_record()
    rel_tol, abs_tol = tolerance(pins, platform)
    problems = []
    for case in measured if measured is not None else measure_id(env_id):
        key = (case["seed"], case["level"])
        if key not in cases:
            problems.append(
                f"{env_id}: no pin for seed {key[0]} at level {key[1]!r} (the cases changed): "
                f"`python -m fpgym.tools.pins --repin {env_id}`"
            )
            continue
        diff = differences(cases[key], case["figures"], rel_tol, abs_tol)
        if diff:
            more = f" and {len(diff) - SHOWN} more" if len(diff) > SHOWN else ""
            where = pins.get("platform", {})
            mismatch = engine_problem(pins, platform)
            cause = f"{mismatch}; otherwise " if mismatch else ""
            problems.append(
                f"{env_id}, seed {key[0]} at level {key[1]!r}: the expert's scorecard changed "
                f"({'; '.join(diff[:SHOWN])}{more}): {cause}{bump_hint(env_id)}. Pinned on "
                f"{where.get('machine', '?')} with mujoco {where.get('mujoco', '?')}, numpy "
                f"{where.get('numpy', '?')}, numba {where.get('numba', '?')}"
                + (
                    ""
                    if same_platform(pins, platform)
                    else f" (here: another platform, compared to relative {rel_tol:g}: "
                    + ", ".join(f"{k} {v}" for k, v in platform.items() if k in PLATFORM_KEYS)
                    + ")"
                )
            )
    return problems


def write_pins(path: Path, env_ids: list[str], data: dict[str, Any]) -> list[str]:
    """Pins ``env_ids`` (measured now) into ``data``, drops the pins of unregistered ids, and writes the file;
    returns what it did, one line each."""
    import fpgym

    done = []
    registered = set(fpgym.registered_ids())
    for gone in sorted(set(data["pins"]) - registered):
        del data["pins"][gone]
        done.append(f"dropped the pin of {gone} (no longer registered)")
    for env_id in env_ids:
        data["pins"][env_id] = {"cases": measure_id(env_id)}
        done.append(f"pinned {env_id}")
    out = {
        "about": "The expert's scorecard and return per env id and version (fpgym.tools.pins; "
        "docs/versioning.md). Written by `python -m fpgym.tools.pins --write`; never edit by hand.",
        "fpgym_version": fpgym.__version__,
        "tolerance": {"rel": REL_TOL, "abs": ABS_TOL},
        "platform": platform_record(),
        "pins": dict(sorted(data["pins"].items())),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)
    return done


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (module docstring)."""
    import fpgym

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--file", type=Path, default=PIN_FILE, help=f"the pin file (default {PIN_FILE})")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="pin the ids that have no pin; drop unregistered ids'")
    mode.add_argument("--repin", nargs="+", metavar="ID", help="recompute and overwrite these ids' pins (or all)")
    parser.add_argument("--env", nargs="+", metavar="ID", help="check only these ids (default: all)")
    args = parser.parse_args(argv)
    ids = fpgym.registered_ids()
    for env_id in (args.env or []) + [i for i in (args.repin or []) if i != "all"]:
        if env_id not in ids:
            print(f"unknown env {env_id!r}; choose one of {', '.join(ids)}", file=sys.stderr)
            return 2
    try:
        data = read_pins(args.file)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.write or args.repin:
        todo = ids if args.repin == ["all"] else (args.repin or [i for i in ids if i not in data["pins"]])
        for line in write_pins(args.file, list(todo), data):
            print(line)
        print(f"wrote {args.file}")
        return 0
    mismatch = engine_problem(data)
    problems = [mismatch] if mismatch else []
    for env_id in args.env or ids:
        found = check_id(env_id, data)
        print(f"{env_id}: {'ok' if not found else 'CHANGED'}")
        problems += found
    for gone in sorted(set(data["pins"]) - set(ids)):
        problems.append(f"{gone} is pinned but not registered: drop it with `python -m fpgym.tools.pins --write`")
    for line in problems:
        print(line, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
