"""The information tracks (fpgym.policies.tracks) and the headroom report on them (fpgym.eval.headroom): each
track's baselines read its sensors or fewer and are never privileged; its reference is; the report picks the
strongest baseline per metric, never the reference, and measures the gap with paired intervals (both halves: a
cell with headroom and one without, an upper reference and one that is not)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fpgym
from fpgym.eval import headroom
from fpgym.policies.tracks import TRACKS, check_tracks, track, tracks_for


def test_every_track_is_sound_and_every_id_has_one() -> None:
    check_tracks()
    assert [t.name for t in TRACKS] == ["puma-sensorless", "puma-wrist", "irb140"]
    for env_id in fpgym.registered_ids():
        own = tracks_for(env_id)
        assert own and all(t.baselines_for(env_id) for t in own), env_id
    assert track("puma-wrist").env_kwargs == {"wrist_sensor": True}
    assert track("irb140").baselines_for("fpgym/Irb140Insert-v0") == ("expert", "jam-aware")  # insertion only
    assert track("irb140").baselines_for("fpgym/Irb140Polish-v1") == ("expert", "adaptive-stiffness")  # surfaces only
    with pytest.raises(ValueError, match="unknown track 'puma'"):
        track("puma")


def test_a_privileged_baseline_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    import fpgym.policies.tracks as tracks

    bad = tracks.Track("x", "drives", "", baselines=("expert", "privileged"), references=("privileged-wrist",))
    monkeypatch.setattr(tracks, "TRACKS", (bad,))
    with pytest.raises(ValueError, match="the privileged privileged cannot be a baseline"):
        tracks.check_tracks()


def _rows(env_id: str, means: dict[str, tuple[float, float]], level: str = "test", n: int = 20) -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for policy, (e3, success) in means.items():
        for seed in range(n):
            rows.append(
                {
                    "env": env_id,
                    "policy": policy,
                    "seed": seed,
                    "randomize": level,
                    "force_err_rms_n": e3 * (1 + 0.05 * rng.standard_normal()),
                    "success": float(seed < round(success * n)),
                }
            )
    return rows


def test_the_report_finds_headroom_where_there_is_some_and_none_where_there_is_not() -> None:
    env_id = "fpgym/Irb140Polish-v0"
    wide = _rows(env_id, {"expert": (0.12, 0.75), "adaptive-stiffness": (0.2, 0.7), "privileged": (0.05, 1.0)})
    (cell,) = headroom.headroom(wide, ["test"])
    assert cell["track"] == "irb140" and cell["strongest_e3"] == "expert" and cell["reference"] == "privileged"
    ratio, low, high = cell["e3_ratio"]
    assert ratio == pytest.approx(2.4, rel=0.05) and low < ratio < high
    assert cell["success_gap"][0] == pytest.approx(0.25) and cell["headroom"] and cell["reference_upper"]
    flat = _rows(env_id, {"expert": (0.10, 1.0), "adaptive-stiffness": (0.2, 0.7), "privileged": (0.09, 1.0)})
    (cell,) = headroom.headroom(flat, ["test"])
    assert not cell["headroom"] and cell["reference_upper"]
    worse = _rows(env_id, {"expert": (0.10, 1.0), "adaptive-stiffness": (0.2, 0.7), "privileged": (0.3, 1.0)})
    (cell,) = headroom.headroom(worse, ["test"])
    assert not cell["reference_upper"] and cell["e3_ratio"][0] < 1
    table = headroom.headroom_table([cell])
    assert "| Irb140Polish-v0 | irb140 | test (headline) |" in table and table.rstrip().endswith("| no | no |")


def test_the_report_runs_every_track_of_an_id_once_per_controller() -> None:
    jobs = headroom.headroom_jobs(["fpgym/PumaPolish-v0"], ["test"], seeds=(1, 2))
    names = [
        "expert",
        "expert-wrist",
        "observer",
        "privileged",
        "privileged-integral",
        "privileged-observer",
        "privileged-wrist",
        "wrist-integral",
    ]
    assert sorted({j[1] for j in jobs}) == names
    assert len(jobs) == 8 * 2
    jobs = headroom.headroom_jobs(["fpgym/Irb140Insert-v1"], ["train"], seeds=(1, 2))
    assert sorted({j[1] for j in jobs}) == ["expert", "jam-aware", "privileged"] and len(jobs) == 3 * 2
    irb = headroom.headroom_jobs(["fpgym/Irb140Polish-v1"], ["train"], seeds=(1, 2))  # expert-scheduled: out
    assert sorted({j[1] for j in irb}) == ["adaptive-stiffness", "expert", "privileged"] and len(irb) == 3 * 2


def test_the_normalised_score_is_0_at_the_expert_and_1_at_the_reference() -> None:
    env_id = "fpgym/Irb140Polish-v0"
    rows = _rows(env_id, {"expert": (0.12, 1.0), "adaptive-stiffness": (0.085, 1.0), "privileged": (0.05, 1.0)})
    t = track("irb140")
    scores = headroom.normalised_scores(rows, env_id, t, ["expert", "adaptive-stiffness", "privileged"])
    assert np.mean(scores["expert"]) == pytest.approx(0.0, abs=1e-12)
    assert np.mean(scores["privileged"]) == pytest.approx(1.0)
    assert 0.3 < np.mean(scores["adaptive-stiffness"]) < 0.7
    pytest.importorskip("rliable")
    result = headroom.aggregates({p: {env_id: v} for p, v in scores.items()}, resamples=200)
    assert result["ids"] == [env_id] and result["privileged"]["iqm"][0] == pytest.approx(1.0, abs=0.1)
    assert result["adaptive-stiffness"]["p_improve_on_expert"][0] > 0.5
    assert math.isclose(result["expert"]["optimality_gap"][0], 1.0, abs_tol=0.05)
    np.random.seed(7)
    before = np.random.get_state()[1].copy()
    assert headroom.aggregates({p: {env_id: v} for p, v in scores.items()}, resamples=200) == result  # seeded
    assert np.array_equal(np.random.get_state()[1], before)  # NumPy's global generator left as it was


def test_the_success_score_is_0_at_the_expert_and_1_at_the_reference_and_absent_without_a_gap() -> None:
    """On success, 0 is the expert's rate and 1 the reference's; where the two are equal there is no gap to normalise
    by, and the id has no success score (its aggregates leave it out)."""
    env_id = "fpgym/Irb140Polish-v1"
    rows = _rows(
        env_id, {"expert": (0.12, 0.5), "adaptive-stiffness": (0.085, 0.75), "privileged": (0.05, 1.0)}, level="train"
    )
    t = track("irb140")
    scores = headroom.normalised_scores(rows, env_id, t, ["expert", "adaptive-stiffness"], metric=headroom.SUCCESS)
    assert np.mean(scores["expert"]) == pytest.approx(0.0) and np.mean(scores["adaptive-stiffness"]) == pytest.approx(
        0.5
    )
    flat = _rows(env_id, {"expert": (0.12, 1.0), "privileged": (0.05, 1.0)}, level="train")
    assert headroom.normalised_scores(flat, env_id, t, ["expert"], metric=headroom.SUCCESS)["expert"].size == 0
    assert headroom.normalised_scores(flat, env_id, t, ["expert"])["expert"].size > 0  # e3 still has its gap


def test_a_track_takes_the_best_of_its_references_per_metric() -> None:
    """On puma-wrist the sensorless privileged controller is a reference too: where it is the better one (the
    nominal plant, where the wrist loop's noise costs more than it gives), the report measures against it."""
    rows = _rows(
        "fpgym/PumaCurved-v0",
        {"expert": (0.64, 1.0), "expert-wrist": (1.4, 1.0), "privileged": (0.64, 1.0), "privileged-wrist": (1.42, 1.0)},
        level="none",
    )
    cells = {c["track"]: c for c in headroom.headroom(rows, ["none"])}
    wrist = cells["puma-wrist"]
    assert wrist["reference"] == "privileged" and wrist["strongest_e3"] == "expert" and wrist["reference_upper"]
    assert track("puma-wrist").references == (
        "privileged-wrist",
        "privileged-integral",
        "privileged",
        "privileged-observer",
    )


def test_a_policy_s_track_is_what_its_env_kwargs_let_it_read() -> None:
    from fpgym.policies.tracks import track_of

    assert track_of("fpgym/PumaPolish-v0", {"wrist_sensor": True}).name == "puma-wrist"
    assert track_of("fpgym/PumaPolish-v0", {"wrist_sensor": False}).name == "puma-sensorless"
    assert track_of("fpgym/PumaInsert-v0").name == "puma-sensorless"
    assert track_of("fpgym/Irb140Insert-v0", {"randomize": "train"}).name == "irb140"


def test_the_report_writes_between_each_pair_of_markers_a_page_has() -> None:
    """:func:`headroom.write_docs` fills the report's markers with the whole report and the headline markers with the
    headline rows only (the README's table), keeps the rest of the page, and has nothing to write in a page
    without either pair."""
    pytest.importorskip("rliable")
    env_id = "fpgym/Irb140Polish-v1"
    rows = []
    for level in ("none", "train"):
        rows += _rows(
            env_id, {"expert": (0.12, 0.75), "adaptive-stiffness": (0.2, 0.7), "privileged": (0.05, 1.0)}, level
        )
    page = "a\n<!-- headroom:begin -->\nx\n<!-- headroom:end -->\nb\n<!-- headroom-headline:begin -->\ny\n"
    page += "<!-- headroom-headline:end -->\nc\n"
    out = headroom.write_docs(page, rows)
    assert out is not None and out.startswith("a\n") and out.endswith("c\n") and "\nx\n" not in out
    full, short = out.split("<!-- headroom-headline:begin -->")
    assert "| Irb140Polish-v1 | irb140 | none |" in full and "| Irb140Polish-v1 | irb140 | train (headline) |" in full
    assert "| irb140 (e3): policy |" in full and "| irb140 (success): policy |" in full
    assert "| Irb140Polish-v1 | irb140 | expert | 0.00 | 0.00 |" in full  # the per-id normalised scores
    assert "| Irb140Polish-v1 | irb140 | adaptive-stiffness | -1.20 | -0.20 |" in full
    assert [line[:26] for line in short.splitlines() if line.startswith("| Irb")] == ["| Irb140Polish-v1 | irb140"]
    assert headroom.write_docs("no markers\n", rows) is None and not headroom.has_markers("no markers\n")


def test_the_protocol_writes_a_table_per_track_with_every_level_and_its_intervals() -> None:
    """:func:`protocol.track_tables`: per track, its baselines then its references (marked) on its robot's ids, a
    column per level, each cell ``e3 RMS mean [CI] · success``; policies of no track (zero) are no rows; a cell
    not run is ``–``; :func:`protocol.write_track_tables` writes between its markers and refuses a page without."""
    from fpgym.eval import protocol

    rows = []
    for level in ("none", "train"):
        rows += _rows("fpgym/Irb140Polish-v1", {"expert": (0.12, 0.75), "privileged": (0.05, 1.0)}, level)
        rows += _rows("fpgym/PumaPolish-v1", {"expert": (6.0, 1.0), "zero": (9.0, 0.0)}, level)
    rows += _rows("fpgym/PumaPolish-v1", {"wrist-integral": (0.7, 1.0)}, "train")
    rows = [{"force_err_max_n": 1.0, "pos_err_max_m": 1e-4, **r} for r in rows]
    summary = protocol.summarize(rows)
    text = protocol.track_tables(summary)
    tables = {part.lstrip("*").split("**")[0]: part for part in text.split("\n\n**")}
    assert set(tables) == {"irb140", "puma-sensorless", "puma-wrist"}
    irb = tables["irb140"]
    assert "| env | policy | none | train |" in irb
    expert = next(line for line in irb.splitlines() if line.startswith("| Irb140Polish-v1 | expert |"))
    assert expert.count(" · 0.75") == 2 and expert.count("[") == 2
    assert "| Irb140Polish-v1 | privileged (reference) |" in irb
    wrist = tables["puma-wrist"]
    assert "| PumaPolish-v1 | wrist-integral | – | 0.69" in wrist  # run at train only
    assert "zero" not in text
    page = protocol.write_track_tables(f"a\n{protocol.TRACKS_BEGIN}\nold\n{protocol.TRACKS_END}\nb\n", summary)
    assert page is not None and "old" not in page and page.startswith("a\n") and page.endswith("b\n")
    assert protocol.write_track_tables("no markers", summary) is None
