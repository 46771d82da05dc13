"""The scene's light level: every light scaled by one factor (``[camera] light_scale``).

:func:`scale_lights` multiplies the diffuse, ambient and specular colours of every light of a
model, and the headlight's, by a factor, from base levels (:class:`LightLevels`) it returns, so
that scaling the same model again does not compound. The images' hues stay; their brightness
follows (MuJoCo's lighting is linear in the light colours until a channel clips at 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from trocar.errors import TrocarError
from trocar.geometry.arrays import FloatArray


@dataclass(frozen=True)
class LightLevels:
    """A model's light colours to scale from (its lights' and its headlight's)."""

    diffuse: FloatArray
    ambient: FloatArray
    specular: FloatArray
    headlight: FloatArray

    @classmethod
    def of(cls, model: mujoco.MjModel) -> LightLevels:
        """The model's current light colours."""
        head = model.vis.headlight
        return cls(
            np.array(model.light_diffuse),
            np.array(model.light_ambient),
            np.array(model.light_specular),
            np.array([head.diffuse, head.ambient, head.specular]),
        )


def scale_lights(
    model: mujoco.MjModel, factor: float, base: LightLevels | None = None
) -> LightLevels:
    """Set every light's colours (and the headlight's) to ``factor`` times ``base``.

    The diffuse, ambient and specular colours are scaled; ``base`` defaults to the model's
    current colours.

    Returns:
        The base levels, to scale the same model again without compounding.

    Raises:
        TrocarError: ``factor`` is not a finite number >= 0.
    """
    if not (np.isfinite(factor) and factor >= 0.0):
        raise TrocarError(f"light scale must be a finite number >= 0, got {factor}")
    levels = LightLevels.of(model) if base is None else base
    head = model.vis.headlight
    model.light_diffuse[:] = factor * levels.diffuse
    model.light_ambient[:] = factor * levels.ambient
    model.light_specular[:] = factor * levels.specular
    head.diffuse[:] = factor * levels.headlight[0]
    head.ambient[:] = factor * levels.headlight[1]
    head.specular[:] = factor * levels.headlight[2]
    return levels


__all__ = ["LightLevels", "scale_lights"]
