"""Camera presets of the viewer: the room's overview, a close-up of the port, the hand camera.

A preset moves the camera of every connected browser (and of those that connect later). The hand
preset follows the palm camera while it is selected (:meth:`CameraPresets.follow`).
"""

from __future__ import annotations

import numpy as np
import viser

from trocar.geometry.arrays import FloatArray
from trocar.sim.posing import ScenePoser

#: The presets, in the order of their buttons.
PRESETS = ("overview", "port", "hand")
#: The model's cameras the overview and hand presets look through.
OVERVIEW_CAMERA, HAND_CAMERA = "overview", "stereo_left"
#: Distance of the overview preset from the trocar point [m].
OVERVIEW_DISTANCE = 2.2


class CameraPresets:
    """Moves the browsers' cameras to a preset view.

    Args:
        server: The viser server.
        poser: The posed scene (for the model's cameras).
        fulcrum: The trocar point (3,) [m] the port preset looks at.
    """

    def __init__(self, server: viser.ViserServer, poser: ScenePoser, fulcrum: FloatArray) -> None:
        """Start with the overview; new browsers get the current preset."""
        self.server, self.poser = server, poser
        self.fulcrum = np.nan_to_num(np.asarray(fulcrum, dtype=np.float64))
        self.current = "overview"
        server.on_client_connect(lambda client: self._apply(client))
        position, look_at, _ = self.view("overview")
        server.initial_camera.position = tuple(position)
        server.initial_camera.look_at = tuple(look_at)

    def view(self, name: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Camera position [m], the point it looks at [m] and its up direction for a preset."""
        if name == "port":
            offset = np.array([-0.45, 0.45, 0.5])
            return self.fulcrum + offset, self.fulcrum, np.array([0.0, 0.0, 1.0])
        if name == "overview":  # the model's overview direction, nearer: the arm fills more
            position, _, up = self.poser.camera_view(OVERVIEW_CAMERA)
            away = position - self.fulcrum
            near = self.fulcrum + OVERVIEW_DISTANCE * away / np.linalg.norm(away)
            return near, self.fulcrum, np.array([0.0, 0.0, 1.0])
        position, forward, up = self.poser.camera_view(HAND_CAMERA)
        return position, position + 0.3 * forward, up

    def select(self, name: str) -> None:
        """Move every browser's camera to the preset ``name``."""
        self.current = name
        for client in self.server.get_clients().values():
            self._apply(client)

    def follow(self) -> None:
        """Move the cameras along with the hand while the hand preset is selected."""
        if self.current == "hand":
            self.select("hand")

    def _apply(self, client: viser.ClientHandle) -> None:
        position, look_at, up = self.view(self.current)
        with client.atomic():
            client.camera.up_direction = tuple(up)
            client.camera.position = tuple(position)
            client.camera.look_at = tuple(look_at)

    def add_buttons(self, gui: viser.GuiApi) -> None:
        """Add one button per preset."""
        group = gui.add_button_group("camera", list(PRESETS))
        group.on_click(lambda event: self.select(str(event.target.value)))


__all__ = ["HAND_CAMERA", "OVERVIEW_CAMERA", "PRESETS", "CameraPresets"]
