"""The teleoperation's motion-shaping options of ``trocar teleop`` and ``trocar bench teleop``.

Their defaults are :class:`trocar.teleop.TeleopOptions`' (a test checks it).
"""

from __future__ import annotations

from typing import Annotated

import typer

TremorHz = Annotated[
    float, typer.Option(min=0.1, max=100.0, help="Cutoff of the tremor filter [Hz].")
]
MaxAcceleration = Annotated[
    float, typer.Option(min=1e-4, max=10.0, help="Tip target's acceleration limit [m/s^2].")
]
MaxJerk = Annotated[float, typer.Option(min=1e-3, max=1e3, help="Tip target's jerk limit [m/s^3].")]
#: TeleopOptions' defaults of the three.
TREMOR_HZ, MAX_ACCELERATION, MAX_JERK = 2.0, 0.02, 1.0

__all__ = ["MAX_ACCELERATION", "MAX_JERK", "TREMOR_HZ", "MaxAcceleration", "MaxJerk", "TremorHz"]
