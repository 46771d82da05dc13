"""Command-to-motion latency of teleoperation: :func:`measure_latency` (``trocar bench teleop``).

A trial is one button press: the master moves by :data:`~trocar.viewer.teleop_page.NUDGE_M`
along a world axis (1 mm of tip at 1:3), and the simulated tip (ground truth) is followed until
it has moved :data:`THRESHOLD` of the commanded step along it. Two ways of giving the command:

* **api** (simulated time): :meth:`TeleopSession.nudge` between two :meth:`TeleopSession.run`
  calls; the latency is the simulated time from the first tick that takes the command to the
  first sample past the threshold. The same is measured for the tip *reference* the arm tracks
  (:attr:`Command.tip_ref`: what the tremor filter and the jerk-limited trajectory make of the
  command) and for the motion's onset (:data:`ONSET_M` along the step).
* **live** (wall time): the browser's path without the browser. :class:`TeleopPage` serves the
  scene (viser, 127.0.0.1) and steps the physics in its real-time slices; a second thread
  presses the page's buttons (the callback the browser's click runs) at random moments; the
  latency is the wall time from the press to the tick whose sample is past the threshold, and
  ``shown`` to the end of the redraw after it (the pose sent to the browser).

Each trial waits :data:`SETTLE_S` for the tip to come to rest; the presses go +x, -x, +y, -y,
+z, -z in turn so that the tip stays where the insertion left it. Each API trial also gives what
the press did to the shaft, from the press to the end of its wait: ``e_rcm_max_m`` (the largest
true RCM error), ``give_at_e_rcm_max_m`` (at that tick, how far the simulated shaft had moved
sideways at the trocar point in the flange frame of the measured joints since the press: the
instrument's give in the fingers) and ``q_error_max_rad`` (the arm's largest joint error).
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from trocar.geometry.arrays import FloatArray
from trocar.kinematics import fk
from trocar.rcm.metrics import rcm_error
from trocar.scenario import Scenario
from trocar.sim.loop import Command
from trocar.sim.sample import WorldSample
from trocar.sim.world import CONTROL_PERIOD
from trocar.teleop.commander import TeleopOptions
from trocar.teleop.session import TeleopSession

#: Share of the commanded step the tip has to cover [-].
THRESHOLD = 0.1
#: Tip motion along the step that counts as its onset [m].
ONSET_M = 10e-6
#: Simulated time a trial waits for the tip to come to rest [s].
SETTLE_S = 1.6
#: Master directions of the presses, in turn.
PRESSES = ("+x", "-x", "+y", "-y", "+z", "-z")


@dataclass
class TipTrace:
    """A monitor that keeps every tick's time, wall time, tip, tip reference and RCM error.

    It never stops the loop. ``fulcrum`` is the true trocar point (3,) [m]. With the robot base
    ``X_WB`` (4, 4) it also keeps the simulated shaft in the flange frame of the measured joints
    (its point nearest the trocar point and its direction: how the instrument sits in the hand)
    and the joint tracking error of every command.
    """

    fulcrum: FloatArray
    X_WB: FloatArray | None = None
    name: str = "tip trace"
    t: list[float] = field(default_factory=list)
    wall: list[float] = field(default_factory=list)
    tip: list[FloatArray] = field(default_factory=list)
    ref: list[FloatArray] = field(default_factory=list)
    e_rcm: list[float] = field(default_factory=list)
    grip: list[FloatArray] = field(default_factory=list)
    q_error: list[float] = field(default_factory=list)

    def check(self, k: int, sample: WorldSample, previous: Command | None) -> str | None:
        """Keep this tick's values (the reference is the previous tick's command's)."""
        self.t.append(float(sample.t))
        self.wall.append(time.perf_counter())
        self.tip.append(np.array(sample.tip))
        if previous is not None:
            self.ref.append(np.array(previous.tip_ref))
        else:  # the first tick of a loop: the reference is still the last loop's last one
            self.ref.append(self.ref[-1] if self.ref else np.full(3, np.nan))
        self.e_rcm.append(float(rcm_error(self.fulcrum, sample.tip, sample.axis)))
        self.q_error.append(np.nan if previous is None else float(previous.q_error_max))
        if self.X_WB is not None:
            X_WE = self.X_WB @ fk(sample.q)
            nearest = sample.tip + float((self.fulcrum - sample.tip) @ sample.axis) * sample.axis
            R = X_WE[:3, :3].T
            self.grip.append(np.concatenate([R @ (nearest - X_WE[:3, 3]), R @ sample.axis]))
        return None

    def give(self, start: int) -> FloatArray:
        """Sideways move [m] of the shaft in the hand at each row since row ``start`` (n,).

        The move of the shaft's point nearest the trocar point in the flange frame, normal to
        the shaft: what the instrument's give in the fingers alone does to the RCM error.
        """
        grip = np.array(self.grip[start:]).reshape(-1, 6)
        moved = grip[:, :3] - grip[:1, :3]
        lateral = moved - np.outer(moved @ grip[0, 3:], grip[0, 3:]) if len(grip) else moved
        return np.asarray(np.linalg.norm(lateral, axis=1))

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Times (n,) [s], wall times (n,) [s], tips (n, 3) and references (n, 3) [m]."""
        return (np.array(self.t), np.array(self.wall), np.array(self.tip).reshape(-1, 3),
                np.array(self.ref).reshape(-1, 3))  # fmt: skip


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


def _crossing(path: FloatArray, start: int, direction: FloatArray, distance: float) -> int | None:
    """First row from ``start`` on where ``path`` moved ``distance`` along ``direction``."""
    moved = (path[start:] - path[start]) @ direction
    hit = _first(moved >= distance)
    return None if hit is None else start + hit


def _direction(press: str) -> FloatArray:
    axis = np.zeros(3)
    axis["xyz".index(press[1])] = 1.0 if press[0] == "+" else -1.0
    return axis


def _stats(values: Sequence[float]) -> dict[str, float | None]:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "max": float(v.max())}  # fmt: skip


def api_trials(
    session: TeleopSession, trace: TipTrace, trials: int, step: float
) -> list[dict[str, Any]]:
    """Presses through the Python API; latencies in simulated time [s] (see the module)."""
    out: list[dict[str, Any]] = []
    scale = session.options.scale
    for i in range(trials):
        d = _direction(PRESSES[i % len(PRESSES)])
        first = len(trace.t)  # the next tick takes the command
        session.nudge(d * step / scale)
        session.run(SETTLE_S)
        t, _, tip, ref = trace.arrays()
        row: dict[str, Any] = {"press": PRESSES[i % len(PRESSES)]}
        for key, path, distance in (("tip", tip, THRESHOLD * step), ("onset", tip, ONSET_M),
                                    ("reference", ref, THRESHOLD * step)):  # fmt: skip
            # The reference of row k is the command of tick k - 1: it starts a row later.
            start = first + 1 if key == "reference" else first
            hit = _crossing(path, start, d, distance)
            row[key] = np.nan if hit is None else float(t[hit] - t[first])
        row["e_rcm_max_m"] = max(trace.e_rcm[first:], default=float("nan"))
        give = trace.give(first)
        worst = int(np.argmax(trace.e_rcm[first:]))
        row["give_at_e_rcm_max_m"] = float(give[worst]) if give.size > worst else np.nan
        row["q_error_max_rad"] = float(np.nanmax(trace.q_error[first + 1 :]))
        out.append(row)
    return out


def live_trials(
    session: TeleopSession, trace: TipTrace, trials: int, seed: int
) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Presses of the page's buttons from a second thread; latencies in wall time [s]."""
    from trocar.viewer.teleop_page import NUDGE_M, UPDATE_HZ, TeleopPage

    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout carries the JSON
        page = TeleopPage(session, port=0)
    shown: list[float] = []
    presses: list[tuple[float, str, int]] = []
    rng = np.random.default_rng(seed)
    done = threading.Event()

    def settle() -> None:
        """Wait for SETTLE_S of simulated time (slower than real time on a loaded machine)."""
        n = len(trace.t)
        while len(trace.t) - n < SETTLE_S / CONTROL_PERIOD and not done.is_set():
            time.sleep(0.01)

    def press() -> None:
        try:
            for i in range(trials + 1):
                settle()
                if i == trials or session.stop_reason:
                    break
                time.sleep(float(rng.uniform(0.0, 1.0)) / UPDATE_HZ)  # anywhere in a slice
                name = PRESSES[i % len(PRESSES)]
                presses.append((time.perf_counter(), name, len(trace.t)))
                page.press(name)
        finally:
            done.set()

    ticks0, wall0 = len(trace.t), time.perf_counter()
    presser = threading.Thread(target=press, daemon=True)
    presser.start()
    try:
        while not done.is_set() and not session.stop_reason:
            page.step()
            shown.append(time.perf_counter())
    finally:
        done.set()
        presser.join(timeout=5.0)
        with contextlib.redirect_stdout(sys.stderr):
            page.server.stop()
    t, wall, tip, ref = trace.arrays()
    shown_at = np.array(shown)
    out: list[dict[str, Any]] = []
    for w_cmd, name, row0 in presses:
        d = _direction(name)
        base = max(row0 - 1, 0)  # the last tick before the press
        row: dict[str, Any] = {"press": name}
        for key, distance in (("tip", THRESHOLD * NUDGE_M * session.options.scale),
                              ("onset", ONSET_M)):  # fmt: skip
            hit = _crossing(tip, base, d, distance)
            row[key] = np.nan if hit is None else float(wall[hit] - w_cmd)
            if key == "tip":
                later = shown_at[shown_at >= wall[hit]] if hit is not None else shown_at[:0]
                row["shown"] = float(later[0] - w_cmd) if later.size else np.nan
        # The first tick whose reference moved along the press: row r holds tick r - 1's.
        hit = _crossing(ref, base + 1, d, 1e-12)
        row["command"] = np.nan if hit is None else float(wall[hit - 1] - w_cmd)
        out.append(row)
    ticks = len(trace.t) - ticks0
    elapsed = time.perf_counter() - wall0
    span = float(t[-1] - t[ticks0]) if ticks > 1 else 0.0
    return out, {"ticks_per_wall_s": ticks / elapsed, "real_time_factor": span / elapsed}


def measure_latency(
    scenario: Scenario,
    *,
    trials: int = 6,
    live: bool = True,
    options: TeleopOptions | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Start a session (the automatic pick and insertion), then the trials; JSON-ready results.

    Keys ``latency_ms_median`` and ``latency_ms_p95`` are the live session's (wall time, press
    to the tip past :data:`THRESHOLD` of the step); without ``live`` the API's (simulated time).
    """
    from trocar.viewer.teleop_page import NUDGE_M

    session = TeleopSession(scenario, options=options)
    start = time.perf_counter()
    if not session.start():
        failed = next((o for o in session.outcomes if o.status != "success"), None)
        why = "a safety trip" if failed is None else f"{failed.name}: {failed.reason}"
        raise RuntimeError(f"the automatic part of the session failed ({why})")
    start_s = time.perf_counter() - start
    controller = session.controller
    trace = TipTrace(session.fulcrum, None if controller is None else controller.setup.X_WB)
    session.physics = replace(session.physics, monitors=(*session.physics.monitors, trace))
    step = NUDGE_M * session.options.scale
    api = api_trials(session, trace, trials, step)
    result: dict[str, Any] = {
        "scenario": scenario.name,
        "step_m": step,
        "threshold": THRESHOLD,
        "onset_m": ONSET_M,
        "trials": trials,
        "tremor_hz": session.options.tremor_hz,
        "max_acceleration_m_s2": session.options.max_acceleration,
        "max_jerk_m_s3": session.options.max_jerk,
        "start_wall_s": start_s,
    }
    for key in ("tip", "reference", "onset"):
        s = _stats([1e3 * r[key] for r in api])
        name = "sim_latency" if key == "tip" else f"sim_{key}_latency"
        result.update({f"{name}_ms_{k}": v for k, v in s.items()})
    if live:
        rows, rates = live_trials(session, trace, trials, seed)
        names = {"tip": "latency", "onset": "onset_latency", "shown": "shown_latency",
                 "command": "command_latency"}  # fmt: skip
        for key, name in names.items():
            result.update(
                {f"{name}_ms_{k}": v for k, v in _stats([1e3 * r[key] for r in rows]).items()}
            )
        result.update(rates)
        result["live_trials"] = rows
    else:
        result["latency_ms_median"] = result["sim_latency_ms_median"]
        result["latency_ms_p95"] = result["sim_latency_ms_p95"]
    result["e_rcm_max_m"] = max(trace.e_rcm, default=float("nan"))  # every traced tick
    result["api_trials"] = api
    if session.world is not None:
        session.world.close()
    return result


__all__ = ["ONSET_M", "PRESSES", "SETTLE_S", "THRESHOLD", "TipTrace", "measure_latency"]
