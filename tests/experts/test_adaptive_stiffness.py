"""The IRB140's adaptive-stiffness force loop (``adaptive-stiffness``; docs/position_force.md, "Adaptive stiffness"):
its estimator, its gain law's bound, its options, and its episodes against the fixed-gain expert."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import load_script

import fpgym
from fpgym.controllers.position_force import RlsStiffness, SurfaceSlope, adaptive_gain_scales, jury_bound_n_per_m
from fpgym.experts.position_force import ADAPTIVE_KI_LOOP, ADAPTIVE_KP_LOOP
from fpgym.policies.registry import make_policy

DT = 0.03  # the IRC5 link's period [s]


def _closed_loop_signal(k: float, rng: np.random.Generator, n: int = 200, noise_n: float = 0.1) -> list[tuple]:
    """A slow PI force loop on a spring k behind one period's delay, with sensor noise: the (command a period
    earlier, measured force) pairs the estimator sees in contact."""
    x0, f_d, kp, ki = 0.002, 1.5, 2e-5, 2e-4  # contact point [m], set point [N], slow gains [m/N], [m/(N·s)]
    x, integral, pairs = x0 + 1.5e-3, 0.0, []  # pressed 1.5 mm in: the held pose after contact
    for _ in range(n):
        f = k * (x - x0) + noise_n * rng.standard_normal()
        pairs.append((x, f))
        integral += DT * (f_d - f)
        x = x0 + 1.5e-3 + kp * (f_d - f) + ki * integral
    return [(xp, f) for (xp, _), (_, f) in zip(pairs[:-1], pairs[1:])]  # f_k against x_{k-1}


@pytest.mark.parametrize("prior", [100.0, 6000.0])
def test_the_estimator_converges_to_a_known_stiffness_from_either_prior(prior: float) -> None:
    """A 2 kN/m spring in closed loop with noisy force readings: from a prior 20× too soft or 3× too stiff the
    estimate ends within 5 % of the truth; the prior alone (no data) would have been 3–20× off."""
    k = 2000.0
    est = RlsStiffness(prior)
    for x, f in _closed_loop_signal(k, np.random.default_rng(0)):
        est.update(x, f)
    assert est.samples > 100
    assert est.k_n_per_m == pytest.approx(k, rel=0.05), est.k_n_per_m
    assert max(prior / k, k / prior) >= 3.0  # the prior alone would have been 3–20× off


def test_the_estimator_ignores_samples_off_the_surface_and_projects() -> None:
    est = RlsStiffness(500.0, k_min=50.0, k_max=800.0)
    est.update(0.001, 0.1)  # below contact_n: not a contact sample
    assert est.samples == 0 and est.k_n_per_m == 500.0
    for i in range(50):  # a 5 kN/m spring: beyond the projection's ceiling
        est.update(0.001 + 1e-5 * i, 1.0 + 0.05 * i)
    assert est.k_n_per_m == 800.0


def test_the_slope_fit_finds_a_tilted_surface_and_follows_a_curved_one() -> None:
    """A 2° tilt seen through noisy contact points: the slope within 5 % of tan 2° from the prior 0; on a crown of
    radius 0.4 m the local fit with forgetting follows the slope s / R along the path (within 10 % of the span)."""
    rng = np.random.default_rng(1)
    fit = SurfaceSlope(0.95)
    slope = np.tan(np.radians(2.0))
    for s in np.linspace(0.0, 0.1, 260):
        fit.update(s, 0.003 - slope * s + 2e-5 * rng.standard_normal())
    assert fit.slope == pytest.approx(-slope, rel=0.05)
    flat = SurfaceSlope(0.95, significance=2.0)  # a level surface: the fit's noise is hardly fed forward
    for s in np.linspace(0.0, 0.1, 260):
        flat.update(s, 0.003 + 2e-5 * rng.standard_normal())
    assert abs(flat.slope) < 0.25 * abs(float(flat.theta[1])) + 1e-6
    crown = SurfaceSlope(0.9)
    errors = []
    for s in np.linspace(-0.05, 0.05, 260):
        crown.update(s, s**2 / (2 * 0.4))
        errors.append(crown.slope - s / 0.4)
    assert max(abs(e) for e in errors[60:]) < 0.1 * (0.1 / 0.4)


def test_jurys_bound_separates_a_stable_delayed_loop_from_an_unstable_one() -> None:
    """The thesis' axial gains (1 mm/N, 5 mm/(N·s)) at 33 Hz: 930 N/m; simulated, the delayed PI loop on a spring
    converges 10 % below it and diverges 10 % above."""
    bound = jury_bound_n_per_m(1.0, 5.0, DT)
    assert bound == pytest.approx(930.2, rel=1e-3)

    def final_error(k: float) -> float:
        f, integral = 0.0, 0.0
        for _ in range(400):
            df = 1.5 - f
            integral += DT * df
            f = k * (1e-3 * df + 5e-3 * integral)  # f_{k+1} = k·u_k
        return abs(1.5 - f)

    assert final_error(0.9 * bound) < 1e-3 and final_error(1.1 * bound) > 10.0


def test_the_gain_law_keeps_the_loop_inside_the_bound_at_any_stiffness() -> None:
    """For estimates from 10 N/m to 100 kN/m the scaled loop gains satisfy 2a + b < 2; at the nominal 300 N/m and
    below the integral gain is the thesis' own."""
    for k in np.geomspace(10.0, 1e5, 60):
        s_p, s_i = adaptive_gain_scales(k, 1.0, 5.0, DT, ADAPTIVE_KP_LOOP, ADAPTIVE_KI_LOOP)
        a, b = k * 1e-3 * s_p, k * 5e-3 * DT * s_i
        assert 2 * a + b < 2 and 0 < s_p <= 1 and 0 < s_i <= 1
    assert adaptive_gain_scales(300.0, 1.0, 5.0, DT, ADAPTIVE_KP_LOOP, ADAPTIVE_KI_LOOP)[1] == 1.0


def test_the_options_reach_the_controller() -> None:
    env = gym.make("fpgym/Irb140Polish-v1")
    policy = fpgym.make_expert(
        env,
        adaptive_stiffness=True,
        adaptive_kp_loop=0.4,
        adaptive_ki_loop=0.3,
        adaptive_prior_n_per_m=2000.0,
        adaptive_forgetting=0.9,
        adaptive_slope_forgetting=0.8,
        adaptive_slope_significance=3.0,
    )
    assert policy.adaptive_loop == (0.4, 0.3) and policy.rls.forgetting == 0.9 and policy.rls.k_prior == 2000.0
    assert policy.slope.forgetting == 0.8 and policy.slope.significance == 3.0
    assert fpgym.make_expert(env, adaptive_stiffness=True, adaptive_slope=False).slope is None
    # the cautious start: the gains for the prior, a = 0.4 → K_P = 0.2 mm/N, b = 0.3 → K_I = 5 mm/(N·s)·0.3/0.3
    assert policy.force_law.kp_mm_per_n[2] == pytest.approx(0.4 / 2.0)
    assert policy.force_law.ki_mm_per_ns[2] == pytest.approx(5.0 * min(1.0, 0.3 / (2000.0 * 5e-3 * DT)))
    assert fpgym.make_expert(env).force_law.kp_mm_per_n[2] == 1.0  # the fixed-gain expert is untouched
    with pytest.raises(ValueError, match="adaptive_forgetting"):
        fpgym.make_expert(env, adaptive_stiffness=True, adaptive_forgetting=1.5)
    with pytest.raises(ValueError, match="adaptive_slope_forgetting"):
        fpgym.make_expert(env, adaptive_stiffness=True, adaptive_slope_forgetting=0.0)
    with pytest.raises(ValueError, match="adaptive_slope_significance"):
        fpgym.make_expert(env, adaptive_stiffness=True, adaptive_slope_significance=-1.0)
    with pytest.raises(ValueError, match="adaptive_kp_loop"):
        fpgym.make_expert(env, adaptive_stiffness=True, adaptive_kp_loop=0.0)
    env.close()
    with pytest.raises(ValueError, match="surface tasks"):
        fpgym.make_expert(gym.make("fpgym/Irb140Insert-v1"), adaptive_stiffness=True)


def _episode(policy: str, level: str, seed: int, env_id: str = "fpgym/Irb140Polish-v1") -> tuple[dict, object]:
    env = fpgym.wrappers.Scorecard(gym.make(env_id, randomize=level))
    act = make_policy(policy, env, seed)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            env.close()
            return info["scorecard"], act


@pytest.mark.slow  # two whole episodes on the stiffest level (≈ 3 s, 6 s on a busy machine)
def test_on_the_stiffest_level_it_keeps_the_contact_where_the_fixed_gains_lose_it() -> None:
    """An ``ood-far`` episode (tuning seed 50001: 19.4× the nominal spring, 5.8 kN/m): the adaptive loop completes
    it with no contact lost and its estimate within a factor 1.5 of the spring; the fixed-gain expert does not
    complete it."""
    card, act = _episode("adaptive-stiffness", "ood-far", 50001)
    k = act.env.unwrapped.randomization["stiffness_scale"] * 300.0
    assert k > 5000.0
    assert card["complete"] and card["contact_loss_s"] == 0.0, card
    assert k / 1.5 < act.rls.k_n_per_m < 1.5 * k
    expert, _ = _episode("expert", "ood-far", 50001)
    assert not expert["complete"]


@pytest.mark.slow  # three whole episodes
def test_it_beats_the_fixed_gain_expert_on_a_stiff_train_episode() -> None:
    """Tuning seed 50002 at ``train`` (11.6× the nominal spring, 3.5 kN/m): the adaptive loop succeeds with a
    smaller e3 RMS and e3 max than the fixed-gain expert, which fails; zero actions fail."""
    adaptive, _ = _episode("adaptive-stiffness", "train", 50002)
    expert, _ = _episode("expert", "train", 50002)
    zero, _ = _episode("zero", "train", 50002)
    assert adaptive["success"] and not expert["success"] and not zero["success"]
    assert adaptive["force_err_rms_n"] < expert["force_err_rms_n"]
    assert adaptive["force_err_max_n"] < expert["force_err_max_n"]


@pytest.mark.slow  # ≈ 36 whole episodes
def test_the_tuning_script_prints_its_ceilings_and_the_validation(capsys: pytest.CaptureFixture) -> None:
    module = load_script("baselines/tune_adaptive_stiffness.py")
    assert module.main(["--quick", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "best: {'adaptive_kp_loop':" in out and "| train | adaptive-stiffness (" in out
    assert "| train | expert |" in out and "| train | expert-scheduled |" in out


def test_the_slope_feed_forward_reaches_the_commands() -> None:
    """On a tilted train episode the commands with the slope fed forward leave those without it once the tool
    slides, and the fit has read a slope."""
    actions = {}
    for slope in (True, False):
        env = gym.make("fpgym/Irb140Polish-v1", randomize="train")
        policy = fpgym.make_expert(env, adaptive_stiffness=True, adaptive_slope=slope)
        obs, _ = env.reset(seed=50000)
        rows = []
        for _ in range(320):
            rows.append(policy(obs))
            obs, *_ = env.step(rows[-1])
        actions[slope] = np.array(rows)
        if slope:
            assert policy.t_task is not None and abs(policy.slope.slope) > 1e-3
        env.close()
    assert np.max(np.abs(actions[True] - actions[False])) > 1e-5


def test_on_a_soft_workpiece_the_approach_sets_the_prior() -> None:
    """75 N/m (a quarter of the nominal spring, the soft end of ``ood-near``): the approach's ramp into the surface
    gives the fit a soft prior, so the estimate ends below 2× the spring (from the cautious prior alone it stayed
    near 580 N/m), the thesis' gains hold, and its e3 RMS is at most the fixed-gain expert's."""
    cards = {}
    for name, options in (("adaptive", {"adaptive_stiffness": True}), ("expert", {})):
        env = fpgym.wrappers.Scorecard(gym.make("fpgym/Irb140Polish-v1", stiffness_n_per_m=75.0))
        policy = fpgym.make_expert(env, **options)
        obs, _ = env.reset(seed=50000)
        while True:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                break
        cards[name] = info["scorecard"]
        if name == "adaptive":
            assert policy.approach_fit.samples >= 5 and policy.rls.k_n_per_m < 150.0
            assert policy.gain_scale == (1.0, 1.0)
        env.close()
    assert cards["adaptive"]["success"] and cards["adaptive"]["force_err_rms_n"] <= cards["expert"]["force_err_rms_n"]
