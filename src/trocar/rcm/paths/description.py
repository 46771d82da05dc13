"""Rebuild a tip path from its :meth:`~trocar.rcm.paths.TipPath.describe` dict (scenario files)."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from trocar.errors import UnknownNameError
from trocar.rcm.paths.base import TipPath
from trocar.rcm.paths.circular import Arc, Circle, Helix
from trocar.rcm.paths.errors import PathParameterError
from trocar.rcm.paths.line import Line
from trocar.rcm.paths.splines import Bezier, BSpline, HermiteSpline

#: Path classes by their ``kind``.
PATH_TYPES: dict[str, type[TipPath]] = {
    cls.kind: cls for cls in (Line, Circle, Arc, Helix, HermiteSpline, Bezier, BSpline)
}


def path_from_description(description: Mapping[str, Any]) -> TipPath:
    """Build the path ``{"kind": ..., <constructor arguments>}`` describes.

    Args:
        description: A mapping with ``"kind"`` (one of :data:`PATH_TYPES`) and the keyword
            arguments of that class, as :meth:`~trocar.rcm.paths.TipPath.describe` returns.

    Raises:
        UnknownNameError: the kind is unknown (the message lists the allowed kinds).
        PathParameterError: a key is unknown or a required one is missing (both listed), or
            a value is out of range.
    """
    arguments = dict(description)
    kind = arguments.pop("kind", None)
    if kind not in PATH_TYPES:
        allowed = ", ".join(sorted(PATH_TYPES))
        raise UnknownNameError(f"unknown path kind {kind!r}; allowed: {allowed}")
    cls = PATH_TYPES[kind]
    parameters = inspect.signature(cls.__init__).parameters
    names = [name for name in parameters if name != "self"]
    unknown = sorted(set(arguments) - set(names))
    missing = [
        name
        for name in names
        if parameters[name].default is inspect.Parameter.empty and name not in arguments
    ]
    if unknown or missing:
        raise PathParameterError(
            f"{kind} path: unknown keys {unknown}, missing keys {missing}; allowed keys: {names}"
        )
    path: TipPath = cls(**arguments)
    return path
