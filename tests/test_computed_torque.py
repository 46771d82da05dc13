"""Computed-torque control on the physics world: model, tracking bounds, gravity hold, saturation.

Tracking bounds come from the discrete loop. The world integrates with semi-implicit Euler at the
1 ms control period ``dt``, so, with an exact model, the error obeys per joint
``e' = ed - (dt / 2) qdd_r`` and ``ed' = -(Kp e + Kd ed + Ki z) + (dt / 2) qddd_r``: the sampled
loop lags the reference by half a step. Eliminating ``ed`` gives
``E(s) = -(dt / 2) Kd J(s) / (s + omega)^3`` with PID gains (``J`` the reference jerk), whose
impulse response ``t^2 exp(-omega t) / 2`` is positive with integral ``1 / omega^3``, so
``|e| <= (3 dt / 2) max|qddd_r| / omega^2``; and ``E(s) = -dt omega A(s) / (s + omega)^2`` with PD
gains, so ``|e| <= dt max|qdd_r| / omega``.
"""

from __future__ import annotations

import numpy as np
import pytest

from trocar.control import ComputedTorqueController, Gains, computed_torque
from trocar.errors import TrocarError
from trocar.kinematics import fk
from trocar.robots import iiwa14, instrument, scene
from trocar.sim.dynamics_model import ArmDynamicsModel, instrument_inertia
from trocar.sim.tracking import track
from trocar.sim.world import CONTROL_PERIOD, World

Q0 = np.array([0.0, 0.35, 0.0, -1.2, 0.0, 1.0, 0.0])
DQ = np.array([0.5, 0.3, -0.4, 0.4, 0.5, -0.4, 0.6])
OMEGA = 40.0
#: Margin over the linear bounds for what they leave out: the hand's coupling, the implicit
#: integration of joint damping and the second-order terms of the half-step expansion.
MARGIN = 1.25


def quintic(
    q0: np.ndarray, q1: np.ndarray, duration: float, hold: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest quintic move sampled every 1 ms, then a hold; returns q, qd, qdd, jerk."""
    t = np.arange(round((duration + hold) / CONTROL_PERIOD) + 1) * CONTROL_PERIOD
    s = np.minimum(t / duration, 1.0)[:, None]
    d = q1 - q0
    q = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * d
    qd = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * d
    qdd = (60 * s - 180 * s**2 + 120 * s**3) / duration**2 * d
    jerk = (60 - 360 * s + 360 * s**2) / duration**3 * d
    moving = (t <= duration)[:, None]
    return q, qd * moving, qdd * moving, jerk * moving


@pytest.fixture(scope="module")
def world() -> World:
    return World()


@pytest.fixture(scope="module")
def dynamics() -> ArmDynamicsModel:
    return ArmDynamicsModel()


def test_inverse_dynamics_is_mass_matrix_times_acceleration_plus_bias(
    dynamics: ArmDynamicsModel,
) -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX) * 0.8
        qd, qdd = rng.normal(0, 1, 7), rng.normal(0, 3, 7)
        M = dynamics.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0.0
        expected = M @ qdd + dynamics.bias(q, qd)
        np.testing.assert_allclose(dynamics.inverse_dynamics(q, qd, qdd), expected, atol=1e-9)


def test_payload_adds_the_gradient_of_its_potential_energy(dynamics: ArmDynamicsModel) -> None:
    mass, p_EC = 0.7, np.array([0.01, -0.02, 0.15])
    q, h = Q0 + 0.1, 1e-6

    def height(qq: np.ndarray) -> float:
        return float((np.asarray(scene.X_WB) @ fk(qq) @ np.append(p_EC, 1.0))[2])

    grad = np.array([(height(q + h * e) - height(q - h * e)) / (2 * h) for e in np.eye(7)])
    before = dynamics.bias(q, np.zeros(7))
    dynamics.set_payload(mass, p_EC=p_EC, I_C=np.diag([1e-3, 2e-3, 2.5e-3]))
    try:
        added = dynamics.bias(q, np.zeros(7)) - before
    finally:
        dynamics.set_payload(0.0)
    np.testing.assert_allclose(added, mass * 9.81 * grad, atol=1e-7)
    np.testing.assert_allclose(dynamics.bias(q, np.zeros(7)), before, atol=1e-12)


def test_the_held_instruments_inertia_is_its_box_and_cylinder_about_their_centre() -> None:
    # Handle: a 0.10 x 0.05 x 0.15 m box of 0.15 kg centred 0.075 m behind the body origin;
    # shaft: a 10 mm, 0.415 m cylinder of 0.05 kg centred 0.2075 m ahead (instrument.xml).
    m_h, (a, b, c), z_h = 0.15, (0.10, 0.05, 0.15), -0.075
    m_s, r, length, z_s = 0.05, 0.005, 0.415, 0.2075
    z_c = (m_h * z_h + m_s * z_s) / (m_h + m_s)
    box = m_h / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    rod = m_s * np.array([(3 * r * r + length**2) / 12] * 2 + [r * r / 2])
    shift = np.array([1.0, 1.0, 0.0])  # the parallel axis term is across the shaft only
    expected = np.diag(box + m_h * (z_h - z_c) ** 2 * shift + rod + m_s * (z_s - z_c) ** 2 * shift)
    np.testing.assert_allclose(instrument_inertia(), expected, rtol=1e-9, atol=1e-15)


def test_holding_the_instrument_adds_its_rigid_body_inertia(dynamics: ArmDynamicsModel) -> None:
    # M(q) gains J^T [m I, m [p]x^T; ...; I_C] J of the payload: checked through its kinetic
    # energy along a joint velocity, 1/2 (m |v_C|^2 + w^T I_C w), with v_C and w by differences.
    q, qd, h = Q0 + 0.1, np.linspace(0.3, -0.2, 7), 1e-6
    X_EI = np.eye(4)
    X_EI[:3, 3] = [0.0, 0.02, 0.1]
    X_EI[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    before = dynamics.mass_matrix(q)
    dynamics.hold_instrument(X_EI)
    try:
        added = dynamics.mass_matrix(q) - before
    finally:
        dynamics.set_payload(0.0)
    p_EC = X_EI[:3, :3] @ instrument.P_I_COM + X_EI[:3, 3]
    X0, X1 = fk(q - h * qd), fk(q + h * qd)
    v = (X1[:3, :3] @ p_EC + X1[:3, 3] - X0[:3, :3] @ p_EC - X0[:3, 3]) / (2 * h)
    dR = (X1[:3, :3] - X0[:3, :3]) / (2 * h) @ fk(q)[:3, :3].T
    w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
    R_WI = fk(q)[:3, :3] @ X_EI[:3, :3]
    energy = instrument.MASS * v @ v + w @ R_WI @ instrument_inertia() @ R_WI.T @ w
    assert qd @ added @ qd == pytest.approx(energy, rel=1e-6)


def test_gains_from_bandwidth_place_a_triple_pole() -> None:
    gains = Gains.from_bandwidth(OMEGA)
    # (s + w)^3 = s^3 + 3 w s^2 + 3 w^2 s + w^3
    poles = np.roots([1.0, gains.kd[0], gains.kp[0], gains.ki[0]])
    np.testing.assert_allclose(poles, -OMEGA, atol=1e-2)
    with pytest.raises(TrocarError, match="omega"):
        Gains.from_bandwidth(0.0)


def test_pid_tracks_a_quintic_move_within_the_half_step_lag_bound(
    world: World, dynamics: ArmDynamicsModel
) -> None:
    q, qd, qdd, jerk = quintic(Q0, Q0 + DQ, 1.5, hold=0.3)
    controller = ComputedTorqueController(dynamics, gains=Gains.from_bandwidth(OMEGA))
    result = track(world, controller, q, qd, qdd)
    bound = 1.5 * CONTROL_PERIOD * np.abs(jerk).max(axis=0) / OMEGA**2
    assert np.all(np.abs(result.error).max(axis=0) <= MARGIN * bound)
    assert result.max_error < 1e-3
    # After the hold of 12 / omega the triple pole has decayed by exp(-12) (1 + 12 + 72).
    assert np.abs(result.error[-1]).max() < 1e-7
    assert result.saturated_ticks == 0
    assert result.mujoco_warnings == 0


def test_pd_tracking_error_matches_the_acceleration_lag_bound(
    world: World, dynamics: ArmDynamicsModel
) -> None:
    q, qd, qdd, _ = quintic(Q0, Q0 + DQ, 1.5)
    gains = Gains.from_bandwidth(OMEGA, integral=False)
    result = track(world, ComputedTorqueController(dynamics, gains=gains), q, qd, qdd)
    bound = CONTROL_PERIOD * np.abs(qdd).max(axis=0) / OMEGA
    peak = np.abs(result.error).max(axis=0)
    assert np.all(peak <= MARGIN * bound)
    # The bound is the static gain of the lag, reached where qdd_r peaks: it is tight.
    assert np.all(peak >= 0.5 * bound)
    assert result.mujoco_warnings == 0


def test_model_gravity_compensation_alone_holds_a_static_pose(
    world: World, dynamics: ArmDynamicsModel
) -> None:
    n = round(1.0 / CONTROL_PERIOD)
    zero = np.zeros(7)
    no_feedback = Gains(kp=zero, kd=zero, ki=zero, integral_limit=zero)
    result = track(
        world,
        ComputedTorqueController(dynamics, gains=no_feedback),
        np.tile(Q0, (n, 1)),
        np.zeros((n, 7)),
        np.zeros((n, 7)),
    )
    assert np.abs(world.q - Q0).max() < 1e-6
    assert result.max_error < 1e-6
    assert result.mujoco_warnings == 0


def test_an_infeasible_reference_saturates_and_the_integral_stays_clamped(
    world: World, dynamics: ArmDynamicsModel
) -> None:
    # 0.5 rad of joint 1 in 0.1 s needs a peak 289 rad/s^2: several times the 320 N m it has.
    q1 = Q0 + np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    q, qd, qdd, _ = quintic(Q0, q1, 0.1, hold=0.5)
    controller = ComputedTorqueController(dynamics)
    result = track(world, controller, q, qd, qdd)
    assert result.saturated_ticks > 0
    assert np.all(np.abs(result.tau) <= iiwa14.TAU_MAX)
    assert world.clipped_steps == 0  # the controller clipped before the world had to
    assert np.all(np.abs(controller.integral) <= controller.gains.integral_limit)
    # Once the reference is feasible again (the hold), the arm recovers.
    assert np.abs(result.error[-1]).max() < 1e-6
    assert result.mujoco_warnings == 0


def test_computed_torque_reports_saturated_joints_only() -> None:
    class Unit:
        def mass_matrix(self, q: np.ndarray) -> np.ndarray:
            return np.eye(7)

        def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            return np.zeros(7)

        def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
            return qdd

    zero = np.zeros(7)
    qdd_ref = np.array([500.0, 0, 0, 0, 0, -50.0, 1.0])
    out = computed_torque(
        Unit(),
        zero,
        zero,
        zero,
        zero,
        qdd_ref,
        integral=zero,
        gains=Gains.from_bandwidth(),
        tau_max=np.asarray(iiwa14.TAU_MAX),
    )
    np.testing.assert_array_equal(out.saturated, [True, False, False, False, False, True, False])
    # The acceleration is scaled as a whole by 320 / 500, the tightest joint: its direction is kept.
    np.testing.assert_allclose(out.tau, 0.64 * qdd_ref)
    np.testing.assert_allclose(out.tau_unsaturated, qdd_ref)
