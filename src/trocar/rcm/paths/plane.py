"""The right-handed basis of a plane from its normal, for circles, arcs and helices."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, frozen
from trocar.rcm.paths.errors import PathParameterError, as_unit

# Above this |n . x_F| the default e1 comes from y_F instead (normal within 0.08 deg of x_F).
_X_PARALLEL = 1.0 - 1e-6
_F_X, _F_Y = frozen([1.0, 0.0, 0.0]), frozen([0.0, 1.0, 0.0])


def plane_basis(
    normal: npt.ArrayLike, x_axis: npt.ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Right-handed orthonormal basis (e1, e2, n) of the plane with normal ``normal``.

    ``n = normal / |normal|``. ``e1`` is the unit projection onto the plane of ``x_axis`` when
    given, else of the {F} x axis (1, 0, 0), or of the {F} y axis (0, 1, 0) when the normal lies
    within about 0.08 deg of +-x (``|n_x| > 1 - 1e-6``). ``e2 = n x e1``. So the normal
    (0, 0, 1) gives e1 = x, e2 = y (the paper's circle ``(cos 2 pi s, sin 2 pi s, 0)``);
    (0, 0, -1) gives e1 = x, e2 = -y; (1, 0, 0) gives e1 = y, e2 = z.

    Args:
        normal: Plane normal, shape (3,), nonzero.
        x_axis: Direction of e1 (the angle-zero direction), shape (3,), not parallel to the
            normal (it is projected onto the plane, so it need not be orthogonal).

    Returns:
        ``(e1, e2, n)``, each shape (3,), read-only.

    Raises:
        PathParameterError: ``normal`` is zero, or ``x_axis`` is (nearly) parallel to it.
    """
    n = as_unit(normal, "normal")
    if x_axis is None:
        reference = _F_Y if abs(float(n[0])) > _X_PARALLEL else _F_X
    else:
        reference = as_unit(x_axis, "x_axis")
    projected = reference - float(reference @ n) * n
    size = float(np.linalg.norm(projected))
    if size < 1e-6:
        raise PathParameterError(
            f"x_axis must not be parallel to the normal, got x_axis {reference.tolist()} and "
            f"normal {n.tolist()}"
        )
    e1 = projected / size
    # A second projection removes the rounding left by cancellation when the reference is
    # nearly parallel to the normal (classical Gram-Schmidt, reorthogonalised).
    e1 = e1 - float(e1 @ n) * n
    e1 = frozen(e1 / np.linalg.norm(e1))
    return e1, frozen(np.cross(n, e1)), n
