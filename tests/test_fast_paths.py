"""The tick loop's fast paths give the same bits as the general code they replace.

The single-pose helpers of :mod:`trocar.geometry.single`, the wall, the RCM loop's geometry and
the controller's trimmed dynamics model are checked against the batched or original computation
on random inputs: equal, not merely close (the physics run's time series must not change).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import pytest

from trocar.errors import ShapeError
from trocar.geometry import se3, single, so3
from trocar.rcm.frames import swing, unit
from trocar.rcm.metrics import rcm_error, rcm_error_vector, wall_contact
from trocar.robots import iiwa14
from trocar.sim.dynamics_model import PAYLOAD_BODY, ArmDynamicsModel, controller_spec

N = 2000


def _rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return np.array([so3.matrix_from_quaternion(v) for v in q])


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, :3] = _rotations(rng, n)
    X[:, :3, 3] = rng.normal(size=(n, 3))
    return X


def _same(a: object, b: object) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))


def test_single_pose_helpers_equal_the_batched_ones_bit_for_bit() -> None:
    rng = np.random.default_rng(1)
    X, Y = _poses(rng, N), _poses(rng, N)
    # Rotations a tiny angle apart too (the atan2 form matters there).
    tiny = np.array([so3.axis_angle(unit(rng.normal(size=3), "a"), 1e-9) for _ in range(50)])
    for k in range(N):
        v, w = rng.normal(size=3), rng.normal(size=3)
        q = rng.normal(size=4)
        assert _same(single.inverse(X[k]), se3.invert_pose(X[k]))
        assert _same(single.pose(X[k, :3, :3], v), se3.make_pose(X[k, :3, :3], v))
        assert single.rotation_distance(X[k, :3, :3], Y[k, :3, :3]) == so3.rotation_distance(
            X[k, :3, :3], Y[k, :3, :3]
        )
        assert _same(single.rotation_of_quaternion(q), so3.matrix_from_quaternion(q))
        qpos = np.concatenate([v, q])
        assert _same(single.pose_of_qpos(qpos), se3.make_pose(so3.matrix_from_quaternion(q), v))
        assert single.rcm_error(w, v, X[k, :3, 2] * 1.3) == float(
            rcm_error(w, v, X[k, :3, 2] * 1.3)
        )
        assert _same(single.cross(v, w), np.cross(v, w))
        assert _same(single.skew(v), so3.skew(v))
        assert single.norm(v) == float(np.linalg.norm(v))
        assert single.norm(X[k, :3, 0]) == float(np.linalg.norm(X[k, :3, 0]))
        assert single.norm_last(v) == float(np.linalg.norm(v, axis=-1))
        angle = float(rng.uniform(-4.0, 4.0))
        axis = unit(v, "v")
        assert _same(single.axis_angle(axis, angle), so3.axis_angle(axis, angle))
    for R in tiny:
        assert single.rotation_distance(np.eye(3), R) == so3.rotation_distance(np.eye(3), R)
        assert 0.0 < single.rotation_distance(np.eye(3), R) < 2e-9


def test_the_rcm_loops_geometry_equals_the_general_functions() -> None:
    from trocar.control import rcm_loop

    rng = np.random.default_rng(2)
    for _ in range(N):
        R = _rotations(rng, 1)[0]
        u = R[:, 2]
        d = unit(u + 0.3 * rng.normal(size=3), "d")
        assert _same(rcm_loop._swing(u, d), swing(u, d))
        c = rng.normal(size=3)
        assert _same(rcm_loop._unit(c, "c"), unit(c, "c"))


def test_the_rcm_error_of_one_update_equals_rcm_error_vector() -> None:
    from trocar.control.rcm_loop import RcmLoop, RcmLoopOptions

    rng = np.random.default_rng(3)
    for _ in range(200):
        fulcrum = rng.normal(size=3)
        loop = RcmLoop(
            X_WB=np.eye(4), X_ET=np.eye(4), fulcrum=fulcrum, options=RcmLoopOptions(enabled=False)
        )
        p, x = rng.normal(size=3), unit(rng.normal(size=3), "x")
        step = loop.step(np.zeros(7), psi=0.0, gc=(1, 1, 1), axis_point=p, axis_direction=x)
        # The old step made the direction a unit vector, then rcm_error_vector normalised it again.
        expected = rcm_error_vector(fulcrum, p, unit(x, "axis_direction"))
        assert _same(step.error, expected)
        assert step.e_rcm == float(np.linalg.norm(expected))


def _instrument_near(
    world: Any, X_WF: np.ndarray, rng: np.random.Generator, n: int
) -> Iterator[int]:
    """Put instrument_1 at ``n`` random poses near the port (5 cm, mostly upright), one per item."""
    d, a = world.data, world.scene.instrument_qpos
    for k in range(n):
        d.qpos[a : a + 3] = X_WF[:3, 3] + rng.normal(scale=0.05, size=3)
        quaternion = rng.normal(size=4) * [3.0, 1.0, 1.0, 1.0]
        d.qpos[a + 3 : a + 7] = quaternion / np.linalg.norm(quaternion)
        yield k


def test_the_wall_applies_the_force_of_wall_contact() -> None:
    from trocar.sim.wall import AbdominalWall
    from trocar.sim.world import World

    rng = np.random.default_rng(4)
    with World() as world:
        d = world.data
        assert d is not None
        X_WF = world.scene.fulcrum_pose("F2")
        wall = AbdominalWall(world.model, instrument="instrument_1", X_WF=X_WF, capture_radius=1.0)
        body = world.model.body("instrument_1").id
        active = 0
        for _ in _instrument_near(world, X_WF, rng, 300):
            force = wall.apply(d)
            p = np.array(d.site_xpos[wall._axis])
            x = np.array(d.site_xmat[wall._axis]).reshape(3, 3)[:, 2]
            contact = wall_contact(X_WF[:3, 3], X_WF[:3, 2], p, x, wall.stiffness)
            assert _same(force.crossing, contact.crossing)
            assert force.e_s == float(contact.e_s)
            active += force.active
            if force.active:
                assert _same(force.force, contact.force)
                qfrc = np.zeros(world.model.nv)
                mujoco.mj_applyFT(
                    world.model, d, contact.force, np.zeros(3), contact.crossing, body, qfrc
                )
                assert _same(d.qfrc_applied[wall._dofs], qfrc[wall._dofs])
                com = np.array(d.xipos[body])
                assert _same(force.torque, np.cross(contact.crossing - com, contact.force))
        assert active > 20


def _full_controller_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The controller's model as it was built before it was trimmed to the arm."""
    model = controller_spec(trimmed=False).compile()
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("payload", [False, True])
def test_the_trimmed_dynamics_model_gives_the_inverse_dynamics_of_the_full_one(
    payload: bool,
) -> None:
    rng = np.random.default_rng(5)
    fast = ArmDynamicsModel()
    m, d = _full_controller_model()
    if payload:
        X_EI = se3.make_pose(so3.rot_x(0.3), [0.01, -0.02, 0.15])
        fast.hold_instrument(X_EI)
        b = m.body(PAYLOAD_BODY).id
        b_fast = fast.model.body(PAYLOAD_BODY).id
        for name in ("body_mass", "body_ipos", "body_inertia", "body_iquat", "body_sameframe"):
            getattr(m, name)[b] = getattr(fast.model, name)[b_fast]
    hand = np.array([m.joint(n).qposadr[0] for n in fast_hand_joints()])
    rne = np.zeros(m.nv)
    for _ in range(500):
        q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX)
        qd, qdd = rng.normal(size=7), rng.normal(scale=5.0, size=7)
        q_hand = rng.uniform(0.0, 1.0, size=8)
        fast.set_hand_qpos(q_hand)
        tau = fast.inverse_dynamics(q, qd, qdd)
        d.qpos[:] = 0.0
        d.qpos[:7] = q
        d.qpos[hand] = q_hand
        d.qvel[:] = 0.0
        d.qvel[:7] = qd
        d.qacc[:] = 0.0
        d.qacc[:7] = qdd
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_rne(m, d, 1, rne)
        expected = rne[:7] + m.dof_armature[:7] * qdd + m.dof_damping[:7] * qd
        assert _same(tau, expected)


def fast_hand_joints() -> tuple[str, ...]:
    from trocar.robots import bh282

    return tuple(bh282.JOINT_NAMES)


def test_ik_configuration_of_one_pose_equals_the_batched_solve() -> None:
    from trocar.kinematics import fk, ik_configuration
    from trocar.kinematics.redundancy import GLOBAL_CONFIGURATIONS

    rng = np.random.default_rng(6)
    q = rng.uniform(iiwa14.Q_MIN, iiwa14.Q_MAX, size=(300, 7))
    X = fk(q)
    psi = rng.uniform(-np.pi, np.pi, size=300)
    for k in range(300):
        gc = GLOBAL_CONFIGURATIONS[k % 8]
        one = ik_configuration(X[k], float(psi[k]), gc)
        batched = ik_configuration(X[k : k + 1], psi[k : k + 1], gc)[0]
        assert _same(one, batched)
    with pytest.raises(ShapeError):
        ik_configuration(X[0], 0.0, (1.0, 0.0, 1.0))


def test_the_tick_log_holds_every_sample_and_command_and_the_rim_force_is_sensed() -> None:
    from trocar.planning.trajectory import SampledTrajectory
    from trocar.sim.controllers import JointReference, JointTracker
    from trocar.sim.loop import run_loop
    from trocar.sim.world import World
    from trocar.task.motion import arm_controller

    class Watch:
        name = "watch"

        def __init__(self, world: World) -> None:
            self.world = world
            self.samples: list[object] = []
            self.commands: list[object] = []
            # The rim force of the contacts before each tick's sense: those of the step before.
            self.contacts: list[float] = []
            step = world.step

            def stepped(tau: object, hand: object = None) -> bool:
                clipped = step(tau, hand)  # type: ignore[arg-type]
                self.contacts.append(world.contact_force("instrument_1", "phantom"))
                return clipped

            world.step = stepped  # type: ignore[method-assign]

        def check(self, k: int, sample: object, previous: object) -> None:
            self.samples.append(sample)
            if previous is not None:
                self.commands.append(previous)
            return None

    with World() as world:
        # Drop the instrument onto the phantom, so that the rim force is not zero.
        X = world.scene.fulcrum_pose("F2")
        X[:3, 3] += [0.0, -0.05, 0.03]
        X[:3, :3] = so3.rot_y(np.pi / 2)
        world.place_instrument("instrument_1", X)
        n = 60
        q0 = world.q
        sampled = SampledTrajectory(
            t=np.arange(n) * 1e-3,
            segment=np.zeros(n, dtype=np.int64),
            phase=np.array(["hold"] * n),
            q=np.tile(q0, (n, 1)),
            qd=np.zeros((n, 7)),
            qdd=np.zeros((n, 7)),
        )
        watch = Watch(world)
        watch.contacts.append(world.contact_force("instrument_1", "phantom"))
        tracker = JointTracker(
            JointReference.from_sampled(sampled, hand=np.zeros(4)), arm_controller(None)
        )
        log = run_loop(world, tracker, n, monitors=(watch,)).log
    assert log.n == n
    for name in ("t", "q", "qd", "tip", "axis", "R_WT", "X_WI", "tactile", "slip_m", "rim_force"):
        stacked = np.asarray([getattr(s, name) for s in watch.samples])
        assert _same(log[name], stacked), name
    for name in ("hand", "q_ref", "tip_ref", "q_error_max", "rcm_correction"):
        stacked = np.asarray([getattr(c, name) for c in watch.commands])
        assert _same(log[name][:-1], stacked), name
    assert log["phase"].tolist() == ["hold"] * n
    rim = np.array([s.rim_force for s in watch.samples])  # type: ignore[attr-defined]
    assert _same(rim, np.array(watch.contacts[:n]))
    assert rim.max() > 0.01


def test_joining_logs_at_once_equals_adding_them_one_by_one() -> None:
    from trocar.sim.loop import TickLog, empty_log, join_logs

    rng = np.random.default_rng(5)

    def log(n: int, start: float) -> TickLog:
        return TickLog(
            arrays={
                "t": start + np.arange(n) * 1e-3,
                "q": rng.normal(size=(n, 7)),
                "phase": np.array(["pivot"] * n),
            },
            wall_s=float(rng.uniform()),
            tick_s=rng.uniform(size=n),
            saturated_ticks=int(rng.integers(5)),
            ik_failures=int(rng.integers(5)),
            warnings=int(rng.integers(5)),
        )

    a, b, c = log(4, 0.0), log(3, 0.004), log(5, 0.007)
    added, joined = (a + b) + c, join_logs([a, empty_log(), b, c])
    assert set(joined.arrays) == set(added.arrays)
    for name in added.arrays:
        assert np.array_equal(joined[name], added[name]), name
    assert _same(joined.tick_s, added.tick_s)
    assert (joined.wall_s, joined.saturated_ticks, joined.ik_failures, joined.warnings) == (
        added.wall_s,
        added.saturated_ticks,
        added.ik_failures,
        added.warnings,
    )
    assert join_logs([a]) is a
    assert join_logs([]).n == 0


def test_the_finger_ik_of_one_point_equals_the_batched_one() -> None:
    from trocar.kinematics.barrett import finger_fk, finger_ik, finger_ik_one
    from trocar.robots import bh282

    rng = np.random.default_rng(6)
    solved = 0
    for finger in (1, 2, 3):
        spread = bh282.FINGER_SPREAD_RANGES[finger - 1]
        targets = [np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, 0.5])]
        for _ in range(N // 2):
            if rng.uniform() < 0.6:  # near the workspace (inside, on and past the limits)
                q = [rng.uniform(*spread), rng.uniform(*bh282.PROXIMAL_RANGE), 0.0]
                q[2] = rng.uniform(*bh282.DISTAL_RANGE)
                targets.append(finger_fk(q) + rng.normal(size=3) * 1e-3 * rng.uniform())
            else:
                targets.append(rng.normal(size=3) * 0.1)
        for p in targets:
            batched = finger_ik(p, finger=finger)
            assert _same(finger_ik_one(p, finger), batched), (finger, p)
            solved += int(np.isfinite(batched).all())
    assert solved > N // 2


def test_a_sense_before_each_step_gives_the_bits_of_whole_mujoco_steps() -> None:
    import mujoco

    from trocar.sim.world import World

    rng = np.random.default_rng(7)
    with World() as split, World() as whole:
        # The whole steps evaluate MuJoCo's sensors in every step; the split ones on demand.
        whole.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0])
        split.reset(q0)
        whole.reset(q0)
        for k in range(200):
            tau = rng.normal(scale=5.0, size=7)
            hand = rng.uniform(0.0, 1.0, size=4)
            if k:  # the touch cells of the last step, as the whole step's sensors gave them
                assert _same(split.sense().tactile, whole.data.sensordata), k
            else:
                split.sense()
            if k % 50 == 7:
                split.sense()  # a second sense of the same state changes nothing
            split.step(tau, hand)
            whole.step(tau, hand)
            ds, dw = split.data, whole.data
            assert ds is not None
            assert dw is not None
            for name in ("qpos", "qvel", "actuator_force", "qacc_warmstart"):
                assert _same(getattr(ds, name), getattr(dw, name)), (k, name)
        # A loop stopped after a sense: completing it leaves the next step as it was.
        split.sense()
        split.complete()
        split.step(np.zeros(7))
        whole.step(np.zeros(7))
        assert split.data is not None
        assert whole.data is not None
        assert _same(split.data.qpos, whole.data.qpos)
        assert split.mujoco_warnings == whole.mujoco_warnings == 0


def test_the_walls_tick_force_equals_its_full_result() -> None:
    from trocar.sim.wall import AbdominalWall
    from trocar.sim.world import World

    rng = np.random.default_rng(8)
    with World() as world:
        d = world.data
        assert d is not None
        X_WF = world.scene.fulcrum_pose("F2")
        wall = AbdominalWall(world.model, instrument="instrument_1", X_WF=X_WF, capture_radius=1.0)
        active = 0
        for _ in _instrument_near(world, X_WF, rng, 200):
            full = wall.apply(d)
            applied = np.array(d.qfrc_applied)
            on, force, size = wall.apply_force(d)
            assert on == full.active
            assert _same(force, full.force)
            assert size == full.magnitude
            assert _same(d.qfrc_applied, applied)
            active += on
        assert active > 20


def test_the_compiled_control_arithmetic_equals_the_numpy_expressions() -> None:
    import importlib

    ct = importlib.import_module("trocar.control.computed_torque")
    from trocar.sim.dynamics_model import _joint_torque

    rng = np.random.default_rng(9)
    gains = ct.Gains.from_bandwidth()
    for _ in range(N):
        q, qd, q_ref, qd_ref, qdd_ref = rng.normal(size=(5, 7)) * rng.uniform(0.01, 10.0)
        z = rng.normal(scale=1e-4, size=7)
        e, v, e_max = ct._law(q, qd, q_ref, qd_ref, qdd_ref, z, gains.kp, gains.kd, gains.ki)
        assert _same(e, q_ref - q)
        expected = qdd_ref + gains.kp * (q_ref - q) + gains.kd * (qd_ref - qd) + gains.ki * z
        assert _same(v, expected)
        assert e_max == float(np.abs(q_ref - q).max())
        frozen = rng.uniform(size=7) < 0.3
        limit = gains.integral_limit
        grown = np.where(frozen, z, z + 1e-3 * e)
        assert _same(ct._integrate(z, e, 1e-3, limit, frozen), np.clip(grown, -limit, limit))
        tau_max = rng.uniform(0.5, 2.0, size=7)
        over, any_over = ct._over(v, tau_max)
        assert _same(over, np.abs(v) > tau_max)
        assert any_over == bool((np.abs(v) > tau_max).any())
        rne, arm, damp = rng.normal(size=(3, 7))
        assert _same(_joint_torque(rne, arm, qdd_ref, damp, qd), rne + arm * qdd_ref + damp * qd)
    nan = np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert np.isnan(ct._law(nan, nan, nan * 0, nan, nan, nan, nan, nan, nan)[2])


def test_the_safety_monitors_float_geometry_equals_the_array_functions() -> None:
    from trocar.sim.sample import WorldSample
    from trocar.task import safety

    rng = np.random.default_rng(10)
    for _ in range(N):
        fulcrum, tip, axis, offset = rng.normal(size=(4, 3))
        axis *= rng.uniform(0.5, 2.0)
        sample = WorldSample(
            t=0.0, q=np.zeros(7), qd=np.zeros(7), hand_qpos=np.zeros(8), tip=tip, axis=axis,
            flange=np.zeros(3), R_WT=np.eye(3), X_WI=np.eye(4), wall_force=0.0,
            wall_active=False, rim_force=0.0, slip_m=0.0, slip_rad=0.0, tactile=np.zeros(96),
            patient_offset=offset,
        )  # fmt: skip
        moved = safety._true_fulcrum(fulcrum.tolist(), sample)
        assert _same(moved, safety.true_fulcrum(fulcrum, sample))
        e = single.rcm_error_of_floats(moved, tip.tolist(), axis.tolist())
        assert e == single.rcm_error(safety.true_fulcrum(fulcrum, sample), tip, axis)


def test_the_compiled_clip_writes_numpys_clip_and_rejects_non_finite_commands() -> None:
    from trocar.sim.actuation import clip_into

    rng = np.random.default_rng(11)
    index = np.array([3, 0, 5, 1, 2, 6, 4], dtype=np.intp)
    for _ in range(N):
        values = rng.normal(scale=2.0, size=7)
        high = rng.uniform(0.5, 2.0, size=7)
        out = np.full(9, 7.0)
        finite, clipped = clip_into(values, -high, high, out, index)
        expected = np.minimum(np.maximum(values, -high), high)
        assert finite
        assert clipped == bool((expected != values).any())
        assert _same(out[index], expected)
        assert _same(out[7:], [7.0, 7.0])
    bad = np.array([0.0, 1.0, np.inf, 0.0, 0.0, 0.0, 0.0])
    out = np.zeros(7)
    assert clip_into(bad, -np.ones(7), np.ones(7), out, index) == (False, False)
    assert _same(out, np.zeros(7))
