"""The video's scene model: the phantom's boxes merged into one mesh draw the same picture."""

from __future__ import annotations

import numpy as np
import pytest

from trocar.robots import scene
from trocar.sim.posing import ScenePoser, cheap_rendering
from trocar.sim.render import LookAt, Renderer
from trocar.sim.render_scene import MERGE_AT_LEAST, merged_model, video_scene


def test_the_phantoms_boxes_become_one_mesh_and_nothing_that_moves_changes() -> None:
    plain = ScenePoser().model
    merged = merged_model()
    boxes = sum(
        1
        for g in range(plain.ngeom)
        if plain.body(int(plain.geom_bodyid[g])).name == "phantom"
        and plain.geom_type[g] == 6  # mjGEOM_BOX
    )
    assert boxes >= MERGE_AT_LEAST
    assert merged.ngeom == plain.ngeom - boxes + 1
    mesh = merged.mesh("phantom_merged_boxes")
    assert int(merged.mesh_facenum[mesh.id]) == 12 * boxes  # 12 triangles per box
    # Each triangle keeps its own 3 vertices (flat faces); MuJoCo may merge repeated ones.
    assert int(merged.mesh_vertnum[mesh.id]) <= 36 * boxes
    for count in ("nq", "nbody", "njnt", "nsite", "ncam", "nlight"):
        assert getattr(merged, count) == getattr(plain, count), count


@pytest.mark.parametrize("close", [False, True])
def test_the_merged_scene_draws_the_picture_the_plain_scene_draws(close: bool) -> None:
    a, b = ScenePoser(), ScenePoser(video_scene())
    for poser in (a, b):
        cheap_rendering(poser.model)
        poser.set(np.array([0.3, 0.5, -0.2, -1.2, 0.1, 0.9, 0.2]))
    port = scene.PORT_NAMES[0]
    fulcrum = a.site(f"fulcrum_{port}")
    view = (
        LookAt(target=tuple(fulcrum), distance=0.6, azimuth_deg=135.0, elevation_deg=-30.0)
        if close
        else "overview"
    )
    with Renderer(a.model, 320, 180) as ra, Renderer(b.model, 320, 180) as rb:
        plain, merged = ra.rgb(a.data, view), rb.rgb(b.data, view)
    assert plain.std() > 20.0  # a scene, not a blank image
    diff = np.abs(plain.astype(int) - merged.astype(int)).max(axis=2)
    assert diff.mean() < 0.5
    assert (diff > 16).mean() < 1e-3
