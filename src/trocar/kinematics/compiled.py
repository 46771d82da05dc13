"""Compilation of the scalar kernels with numba."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

_F = TypeVar("_F", bound=Callable[..., Any])


def compiled(fn: _F) -> _F:
    """Compile a scalar kernel with numba (nopython, no GIL, cached on disk)."""
    return cast(_F, numba.njit(cache=True, nogil=True, error_model="numpy")(fn))
