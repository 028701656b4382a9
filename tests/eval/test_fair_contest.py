"""A fair contest: the classical controllers that use the learner's sensors (the PUMA expert's force loop on the
wrist reading, the IRB140 expert's gains scheduled on the measured stiffness), the model-privileged controllers
named for what they are, the strongest classical controller per metric in the protocol's table, and a ``test``
level (an unknown workpiece tilt) that the strongest classical controller does not saturate."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_script, per_id

import fpgym
from fpgym.eval import protocol
from fpgym.eval.runner import interface_kind, make_policy, rollout, run_jobs, supports
from fpgym.experts import WRIST_FORCE_LOOP, StiffnessEstimator
from fpgym.policies.registry import CLASSICAL

PUMA_IDS = [i for i in fpgym.registration.registered_ids(1) if interface_kind(i) == "drives"]
"""The PUMA ids ``expert-wrist`` was tuned on (``baselines/tune_wrist.py``: the ``-v1`` ids, every level)."""
TILTED = ("fpgym/PumaPolish-v0", "fpgym/Irb140Polish-v0")
"""The ids whose ``test`` level tilts the workpiece (``surface_tilt_deg`` in their TOML)."""


@pytest.mark.slow
# ---------------------------------------------------------------- the PUMA expert on the wrist sensor
@pytest.mark.parametrize("env_id", per_id(PUMA_IDS))
def test_the_wrist_expert_never_loses_to_the_plain_integral_loop(env_id: str) -> None:
    """At the level it is tuned for (``train``) and the widest (``ood-far``), on tuning seeds, the tuned wrist loop
    (``expert-wrist``) has an e3 RMS no larger than the plain integral loop's (``wrist-integral``, the floor of the
    wrist track) beyond 5 %, and succeeds as often; at ``train`` its e3 max too; and it differs from it (the
    comparison can fail); 2 seeds at ``train``, 1 at ``ood-far``. The e3 max of an ``ood-far`` insertion is one
    landing, too noisy for a 5 % bar
    (seed 50001: 57 N against the floor's 35 N; over the 6 tuning seeds 39 N against 321 N).
    ``baselines/tune_wrist.py`` checks every level of every PUMA id on 6 seeds."""
    from fpgym.eval import tuning as tune
    from fpgym.experts import WRIST_INTEGRAL_LOOP

    for level, seeds in (("train", tune.TUNE_SEEDS[:2]), ("ood-far", tune.TUNE_SEEDS[:1])):
        tuned = [tune.episode(env_id, s, WRIST_FORCE_LOOP, level) for s in seeds]
        plain = [tune.episode(env_id, s, WRIST_INTEGRAL_LOOP, level) for s in seeds]
        mean = lambda rows, key: float(np.mean([r[key] for r in rows]))  # noqa: E731
        assert mean(tuned, "rms") <= 1.05 * mean(plain, "rms"), (level, tuned, plain)
        if level == "train":
            assert mean(tuned, "max") <= 1.05 * mean(plain, "max"), (level, tuned, plain)
        assert mean(tuned, "success") >= mean(plain, "success"), level
        assert abs(mean(tuned, "rms") - mean(plain, "rms")) > 1e-4, level


def test_the_wrist_expert_reads_the_sensor() -> None:
    """Its normal force is the wrist reading (world vertical), not the current-based estimate: in steady
    sliding contact they differ, and the reading is within a few newtons of the plant's true normal force."""
    env = gym.make("fpgym/PumaPolish-v0", wrist_sensor=True)
    policy = fpgym.make_expert(env, force_feedback="wrist")
    estimate = fpgym.make_expert(env)
    obs, _ = env.reset(seed=1)
    for k in range(1500):
        estimate(obs)
        obs, _, _, _, info = env.step(policy(obs))
        if k > 800:
            assert abs(policy.measured_force_n(obs) - info["force_n"]) < 5.0
    assert policy.signals()[0] == pytest.approx(policy.measured_force_n(obs), abs=10.0)
    assert abs(policy.controller.force_integral - estimate.controller.force_integral) > 1e-3


def test_bad_force_feedback_arguments_are_refused_naming_them() -> None:
    env = gym.make("fpgym/PumaPolish-v0")
    with pytest.raises(ValueError, match="force_feedback 'sensor'"):
        fpgym.make_expert(env, force_feedback="sensor")
    with pytest.raises(ValueError, match="wrist_sensor=True"):
        fpgym.make_expert(env, force_feedback="wrist")
    with pytest.raises(ValueError, match="variant 'ours'"):
        fpgym.make_expert(gym.make("fpgym/PumaPolish-v0", wrist_sensor=True), "lq", force_feedback="wrist")
    irb = gym.make("fpgym/Irb140Polish-v0")
    with pytest.raises(ValueError, match="no option 'force_feedback'"):
        fpgym.make_expert(irb, force_feedback="wrist")
    with pytest.raises(ValueError, match="gain_schedule"):
        fpgym.make_expert(gym.make("fpgym/Irb140Insert-v0"), gain_schedule=True)
    with pytest.raises(ValueError, match="gain_schedule"):
        fpgym.make_expert(irb, gain_schedule=True, privileged=True)
    with pytest.raises(TypeError):
        fpgym.make_expert(env, gain_schedule=True)  # the PUMA expert has no such option


def test_named_classical_policies_apply_where_they_can() -> None:
    assert supports("expert-wrist", "fpgym/PumaInsert-v0") and not supports("expert-wrist", "fpgym/Irb140Polish-v0")
    assert supports("expert-scheduled", "fpgym/Irb140Deburr-v0")
    assert not supports("expert-scheduled", "fpgym/Irb140Insert-v0")
    assert not supports("expert-scheduled", "fpgym/PumaPolish-v0")
    assert supports("jam-aware", "fpgym/Irb140Insert-v1")  # the jam supervisor: the IRB140's insertion only
    assert not supports("jam-aware", "fpgym/Irb140Deburr-v1") and not supports("jam-aware", "fpgym/PumaInsert-v1")
    assert supports("adaptive-stiffness", "fpgym/Irb140Polish-v1")
    assert not supports("adaptive-stiffness", "fpgym/Irb140Insert-v1")
    assert not supports("adaptive-stiffness", "fpgym/PumaPolish-v1")
    assert all(supports("privileged", i) for i in fpgym.registered_ids())
    row, _ = rollout("fpgym/PumaInsert-v0", "expert-wrist", 0)  # the evaluation builds its env with the sensor
    assert row["policy"] == "expert-wrist" and np.isfinite(row["force_err_rms_n"])
    with pytest.raises(ValueError, match="wrist_sensor=True"):
        make_policy("expert-wrist", gym.make("fpgym/PumaPolish-v0"), 0)


# ---------------------------------------------------------------- the IRB140 expert, gain-scheduled
def test_stiffness_estimator_recovers_the_slope_through_period_two_ringing() -> None:
    """On a synthetic contact, f = k·(x − x₀) with sensor noise and a period-2 ringing of the commanded position
    (the fixed gains on a stiff workpiece), the estimate is within 10 % of k; with no data it is the nominal."""
    est = StiffnessEstimator(300.0)
    assert est.k_n_per_m == 300.0
    rng = np.random.default_rng(0)
    k = 2400.0
    for i in range(60):
        x = 1e-3 * (1.0 - math.exp(-i / 15.0)) + 1.5e-4 * (-1) ** i
        est.update(x, k * x + 0.3 + rng.normal(0.0, 0.05))
    assert est.k_n_per_m == pytest.approx(k, rel=0.1)


def test_the_scheduled_expert_follows_a_stiff_workpiece_and_keeps_the_nominal_one() -> None:
    """On a workpiece 8× the nominal stiffness its estimate is several times the nominal and its force error is
    well below the fixed-gain expert's; on the nominal workpiece it scores as the expert within 10 %."""

    def run(policy: str, stiffness: float) -> tuple[float, object]:
        env = gym.make("fpgym/Irb140Polish-v0", stiffness_n_per_m=stiffness)
        env = fpgym.wrappers.Scorecard(env)
        act = make_policy(policy, env, 0)
        obs, _ = env.reset(seed=3)
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            if terminated or truncated:
                return info["scorecard"]["force_err_rms_n"], act

    stiff = 8 * 300.0
    fixed, _ = run("expert", stiff)
    scheduled, act = run("expert-scheduled", stiff)
    assert act.stiffness.k_n_per_m > 3 * 300.0
    assert scheduled < 0.7 * fixed, (scheduled, fixed)
    nominal, _ = run("expert", 300.0)
    nominal_scheduled, _ = run("expert-scheduled", 300.0)
    assert nominal_scheduled == pytest.approx(nominal, rel=0.1)


# ---------------------------------------------------------------- the workpiece tilt
@pytest.mark.parametrize("env_id", TILTED)
def test_the_tilt_kwarg_reaches_the_plant(env_id: str) -> None:
    """The drawn tilt turns the workpiece in MuJoCo: its top's normal leans by θ about x, and the top rises
    tan θ per metre along +y through the path's start; none at level ``none``; within ±train max at ``train``."""
    env = gym.make(env_id, randomize="test")
    env.reset(seed=5)
    base = env.unwrapped
    theta = base.randomization["surface_tilt_rad"]
    lo, hi = (math.radians(a) for a in gym.spec(env_id).kwargs["surface_tilt_deg"])
    assert lo <= abs(theta) <= hi
    plant = base.interface.plant
    _, normal = plant.workpiece_frame()
    assert math.atan2(-normal[1], normal[2]) == pytest.approx(theta, abs=1e-9)
    start = np.asarray(base.task.spec.start_point)
    point, _ = plant.workpiece_frame()
    height = lambda y: point[2] + math.tan(theta) * (y - point[1])  # noqa: E731  the plane through the site
    offset = base.randomization.get("surface_offset_m", 0.0)  # the IRB140's along the tilted spring: ≈ the same
    assert height(start[1]) == pytest.approx(start[2] + offset, abs=2e-4)  # the pivot: the path's start
    env.reset(seed=5, options=None)
    none = gym.make(env_id)
    none.reset(seed=5)
    assert (
        "surface_tilt_rad" not in none.unwrapped.randomization
        or none.unwrapped.randomization["surface_tilt_rad"] == 0.0
    )
    train = gym.make(env_id, randomize="train")
    for seed in range(5):
        train.reset(seed=seed)
        assert abs(train.unwrapped.randomization["surface_tilt_rad"]) <= lo + 1e-12


def test_tilt_arguments_are_refused_naming_them() -> None:
    with pytest.raises(ValueError, match="surface_tilt_deg"):
        gym.make("fpgym/PumaInsert-v0", surface_tilt_deg=(1.0, 2.0))
    with pytest.raises(ValueError, match="surface_tilt_deg"):
        gym.make("fpgym/PumaPolish-v0", surface_tilt_deg=(2.0, 1.0))


def test_a_tilted_circle_runs_on_the_tilted_plane() -> None:
    """The circle path on a tilted workpiece: the privileged plan's points lie on the true plane (z rises tan θ
    per metre of y from the start), and the episode succeeds."""
    env = gym.make("fpgym/PumaPolish-v0", path="circle", randomize="test")
    policy = fpgym.make_expert(env, privileged=True)
    obs, _ = env.reset(seed=2)
    policy(obs)
    theta = env.unwrapped.randomization["surface_tilt_rad"]
    start, plan = np.asarray(env.unwrapped.task.spec.start_point), policy._ref.p
    rise = plan[:, 2] - plan[0, 2]
    assert np.allclose(rise, math.tan(theta) * (plan[:, 1] - start[1]), atol=1e-9) and np.ptp(rise) > 1e-3
    row, _ = rollout("fpgym/PumaPolish-v0", "privileged", 2, {"path": "circle", "randomize": "test"})
    assert row["success"], row


@pytest.mark.slow
@pytest.mark.parametrize("env_id", TILTED)
def test_the_tilted_test_level_is_not_saturated_by_the_strongest_classical_controller(env_id: str) -> None:
    """On the protocol's first ``test`` seeds: the better model-privileged controller (it plans on the true tilt)
    succeeds on every one; the best non-privileged classical controller of the ``-v0`` tables (``expert``,
    ``expert-wrist``, ``expert-scheduled``) fails on some, or its mean e3 RMS is at least twice the privileged one's;
    zero and random actions succeed on none. The wrist-sensor loops tuned on the ``-v1`` levels (``wrist-integral``,
    and ``expert-wrist`` retuned for its worst level in issue 39) do saturate PumaPolish-v0's tilted ``test`` level:
    within 1.2× of the best privileged controller (measured 0.62 against 0.58 N for the plain loop;
    docs/benchmark.md, "A tilted workpiece"); so does the
    IRB140's adaptive loop (``adaptive-stiffness``, issue 39: it feeds the slope it fits forward) on
    Irb140Polish-v0's: within 1.6× (measured 0.046 against 0.032 N, every seed a success). The sensorless
    ``observer`` does not: it succeeds on every seed with an e3 RMS of 1.94 N (measured), over twice the reference;
    it and ``privileged-observer`` (whose calibration costs) are left out here: the ``-v1`` tables measure them."""
    seeds = protocol.EVAL_SEEDS[:3]
    measured_on_v1 = ("observer", "privileged-observer")  # issue 39's, measured in the -v1 tables (docs/observer.md)
    names = [p for p in CLASSICAL if supports(p, env_id) and p not in measured_on_v1] + ["zero", "random"]
    jobs = [(env_id, p, s, "test") for p in names for s in seeds]
    rows = [r for r, _ in run_jobs(jobs, workers=2, progress=False)]
    by = {p: [r for r in rows if r["policy"] == p] for p in names}
    rms = lambda p: float(np.mean([r["force_err_rms_n"] for r in by[p]]))  # noqa: E731
    best = min((p for p in names if p.startswith("privileged")), key=rms)  # the model-privileged reference
    assert all(r["success"] for r in by[best]), by[best]
    assert not any(r["success"] for p in ("zero", "random") for r in by[p])
    privileged = rms(best)
    for p in ("wrist-integral", "expert-wrist"):
        if p in names:
            assert rms(p) < 1.2 * privileged, (p, rms(p), privileged)
    if "adaptive-stiffness" in names:
        assert all(r["success"] for r in by["adaptive-stiffness"]), by["adaptive-stiffness"]
        assert rms("adaptive-stiffness") < 1.6 * privileged, (rms("adaptive-stiffness"), privileged)
    for p in names:
        if p.startswith("privileged") or p in (
            "zero",
            "random",
            "wrist-integral",
            "expert-wrist",
            "adaptive-stiffness",
        ):
            continue
        rms = float(np.mean([r["force_err_rms_n"] for r in by[p]]))
        assert sum(r["success"] for r in by[p]) < len(seeds) or rms >= 2 * privileged, (p, rms, privileged)


# ---------------------------------------------------------------- the strongest classical controller
def test_the_protocol_table_names_the_strongest_classical_controller_per_metric_within_a_track() -> None:
    """Per (id, level) and track: the best of the track's baselines per metric; the privileged reference is marked
    as one and never chosen, even where it is best; a track with one baseline there gets no row."""
    stats = lambda m: {"mean": m, "iqm": m, "ci_low": m, "ci_high": m, "n": 4}  # noqa: E731

    def record(policy: str, success: float, rms: float) -> dict:
        return {
            "env": "fpgym/PumaPolish-v0",
            "policy": policy,
            "randomize": "test",
            "episodes": 4,
            "success": stats(success),
            "force_err_rms_n": stats(rms),
            "force_err_max_n": stats(rms * 3),
            "pos_err_max_m": stats(1e-4),
        }

    summary = [
        record("expert", 0.5, 3.0),
        record("expert-wrist", 1.0, 1.0),
        record("privileged", 1.0, 0.5),
        record("privileged-wrist", 1.0, 0.2),
        record("zero", 0.0, 50.0),
    ]
    by_track = {r["track"]: r for r in protocol.strongest_classical(summary)}
    assert set(by_track) == {"puma-sensorless", "puma-wrist"}
    wrist = by_track["puma-wrist"]
    assert wrist["policy"] == "strongest classical (puma-wrist)"
    assert wrist["best"]["success"] == "expert-wrist" and wrist["best"]["force_err_rms_n"] == "expert-wrist"
    assert by_track["puma-sensorless"]["best"]["force_err_rms_n"] == "expert"  # not privileged's 0.5
    summary[0]["force_err_max_n"] = stats(0.5)
    wrist = {r["track"]: r for r in protocol.strongest_classical(summary)}["puma-wrist"]
    assert wrist["best"]["force_err_max_n"] == "expert"  # per metric, not one controller for all
    table = protocol.protocol_table(summary)
    assert "| strongest classical (puma-wrist) |" in table and "(expert-wrist)" in table
    assert "strongest classical (puma-sensorless)" not in table  # one baseline there: no row
    assert "| privileged (reference) |" in table and "| privileged-wrist (reference) |" in table
    assert "(privileged" not in table.replace("privileged (reference)", "").replace("privileged-wrist (reference)", "")
    assert "zero" not in table.splitlines()[-1]


def test_the_adaptive_loop_replaces_the_scheduled_one_among_the_irb140_baselines() -> None:
    """``adaptive-stiffness`` is a classical baseline of the ``irb140`` track; ``expert-scheduled``, a measured
    negative (docs/position_force.md, "Adaptive stiffness"), is in neither the track's table nor the protocol's
    defaults, and still builds by name."""
    from fpgym.policies.tracks import track

    assert track("irb140").baselines == ("expert", "adaptive-stiffness", "jam-aware")
    assert "adaptive-stiffness" in CLASSICAL
    assert "expert-scheduled" not in CLASSICAL and "expert-scheduled" not in protocol.DEFAULT_POLICIES
    env = gym.make("fpgym/Irb140Polish-v1")
    assert make_policy("adaptive-stiffness", env, 0).rls is not None
    assert make_policy("expert-scheduled", env, 0).stiffness is not None
    env.close()


def test_the_plain_wrist_loop_is_a_baseline_of_the_wrist_track_with_its_own_gains() -> None:
    """``wrist-integral`` builds the wrist loop with only its tuned integral gain (no proportional term, gate or
    limit), on the wrist track beside ``expert-wrist``, and acts differently from it."""
    from fpgym.experts import WRIST_INTEGRAL_LOOP
    from fpgym.policies.tracks import track

    assert "wrist-integral" in track("puma-wrist").baselines and "wrist-integral" in CLASSICAL
    env = gym.make("fpgym/PumaPolish-v1", wrist_sensor=True)
    plain, tuned = make_policy("wrist-integral", env, 0), make_policy("expert-wrist", env, 0)
    cfg = plain.config
    assert (cfg.force_ki, cfg.force_kp, cfg.force_integral_max_ns) == (WRIST_INTEGRAL_LOOP["force_ki"], 0.0, math.inf)
    assert cfg.contact_gate_n == -math.inf and plain.force_feedback == "wrist"
    assert (tuned.config.force_ki, tuned.config.force_kp) != (cfg.force_ki, cfg.force_kp)
    obs, _ = env.reset(seed=0)
    actions = []
    for _ in range(300):
        a, b = plain(obs), tuned(obs)
        actions.append(float(np.max(np.abs(a - b))))
        obs, *_ = env.step(a)
    assert max(actions) > 1e-6
    env.close()


@pytest.mark.slow  # 12 whole PUMA episodes
def test_the_wrist_tuning_script_prints_both_stages_and_the_validation(capsys: pytest.CaptureFixture) -> None:
    """``baselines/tune_wrist.py --quick``: the train stage's table, the every-level stage's worst cells, the
    winner and its validation rows beside the floor and the former gains."""
    module = load_script("baselines/tune_wrist.py")
    assert module.main(["--quick", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "stage 1: train level" in out and "| wrist-integral (the floor) |" in out
    assert "stage 2:" in out and "| former expert-wrist |" in out and "best: {'force_ki':" in out
    assert "| PumaPolish-v1 | none |" in out


@pytest.mark.slow  # 32 whole PUMA episodes
def test_the_plain_loop_tuning_script_prints_its_gain_and_the_validation(capsys: pytest.CaptureFixture) -> None:
    """``baselines/tune_wrist_integral.py --quick``: the grid's table, the winner, and the validation rows of the
    winner beside ``expert-wrist``."""
    module = load_script("baselines/tune_wrist_integral.py")
    assert module.main(["--quick", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "best: {'force_ki':" in out and "| train | wrist-integral (ki " in out and "| train | expert-wrist |" in out


@pytest.mark.slow  # 9 whole insertion episodes
def test_the_jam_tuning_script_prints_its_settings_and_the_validation(capsys: pytest.CaptureFixture) -> None:
    """``baselines/tune_jam.py --quick --fresh 1``: the grid's table, the winner, and the validation rows (on one
    fresh seed) of the winner beside the thesis' law and the privileged reference on the IRB140, and the paper's law
    on the PUMA."""
    module = load_script("baselines/tune_jam.py")
    assert module.main(["--quick", "--fresh", "1", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert (
        "best: {'tilt_step_deg':" in out
        and "(1 fresh seeds from 60000 per cell)" in out
        and "| Irb140Insert-v1 | train | jam-aware (" in out
    )
    assert "| Irb140Insert-v1 | train | expert |" in out and "| PumaInsert-v1 | train | expert-wrist |" in out
