"""The thesis' position-based force/moment laws and contact machine (docs/position_force.md)."""

from __future__ import annotations

import numpy as np
import pytest

from fpgym.controllers.planner import rotation
from fpgym.controllers.position_force import (
    ContactFSM,
    ContactState,
    ForceLaw,
    MomentLaw,
    orientation_error,
    quat_conj,
    quat_exp,
    quat_from_matrix,
    quat_mul,
    quat_to_matrix,
)


def test_quaternion_helpers_and_eq26_identity() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        axis = rng.normal(size=3)
        r = rotation(axis / np.linalg.norm(axis), rng.uniform(0, 3))
        q = quat_from_matrix(r)
        assert np.allclose(quat_to_matrix(q), r, atol=1e-12)
        q_d, q_r = quat_exp(rng.normal(size=3)), quat_exp(rng.normal(size=3))
        eta_d, eps_d, eta_r, eps_r = q_d[0], q_d[1:], q_r[0], q_r[1:]
        e26 = eta_r * eps_d - eta_d * eps_r - np.cross(eps_d, eps_r)  # (26) as printed
        assert np.allclose(orientation_error(q_d, q_r), e26)
        assert np.allclose(quat_mul(q, quat_conj(q)), [1, 0, 0, 0])


def test_force_law_units_and_sign() -> None:
    """Too little force (Δf > 0) moves the tool further along +z_e (into the surface); gains are mm/N."""
    law = ForceLaw(dt=0.03)
    p_c = law(np.array([0, 0, 1.5]), np.array([0, 0, 0.5]), np.eye(3))
    assert p_c[2] == pytest.approx(1e-3 * (1.0 * 1.0 + 5.0 * 0.03 * 1.0))  # (K_P + K_I T) Δf, in metres
    assert p_c[0] == 0.0  # x not controlled: K_Pf = K_If = 0
    held = law(np.zeros(3), np.ones(3), np.eye(3), active=False)  # inputs forced to 0: only the integral acts
    assert np.allclose(held, 1e-3 * np.array([0.0, 0.0, 5.0 * 0.03 * 1.0]))
    rotated = ForceLaw(dt=0.03)(np.array([0, 0, 1.0]), np.zeros(3), np.diag([1.0, -1.0, -1.0]))
    assert rotated[2] < 0  # z_e into the surface = −z of the base


@pytest.mark.parametrize("k_e_n_per_m, stable", [(300.0, True), (5000.0, False)])
def test_force_loop_on_a_spring(k_e_n_per_m: float, stable: bool) -> None:
    """Discrete PI against a linear spring with one sample of delay: stable for k_e up to ~0.9 N/mm
    (docs/position_force.md, "Gain units and stability")."""
    law = ForceLaw(dt=0.03)
    x = 0.0  # tool penetration into the spring [m]
    f_hist = []
    for _ in range(400):
        f_e = k_e_n_per_m * max(x, 0.0)
        x = law(np.array([0, 0, 1.5]), np.array([0, 0, f_e]), np.eye(3))[2]  # reached within one sample
        f_hist.append(f_e)
    if stable:
        assert f_hist[-1] == pytest.approx(1.5, abs=1e-3)
    else:
        assert max(abs(f - 1.5) for f in f_hist[-20:]) > 1.0


def test_moment_law_orientation_loop() -> None:
    """docs/position_force.md, "Orientation loop at 33 Hz": with a constant ω_c the commanded orientation settles
    2|ω_c|/K_O from Q_d; at 33 Hz with K_O = 100
    the error alternates with factor −0.5 (stable)."""
    law = MomentLaw(kp=0.0, ki=0.0, ko=100.0, dt=0.03)
    q_d = np.array([1.0, 0, 0, 0])
    law.reset(quat_exp(np.array([0.0, 0.2, 0.0])))
    angles = []
    for _ in range(3):
        q = law(np.zeros(3), np.zeros(3), np.eye(3), q_d)
        angles.append(2 * np.arccos(min(1.0, abs(q[0]))))
    assert angles[0] == pytest.approx(0.1, abs=2e-3) and angles[1] == pytest.approx(0.05, abs=2e-3)
    law = MomentLaw(kp=1.0, ki=0.0, ko=100.0, axes=(0, 1, 0), dt=0.03)
    law.reset(q_d)
    for _ in range(200):
        q = law(np.array([0, 0.3, 0]), np.zeros(3), np.eye(3), q_d)  # ω_c = K_Pm Δμ = 0.3 rad/s
    assert 2 * np.arccos(q[0]) == pytest.approx(2 * 0.3 / 100, rel=1e-2)  # 0.006 rad


def test_contact_machine_order_and_no_way_back() -> None:
    fsm = ContactFSM(h_d=1.5, t1=0.3, t2=0.9, count=5)
    fsm.reset(0.0)
    t, states = 0.0, []
    samples = [0.0] * 10 + [3.0] * 5 + [1.5] * 30 + [0.0] * 5 + [1.5] * 60
    for k, h in enumerate(samples):
        t = k * 0.03
        states.append(fsm.update(t, h, trajectory_done=k == len(samples) - 1))
        assert (not fsm.pi_active) or states[-1] >= ContactState.FORCE_STAB
    order = [s for _, s in fsm.history]
    assert order == [ContactState.APPROACH, ContactState.FORCE_STAB, ContactState.TASK, ContactState.STOP]
    assert all(a <= b for a, b in zip(states, states[1:]))  # never back, even when the force drops to 0
    first_stab = states.index(ContactState.FORCE_STAB)
    # the t1 wait: no TASK before t1 + count samples, even though the force is in band right away
    assert states[first_stab + int(0.3 / 0.03) + 3] == ContactState.FORCE_STAB
