"""Tip paths in the fulcrum frame {F}: curves ``p(s)``, s in [0, 1], with arc length and checks.

- :class:`TipPath`: the protocol (position, derivatives, tangent, arc length and its inverse,
  sampling by arc length, reversal, description).
- :class:`Line` (:mod:`~trocar.rcm.paths.line`), :class:`Circle`, :class:`Arc`, :class:`Helix`
  (:mod:`~trocar.rcm.paths.circular`, basis from :func:`plane_basis`): closed forms;
  :class:`HermiteSpline`, :class:`Bezier`, :class:`BSpline`: piecewise cubics
  (:mod:`~trocar.rcm.paths.splines`).
- :class:`RollProfile`: tool roll about the shaft along s.
- :func:`check_path`, :func:`require_path_inside`: inside the body and within the insertion.
- :func:`rp3b_line`, :func:`reference_circle`, :func:`reference_helix`: the paper's paths.
"""

from trocar.rcm.paths.base import TipPath, as_parameter
from trocar.rcm.paths.circular import Arc, Circle, Helix
from trocar.rcm.paths.description import PATH_TYPES, path_from_description
from trocar.rcm.paths.errors import PathParameterError, PathRejectedError
from trocar.rcm.paths.line import Line
from trocar.rcm.paths.plane import plane_basis
from trocar.rcm.paths.reference import reference_circle, reference_helix, rp3b_line
from trocar.rcm.paths.roll import RollProfile
from trocar.rcm.paths.splines import Bezier, BSpline, HermiteSpline
from trocar.rcm.paths.validation import PathCheck, check_path, require_path_inside

__all__ = [
    "PATH_TYPES",
    "Arc",
    "BSpline",
    "Bezier",
    "Circle",
    "Helix",
    "HermiteSpline",
    "Line",
    "PathCheck",
    "PathParameterError",
    "PathRejectedError",
    "RollProfile",
    "TipPath",
    "as_parameter",
    "check_path",
    "path_from_description",
    "plane_basis",
    "reference_circle",
    "reference_helix",
    "require_path_inside",
    "rp3b_line",
]
