"""The benchmark protocol: fixed seeds and splits, the statistics (IQM, bootstrap CI), and the CLI table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import load_script
from scipy import stats

from fpgym.eval import protocol


def test_protocol_is_fixed() -> None:
    assert len(protocol.EVAL_SEEDS) == 20 and len(set(protocol.EVAL_SEEDS)) == 20
    assert protocol.TRAIN_LEVEL == "train" and protocol.REPORT_LEVEL == "test"
    from fpgym.policies.registry import CLASSICAL

    # the protocol's policies are the registry's classical controllers, in their order (written out in the protocol
    # so that importing it does not import the controllers), then the trivial ones
    assert protocol.DEFAULT_POLICIES == (*CLASSICAL, "zero", "random")
    from fpgym.randomization import IRB140_RANGES, PUMA_RANGES, robot_ranges

    v1 = [robot_ranges(robot, "v1") for robot in ("puma", "irb140")]
    for table in (PUMA_RANGES, IRB140_RANGES, *v1):  # the splits are disjoint (Range refuses overlapping intervals)
        for r in table.values():
            assert r.ood and all(b <= r.train[0] or a >= r.train[1] for v in r.ood.values() for a, b in v)
    for old, new in zip((PUMA_RANGES, IRB140_RANGES), v1):  # -v1's train holds every difficulty of -v0's levels
        assert list(old) == list(new)
        for name, r in old.items():
            low = min(r.train[0], *(a for a, _ in r.test))
            high = max(r.train[1], *(b for _, b in r.test))
            assert new[name].train[0] <= low and high <= new[name].train[1], name


def test_iqm_is_the_interquartile_mean() -> None:
    assert protocol.iqm([1, 2, 3, 4]) == pytest.approx(2.5)
    assert protocol.iqm(range(1, 9)) == pytest.approx(4.5)
    assert protocol.iqm([1, 2, 3, 4, 5]) == pytest.approx(3.0)  # fractional weights at the quartiles
    x = np.random.default_rng(0).normal(size=40)
    assert protocol.iqm(x) == pytest.approx(stats.trim_mean(x, 0.25))  # n divisible by 4: scipy's trimmed mean
    assert protocol.iqm([0, 0, 0, 100]) == 0.0  # robust to an outlier episode
    assert math.isnan(protocol.iqm([]))


def test_bootstrap_ci_brackets_the_mean_and_is_seeded() -> None:
    x = np.random.default_rng(1).normal(5.0, 1.0, 20)
    low, high = protocol.bootstrap_ci(x)
    assert low < x.mean() < high and high - low < 1.5
    assert protocol.bootstrap_ci(x) == (low, high)
    assert protocol.bootstrap_ci([2.0] * 20) == (2.0, 2.0)
    s = protocol.statistics([1.0, float("nan"), 3.0])
    assert s["n"] == 2 and s["mean"] == 2.0


def test_protocol_jobs_cover_every_policy_level_and_seed() -> None:
    """Every id at its own scheme's levels (three on -v0, four on -v1); a level an id lacks is refused naming it."""
    ids = ["fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0", "fpgym/Irb140Polish-v1"]
    jobs = protocol.protocol_jobs(ids, ("expert", "pd", "zero"))
    puma = [j for j in jobs if j[0] == "fpgym/PumaPolish-v0"]
    irb = [j for j in jobs if j[0] == "fpgym/Irb140Polish-v0"]
    irb1 = [j for j in jobs if j[0] == "fpgym/Irb140Polish-v1"]
    assert len(puma) == 3 * 3 * 20 and len(irb) == 2 * 3 * 20 and len(irb1) == 2 * 4 * 20  # pd needs the drives
    assert {j[2] for j in jobs} == set(protocol.EVAL_SEEDS)
    assert {j[3] for j in irb} == {"none", "train", "test"} and {j[3] for j in irb1} == {
        "none",
        "train",
        "ood-near",
        "ood-far",
    }
    assert {j[3] for j in protocol.protocol_jobs(ids, ("expert",), ["none", "train"])} == {"none", "train"}
    with pytest.raises(ValueError, match="fpgym/Irb140Polish-v1 has no level 'test'; its levels are none, train, ood"):
        protocol.protocol_jobs(ids, ("expert",), ["test"])


def test_evaluate_protocol_cli(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    module = load_script("baselines/evaluate.py")
    out = tmp_path / "protocol.json"
    assert (
        module.main(
            [
                "--protocol",
                "--env",
                "fpgym/Irb140Polish-v0",
                "--policy",
                "zero",
                "--set",
                "max_time_s=0.3",
                "--workers",
                "2",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    table = capsys.readouterr().out
    assert "| Irb140Polish-v0 | zero | test | 20 | 0.00 / 0.00 [0.00, 0.00] |" in table and "IQM" in table
    summary = json.loads(out.read_text())["protocol"]
    assert [(r["randomize"], r["episodes"]) for r in summary] == [(level, 20) for level in ("none", "train", "test")]


@pytest.mark.slow  # 60 whole IRB140 episodes
def test_evaluate_protocol_cli_writes_the_track_tables_between_their_markers(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``--protocol --docs FILE``: the per-track tables (every level run, the track's baselines) written between
    ``<!-- protocol-tracks:begin/end -->``; a page without those lines is refused before any episode runs."""
    module = load_script("baselines/evaluate.py")
    page = tmp_path / "bench.md"
    page.write_text("# b\n<!-- protocol-tracks:begin -->\nold\n<!-- protocol-tracks:end -->\nend\n")
    args = ["--protocol", "--env", "fpgym/Irb140Polish-v0", "--policy", "expert", "--randomize", "none"]
    args += ["--set", "max_time_s=0.3", "--workers", "2", "--rows", str(tmp_path / "rows.jsonl")]
    assert module.main([*args, "--docs", str(page)]) == 0
    text = page.read_text()
    assert "old" not in text and "**irb140**" in text and "| Irb140Polish-v0 | expert | " in text
    assert text.startswith("# b\n") and text.endswith("end\n")
    bare = tmp_path / "bare.md"
    bare.write_text("no markers\n")
    capsys.readouterr()
    with pytest.raises(SystemExit):
        module.main([*args, "--docs", str(bare)])
    assert "no <!-- protocol-tracks:begin -->" in capsys.readouterr().err


@pytest.mark.slow  # 60 whole IRB140 episodes (≈ 24 s): the fast tier's largest test
def test_evaluate_headroom_cli_writes_its_report_between_the_markers(tmp_path: Path, capsys) -> None:
    """``--headroom``: each track's baselines and reference on the evaluation seeds, the table printed and written
    between the markers of --docs (the rest of the page kept); a page without them, --policy beside it, or --docs
    without it: one line, exit status 2, before any episode."""
    module = load_script("baselines/evaluate.py")
    page, readme = tmp_path / "page.md", tmp_path / "README.md"
    page.write_text("# before\n\n<!-- headroom:begin -->\nold\n<!-- headroom:end -->\n\nafter\n")
    readme.write_text("# r\n<!-- headroom-headline:begin -->\nold\n<!-- headroom-headline:end -->\nend\n")
    args = ["--headroom", "--env", "fpgym/Irb140Polish-v0", "--randomize", "test"]
    assert module.main([*args, "--workers", "2", "--docs", str(page), str(readme)]) == 0
    text = page.read_text()
    assert text.startswith("# before") and text.rstrip().endswith("after") and "old" not in text
    assert "| Irb140Polish-v0 | irb140 | test (headline) |" in text and "| irb140 (e3): policy | IQM |" in text
    short = readme.read_text()  # the headline rows only: the -v0 id's test level
    assert short.startswith("# r") and short.rstrip().endswith("end") and "old" not in short
    assert [line.split(" | ")[:2] for line in short.splitlines() if line.startswith("| Irb")] == [
        ["| Irb140Polish-v0", "irb140"]
    ]
    bare = tmp_path / "bare.md"
    bare.write_text("# nothing to write between\n")
    for bad, message in (
        ([*args, "--docs", str(bare)], "no <!-- headroom:begin -->"),
        ([*args, "--policy", "expert"], "--headroom runs its own policies"),
        (["--docs", str(page)], "--docs writes the headroom report"),
    ):
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_:
            module.main(bad)
        assert exit_.value.code == 2 and message in capsys.readouterr().err
    assert bare.read_text() == "# nothing to write between\n"
