"""The figures of a run report (paper Figs. 10-13 and the signals behind them).

Every number plotted is a column of ``timeseries.parquet`` as the main job logged it: the RCM error
``e_rcm = |(O_F - p) x x_hat|`` and its signed components are measured from the instrument body
(tip ``p`` and shaft direction ``x_hat``) and the true trocar point ``O_F`` in the simulation, not
from commanded values. :data:`FIGURES` lists them in report order.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.axes3d import Axes3D  # type: ignore[import-untyped]

from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import RCM_PHASES
from trocar.results.physics_figures import PHYSICS_FIGURES
from trocar.results.plotting import (
    FLOOR_M,
    TOLERANCE_M,
    FigureOptions,
    FigureSpec,
    format_length,
    headroom,
    time_figure,
)
from trocar.results.series import TimeSeries

MEASURED = "measured from the instrument body and the true trocar point in the simulation, not "
MEASURED += "from commanded values"
_PIVOTING = ("pivot", "pivot_reverse")
_IN_PORT = ", ".join(RCM_PHASES)
_XYZ = ("x", "y", "z")
_LINTHRESH_M = 1e-12


def _xyz(ts: TimeSeries, prefix: str) -> FloatArray:
    return np.column_stack([ts[f"{prefix}_{c}"] for c in _XYZ])


def _floored(values: FloatArray) -> FloatArray:
    return np.maximum(values, FLOOR_M)


def _log_axis(ax: Axes, values: FloatArray, reference: float | None = None) -> None:
    """Log y axis from a decade below the smallest to a decade above the largest value.

    The reference value is kept in range; values below :data:`FLOOR_M` count as the floor.
    """
    finite = _floored(values[np.isfinite(values)])
    extremes = [float(finite.min()), float(finite.max())] if finite.size else []
    extremes += [] if reference is None else [reference]
    top = max([*extremes, 10 * FLOOR_M])
    bottom = min([*extremes, top / 100])
    ax.set_yscale("log")
    ax.set_ylim(max(bottom / 10, FLOOR_M / 3), top * 10)
    headroom(ax, 0.08)


def rcm_error(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """Paper Fig. 11: the RCM error against time on a log axis, with reference lines."""
    fig, (ax,) = time_figure(ts)
    e = ts["e_rcm"]
    _log_axis(ax, e, opt.paper_pivoting_mean_m)
    ax.plot(ts.t, _floored(e), color="C0", lw=1.0, label="RCM error $e_{rcm}$")
    ax.axhline(TOLERANCE_M, color="C3", ls="--", lw=1.2, label="planner tolerance 1 nm")
    paper = format_length(opt.paper_pivoting_mean_m)
    ax.axhline(opt.paper_pivoting_mean_m, color="k", ls=":", lw=1.5, label=f"paper: {paper}")
    ax.set(ylabel="RCM error $e_{rcm}$ [m]", title="RCM error (distance trocar point - shaft)")
    fig.legend(loc="outside lower center", ncols=3)
    floored = int(np.count_nonzero(e < FLOOR_M))
    below = (
        f"{floored} of the {e.size} values are below {FLOOR_M:.0e} m (exact zeros included) and "
        "drawn at that floor"
        if floored
        else f"none of the {e.size} values is below {FLOOR_M:.0e} m"
    )
    return fig, (
        "Distance e_rcm from the true trocar point to the instrument's shaft line at every logged "
        f"1 kHz tick, {MEASURED}. It is an RCM error only with the tip in the port ({_IN_PORT}); "
        f"before and after, the tip is outside and the distance is no RCM error. {below}; the "
        "dashed line is the pivot planner's 1 nm tolerance and the dotted line the paper's "
        f"pivoting mean of {paper} (Table I)."
    )


def rcm_distribution(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """Paper Fig. 12: histograms of the RCM error for all rows, pivoting and still."""
    e = ts["e_rcm"]
    groups = (
        ("tip in the port (insertion to retraction)", ts.in_phases(RCM_PHASES), None),
        ("pivoting (pivot + pivot_reverse)", ts.in_phases(_PIVOTING), opt.paper_pivoting_mean_m),
        ("inserted and still", ts.in_phases(("still",)), opt.paper_still_mean_m),
    )
    in_port = ts.in_phases(RCM_PHASES) & np.isfinite(e)
    shown = _floored(e[in_port if in_port.any() else np.isfinite(e)])  # the bins' range
    refs = [paper for _, _, paper in groups if paper is not None]
    lo = np.floor(np.log10(min(shown.min(initial=np.inf), *refs)))
    hi = max(np.ceil(np.log10(max(shown.max(initial=0.0), *refs))), lo + 1)
    bins = np.logspace(lo, hi, int(8 * (hi - lo)) + 1)
    fig = Figure(figsize=(12.0, 4.2), layout="constrained")
    axes = fig.subplots(1, 3, sharex=True)
    for ax, (title, mask, paper) in zip(axes, groups, strict=True):
        values = e[mask & np.isfinite(e)]
        ax.set(xscale="log", title=title, xlabel="RCM error $e_{rcm}$ [m]", ylabel="samples")
        ax.grid(True, alpha=0.35, lw=0.6)
        if values.size == 0:
            ax.text(0.5, 0.5, "no samples", transform=ax.transAxes, ha="center", fontsize=12)
            continue
        ax.hist(_floored(values), bins=bins, color="C0", alpha=0.85)
        mean = float(values.mean())
        ax.axvline(max(mean, FLOOR_M), color="C1", lw=1.5, label="mean")
        if paper is not None:
            ax.axvline(paper, color="k", ls=":", lw=1.5, label="paper mean (Table I)")
        stats = (
            f"n = {values.size}\nmean = {format_length(mean)}\n"
            f"std = {format_length(float(values.std()))}\nmax = {format_length(values.max())}\n"
            f"zeros = {int(np.count_nonzero(values == 0))}"
        )
        box = {"boxstyle": "round", "fc": "white", "ec": "0.6", "alpha": 0.9}
        ax.text(0.97, 0.96, stats, transform=ax.transAxes, ha="right", va="top", bbox=box)
        ax.set_ylim(0, 1.45 * ax.get_ylim()[1])
        ax.legend(loc="upper left", fontsize=8)
    return fig, (
        "Histograms (log-spaced bins) of the RCM error e_rcm over the rows of the phases with the "
        f"tip in the port ({_IN_PORT}; before and after, the tip is outside the port), the pivot "
        f"and pivot_reverse rows, and the still rows, {MEASURED}; values below {FLOOR_M:.0e} m are "
        "counted in the first bin, the statistics are those of the unclipped values, and the "
        "dotted lines are the paper's means (Table I)."
    )


def manipulability(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """Paper Fig. 13: the manipulability sqrt(det(J J^T)) against time."""
    fig, (ax,) = time_figure(ts)
    m = ts["manipulability"]
    ax.plot(ts.t, m, color="C2", lw=1.3, label="manipulability")
    if np.isfinite(m).any():
        k = int(np.nanargmin(m))
        ax.plot(ts.t[k], m[k], "v", color="C3", ms=8, label=f"min {m[k]:.3g} at {ts.t[k]:.2f} s")
        fig.legend(loc="outside lower center", ncols=2)
    headroom(ax, 0.12)
    ax.set(ylabel=r"$\mathcal{M} = \sqrt{\det(J J^{T})}$ [-]", title="Manipulability")
    return fig, (
        "Manipulability sqrt(det(J J^T)) of the arm's Jacobian J at the simulated joint "
        "positions of every logged tick, as the main job logged it, with its minimum marked."
    )


def joints(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """Joint positions and speeds against their limits (normalised when limits are known)."""
    fig, (top, bottom) = time_figure(ts, 2, height=7.0)
    idx = [i for i in range(7) if ts.has(f"q{i + 1}")]
    limits = opt.q_min is not None and opt.q_max is not None
    for i in idx:
        q = ts[f"q{i + 1}"]
        if opt.q_min is not None and opt.q_max is not None:
            q = (q - opt.q_min[i]) / (opt.q_max[i] - opt.q_min[i])
        top.plot(ts.t, q, color=f"C{i}", lw=1.2, label=f"joint {i + 1}")
    if limits:
        for y in (0.0, 1.0):
            top.axhline(y, color="C3", ls="--", lw=1.2, label="limit" if y else None)
        top.set_ylim(-0.05, 1.15)
    else:
        headroom(top, 0.12)
    top.set(
        title="Joint positions" + (" (0 and 1: the joint limits)" if limits else ""),
        ylabel=r"$(q - q_{min}) / (q_{max} - q_{min})$ [-]" if limits else "q [rad]",
    )
    speeds = opt.qd_max is not None
    for i in [i for i in idx if ts.has(f"qd{i + 1}")]:
        qd = np.abs(ts[f"qd{i + 1}"])
        bottom.plot(ts.t, qd / opt.qd_max[i] if opt.qd_max is not None else qd, color=f"C{i}")
    if opt.qd_max is not None:
        bottom.axhline(1.0, color="C3", ls="--", lw=1.2)
        if opt.qd_datasheet is not None:
            ratio = opt.qd_datasheet / opt.qd_max
            if np.allclose(ratio, ratio[0]):
                bottom.axhline(ratio[0], color="k", ls=":", lw=1.2, label="data-sheet speed limit")
    bottom.set(
        title="Joint speeds",
        ylabel=r"$|\dot q| / \dot q_{max}$ [-]" if speeds else r"$|\dot q|$ [rad/s]",
    )
    headroom(bottom, 0.12)
    handles, names = top.get_legend_handles_labels()
    more, more_names = bottom.get_legend_handles_labels()
    fig.legend([*handles, *more], [*names, *more_names], loc="outside right upper")
    return fig, (
        "Simulated joint positions, scaled so that 0 and 1 are each joint's lower and upper "
        "limit, and joint speed magnitudes divided by the scenario's speed limit (a factor times "
        "the data-sheet limit), at every logged tick; limits from summary.json."
    )


def path_3d(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """Paper Fig. 10: tip path (actual, planned), flange path, fulcrum and shaft lines in 3D."""
    rows = ts.in_phases(RCM_PHASES)
    omitted = (
        f" in the phases with the tip in the port ({_IN_PORT})"
        if rows.any() and not rows.all()
        else ""
    )
    rows = rows if rows.any() else np.ones(len(ts), dtype=bool)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax: Axes3D = fig.add_subplot(projection="3d")
    tip = _xyz(ts, "tip")[rows]
    fulcrum = np.nanmean(_xyz(ts, "fulcrum")[rows], axis=0)
    points = [tip, fulcrum[None]]
    ax.plot(*tip.T, color="C0", lw=2.0, label="tip (actual)")
    if ts.has("tip_ref_x", "tip_ref_y", "tip_ref_z"):
        ref = _xyz(ts, "tip_ref")[rows]
        ax.plot(*ref.T, color="C1", ls="--", lw=1.5, label="tip (planned)")
    caption = ""
    if ts.has("flange_x", "flange_y", "flange_z", "axis_x", "axis_y", "axis_z"):
        flange, axis = _xyz(ts, "flange")[rows], _xyz(ts, "axis")[rows]
        ax.plot(*flange.T, color="C2", lw=1.5, label="flange")
        points.append(flange)
        pick = np.flatnonzero(ts.in_phases(_PIVOTING)[rows])
        pick = pick if pick.size >= 2 else np.arange(tip.shape[0])
        t = ts.t[rows]
        step_ms = _nice_step(1e3 * float(t[pick[-1]] - t[pick[0]]) / 12)
        grid = np.arange(t[pick[0]], t[pick[-1]] + 1e-9, step_ms / 1e3)
        chosen = pick[np.unique(np.searchsorted(t[pick], grid).clip(0, pick.size - 1))]
        colours = ScalarMappable(Normalize(float(t[chosen[0]]), float(t[chosen[-1]])), "viridis")
        for k in chosen:
            back = tip[k] - np.dot(tip[k] - flange[k], axis[k]) * axis[k]
            ax.plot(*np.stack([back, tip[k]]).T, color=colours.to_rgba(t[k]), lw=1.0)
        fig.colorbar(colours, ax=ax, shrink=0.6, label="shaft line time [s]")
        caption = f", and the shaft line every {step_ms:g} ms from the flange level to the tip"
    ax.scatter(*fulcrum, color="C3", marker="*", s=160, label="trocar point", depthshade=False)
    cloud = np.vstack(points)
    cloud = cloud[np.isfinite(cloud).all(axis=1)]
    centre = 0.5 * (cloud.max(axis=0) + cloud.min(axis=0)) if cloud.size else np.zeros(3)
    half = 0.55 * max(float(np.ptp(cloud, axis=0).max()) if cloud.size else 0.0, 1e-3)
    ax.view_init(elev=20.0, azim=_side_view_azimuth(tip))
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half))
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="Tip, flange and shaft (world)")
    ax.legend(loc="upper left")
    return fig, (
        "World-frame paths of the simulated instrument tip (actual, and planned dashed) and of "
        f"the flange{omitted}, the true trocar point (star)"
        f"{caption}, on equal axis scales."
    )


def _side_view_azimuth(tip: FloatArray) -> float:
    """Camera azimuth [deg] that sees the tip's main horizontal motion from the side."""
    xy = tip[np.isfinite(tip).all(axis=1), :2]
    if xy.shape[0] < 2 or np.ptp(xy, axis=0).max() < 1e-6:
        return -60.0
    direction = np.linalg.svd(xy - xy.mean(axis=0), full_matrices=False)[2][0]
    return float(np.degrees(np.arctan2(direction[1], direction[0]))) - 65.0


def _nice_step(ms: float) -> float:
    """The smallest of 1, 2, 5 x 10^k milliseconds that is at least ``ms``."""
    for k in range(0, 7):
        for m in (1, 2, 5):
            if m * 10**k >= ms:
                return float(m * 10**k)
    return 1e7


def rcm_components(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The signed RCM error components e_y, e_z and the wall force against time."""
    wall = ts.has("wall_force")
    fig, axes = time_figure(ts, 2 if wall else 1, height=7.0 if wall else 4.2)
    ax = axes[0]
    ax.plot(ts.t, ts["e_y"], color="C0", lw=1.0, label="$e_y$")
    ax.plot(ts.t, ts["e_z"], color="C1", lw=1.0, label="$e_z$")
    for sign in (-1.0, 1.0):
        ax.axhline(sign * TOLERANCE_M, color="C3", ls="--", lw=1.0)
    ax.set_yscale("symlog", linthresh=_LINTHRESH_M)
    largest = float(np.nanmax(np.abs([*ts["e_y"], *ts["e_z"], TOLERANCE_M])))
    k_lo, k_hi = int(np.log10(_LINTHRESH_M)), int(np.ceil(np.log10(largest)))
    step = max(1, int(np.ceil((k_hi - k_lo) / 4)))
    decades = np.arange(k_lo + step if k_hi > k_lo + step else k_lo, k_hi + 1, step)
    ax.set_yticks([*(-(10.0 ** decades[::-1])), 0.0, *(10.0**decades)])
    ax.set_ylim(-(10 ** (k_hi + 0.2)), 10 ** (k_hi + 0.2 + 0.12 * (k_hi - k_lo)))
    ax.set(ylabel="signed RCM error [m]", title="RCM error components in the tool's normal axes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    if wall:
        force = np.where(ts.in_phases(RCM_PHASES), ts["wall_force"], np.nan)
        _log_axis(axes[1], force)
        axes[1].plot(ts.t, _floored(force), color="C4", lw=1.0)
        axes[1].set(ylabel="wall force $|f_s|$ [N]", title="Abdominal wall force")
    return fig, (
        "Signed components e_y and e_z of the RCM error vector (I - x x^T)(O_F - p) along the "
        f"tool's two axes normal to the shaft, {MEASURED}, on a symmetric log axis linear within "
        "1 pm (dashed: +-1 nm)"
        + (
            ", and the wall force lambda e_s in the phases with the tip in the port (floored at "
            "1e-15 N)."
            if wall
            else "."
        )
    )


def tip_error(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The tip tracking error |p_tip - p_ref| against time on a log axis."""
    fig, (ax,) = time_figure(ts)
    _log_axis(ax, ts["tip_error"])
    ax.plot(ts.t, _floored(ts["tip_error"]), color="C5", lw=1.0)
    ax.set(ylabel="tip error [m]", title="Tip tracking error")
    return fig, (
        "Distance between the simulated instrument tip and the planned tip at every logged tick "
        f"(values below {FLOOR_M:.0e} m drawn at that floor)."
    )


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("rcm_error", "RCM error against time (paper Fig. 11)", ("e_rcm",), rcm_error),
    FigureSpec(
        "rcm_distribution", "RCM error distributions (paper Fig. 12)", ("e_rcm",), rcm_distribution
    ),
    FigureSpec(
        "manipulability", "Manipulability (paper Fig. 13)", ("manipulability",), manipulability
    ),
    FigureSpec("joints", "Joint positions and speeds against limits", ("q1",), joints),
    FigureSpec(
        "path_3d",
        "Tip, flange and shaft in 3D (paper Fig. 10)",
        tuple(f"{p}_{c}" for p in ("tip", "fulcrum") for c in _XYZ),
        path_3d,
    ),
    FigureSpec("rcm_components", "Signed RCM error components", ("e_y", "e_z"), rcm_components),
    FigureSpec("tip_error", "Tip tracking error", ("tip_error",), tip_error),
    *PHYSICS_FIGURES,
)
"""The report's figures in order (the physics ones, last, only for a run with physics data)."""
