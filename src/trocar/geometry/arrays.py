"""Array validation helpers shared by every layer.

They turn misuse into one clear :class:`~trocar.errors.TrocarError` at the boundary of a public
function, so that algorithms below can assume well-formed input.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from trocar.errors import NonFiniteError, ShapeError

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IndexArray = npt.NDArray[np.intp]


def frozen(values: npt.ArrayLike) -> FloatArray:
    """Return a read-only float64 copy of ``values`` (for module-level constants)."""
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


def as_float_array(
    value: npt.ArrayLike,
    name: str,
    *,
    trailing: Sequence[int],
    allow_nan: bool = False,
) -> FloatArray:
    """Convert ``value`` to a float64 array whose last dimensions are ``trailing``.

    Any number of leading (batch) dimensions is accepted.

    Args:
        value: Array-like input.
        name: Argument name used in error messages.
        trailing: Required trailing shape, for example ``(4, 4)`` or ``(7,)``.
        allow_nan: Accept NaN entries (infinities are still rejected).

    Returns:
        The validated array (a view when no conversion was needed).

    Raises:
        ShapeError: The trailing dimensions differ from ``trailing``.
        NonFiniteError: The array holds NaN (unless allowed) or infinity.
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ShapeError(f"{name} must be a numeric array, got {type(value).__name__}") from error
    need = tuple(trailing)
    if array.ndim < len(need) or array.shape[array.ndim - len(need) :] != need:
        pretty = ", ".join(str(n) for n in need)
        raise ShapeError(f"{name} must have shape (..., {pretty}), got {array.shape}")
    bad = np.isinf(array) if allow_nan else ~np.isfinite(array)
    if bad.any():
        what = "infinite" if allow_nan else "non-finite (NaN or infinite)"
        raise NonFiniteError(f"{name} contains {what} values")
    return array


def index_span(index: npt.ArrayLike) -> slice | IndexArray:
    """A slice for consecutive indices (indexing with it gives a view, not a gather), else them.

    ``a[index_span(i)]`` reads the same elements as ``a[i]`` and writes to the same ones.
    """
    array = np.asarray(index, dtype=np.intp).reshape(-1)
    if array.size and np.array_equal(array, np.arange(array[0], array[0] + array.size)):
        return slice(int(array[0]), int(array[0]) + array.size)
    return array
