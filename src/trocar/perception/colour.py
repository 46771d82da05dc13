"""Colour classes of the scene by hue: the blue instruments, their handle codes, the green phantom.

A light that is scaled (0.6x to 1.4x) changes a surface's brightness, not its hue, and barely its
saturation until a channel clips; so every class is a hue interval with floors on saturation and
value (OpenCV's HSV of 8-bit images: hue in [0, 180) is degrees / 2, saturation and value in
[0, 255]). The floors keep out the grey floor, the beige table and the grey hand. The code
classes are the hues of :data:`trocar.robots.instrument.CODE_RGBA`; their intervals are built
from those colours, so the model and the detector cannot drift apart.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from trocar.robots import instrument

BoolImage = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class HueClass:
    """Pixels whose hue lies within ``width`` of ``hue`` (OpenCV units) and bright enough.

    Attributes:
        hue: Centre hue in [0, 180).
        width: Half-width of the interval (wraps around 0).
        min_saturation: Saturation floor in [0, 255].
        min_value: Value floor in [0, 255].
    """

    hue: float
    width: float
    min_saturation: int
    min_value: int

    def mask(self, hsv: npt.NDArray[np.uint8]) -> BoolImage:
        """Where the pixels of an HSV image (H, W, 3) belong to the class."""
        lo, hi = self.hue - self.width, self.hue + self.width
        ranges = [(max(lo, 0.0), min(hi, 179.0))]
        if lo < 0.0:
            ranges.append((lo + 180.0, 179.0))
        if hi > 179.0:
            ranges.append((0.0, hi - 180.0))
        out: npt.NDArray[np.uint8] | None = None
        for a, b in ranges:
            low = np.array([np.ceil(a), self.min_saturation, self.min_value], dtype=np.uint8)
            high = np.array([np.floor(b), 255, 255], dtype=np.uint8)
            found = np.asarray(cv2.inRange(hsv, low, high), dtype=np.uint8)
            out = found if out is None else np.bitwise_or(out, found)
        assert out is not None
        return np.asarray(out > 0)


def _hue(rgba: tuple[float, ...]) -> float:
    return float(colorsys.rgb_to_hsv(*rgba[:3])[0] * 180.0)


#: The instruments' blue (shaft and handle); dark side faces are kept (a low value floor).
BLUE = HueClass(_hue(instrument.RGBA), 14.0, 120, 20)
#: The handle codes, by instrument name.
CODES = {name: HueClass(_hue(rgba), 10.0, 120, 60) for name, rgba in instrument.CODE_RGBA.items()}
#: The abdomen phantom's green.
GREEN = HueClass(62.0, 14.0, 80, 40)


def check_rgb(image: npt.NDArray[np.uint8]) -> None:
    """Raise ValueError unless ``image`` is an RGB image (H, W, 3) uint8."""
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be RGB uint8 (H, W, 3), got {image.dtype} {image.shape}")


def to_hsv(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """HSV (OpenCV units) of an RGB image (H, W, 3) uint8."""
    check_rgb(image)
    return np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2HSV))


__all__ = ["BLUE", "CODES", "GREEN", "HueClass", "check_rgb", "to_hsv"]
