"""The arm-angle parameterisation of the iiwa's redundancy (Shimizu et al. 2008).

The iiwa is an S-R-S arm: joints 1-3 form a spherical shoulder at ``p_s = (0, 0, d_bs)``,
joint 4 is the elbow and joints 5-7 a spherical wrist at ``p_w``. The modified DH chain factors as

    R_07 = Rz(q1) Ry(q2) Rz(q3) . Ry(-q4) . Rz(q5) Ry(q6) Rz(q7),

because ``RotX(-pi/2) RotZ(q) RotX(pi/2) = RotY(q)`` and ``RotX(pi/2) RotZ(q) RotX(-pi/2) =
RotY(-q)``: shoulder and wrist are ZYZ Euler triples. For a flange pose, ``p_w`` and so the
shoulder-wrist vector ``x_sw = p_w - p_s`` and ``|q4|`` are fixed. The elbow can still swing on a
circle about ``x_sw``; the **arm angle** psi [rad] is that swing, measured from a reference elbow
in the vertical plane through ``x_sw`` (the plane of the J1 axis and the wrist centre). With
``u = x_sw / |x_sw|`` and ``K = [u]x``, the shoulder rotation is

    R_03(psi) = Rot(u, psi) R_03° = A_s sin(psi) + B_s cos(psi) + C_s,
    A_s = K R_03°,  B_s = -K^2 R_03°,  C_s = u u^T R_03°,

where ``R_03° = Rz(q1°) Ry(q2°)`` is the reference (q3 = 0) shoulder of the configuration's q2
sign (see :func:`reference_shoulder`), and the wrist rotation is
``R_47(psi) = Ry(q4) R_03(psi)^T R_07 = A_w sin(psi) + B_w cos(psi) + C_w``. Each joint angle is
then a closed-form function of psi. Positive psi turns the elbow counter-clockwise about ``u``
(right-hand rule), and turning the elbow of a configuration by ``delta`` about ``u`` adds
``delta`` to its arm angle.

The convention at q3 = 0: every q with q3 = 0 has psi = 0 when the elbow and the wrist centre
lie on the same side of the J1 axis and psi = pi when they lie on opposite sides, i.e.
``psi = 0`` if ``g2 (d_se sin q2 + d_ew sin(q2 - q4)) > 0`` and ``psi = pi`` if it is < 0
(``g2 = sign q2``; the bracket is the wrist's horizontal offset along the x axis of frame 1).
Within the joint limits the second case needs q2 and q4 of the same sign. It cannot be psi = 0
for both: for such a q the other q3 = 0 elbow of the same pose, its mirror image across ``x_sw``
in the vertical plane, has q2 of the same sign as well, and with the wrist of the same g6 it is
a second q3 = 0 solution of the same pose and configuration, half a turn away. Since
``(pose, psi, gc)`` determines q, only one of the two can have psi = 0.

Conventions at singularities (documented choices, not errors): psi is continuous in q for fixed
(g2, g4) except where the wrist centre crosses the J1 axis: there q1° turns by pi and psi jumps
by pi. No reference elbow avoids every jump: one that varied continuously with ``x_sw`` over all
its directions would be a nowhere-vanishing tangent field on the sphere (hairy ball theorem).
On the J1 axis itself the reference plane is undefined and q1° = 0 is used; at q4 = 0 (arm
stretched) the elbow lies on ``x_sw`` and psi is the rotation of the whole shoulder frame about
``x_sw``.

The scalar kernels here are compiled with numba (``cache=True``); they are the single
implementation of this geometry, called by :func:`trocar.kinematics.ik`, :func:`arm_angle` and
:func:`trocar.kinematics.psi_feasible`.
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np
import numpy.typing as npt

from trocar.geometry.arrays import FloatArray
from trocar.kinematics.compiled import compiled
from trocar.kinematics.forward import joint_frames, validate_q
from trocar.robots import iiwa14

#: The 8 global configurations as rows of signs (GC2, GC4, GC6) of (q2, q4, q6).
GLOBAL_CONFIGURATIONS = np.array(list(product((1.0, -1.0), repeat=3)))
GLOBAL_CONFIGURATIONS.setflags(write=False)

D_BS, D_SE, D_EW, D_WF = iiwa14.D_BS, iiwa14.D_SE, iiwa14.D_EW, iiwa14.D_WF
Q_MIN, Q_MAX = iiwa14.Q_MIN, iiwa14.Q_MAX
# Below this horizontal distance [m] of the wrist centre from the J1 axis the reference plane is
# undefined and q1° = 0 is used.
SHOULDER_SINGULAR_M = 1e-12
# Slack on the law of cosines so that a stretched arm (|x_sw| = d_se + d_ew up to rounding)
# counts as reachable.
REACH_SLACK = 1e-12


@compiled
def wrist_geometry(X: FloatArray) -> tuple[FloatArray, float, bool]:
    """Shoulder-to-wrist vector ``x_sw`` [m], ``|q4|`` [rad] and reachability of one pose.

    Args:
        X: Flange pose ``X_BE`` (4, 4).

    Returns:
        ``(x_sw, q4_abs, reachable)``; ``reachable`` is whether ``|x_sw|`` lies in
        ``[|d_se - d_ew|, d_se + d_ew]``; ``q4_abs`` is clipped to [0, pi] otherwise.
    """
    x_sw = np.empty(3)
    for i in range(3):
        x_sw[i] = X[i, 3] - D_WF * X[i, 2]
    x_sw[2] -= D_BS
    length2 = x_sw[0] ** 2 + x_sw[1] ** 2 + x_sw[2] ** 2
    cos_q4 = (length2 - D_SE * D_SE - D_EW * D_EW) / (2.0 * D_SE * D_EW)
    reachable = abs(cos_q4) <= 1.0 + REACH_SLACK
    return x_sw, math.acos(min(1.0, max(-1.0, cos_q4))), reachable


@compiled
def reference_shoulder(x_sw: FloatArray, q4: float, g2: float) -> FloatArray:
    """Reference shoulder rotation ``R_03° = Rz(q1°) Ry(q2°)`` (q3 = 0), shape (3, 3)."""
    R = np.empty((3, 3))
    reference_shoulder_into(x_sw, q4, g2, R)
    return R


@compiled
def reference_shoulder_into(x_sw: FloatArray, q4: float, g2: float, R: FloatArray) -> None:
    """Write the reference shoulder rotation ``R_03° = Rz(q1°) Ry(q2°)`` (q3 = 0) into R.

    With q3 = 0 the shoulder-wrist vector in frame 3 is
    ``v = (-d_ew sin q4, 0, d_se + d_ew cos q4)``, at polar angle
    ``alpha = atan2(-d_ew sin q4, d_se + d_ew cos q4)``, and ``Rz(q1°) Ry(q2°)`` must map it onto
    ``x_sw``, at azimuth ``theta = atan2(x_sw_y, x_sw_x)`` and polar angle
    ``beta = atan2(hypot(x_sw_x, x_sw_y), x_sw_z)``. Two elbows in the vertical plane through
    ``x_sw`` do, mirror images across ``x_sw``; the configuration sign ``g2`` picks

        q1° = atan2(g2 x_sw_y, g2 x_sw_x),   q2° = g2 beta - alpha,

    that is ``(theta, beta - alpha)`` for g2 = +1 and ``(theta + pi, -beta - alpha)`` for
    g2 = -1: the elbow whose frame-1 x axis, scaled by g2, points towards the wrist centre.
    A q with q3 = 0 therefore has psi = 0 when its elbow and wrist centre are on the same side
    of the J1 axis and psi = pi otherwise (module docstring).

    Args:
        x_sw: Shoulder-to-wrist vector [m] in the base frame, shape (3,).
        q4: Elbow angle [rad] (signed: its sign is g4).
        g2: Sign of q2 of the configuration, +1 or -1.
        R: Output rotation, shape (3, 3); ``q1° = 0`` when the wrist centre is within
            :data:`SHOULDER_SINGULAR_M` of the J1 axis.
    """
    horizontal = math.hypot(x_sw[0], x_sw[1])
    singular = horizontal < SHOULDER_SINGULAR_M
    q1 = 0.0 if singular else math.atan2(g2 * x_sw[1], g2 * x_sw[0])
    v_polar = math.atan2(-D_EW * math.sin(q4), D_SE + D_EW * math.cos(q4))
    q2 = g2 * math.atan2(horizontal, x_sw[2]) - v_polar
    c1, s1, c2, s2 = math.cos(q1), math.sin(q1), math.cos(q2), math.sin(q2)
    R[0, 0], R[0, 1], R[0, 2] = c1 * c2, -s1, c1 * s2
    R[1, 0], R[1, 1], R[1, 2] = s1 * c2, c1, s1 * s2
    R[2, 0], R[2, 1], R[2, 2] = -s2, 0.0, c2


@compiled
def shoulder_coefficients(x_sw: FloatArray, q4: float, g2: float) -> FloatArray:
    """``(A_s, B_s, C_s)`` with ``R_03(psi) = A_s sin psi + B_s cos psi + C_s``, shape (3, 3, 3)."""
    out = np.empty((3, 3, 3))
    shoulder_coefficients_into(x_sw, q4, g2, out, np.empty((3, 3)))
    return out


@compiled
def shoulder_coefficients_into(
    x_sw: FloatArray, q4: float, g2: float, out: FloatArray, R0: FloatArray
) -> None:
    """Write ``(A_s, B_s, C_s)`` into ``out`` (3, 3, 3), using ``R0`` (3, 3) as scratch.

    ``A_s = K R0``, ``B_s = -K A_s``, ``C_s = u (u^T R0)`` with ``K = [u]x``.
    """
    n = math.sqrt(x_sw[0] ** 2 + x_sw[1] ** 2 + x_sw[2] ** 2)
    u0, u1, u2 = x_sw[0] / n, x_sw[1] / n, x_sw[2] / n
    reference_shoulder_into(x_sw, q4, g2, R0)
    for j in range(3):
        r0, r1, r2 = R0[0, j], R0[1, j], R0[2, j]
        a0, a1, a2 = u1 * r2 - u2 * r1, u2 * r0 - u0 * r2, u0 * r1 - u1 * r0
        out[0, 0, j], out[0, 1, j], out[0, 2, j] = a0, a1, a2
        out[1, 0, j] = -(u1 * a2 - u2 * a1)
        out[1, 1, j] = -(u2 * a0 - u0 * a2)
        out[1, 2, j] = -(u0 * a1 - u1 * a0)
        dot = u0 * r0 + u1 * r1 + u2 * r2
        out[2, 0, j], out[2, 1, j], out[2, 2, j] = u0 * dot, u1 * dot, u2 * dot


@compiled
def zyz(R: FloatArray, sign: float, rebuilt: FloatArray) -> tuple[float, float, float]:
    """Sequential ZYZ angles (a, b, c) of R with ``sign(b) = sign``.

    ``Rz(a) Ry(b) Rz(c)`` is written into ``rebuilt`` (3, 3).

    ``a = atan2(g R[1,2], g R[0,2])``, ``b = g atan2(|(R[0,2], R[1,2])|, R[2,2])``, and c is the
    angle of ``(Rz(a) Ry(b))^T R``, so that the rebuilt rotation equals R to rounding even where
    b = 0 and a, c are individually undetermined.
    """
    a = math.atan2(sign * R[1, 2], sign * R[0, 2])
    b = sign * math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    m00 = cb * (ca * R[0, 0] + sa * R[1, 0]) - sb * R[2, 0]
    m10 = -sa * R[0, 0] + ca * R[1, 0]
    c = math.atan2(m10, m00)
    cc, sc = math.cos(c), math.sin(c)
    out = rebuilt
    out[0, 0], out[0, 1], out[0, 2] = ca * cb * cc - sa * sc, -ca * cb * sc - sa * cc, ca * sb
    out[1, 0], out[1, 1], out[1, 2] = sa * cb * cc + ca * sc, -sa * cb * sc + ca * cc, sa * sb
    out[2, 0], out[2, 1], out[2, 2] = -sb * cc, sb * sc, cb
    return a, b, c


@compiled
def ik_kernel(
    X: FloatArray,
    psi: FloatArray,
    q: FloatArray,
    reachable: npt.NDArray[np.bool_],
    within: npt.NDArray[np.bool_],
    only: int,
) -> None:
    """Solve poses ``X`` (N, 4, 4) at arm angles ``psi`` (N,) into preallocated outputs.

    With ``only = -1`` fills ``q`` (N, 8, 7), ``reachable`` (N,) and ``within`` (N, 8), whether
    each row keeps all joints inside :data:`Q_MIN`..:data:`Q_MAX`; row ``4 i2 + 2 i4 + i6`` holds
    the configuration with signs ``(g2, g4, g6)`` where ``g = 1 - 2 i`` (the order of
    :data:`GLOBAL_CONFIGURATIONS`). With ``only = k`` solves configuration k alone into
    ``q`` (N, 1, 7) and ``within`` (N, 1).
    """
    coeff = np.empty((3, 3, 3))
    R0 = np.empty((3, 3))
    R03 = np.empty((3, 3))
    R = np.empty((3, 3))
    R47 = np.empty((3, 3))
    for n in range(X.shape[0]):
        x_sw, q4_abs, ok = wrist_geometry(X[n])
        reachable[n] = ok
        if not ok:
            q[n, :, :] = np.nan
            within[n, :] = False
            continue
        s, c = math.sin(psi[n]), math.cos(psi[n])
        for i4 in range(2):
            if only >= 0 and i4 != (only // 2) % 2:
                continue
            q4 = q4_abs * (1.0 - 2.0 * i4)
            c4, s4 = math.cos(q4), math.sin(q4)
            for i2 in range(2):
                if only >= 0 and i2 != only // 4:
                    continue
                g2 = 1.0 - 2.0 * i2
                shoulder_coefficients_into(x_sw, q4, g2, coeff, R0)
                for i in range(3):
                    for j in range(3):
                        R03[i, j] = coeff[0, i, j] * s + coeff[1, i, j] * c + coeff[2, i, j]
                q1, q2, q3 = zyz(R03, g2, R)
                # R_47 = (R_03 Ry(-q4))^T R_07, with columns of R_04 = R_03 Ry(-q4) inlined.
                for k in range(3):
                    x0, x1, x2 = X[n, 0, k], X[n, 1, k], X[n, 2, k]
                    r0 = R[0, 0] * x0 + R[1, 0] * x1 + R[2, 0] * x2
                    r1 = R[0, 1] * x0 + R[1, 1] * x1 + R[2, 1] * x2
                    r2 = R[0, 2] * x0 + R[1, 2] * x1 + R[2, 2] * x2
                    R47[0, k] = c4 * r0 + s4 * r2
                    R47[1, k] = r1
                    R47[2, k] = -s4 * r0 + c4 * r2
                for i6 in range(2):
                    if only >= 0 and i6 != only % 2:
                        continue
                    q5, q6, q7 = zyz(R47, 1.0 - 2.0 * i6, R0)
                    row = 4 * i2 + 2 * i4 + i6 if only < 0 else 0
                    q[n, row, 0], q[n, row, 1], q[n, row, 2] = q1, q2, q3
                    q[n, row, 3] = q4
                    q[n, row, 4], q[n, row, 5], q[n, row, 6] = q5, q6, q7
                    inside = True
                    for j in range(7):
                        if q[n, row, j] < Q_MIN[j] or q[n, row, j] > Q_MAX[j]:
                            inside = False
                    within[n, row] = inside


@compiled
def _arm_angle_kernel(
    X: FloatArray, R03: FloatArray, q2_sign: FloatArray, q4_sign: FloatArray, out: FloatArray
) -> None:
    for n in range(X.shape[0]):
        x_sw, q4_abs, _ = wrist_geometry(X[n])
        R0 = reference_shoulder(x_sw, q4_abs * q4_sign[n], q2_sign[n])
        Rr = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    Rr[i, j] += R03[n, i, k] * R0[j, k]
        norm = math.sqrt(x_sw[0] ** 2 + x_sw[1] ** 2 + x_sw[2] ** 2)
        sin = (
            0.5
            * (
                x_sw[0] * (Rr[2, 1] - Rr[1, 2])
                + x_sw[1] * (Rr[0, 2] - Rr[2, 0])
                + x_sw[2] * (Rr[1, 0] - Rr[0, 1])
            )
            / norm
        )
        cos = 0.5 * (Rr[0, 0] + Rr[1, 1] + Rr[2, 2] - 1.0)
        out[n] = math.atan2(sin, cos)


def arm_angle(q: npt.ArrayLike) -> FloatArray:
    """Arm angle psi [rad] of joint configurations, in (-pi, pi], shape (...).

    psi is the angle of ``Rot(u, psi) = R_03 R_03°^T`` about ``u = x_sw / |x_sw|``, where
    ``R_03°`` is the reference shoulder of q's signs (g2, g4) (:func:`reference_shoulder`), taken
    from the trace and the skew part of that rotation: ``sin psi = u . vee(R - R^T) / 2``,
    ``cos psi = (tr R - 1) / 2``. It is the inverse of the IK in each configuration:
    ``ik_configuration(fk(q), arm_angle(q), gc(q))`` returns q, and ``arm_angle`` of the IK
    solution at psi is psi. At q3 = 0 it is 0 when the elbow and the wrist centre lie on the
    same side of the J1 axis, ``g2 (d_se sin q2 + d_ew sin(q2 - q4)) > 0``, and pi when they lie
    on opposite sides (see the module docstring for why it cannot be 0 for both).

    Args:
        q: Joint positions [rad], shape (..., 7).

    Returns:
        The arm angles [rad], shape (...).
    """
    q = validate_q(q)
    frames = joint_frames(q).reshape(-1, 8, 4, 4)
    g2 = np.where(q[..., 1].reshape(-1) < 0.0, -1.0, 1.0)
    g4 = np.where(q[..., 3].reshape(-1) < 0.0, -1.0, 1.0)
    out = np.empty(g4.shape)
    _arm_angle_kernel(
        np.ascontiguousarray(frames[:, 7]), np.ascontiguousarray(frames[:, 2, :3, :3]), g2, g4, out
    )
    return out.reshape(q.shape[:-1])


def elbow_magnitude(X_BE: npt.ArrayLike) -> FloatArray:
    """``|q4|`` [rad] that flange poses (..., 4, 4) impose for every arm angle (NaN: unreachable).

    From the law of cosines on the shoulder-wrist distance: every solution of a pose has this
    ``|q4|``, so a pose whose value violates the q4 bounds has no admissible arm angle at all.
    """
    X = np.asarray(X_BE, dtype=np.float64)
    x_sw = X[..., :3, 3] - D_WF * X[..., :3, 2] - np.array([0.0, 0.0, D_BS])
    cos_q4 = (np.einsum("...i,...i->...", x_sw, x_sw) - D_SE**2 - D_EW**2) / (2 * D_SE * D_EW)
    inside = np.abs(cos_q4) <= 1.0 + REACH_SLACK
    return np.where(inside, np.arccos(np.clip(cos_q4, -1.0, 1.0)), np.nan)
