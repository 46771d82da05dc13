"""The instruments' handle code bands are visual only: the physics is the plain instrument's."""

from __future__ import annotations

import colorsys

import mujoco
import numpy as np
import pytest

from trocar.robots import asset_path, instrument, scene
from trocar.sim.collision_pairs import pair_sets


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(asset_path("scene")))


def test_each_instrument_has_one_visual_band_of_its_own_colour(model: mujoco.MjModel) -> None:
    hues = []
    for name in scene.INSTRUMENT_NAMES:
        geom = model.geom(f"{name}_code")
        assert model.body(int(geom.bodyid[0])).name == name
        assert geom.contype[0] == 0
        assert geom.conaffinity[0] == 0
        assert geom.group[0] == instrument.VISUAL_GROUP
        rgba = model.mat_rgba[geom.matid[0]]
        np.testing.assert_allclose(rgba, instrument.CODE_RGBA[name], atol=1e-6)
        hues.append(colorsys.rgb_to_hsv(*rgba[:3])[0] * 360.0)
        # Its outer face is the documented point of I, 0.4 mm proud of the handle's +y face.
        outer = geom.pos + np.array([0.0, geom.size[1], 0.0])
        np.testing.assert_allclose(outer, instrument.P_I_CODE, atol=1e-12)
    blue = colorsys.rgb_to_hsv(*instrument.RGBA[:3])[0] * 360.0
    for i, h in enumerate([*hues, blue]):
        for g in [*hues, blue][i + 1 :]:
            gap = abs(h - g) % 360.0
            assert min(gap, 360.0 - gap) >= 45.0


def test_the_bands_add_no_mass_inertia_or_contact(model: mujoco.MjModel) -> None:
    plain = mujoco.MjModel.from_xml_path(str(asset_path("instrument")))
    for name in scene.INSTRUMENT_NAMES:
        body = model.body(name)
        assert body.mass[0] == plain.body(instrument.BODY).mass[0]
        np.testing.assert_array_equal(body.inertia, plain.body(instrument.BODY).inertia)
        np.testing.assert_array_equal(body.ipos, plain.body(instrument.BODY).ipos)
    # Neither MuJoCo's explicit pairs nor the collision checker's pairs hold a band.
    bands = {model.geom(f"{n}_code").id for n in scene.INSTRUMENT_NAMES}
    assert not bands & (set(model.pair_geom1) | set(model.pair_geom2))
    sets = pair_sets(model, "instrument_1")
    assert not bands & (set(sets.robot.tolist()) | set(sets.scene.tolist()))


def test_a_resting_instrument_never_touches_with_its_band(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=300)
    bands = {model.geom(f"{n}_code").id for n in scene.INSTRUMENT_NAMES}
    touching = {int(g) for g in data.contact.geom1[: data.ncon]} | {
        int(g) for g in data.contact.geom2[: data.ncon]
    }
    assert data.ncon > 0
    assert not bands & touching
