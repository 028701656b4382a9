"""The jam supervisor's pure logic (fpgym.controllers.insertion): the wedging signature, the search's geometry and
its state machine, on synthetic wrench histories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fpgym.controllers.insertion import IDLE, JAM_CONFIG, JamConfig, JamDetector, JamSupervisor, spiral_point

DT = 0.03  # the IRB140's link period [s]


def _feed(detector: JamDetector, depths: np.ndarray, force_n: float, moment: tuple[float, float]) -> list[bool]:
    return [detector.update(d, force_n, np.array(moment), 1.0) for d in depths]


def test_the_detector_fires_on_a_wedged_peg_and_not_on_a_clean_insertion() -> None:
    """Wedged: the depth stalls at 8 mm at the target force with 0.1 N·m about y (as measured on a wedged IRB140
    episode); clean: the peg slides 8 mm/s with a small moment; seated or free: a stall without a moment, or a moment
    without the force."""
    n = 60
    wedged = _feed(JamDetector(JAM_CONFIG, DT), 8e-3 + 1e-5 * np.arange(n), 0.95, (0.0, -0.1))
    assert not any(wedged[:20]) and all(wedged[25:])  # once the window (0.6 s) is full
    clean = _feed(JamDetector(JAM_CONFIG, DT), 8e-3 + 8e-3 * DT * np.arange(n), 0.95, (0.0, 0.01))
    assert not any(clean)
    sliding_tilted = _feed(JamDetector(JAM_CONFIG, DT), 8e-3 + 8e-3 * DT * np.arange(n), 0.95, (0.0, -0.1))
    assert not any(sliding_tilted)  # a moment alone is no jam while the peg advances
    seated = _feed(JamDetector(JAM_CONFIG, DT), np.full(n, 0.03), 1.0, (0.002, 0.005))
    assert not any(seated)
    unloaded = _feed(JamDetector(JAM_CONFIG, DT), np.full(n, 8e-3), 0.1, (0.0, -0.1))
    assert not any(unloaded)  # the axial force is not at its target: the peg is not pushed
    ringing = JamDetector(JAM_CONFIG, DT)  # the force loop rings on a stiff fixture: ±2 N about the target
    assert not any(ringing.update(8e-3, 1.0 + 2.0 * (-1) ** k, np.array([0.0, -0.1]), 1.0) for k in range(n))


def test_the_spiral_grows_by_its_pitch_per_turn_and_stays_bounded() -> None:
    pitch, step, r_max = 2.5e-4, math.pi / 2, 1e-3
    radii = np.array([np.linalg.norm(spiral_point(k, pitch, step, r_max)) for k in range(40)])
    assert radii[3] == pytest.approx(pitch) and radii[7] == pytest.approx(2 * pitch)  # one turn: four points
    assert np.all(np.diff(radii[:16]) > 0) and np.all(radii <= r_max + 1e-15) and radii[-1] == pytest.approx(r_max)
    angles = [math.atan2(*spiral_point(k, pitch, step, r_max)[::-1]) for k in range(4)]
    assert np.allclose(np.diff(np.unwrap(angles)), step)


def _run(sup: JamSupervisor, steps: int, depth_m: float, moment: tuple[float, float], t0: float = 0.0) -> list:
    return [sup.step(t0 + k * DT, depth_m, 0.95, np.array(moment), 1.0, 0.0, True) for k in range(steps)]


def test_the_supervisor_is_idle_without_a_jam_then_backs_off_and_tilts_against_the_moment() -> None:
    sup = JamSupervisor(JAM_CONFIG, DT, 0.03)
    clean = [sup.step(k * DT, 1e-3 + 8e-3 * k * DT, 0.95, np.array([0.0, -0.1]), 1.0, 1e-3, True) for k in range(80)]
    assert all(c is IDLE for c in clean) and sup.jams == 0 and sup.held_s == 0.0
    sup.reset()
    cmds = _run(sup, 200, 8e-3, (0.0, -0.1))
    assert sup.jams >= 1
    first = next(i for i, c in enumerate(cmds) if not c.idle)
    backoff = cmds[first]
    assert backoff.hold and backoff.force_offset_n == pytest.approx(-1.0 - JAM_CONFIG.backoff_n)
    tilts = np.array([c.tilt_rad for c in cmds])
    assert np.all(tilts[:, 0] == 0.0) and tilts[-1, 1] > 0  # about y, against the negative moment
    steps = np.round(tilts[-1, 1] / JAM_CONFIG.tilt_step_rad, 9)
    assert steps == int(steps) and steps == sup.jams  # one step per jam, once ramped in
    other = JamSupervisor(JAM_CONFIG, DT, 0.03)
    assert np.array([c.tilt_rad for c in _run(other, 200, 8e-3, (0.1, 0.0))])[-1, 0] < 0  # about x, against it


def test_the_back_off_ends_once_the_peg_has_risen_its_distance() -> None:
    sup = JamSupervisor(JAM_CONFIG, DT, 0.03)
    _run(sup, 21, 8e-3, (0.0, -0.1))  # the window fills: a jam at 8 mm
    assert sup.mode == "backoff"
    sup.step(21 * DT, 8e-3 - 0.5 * JAM_CONFIG.backoff_m, 0.0, np.zeros(2), 1.0, 0.0, True)
    assert sup.mode == "backoff"  # risen half of it, well within backoff_s
    sup.step(22 * DT, 8e-3 - JAM_CONFIG.backoff_m, 0.0, np.zeros(2), 1.0, 0.0, True)
    assert sup.mode == "realign"


def test_the_tilt_search_is_bounded_and_a_seated_peg_is_left_alone() -> None:
    cfg = JamConfig(tilt_step_rad=math.radians(2.0), max_tilt_rad=math.radians(3.0), rearm_s=0.1)
    sup = JamSupervisor(cfg, DT, 0.03)
    cmds = _run(sup, 1500, 8e-3, (0.0, -0.1))
    assert sup.jams >= 3 and max(c.tilt_rad[1] for c in cmds) == pytest.approx(math.radians(3.0))
    seated = JamSupervisor(JAM_CONFIG, DT, 0.03)
    assert all(c is IDLE for c in _run(seated, 200, 0.0295, (0.0, -0.1)))  # within the depth margin: home


def test_the_plan_waits_while_it_runs_ahead_of_a_peg_short_of_its_seat() -> None:
    sup = JamSupervisor(JAM_CONFIG, DT, 0.03)
    ahead = sup.step(0.0, 0.01, 0.95, np.zeros(2), 1.0, 2 * JAM_CONFIG.lag_m, True)
    assert ahead.hold and ahead.force_offset_n == 0.0 and sup.held_s == pytest.approx(DT)
    assert sup.step(DT, 0.01, 0.95, np.zeros(2), 1.0, 0.5 * JAM_CONFIG.lag_m, True) is IDLE
    assert sup.step(2 * DT, 0.01, 0.95, np.zeros(2), 1.0, 2 * JAM_CONFIG.lag_m, False) is IDLE  # not in contact
    assert sup.step(3 * DT, 0.0295, 0.95, np.zeros(2), 1.0, 2 * JAM_CONFIG.lag_m, True) is IDLE  # home


def test_the_spiral_search_moves_the_peg_laterally_instead_of_tilting_it() -> None:
    cfg = JamConfig(search="spiral")
    sup = JamSupervisor(cfg, DT, 0.03)
    last = _run(sup, 200, 8e-3, (0.0, -0.1))[-1]
    assert last.tilt_rad == (0.0, 0.0)
    expected = spiral_point(sup.jams - 1, cfg.spiral_pitch_m, cfg.spiral_step_rad, cfg.spiral_max_m)
    assert np.allclose(last.lateral_m, expected) and np.linalg.norm(expected) > 0


def test_a_bad_setting_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="unknown search 'zigzag'"):
        JamConfig(search="zigzag")
    with pytest.raises(ValueError, match="tilt_step_rad must be > 0"):
        JamConfig(tilt_step_rad=0.0)
