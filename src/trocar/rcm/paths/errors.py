"""Exceptions of the tip paths (roots: :class:`trocar.errors.TrocarError`), argument checks."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from trocar.errors import NonFiniteError, TrocarError
from trocar.geometry.arrays import FloatArray, as_float_array, frozen


class PathParameterError(TrocarError, ValueError):
    """A tip-path parameter is out of its allowed range (the message names it and the range)."""


class PathRejectedError(TrocarError, ValueError):
    """A tip path leaves the body or needs more insertion than the instrument allows."""


def as_scalar(value: object, name: str) -> float:
    """Return ``value`` as a finite float.

    Args:
        value: A real number (``bool`` is refused).
        name: Parameter name used in error messages.

    Raises:
        PathParameterError: ``value`` is not a real number.
        NonFiniteError: ``value`` is NaN or infinite.
    """
    if isinstance(value, bool):
        raise PathParameterError(f"{name} must be a real number, got {value!r}")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise PathParameterError(f"{name} must be a real number, got {value!r}") from error
    if not math.isfinite(number):
        raise NonFiniteError(f"{name} must be finite, got {number}")
    return number


def as_positive(value: object, name: str, unit: str) -> float:
    """Return ``value`` as a finite float that is strictly positive.

    Args:
        value: A real number.
        name: Parameter name used in error messages.
        unit: Unit shown in the message, for example ``"m"``.

    Raises:
        PathParameterError: ``value`` is not a real number or not > 0.
        NonFiniteError: ``value`` is NaN or infinite.
    """
    number = as_scalar(value, name)
    if number <= 0.0:
        raise PathParameterError(f"{name} must be positive [{unit}], got {number}")
    return number


def as_point(value: npt.ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a read-only point or vector of shape (3,).

    Raises:
        ShapeError: the shape is not (3,) (or (1, 3) ...: one vector).
        NonFiniteError: a component is NaN or infinite.
    """
    array = as_float_array(value, name, trailing=(3,))
    if array.size != 3:
        raise PathParameterError(f"{name} must be one vector of shape (3,), got {array.shape}")
    return frozen(array.reshape(3))


def as_unit(value: npt.ArrayLike, name: str) -> FloatArray:
    """Return ``value`` normalised to a read-only unit vector of shape (3,).

    Raises:
        PathParameterError: the vector is zero.
        ShapeError, NonFiniteError: as :func:`as_point`.
    """
    v = as_point(value, name)
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        raise PathParameterError(f"{name} must be a nonzero vector, got {v.tolist()}")
    return frozen(v / norm)
