"""The exception hierarchy of trocar.

Expected failures (an unreachable pose, a plan that fails) are returned as results with
``success`` and ``reason``. Misuse of the API (wrong shapes, non-finite numbers, unknown names,
invalid scenario values) raises one of the exceptions below, all rooted at :class:`TrocarError`.
"""

from __future__ import annotations


class TrocarError(Exception):
    """Root of every exception raised by trocar on misuse."""


class ShapeError(TrocarError, ValueError):
    """An array argument has the wrong shape."""


class NonFiniteError(TrocarError, ValueError):
    """An array argument contains NaN or infinity."""


class UnknownNameError(TrocarError, KeyError):
    """A name (asset, joint, port, scenario key) is not one of the allowed names."""

    def __str__(self) -> str:
        """Return the message without the quotes that KeyError adds."""
        return str(self.args[0]) if self.args else ""


class ModelError(TrocarError, RuntimeError):
    """A model asset failed to load or compile."""


def interrupt_of(error: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C behind ``error``: ``error`` itself, or the one a compiled function was stopped by.

    A SIGINT that lands while a numba-compiled function runs raises its ``KeyboardInterrupt``
    inside the call; the interpreter then reports ``SystemError: ... returned a result with an
    exception set`` with the interrupt as its cause. None for every other error.
    """
    seen: set[int] = set()
    current: BaseException | None = error
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return current
        if not isinstance(current, SystemError):
            return None
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None
