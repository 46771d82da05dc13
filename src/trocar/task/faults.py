"""The scenario's ``[faults.*]`` as the world's :class:`~trocar.sim.faults.FaultInjector`."""

from __future__ import annotations

import numpy as np

from trocar.scenario import Scenario
from trocar.sim.faults import FaultInjector, TrackerModel, Window

#: Added to the scenario's seed for the faults' generators (their draws differ from the others').
FAULT_SEED_OFFSET = 7919


def injector_for(scenario: Scenario) -> FaultInjector | None:
    """The injector of the scenario's faults, seeded by it (None when no fault is on).

    ``[faults.camera_dropout]`` acts on perception only and is not part of the injector.
    """
    spec = scenario.faults
    if not set(spec.active) - {"camera_dropout"}:
        return None
    tracker = None
    if spec.tracker is not None:
        t = spec.tracker
        tracker = TrackerModel(t.position_std_m, t.rotation_std_rad, t.rate_hz, t.latency_s)
    dropout = None
    if spec.tracker_dropout is not None:
        d = spec.tracker_dropout
        dropout = Window(d.phase, d.time_s, d.duration_s)
    shift = None
    if spec.fulcrum_shift is not None:
        s = spec.fulcrum_shift
        shift = Window(s.phase, s.time_s, s.ramp_s)
    impulse = None
    if spec.impulse is not None:
        i = spec.impulse
        impulse = Window(i.phase, i.time_s, i.duration_s)
    breathing = None
    if spec.breathing is not None:
        b = spec.breathing
        breathing = (b.amplitude_m, b.frequency_hz, np.asarray(b.direction, dtype=np.float64))
    return FaultInjector(
        seed=scenario.seed + FAULT_SEED_OFFSET,
        tracker=tracker,
        dropout=dropout,
        shift=shift,
        shift_offset=None if spec.fulcrum_shift is None else np.array(spec.fulcrum_shift.offset_m),
        breathing=breathing,
        impulse=impulse,
        impulse_force=None if spec.impulse is None else np.array(spec.impulse.force_n),
        torque_std=0.0 if spec.torque_noise is None else spec.torque_noise.std_nm,
    )


__all__ = ["FAULT_SEED_OFFSET", "injector_for"]
