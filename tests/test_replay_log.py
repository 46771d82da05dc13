"""The log carries every pose a replay needs: the scene rebuilt from it is the simulated one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from replay_run import TICKS, GeomTruth, replay_run  # noqa: F401 (a fixture)
from trocar.errors import ShapeError, TrocarError
from trocar.sim.posing import ScenePoser, body_meshes
from trocar.sim.sample import REPLAY_EVERY
from trocar.viewer.replay import held, load_replay


@pytest.fixture
def run(replay_run: tuple[Path, GeomTruth]) -> tuple[Path, GeomTruth]:  # noqa: F811
    return replay_run


def test_every_geom_rebuilt_from_the_log_is_where_the_simulation_had_it(
    run: tuple[Path, GeomTruth],
) -> None:
    run_dir, truth = run
    log = load_replay(run_dir)
    assert len(log) == TICKS
    assert log.hand_qpos is not None
    assert log.instrument_qpos is not None
    poser = ScenePoser()
    # The replay state is float32 in the file (a relative 6e-8): geoms up to 2 m away land
    # within a few float32 steps (measured 4.8e-8 m and 8.5e-8 in the rotations).
    for k in range(0, TICKS, REPLAY_EVERY):  # the rows that log every pose
        poser.set(*log.state(k))
        xpos, xmat = poser.geom_poses()
        np.testing.assert_allclose(xpos, truth.xpos[k], rtol=0, atol=2e-7)
        np.testing.assert_allclose(xmat.reshape(-1, 9), truth.xmat[k], rtol=0, atol=2e-7)


def test_the_motion_is_real_so_the_comparison_can_fail(run: tuple[Path, GeomTruth]) -> None:
    _, truth = run
    moved = np.abs(truth.xpos[-1] - truth.xpos[0]).max()
    assert moved > 0.05  # the arm and the closing fingers move geoms by centimetres
    log = load_replay(run[0])
    assert log.hand_qpos is not None
    assert log.hand_qpos[-1, 1] - log.hand_qpos[0, 1] > 0.3  # finger 1 closed [rad]


def test_between_logged_rows_the_poses_hold_to_within_one_stride(
    run: tuple[Path, GeomTruth],
) -> None:
    run_dir, truth = run
    log = load_replay(run_dir)
    poser = ScenePoser()
    worst = 0.0
    for k in range(1, TICKS, 7):
        poser.set(*log.state(k))
        worst = max(worst, float(np.abs(poser.geom_poses()[0] - truth.xpos[k]).max()))
    assert worst < 5e-3  # 9 ms of finger motion at most [m]


def test_held_repeats_the_last_logged_row_and_leaves_the_start_nan() -> None:
    values = np.array([[np.nan], [1.0], [np.nan], [np.nan], [4.0], [np.nan]])
    np.testing.assert_array_equal(held(values)[1:, 0], [1.0, 1.0, 1.0, 4.0, 4.0])
    assert np.isnan(held(values)[0, 0])


def test_the_model_shapes_cover_every_visible_geom_with_its_colour() -> None:
    poser = ScenePoser()
    shapes = body_meshes(poser.model)
    assert sum(len(s.faces) for s in shapes) >= 12 * 520  # every box at least
    names = {s.body for s in shapes}
    assert {"phantom", "instrument_1", "iiwa_link_4"} <= names
    for s in shapes:
        assert s.faces.max() < len(s.vertices)
        assert s.rgba.min() >= 0.0
        assert s.rgba.max() <= 1.0
    assert len({tuple(s.rgba) for s in shapes}) >= 4


def test_bad_state_and_missing_run_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ShapeError, match="hand_qpos"):
        ScenePoser().set(np.zeros(7), np.zeros(3))
    with pytest.raises(TrocarError, match="timeseries"):
        load_replay(tmp_path)
