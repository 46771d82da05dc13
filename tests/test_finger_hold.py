"""The worm drives' lock: engaged without a jump, carrying loads by statics, released by a move."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from trocar.errors import ModelError
from trocar.robots import asset_path, bh282
from trocar.sim.finger_hold import FingerHold
from trocar.sim.world import CONTROL_PERIOD, World

FLEX_3 = bh282.ACTUATOR_NAMES.index("bh_f3_flex")
#: d L / d (q_proximal, q_distal) of a flex tendon and d c / d (q_proximal, q_distal) of a coupling.
A_FLEX = np.array([0.75, 0.75])
G_COUPLING = np.array([-1.0 / 3.0, 1.0])


class Hand:
    """The hand alone (fixed), stepped with its hold as the world steps it."""

    def __init__(self, *, obstacle: bool = False, hold: bool = True) -> None:
        spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
        if obstacle:  # a block over finger 3's proximal link, as in test_models
            z = bh282.X_EH[2, 3] + bh282.X_HK[2, 2, 3]
            spec.worldbody.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.01, 0.01], pos=[0, -0.085, z + 0.035]
            )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.hold = FingerHold(self.model, CONTROL_PERIOD) if hold else None
        self.distal = self.model.joint("bh_f3_distal").dofadr[0]

    def run(
        self, seconds: float, ctrl: list[float], distal_torque: float = 0.0, *, hold: bool = True
    ) -> np.ndarray:
        """Step (``hold``: updating the hold); return finger 3's (proximal, distal) angles [rad]."""
        self.data.ctrl[:] = ctrl
        self.data.qfrc_applied[self.distal] = distal_torque
        for _ in range(round(seconds / CONTROL_PERIOD)):
            mujoco.mj_step(self.model, self.data)
            if self.hold is not None and hold:
                self.hold.update(self.data)
        return np.array([self.data.joint(f"bh_f3_{j}").qpos[0] for j in ("proximal", "distal")])


def finger_stiffness(kp: float, k_coupling: float) -> np.ndarray:
    """The finger's stiffness in (proximal, distal) [N m/rad]: flex servo and coupling spring."""
    return kp * np.outer(A_FLEX, A_FLEX) + k_coupling * np.outer(G_COUPLING, G_COUPLING)


def lock_loads(distal_torque: float) -> tuple[float, float]:
    """The loads of a locked finger's two locks under a distal torque, by statics.

    ``A_FLEX f + G_COUPLING m = (0, tau)``: tendon force ``f`` [N], coupling torque ``m`` [N m].
    """
    f, m = np.linalg.solve(np.column_stack([A_FLEX, G_COUPLING]), [0.0, distal_torque])
    return abs(float(f)), abs(float(m))


def locks_of(model: mujoco.MjModel, drive: int) -> list[int]:
    """The ids of the locks of drive ``drive`` (``bh282.ACTUATOR_NAMES`` order)."""
    name = bh282.ACTUATOR_NAMES[drive]
    names = [f"{name}_lock"] + ([name.replace("_flex", "_coupling_lock")] if drive else [])
    return [int(model.equality(n).id) for n in names]


def test_the_lock_engages_after_the_hold_time_where_the_hand_is_without_a_jump() -> None:
    hand = Hand()
    assert hand.hold is not None
    assert hand.hold.hold_ticks == round(bh282.HOLD_TIME / 1e-3)
    m, d = hand.model, hand.data
    ctrl = [0.3, 1.0, 1.0, 1.0]
    hand.run(bh282.HOLD_TIME / 2, ctrl)
    assert not hand.hold.engaged.any()  # still moving towards the targets
    assert not d.eq_active[1:].any()
    hand.run(2.0, ctrl, hold=False)  # at rest on the servos alone
    hand.hold.reset(d)
    hand.run(0.3, ctrl)
    assert hand.hold.engaged.all()
    hand.data.ctrl[FLEX_3] = 1.2  # a new target: released, then counted again
    hand.hold.update(d)
    hand.data.ctrl[FLEX_3] = 1.0  # back: a change again, then hold_ticks periods unchanged
    for _ in range(hand.hold.hold_ticks):
        hand.hold.update(d)
        assert not hand.hold.engaged[FLEX_3]
    hand.hold.update(d)
    assert hand.hold.engaged.all()
    flex, coupling = m.tendon("bh_f3_flex_tendon").id, m.tendon("bh_f3_coupling").id
    held = d.ten_length[[flex, coupling]].copy()
    force = d.actuator_force.copy()
    for e, t in zip(locks_of(m, FLEX_3), (flex, coupling), strict=True):
        assert d.eq_active[e]
        assert m.eq_data[e, 0] == d.ten_length[t] - m.tendon_length0[t]
    hand.run(0.2, ctrl)
    # The locks hold the lengths they were engaged at, and the servos carry what they carried:
    # the locks' loads stay a hundredth of their breakaway.
    np.testing.assert_allclose(d.ten_length[[flex, coupling]], held, atol=1e-6)
    np.testing.assert_allclose(d.actuator_force, force, atol=1e-3)
    breakaway = np.array([bh282.FLEX_FORCE_MAX, bh282.COUPLING_BREAKAWAY])
    assert (np.abs(hand.hold.loads) < 0.01 * breakaway).all()


@pytest.mark.parametrize("hold", [True, False])
def test_a_locked_finger_carries_a_load_by_statics_and_a_free_one_gives_by_its_gains(
    hold: bool,
) -> None:
    hand = Hand(hold=hold)
    ctrl = [0.0, 0.0, 0.0, 1.0]
    before = hand.run(0.5, ctrl)
    loads = hand.hold.loads[FLEX_3] if hand.hold is not None else None
    tau = 0.05  # opening the distal link [N m]; the servos stay far from their force limits
    after = hand.run(1.0, ctrl, distal_torque=-tau)
    free = np.linalg.solve(finger_stiffness(bh282.FLEX_KP, bh282.COUPLING_STIFFNESS), [0.0, -tau])
    if not hold:
        np.testing.assert_allclose(after - before, free, rtol=0.03, atol=1e-5)
        return
    assert hand.hold is not None
    assert hand.hold.engaged.all()
    assert np.abs(after - before).max() < 0.02 * np.abs(free).max()  # a worm drive's hold
    # The locks carry the load, but for what the servo and the spring take as they give a little.
    give = np.array([A_FLEX, G_COUPLING]) @ (after - before)
    shares = np.abs(give) * [bh282.FLEX_KP, bh282.COUPLING_STIFFNESS]
    carried = np.abs(hand.hold.loads[FLEX_3] - loads) + shares
    np.testing.assert_allclose(carried, lock_loads(tau), rtol=0.01)
    assert (shares < 0.1 * carried).all()


def test_an_overload_on_a_locked_finger_lets_it_go_and_it_locks_again() -> None:
    ctrl = [0.0, 0.0, 0.0, 1.0]
    f, m = lock_loads(1.0)  # per unit distal torque
    limit = min(bh282.FLEX_FORCE_MAX / f, bh282.COUPLING_BREAKAWAY / m)
    # A step of torque overshoots its static load (at most twice, undamped).
    for tau, held in ((0.45 * limit, True), (1.5 * limit, False)):
        hand = Hand()
        assert hand.hold is not None
        hand.run(0.5, ctrl)
        assert hand.hold.engaged[FLEX_3]
        hand.run(0.05, ctrl, distal_torque=-tau)
        assert bool(hand.hold.engaged[FLEX_3]) is held, tau
        assert all(bool(hand.data.eq_active[e]) is held for e in locks_of(hand.model, FLEX_3))
        hand.run(2 * bh282.HOLD_TIME, ctrl, distal_torque=-tau)
        assert hand.hold.engaged[FLEX_3]  # still again: locked again


def test_a_finger_stalled_against_a_block_is_not_held_and_still_breaks_away() -> None:
    hand = Hand(obstacle=True)
    assert hand.hold is not None
    q_p, q_d = hand.run(1.5, [0.0, 0.0, 0.0, float(bh282.PROXIMAL_RANGE[1])])
    assert q_p < 0.45  # stopped by the block
    assert q_d > 0.7  # and the distal link broke away, as without the hold (test_models)
    assert hand.hold.engaged.tolist() == [True, True, True, False]


def test_a_new_target_and_a_reset_release_the_lock() -> None:
    hand = Hand()
    assert hand.hold is not None
    m, d = hand.model, hand.data
    hand.run(0.5, [0.3, 1.0, 1.0, 1.0])
    assert hand.hold.engaged.all()
    assert d.eq_active[1:].all()
    hand.run(CONTROL_PERIOD, [0.3, 1.0, 1.0, 1.1])
    assert hand.hold.engaged.tolist() == [True, True, True, False]
    assert [bool(d.eq_active[e]) for e in locks_of(m, FLEX_3)] == [False, False]
    hand.hold.reset(d)
    assert not hand.hold.engaged.any()
    assert d.eq_active.tolist() == [True] + [False] * (m.neq - 1)  # the spread's mirror stays


def test_the_world_holds_a_still_hand_and_releases_it_at_reset() -> None:
    world = World()
    world.reset(np.zeros(7))
    targets = np.array([0.0, 0.8, 0.8, 0.8])
    for _ in range(round(3 * bh282.HOLD_TIME / CONTROL_PERIOD)):
        sample = world.sense()  # the arm held up by a PD about its start (a stiffer one, 2000
        # and 50, chatters at 500 Hz and shakes the hand past the locks' breakaway)
        world.step(-300.0 * sample.q - 5.0 * sample.qd, targets)
    assert world.finger_hold.engaged.all()
    world.reset(np.zeros(7))
    assert not world.finger_hold.engaged.any()


def test_bad_arguments_are_refused() -> None:
    model = mujoco.MjModel.from_xml_path(str(asset_path("bh282")))
    with pytest.raises(ModelError, match="period > 0"):
        FingerHold(model, 0.0)
    spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
    spec.delete(spec.actuator("bh_spread"))
    with pytest.raises(ModelError, match="no hand actuator 'bh_spread'"):
        FingerHold(spec.compile(), CONTROL_PERIOD)
    spec = mujoco.MjSpec.from_file(str(asset_path("bh282")))
    spec.delete(spec.equality("bh_f2_coupling_lock"))
    with pytest.raises(ModelError, match="no hand lock 'bh_f2_coupling_lock'"):
        FingerHold(spec.compile(), CONTROL_PERIOD)
