"""``trocar teleop SCENARIO``: the surgeon steers the tip from the browser.

:class:`TeleopPage` shows the live scene of a started :class:`~trocar.teleop.TeleopSession` (as
``trocar run --view`` does) with a transform handle for the master (drag it: the tip target
follows, scaled 1:3 by default, within the body's limits, tremor-filtered), buttons that move the
master by :data:`NUDGE_M` along the world axes, a clutch, the readouts (time, e_rcm, wall force,
slip, whether a limit holds the target) and a button that retracts the instrument and ends the
session. :meth:`TeleopPage.serve` steps the physics in slices of ``1 / UPDATE_HZ`` of simulated
time, paced to real time when the simulation is faster, and redraws after each.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from trocar.sim.posing import ScenePoser
from trocar.teleop import TeleopSession
from trocar.viewer.cameras import CameraPresets
from trocar.viewer.replay_viewer import HOST, start_server
from trocar.viewer.scene import SceneView, ViewState

#: Redraws (and physics slices) per second.
UPDATE_HZ = 30.0
#: Master displacement of one button press [m] (1 mm of tip at 1:3).
NUDGE_M = 0.003
#: The buttons and their master directions.
DIRECTIONS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
              "+z": (0, 0, 1), "-z": (0, 0, -1)}  # fmt: skip


class TeleopPage:
    """The browser page of a teleoperation session (see the module docstring).

    Args:
        session: A session whose :meth:`~TeleopSession.start` succeeded.
        port: TCP port on 127.0.0.1 (0: a free one).
    """

    def __init__(self, session: TeleopSession, *, port: int = 8080) -> None:
        """Start the server with the scene, the master handle and the controls."""
        self.session = session
        self.server = start_server(port)
        self.poser = ScenePoser()
        fulcrum = session.fulcrum
        self.view = SceneView(self.server, self.poser, fulcrum)
        self.cameras = CameraPresets(self.server, self.poser, fulcrum)
        self.cameras.current = "port"
        tip = session.tip_target
        self.master = self.server.scene.add_transform_controls(
            "/master", scale=0.08, disable_rotations=True, position=tuple(tip)
        )
        session.set_clutch(False)
        session.move_master(tip)
        session.set_clutch(True)
        self.master.on_update(lambda _: self._dragged())
        gui = self.server.gui
        self.readout = gui.add_markdown("teleoperation")
        self.clutch = gui.add_checkbox("clutch engaged", True)
        self.clutch.on_update(lambda _: self.session.set_clutch(bool(self.clutch.value)))
        moves = gui.add_button_group("move master (1 mm of tip)", list(DIRECTIONS))
        moves.on_click(lambda event: self.press(str(event.target.value)))
        self.finish_button = gui.add_button("retract and finish", color="red")
        self.finish_button.on_click(lambda _: self._finish())
        self.cameras.add_buttons(gui)
        self.finishing = False
        self.redraw()

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        return f"http://{HOST}:{self.server.get_port()}"

    def _dragged(self) -> None:
        self.session.move_master(np.asarray(self.master.position, dtype=np.float64))

    def _finish(self) -> None:
        self.finishing = True

    def press(self, direction: str) -> None:
        """A direction button: move the master (and its handle) by :data:`NUDGE_M`."""
        step = NUDGE_M * np.asarray(DIRECTIONS[direction], dtype=np.float64)
        self.master.position = np.asarray(self.master.position, dtype=np.float64) + step
        self._dragged()

    def redraw(self) -> None:
        """Pose the scene from the session's last sample and update the readouts."""
        s = self.session.sample
        if s is None:
            return
        self.view.show(ViewState(s.q, s.hand_qpos, s.instrument_qpos, s.tip, s.axis, s.wall_force))
        d = self.session.fulcrum - s.tip
        e = float(np.linalg.norm(d - (d @ s.axis) * s.axis))
        commander = self.session.commander
        held = commander is not None and commander.limited
        slip = "-" if not np.isfinite(s.slip_m) else f"{1e3 * s.slip_m:.3f} mm"
        self.readout.content = (
            f"**teleop** t {s.t:.3f} s  \n**e_rcm** {1e6 * e:.3f} um &nbsp; **wall force** "
            f"{s.wall_force:.4f} N  \n**slip** {slip}"
            + ("  \n**at a body limit**" if held else "")
            + (f"  \n**stopped:** {self.session.stop_reason}" if self.session.stop_reason else "")
        )

    def step(self) -> None:
        """One slice: ``1 / UPDATE_HZ`` of physics, the redraw, and the wait for real time."""
        period = 1.0 / UPDATE_HZ
        start = time.perf_counter()
        self.session.run(period)
        self.redraw()
        time.sleep(max(0.0, period - (time.perf_counter() - start)))

    def serve(self, out: Path | None = None) -> Path:
        """Run until the finish button (or Ctrl-C), then retract and write the run directory."""
        try:
            while not self.finishing and not self.session.stop_reason:
                self.step()
        except KeyboardInterrupt:
            pass
        finally:
            self.readout.content = "retracting and writing the run directory"
        run_dir, _ = self.session.finish(out)
        self.server.stop()
        return run_dir


__all__ = ["DIRECTIONS", "NUDGE_M", "TeleopPage"]
