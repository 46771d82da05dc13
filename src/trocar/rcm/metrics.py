"""RCM metrics from the simulated tool axis and the true trocar point (the paper).

The tool axis is the line through ``p`` with unit direction ``x_hat`` (toward the tip).

- ``e_rcm = |(O_F - p) x x_hat|``: distance from the fulcrum to the shaft line (the original
  system measured a distance to a plane and so saw one component only);
- the signed error vector ``(I - x_hat x_hat^T)(O_F - p)`` (from the shaft to the fulcrum) and
  its components along the two tool axes normal to the shaft;
- the paper's split by the tool spin angle, ``e_y = e sin(spin)``, ``e_z = e cos(spin)``;
- the wall offset ``e_s``: where the shaft crosses the wall plane (through O_F, normal z_F),
  its distance from O_F. It equals ``e / cos(gamma)`` with gamma the angle between the error and
  the wall; the abdominal wall pushes with ``|f| = lambda e_s`` toward O_F.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray, as_float_array


def _axis(p: npt.ArrayLike, x_hat: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    p_arr = as_float_array(p, "p", trailing=(3,))
    x = as_float_array(x_hat, "x_hat", trailing=(3,))
    return p_arr, x / np.linalg.norm(x, axis=-1, keepdims=True)


def rcm_error_vector(O_F: npt.ArrayLike, p: npt.ArrayLike, x_hat: npt.ArrayLike) -> FloatArray:
    """Signed RCM error ``(I - x x^T)(O_F - p)`` [m], from the shaft line to the fulcrum."""
    p_arr, x = _axis(p, x_hat)
    v = as_float_array(O_F, "O_F", trailing=(3,)) - p_arr
    return np.asarray(v - np.einsum("...i,...i->...", v, x)[..., None] * x)


def rcm_error(O_F: npt.ArrayLike, p: npt.ArrayLike, x_hat: npt.ArrayLike) -> FloatArray:
    """RCM error ``e_rcm = |(O_F - p) x x_hat|`` [m], the fulcrum-to-line distance, shape (...)."""
    p_arr, x = _axis(p, x_hat)
    v = as_float_array(O_F, "O_F", trailing=(3,)) - p_arr
    return np.asarray(np.linalg.norm(np.cross(v, x), axis=-1))


def rcm_error_components(
    O_F: npt.ArrayLike, p: npt.ArrayLike, R_WT: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Signed components of the RCM error vector along the tool's two normal axes [m].

    The paper's tool frame has x along the shaft; trocar's tip frame T has z along the shaft, so
    the paper's y and z axes are trocar's ``x_T`` and ``y_T``. Returns ``(e_y, e_z)`` as the
    components along ``x_T`` and ``y_T`` of the error vector from the shaft to the fulcrum.

    Args:
        O_F: Fulcrum points (..., 3) [m].
        p: Points on the shaft axis (..., 3) [m].
        R_WT: Tool rotations (..., 3, 3), third column along the shaft.
    """
    R = as_float_array(R_WT, "R_WT", trailing=(3, 3))
    e = rcm_error_vector(O_F, p, R[..., :, 2])
    return (
        np.asarray(np.einsum("...i,...i->...", e, R[..., :, 0])),
        np.asarray(np.einsum("...i,...i->...", e, R[..., :, 1])),
    )


def spin_split(e_rcm: npt.ArrayLike, spin: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The paper's components ``(e sin(spin), e cos(spin))`` [m], for comparison only."""
    e = np.asarray(e_rcm, dtype=np.float64)
    s = np.asarray(spin, dtype=np.float64)
    return np.asarray(e * np.sin(s)), np.asarray(e * np.cos(s))


@dataclass(frozen=True, slots=True)
class WallContact:
    """Where the shaft crosses the wall plane and what the wall does there.

    Attributes:
        crossing: Point where the shaft line meets the wall plane (..., 3) [m] (NaN if parallel).
        e_s: Its distance from the fulcrum, in the wall plane (..., ) [m].
        force: Force of the wall on the shaft (..., 3) [N]: ``lambda e_s`` toward the fulcrum.
    """

    crossing: FloatArray
    e_s: FloatArray
    force: FloatArray


def wall_contact(
    O_F: npt.ArrayLike,
    z_F: npt.ArrayLike,
    p: npt.ArrayLike,
    x_hat: npt.ArrayLike,
    stiffness: float,
) -> WallContact:
    """Wall offset ``e_s`` and the elastic wall force ``lambda e_s`` (the paper).

    Args:
        O_F: Fulcrum points (..., 3) [m].
        z_F: Wall normals (..., 3) (the port's z axis), normalised here.
        p: Points on the shaft axis (..., 3) [m].
        x_hat: Shaft directions (..., 3).
        stiffness: Wall elasticity lambda [N/m], >= 0.
    """
    p_arr, x = _axis(p, x_hat)
    fulcrum = as_float_array(O_F, "O_F", trailing=(3,))
    n = as_float_array(z_F, "z_F", trailing=(3,))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    along = np.einsum("...i,...i->...", x, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.einsum("...i,...i->...", fulcrum - p_arr, n) / along
    crossing = np.where(np.abs(along)[..., None] > 1e-12, p_arr + t[..., None] * x, np.nan)
    offset = fulcrum - crossing
    e_s = np.linalg.norm(offset, axis=-1)
    return WallContact(crossing=crossing, e_s=e_s, force=stiffness * offset)
