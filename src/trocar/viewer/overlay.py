"""Text written on video frames: :func:`overlay`, white on a black band at the top left.

The text is put together from glyphs drawn once per character and size (:func:`_glyph`, PIL's
default font): drawing the text with PIL on every frame cost a tenth of the frame at 640x360.
"""

from __future__ import annotations

import functools

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw, ImageFont

Image8 = npt.NDArray[np.uint8]


def overlay(image: Image8, lines: list[str]) -> Image8:
    """A copy of ``image`` (H, W, 3) with ``lines`` of white text on a black band, top left."""
    size = max(10, image.shape[0] // 28)
    rows = [_text_line(line, size) for line in lines]
    gap = max(1, size // 5)
    h = min(4 + sum(r.shape[0] + gap for r in rows), image.shape[0])
    w = min(12 + max((r.shape[1] for r in rows), default=0), image.shape[1])
    out = np.array(image, dtype=np.uint8)
    out[:h, :w] = 0
    y = 4
    for r in rows:
        part = r[: max(0, h - y), : w - 6]
        out[y : y + part.shape[0], 6 : 6 + part.shape[1]] = part[..., None]
        y += r.shape[0] + gap
    return out


def _text_line(text: str, size: int) -> Image8:
    """One line of white-on-black text (h, w) uint8, glyph after glyph."""
    glyphs = [_glyph(c, size) for c in text]
    return np.hstack(glyphs) if glyphs else np.zeros((_glyph(" ", size).shape[0], 0), np.uint8)


@functools.cache
def _glyph(char: str, size: int) -> Image8:
    """One character drawn white on black, as wide as its advance (h, w) uint8."""
    font = _font(size)
    ascent, descent = font.getmetrics() if isinstance(font, ImageFont.FreeTypeFont) else (size, 0)
    width = max(1, int(np.ceil(font.getlength(char))))
    pil = Image.new("L", (width, ascent + descent), 0)
    ImageDraw.Draw(pil).text((0, 0), char, fill=255, font=font)
    return np.asarray(pil, dtype=np.uint8)


@functools.cache
def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


__all__ = ["Image8", "overlay"]
