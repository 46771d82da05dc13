"""Barrett finger kinematics: closed forms against each other and against the MJCF hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from trocar.errors import NonFiniteError, ShapeError, UnknownNameError
from trocar.kinematics.barrett import finger_fk, finger_ik
from trocar.robots import asset_path, bh282

L1, L2, L3 = bh282.LINK_LENGTHS
BETA = 2 * np.pi / 9


def random_angles(rng: np.random.Generator, finger: int, n: int) -> np.ndarray:
    lo, hi = bh282.FINGER_SPREAD_RANGES[finger - 1]
    return np.stack(
        [
            rng.uniform(lo, hi, n),
            rng.uniform(*bh282.PROXIMAL_RANGE, n),
            rng.uniform(*bh282.DISTAL_RANGE, n),
        ],
        axis=-1,
    )


def test_open_finger_lies_flat_with_the_distal_bend() -> None:
    expected = [L1 + L2 + L3 * np.cos(BETA), 0.0, L3 * np.sin(BETA)]
    np.testing.assert_allclose(finger_fk([0.0, 0.0, 0.0]), expected, atol=1e-15)


def test_finger_pointing_up_has_the_tip_above_the_proximal_joint_plus_bent_distal() -> None:
    p = finger_fk([np.pi / 2, np.pi / 2, 0.0])
    r = L1 + L3 * np.cos(np.pi / 2 + BETA)
    np.testing.assert_allclose(p, [0.0, r, L2 + L3 * np.sin(np.pi / 2 + BETA)], atol=1e-15)


@pytest.mark.parametrize("finger", [1, 2, 3])
def test_ik_inverts_fk_over_the_joint_ranges(finger: int) -> None:
    angles = random_angles(np.random.default_rng(finger), finger, 100_000)
    solved = finger_ik(finger_fk(angles), finger=finger)
    assert np.isfinite(solved).all()
    np.testing.assert_allclose(solved, angles, atol=1e-12)


@pytest.mark.parametrize("finger", [1, 2, 3])
def test_ik_holds_on_the_joint_limits(finger: int) -> None:
    spread = bh282.FINGER_SPREAD_RANGES[finger - 1]
    corners = np.array(
        [[s, p, d] for s in spread for p in bh282.PROXIMAL_RANGE for d in bh282.DISTAL_RANGE]
    )
    solved = finger_ik(finger_fk(corners), finger=finger)
    np.testing.assert_allclose(finger_fk(solved), finger_fk(corners), atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(
    st.floats(0.0, np.pi),
    st.floats(0.0, float(bh282.PROXIMAL_RANGE[1])),
    st.floats(0.0, float(bh282.DISTAL_RANGE[1])),
)
def test_fk_of_ik_reproduces_any_reachable_point(s: float, p: float, d: float) -> None:
    target = finger_fk([s, p, d])
    np.testing.assert_allclose(finger_fk(finger_ik(target, finger=1)), target, atol=1e-12)


def test_unreachable_targets_give_nan_rows_without_warnings() -> None:
    targets = [
        [1.0, 0.0, 0.0],  # far out of reach
        [0.0, 0.0, 0.0],  # the knuckle itself
        [L1 + L2 + L3, 0.0, 0.0],  # straight distal: needs phi3 = -40 deg
        [0.0, -0.1, 0.1],  # finger 1 cannot spread to -90 deg
    ]
    solved = finger_ik(targets, finger=1)
    assert solved.shape == (4, 3)
    assert np.isnan(solved).all()


def test_finger_3_reaches_only_its_own_plane() -> None:
    on_plane = finger_fk([0.0, 1.0, 0.3])
    off_plane = finger_fk([0.2, 1.0, 0.3])
    assert np.isfinite(finger_ik(on_plane, finger=3)).all()
    assert np.isnan(finger_ik(off_plane, finger=3)).all()


def test_finger_2_spreads_the_mirror_way() -> None:
    angles = np.array([-1.0, 0.8, 0.2])
    np.testing.assert_allclose(finger_ik(finger_fk(angles), finger=2), angles, atol=1e-12)
    assert np.isnan(finger_ik(finger_fk(angles), finger=1)).all()


def test_batches_keep_their_leading_dimensions() -> None:
    angles = random_angles(np.random.default_rng(7), 1, 30).reshape(2, 5, 3, 3)
    p = finger_fk(angles)
    assert p.shape == (2, 5, 3, 3)
    np.testing.assert_allclose(finger_ik(p), angles, atol=1e-12)


def test_wrong_shapes_and_values_raise_trocar_errors_that_say_what_is_expected() -> None:
    with pytest.raises(ShapeError, match=r"angles must have shape \(\.\.\., 3\), got \(2,\)"):
        finger_fk([0.0, 1.0])
    with pytest.raises(ShapeError, match=r"p must have shape \(\.\.\., 3\)"):
        finger_ik(np.zeros((4, 2)))
    with pytest.raises(NonFiniteError, match="p contains"):
        finger_ik([np.nan, 0.0, 0.0])
    with pytest.raises(UnknownNameError, match="finger must be 1, 2 or 3"):
        finger_ik([0.1, 0.0, 0.0], finger=4)


def test_mjcf_fingertip_sites_match_finger_fk() -> None:
    model = mujoco.MjModel.from_xml_path(str(asset_path("bh282")))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    palm = model.body(bh282.PALM_BODY).id
    worst = 0.0
    for _ in range(200):
        angles = np.stack([random_angles(rng, k, 1)[0] for k in (1, 2, 3)])
        for k, finger in enumerate(bh282.FINGERS):
            if k < 2:
                data.joint(f"bh_{finger}_spread").qpos = angles[k, 0]
            data.joint(f"bh_{finger}_proximal").qpos = angles[k, 1]
            data.joint(f"bh_{finger}_distal").qpos = angles[k, 2]
        mujoco.mj_kinematics(model, data)
        R_WH = data.xmat[palm].reshape(3, 3)
        for k, site in enumerate(bh282.FINGERTIP_SITES):
            p_H = R_WH.T @ (data.site(site).xpos - data.xpos[palm])
            X_HK = bh282.X_HK[k]
            p_K = X_HK[:3, :3].T @ (p_H - X_HK[:3, 3])
            worst = max(worst, float(np.abs(p_K - finger_fk(angles[k])).max()))
    assert worst < 1e-12
