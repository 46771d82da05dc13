"""The worm drives' hold: engaged without a jump, as stiff as its gains say, released by a move."""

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

    def run(self, seconds: float, ctrl: list[float], distal_torque: float = 0.0) -> np.ndarray:
        """Step; return finger 3's (proximal, distal) angles [rad]."""
        self.data.ctrl[:] = ctrl
        self.data.qfrc_applied[self.distal] = distal_torque
        for _ in range(round(seconds / CONTROL_PERIOD)):
            mujoco.mj_step(self.model, self.data)
            if self.hold is not None:
                self.hold.update(self.data)
        return np.array([self.data.joint(f"bh_f3_{j}").qpos[0] for j in ("proximal", "distal")])


def finger_stiffness(kp: float, k_coupling: float) -> np.ndarray:
    """The finger's stiffness in (proximal, distal) [N m/rad]: flex servo and coupling spring."""
    return kp * np.outer(A_FLEX, A_FLEX) + k_coupling * np.outer(G_COUPLING, G_COUPLING)


def test_the_hold_engages_after_the_hold_time_without_a_jump_in_force() -> None:
    hand = Hand()
    assert hand.hold is not None
    assert hand.hold.hold_ticks == round(bh282.HOLD_TIME / 1e-3)
    ctrl = [0.3, 1.0, 1.0, 1.0]
    hand.run(bh282.HOLD_TIME / 2, ctrl)
    assert not hand.hold.engaged.any()  # still moving towards the targets
    hand.run(0.5, ctrl)
    assert hand.hold.engaged.all()
    m = hand.model
    for name in bh282.ACTUATOR_NAMES:
        a = m.actuator(name).id
        kp_h, kv_h = bh282.HOLD_SPREAD_GAINS if name == "bh_spread" else bh282.HOLD_FLEX_GAINS
        assert m.actuator_biasprm[a, 1:3].tolist() == [-kp_h, -kv_h]
    # Engaged in one update: evaluate both laws at the state it engaged on.
    hand = Hand()
    assert hand.hold is not None
    hand.run(0.3, ctrl)
    hand.data.ctrl[FLEX_3] = 1.2  # a new target: released, then counted again
    hand.hold.update(hand.data)
    hand.data.ctrl[FLEX_3] = 1.0  # back: a change again, then hold_ticks periods unchanged
    for _ in range(hand.hold.hold_ticks):
        hand.hold.update(hand.data)
        assert not hand.hold.engaged[FLEX_3]
    hand.hold.update(hand.data)
    assert hand.hold.engaged[FLEX_3]
    a, t = m.actuator("bh_f3_flex").id, m.tendon("bh_f3_coupling").id
    u, length = hand.data.ctrl[a], hand.data.actuator_length[a]
    gain, bias = hand.model.actuator_gainprm[a, 0], hand.model.actuator_biasprm[a]
    assert gain * u + bias[0] + bias[1] * length == pytest.approx(
        bh282.FLEX_KP * (u - length), rel=1e-12, abs=1e-12
    )
    q_p, q_d = hand.data.joint("bh_f3_proximal").qpos[0], hand.data.joint("bh_f3_distal").qpos[0]
    c = q_d - q_p / 3.0
    rest = hand.model.tendon_lengthspring[t]
    assert rest[0] == rest[1]
    assert hand.model.tendon_stiffness[t] * (c - rest[0]) == pytest.approx(
        bh282.COUPLING_STIFFNESS * c, rel=1e-12, abs=1e-15
    )


@pytest.mark.parametrize("hold", [True, False])
def test_a_held_finger_gives_as_its_hold_gains_say(hold: bool) -> None:
    hand = Hand(hold=hold)
    ctrl = [0.0, 0.0, 0.0, 1.0]
    before = hand.run(0.5, ctrl)
    tau = 0.05  # opening the distal link [N m]; the servos stay far from their force limits
    after = hand.run(1.0, ctrl, distal_torque=-tau)
    K = (
        finger_stiffness(bh282.HOLD_FLEX_GAINS[0], bh282.COUPLING_HOLD_STIFFNESS)
        if hold
        else finger_stiffness(bh282.FLEX_KP, bh282.COUPLING_STIFFNESS)
    )
    expected = np.linalg.solve(K, [0.0, -tau])
    np.testing.assert_allclose(after - before, expected, rtol=0.03, atol=1e-5)
    if hold:
        assert hand.hold is not None
        assert hand.hold.engaged.all()


def test_an_overload_on_a_held_finger_lets_the_hold_go_and_it_engages_again() -> None:
    ctrl = [0.0, 0.0, 0.0, 1.0]
    kp_h = bh282.HOLD_FLEX_GAINS[0]
    # The torque whose deflection just exceeds the coupling's breakaway (the stiffness matrix's
    # coupling deflection per unit distal torque), and one well within it.
    K = finger_stiffness(kp_h, bh282.COUPLING_HOLD_STIFFNESS)
    dc = G_COUPLING @ np.linalg.solve(K, [0.0, 1.0])
    dL = A_FLEX @ np.linalg.solve(K, [0.0, 1.0])
    limit = min(
        bh282.HOLD_BREAKAWAY[1] / (bh282.COUPLING_HOLD_STIFFNESS * abs(dc)),
        bh282.HOLD_BREAKAWAY[0] / (kp_h * abs(dL)),
    )
    # A step of torque overshoots its static deflection (at most twice, undamped).
    for tau, held in ((0.45 * limit, True), (1.5 * limit, False)):
        hand = Hand()
        assert hand.hold is not None
        hand.run(0.5, ctrl)
        assert hand.hold.engaged[FLEX_3]
        hand.run(0.05, ctrl, distal_torque=-tau)
        assert bool(hand.hold.engaged[FLEX_3]) is held, tau
        hand.run(2 * bh282.HOLD_TIME, ctrl, distal_torque=-tau)
        assert hand.hold.engaged[FLEX_3]  # still again: held again


def test_a_finger_stalled_against_a_block_is_not_held_and_still_breaks_away() -> None:
    hand = Hand(obstacle=True)
    assert hand.hold is not None
    q_p, q_d = hand.run(1.5, [0.0, 0.0, 0.0, float(bh282.PROXIMAL_RANGE[1])])
    assert q_p < 0.45  # stopped by the block
    assert q_d > 0.7  # and the distal link broke away, as without the hold (test_models)
    assert hand.hold.engaged.tolist() == [True, True, True, False]


def test_a_new_target_and_a_reset_release_the_hold() -> None:
    hand = Hand()
    assert hand.hold is not None
    m = hand.model
    bias, stiffness, rest = (
        m.actuator_biasprm.copy(),
        m.tendon_stiffness.copy(),
        m.tendon_lengthspring.copy(),
    )
    hand.run(0.5, [0.3, 1.0, 1.0, 1.0])
    assert hand.hold.engaged.all()
    hand.run(CONTROL_PERIOD, [0.3, 1.0, 1.0, 1.1])
    assert hand.hold.engaged.tolist() == [True, True, True, False]
    a, t = m.actuator("bh_f3_flex").id, m.tendon("bh_f3_coupling").id
    assert m.actuator_biasprm[a].tolist() == bias[a].tolist()
    assert m.tendon_stiffness[t] == stiffness[t]
    assert m.tendon_lengthspring[t].tolist() == rest[t].tolist()
    hand.hold.reset()
    assert not hand.hold.engaged.any()
    np.testing.assert_array_equal(m.actuator_biasprm, bias)
    np.testing.assert_array_equal(m.tendon_stiffness, stiffness)
    np.testing.assert_array_equal(m.tendon_lengthspring, rest)


def test_the_world_holds_a_still_hand_and_releases_it_at_reset() -> None:
    world = World()
    world.reset(np.zeros(7))
    targets = np.array([0.0, 0.8, 0.8, 0.8])
    for _ in range(round(3 * bh282.HOLD_TIME / CONTROL_PERIOD)):
        sample = world.sense()  # the arm held up by a stiff PD about its start
        world.step(-2000.0 * sample.q - 50.0 * sample.qd, targets)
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
