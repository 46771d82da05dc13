"""The physics-mode figures of a run report: wall force, slip, joint torques, grasp tactile cells.

They are listed only for a run that logged physics data (a ``slip_m``, ``tau1`` or
``wall_active`` column, or ``grasp.tactile_n`` in ``summary.json``), so a kinematic run's report
is unchanged. Every value plotted is measured in the MuJoCo simulation: the wall force the wall
model applied, the instrument's pose in the palm frame, the torques applied to the joints and the
touch sensors of the hand.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from trocar.geometry.arrays import FloatArray
from trocar.results.plotting import FigureOptions, FigureSpec, headroom, time_figure
from trocar.results.series import TimeSeries
from trocar.robots import bh282

PHYSICS_COLUMNS = (
    "slip_m",
    "slip_rad",
    "wall_active",
    "rim_force",
    "q_error_max",
    "rcm_correction",
)
"""Columns only the physics mode logs (with ``tau1..tau7``)."""
_PAD_NAMES = ("finger 1", "finger 2", "finger 3", "palm")
_HEAT_CMAP = "YlOrRd"


def is_physics(ts: TimeSeries, opt: FigureOptions) -> bool:
    """Whether the time series holds a column only the physics mode logs."""
    return any(ts.has(name) for name in (*PHYSICS_COLUMNS, "tau1"))


def _max_marker(ax: Axes, t: FloatArray, y: FloatArray, unit: str, fmt: str = ".3g") -> str:
    """Mark the largest finite value of ``y`` on ``ax``; return its text (or "n/a")."""
    if not np.isfinite(y).any():
        return "n/a"
    k = int(np.nanargmax(y))
    text = f"{y[k]:{fmt}} {unit} at t = {t[k]:.2f} s"
    ax.plot(t[k], y[k], "v", color="k", ms=7, label=f"max {text}")
    return text


def wall_contact(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The abdominal-wall force and, if logged, whether the wall acts and the port-rim force."""
    active, rim = ts.has("wall_active"), ts.has("rim_force")
    panels = 1 + int(active) + int(rim)
    fig, axes = time_figure(ts, panels, height=4.2 + 1.8 * (panels - 1))
    force = ts["wall_force"]
    finite = force[np.isfinite(force)]
    milli = finite.size > 0 and float(np.abs(finite).max()) < 0.1
    scale, unit = (1e3, "mN") if milli else (1.0, "N")
    ax = axes[0]
    ax.plot(ts.t, scale * force, color="C4", lw=1.0, label="wall force $|f_s|$")
    peak = _max_marker(ax, ts.t, scale * force, unit)
    ax.set(ylabel=f"wall force $|f_s|$ [{unit}]", title="Abdominal wall force")
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    headroom(ax, 0.15)
    caption = (
        f"Magnitude of the force |f_s| = lambda e_s [{unit}] that the abdominal-wall model "
        "applied to the instrument where its shaft crosses the wall, at every logged 1 kHz tick, "
        f"as measured in the simulation (maximum {peak})"
    )
    if active:
        on = np.nan_to_num(ts["wall_active"]) > 0.5
        axes[1].fill_between(ts.t, on.astype(np.float64), step="post", color="C4", alpha=0.5)
        axes[1].set(
            ylabel="wall acts [-]",
            title="Wall contact (shaft crosses the wall within the capture radius)",
            yticks=[0, 1],
            yticklabels=["no", "yes"],
            ylim=(-0.1, 1.6),
        )
        share = 100.0 * float(np.count_nonzero(on)) / max(on.size, 1)
        caption += (
            f"; wall_active: 1 while the shaft crosses the wall within the model's capture "
            f"radius and the force acts ({share:.1f} % of the ticks)"
        )
    if rim:
        ax = axes[-1]
        ax.plot(ts.t, ts["rim_force"], color="C3", lw=1.0, label="port rim contact force")
        touched = bool((np.nan_to_num(ts["rim_force"]) > 0).any())
        contact = (
            f"maximum {_max_marker(ax, ts.t, ts['rim_force'], 'N')}"
            if touched
            else "0 N: no contact"
        )
        ax.set(ylabel="rim force [N]", title="Contact of the instrument with the phantom")
        ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
        headroom(ax, 0.15)
        caption += (
            "; last, the summed normal force of the MuJoCo contacts between the instrument and "
            f"the phantom (the shaft on the port's rim) [N] ({contact})"
        )
    fig.legend(loc="outside lower center", ncols=2, fontsize=8)
    return fig, caption + "."


def slip(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The instrument's slip in the hand: position [mm] and, if logged, rotation [mrad]."""
    rotation = ts.has("slip_rad")
    fig, axes = time_figure(ts, 2 if rotation else 1, height=6.0 if rotation else 4.2)
    mm = 1e3 * ts["slip_m"]
    axes[0].plot(ts.t, mm, color="C0", lw=1.0, label="slip position")
    peak_mm = _max_marker(axes[0], ts.t, mm, "mm")
    axes[0].set(ylabel="slip $|p_{HI} - p_{HI,0}|$ [mm]", title="Slip position in the hand")
    headroom(axes[0], 0.15)
    caption = (
        "Slip of the instrument relative to the palm, measured in the simulation from the "
        "instrument body's pose X_HI in the palm frame against the pose at the end of the grasp "
        f"closing: position |p_HI(t) - p_HI(t0)| in mm (maximum {peak_mm})"
    )
    if rotation:
        mrad = 1e3 * ts["slip_rad"]
        axes[1].plot(ts.t, mrad, color="C1", lw=1.0, label="slip rotation")
        peak_mrad = _max_marker(axes[1], ts.t, mrad, "mrad")
        axes[1].set(ylabel="slip angle [mrad]", title="Slip rotation")
        headroom(axes[1], 0.15)
        caption += (
            f" and rotation angle(R_HI(t0)^T R_HI(t)) in mrad (maximum {peak_mrad}), at every "
            "logged tick of the task"
        )
    fig.legend(loc="outside lower center", ncols=4, fontsize=8)
    return fig, caption + "."


def torques(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The applied joint torques [N m] and their magnitudes over the torque limits."""
    fig, (top, bottom) = time_figure(ts, 2, height=7.0)
    idx = [i for i in range(7) if ts.has(f"tau{i + 1}")]
    limit = opt.tau_max
    for i in idx:
        tau = ts[f"tau{i + 1}"]
        top.plot(ts.t, tau, color=f"C{i}", lw=1.0, label=f"joint {i + 1}")
        if limit is not None:
            bottom.plot(ts.t, np.abs(tau) / limit[i], color=f"C{i}", lw=1.0)
    top.set(ylabel=r"$\tau$ [N m]", title="Applied joint torques")
    headroom(top, 0.15)
    if limit is not None:
        bottom.axhline(1.0, color="C3", ls="--", lw=1.2, label="torque limit")
        use = [float(np.nanmax(np.abs(ts[f"tau{i + 1}"]) / limit[i])) for i in idx]
        bottom.set_ylim(0.0, 1.15 * max(1.0, *use))
        headroom(bottom, 0.1)
        worst = int(np.argmax(use))
        text = f"largest use {100 * use[worst]:.1f} % (joint {idx[worst] + 1})"
        bottom.set(ylabel=r"$|\tau| / \tau_{max}$ [-]", title=f"Torque use ({text})")
        limits = ", ".join(f"{v:g}" for v in limit)
    handles, names = top.get_legend_handles_labels()
    more, more_names = bottom.get_legend_handles_labels()
    fig.legend([*handles, *more], [*names, *more_names], loc="outside right upper")
    caption = (
        "Torques applied to the arm's joint motors in the simulation at every logged tick (the "
        "computed-torque controller's command after saturation)"
    )
    if limit is not None:
        caption += (
            f", and their magnitudes divided by the joint torque limits ({limits} N m, "
            f"{opt.tau_max_source}); dashed: the limit"
        )
    return fig, caption + "."


def _pad_cells(opt: FigureOptions) -> FloatArray:
    cells = opt.tactile_n
    if cells is None:  # listed() keeps this from happening
        raise ValueError("no tactile cells in the summary")
    return cells.reshape(len(_PAD_NAMES), bh282.N_TACTILE_PER_PAD)


def tactile(ts: TimeSeries, opt: FigureOptions) -> tuple[Figure, str]:
    """The 96 tactile cells at the end of the grasp closing, each pad on its physical grid."""
    pads = _pad_cells(opt)
    f_rows, f_cols = bh282.FINGER_PAD_GRID
    p_rows, p_cols = bh282.PALM_PAD_GRID
    s0, s1 = (1e3 * v for v in bh282.FINGER_PAD_SPAN)
    half_w = 1e3 * bh282.FINGER_WIDTH / 2
    px, py = (1e3 * v / 2 for v in bh282.PALM_PAD_SIZE)
    layout = [((f_rows, f_cols), (-half_w, half_w, s0, s1))] * 3
    layout.append(((p_rows, p_cols), (-px, px, -py, py)))
    top = max(float(pads.max()), 1e-3)
    norm = Normalize(0.0, top)
    fig = Figure(figsize=(11.0, 4.8), layout="constrained")
    widths = [2 * half_w + 14] * 3 + [2 * px + 14]
    axes = fig.subplots(1, 4, gridspec_kw={"width_ratios": widths})
    for k, (ax, name, cells, (grid, extent)) in enumerate(
        zip(axes, _PAD_NAMES, pads, layout, strict=True)
    ):
        image = cells.reshape(grid)  # row-major: cell index = columns * row + column
        ax.imshow(image, origin="lower", extent=extent, cmap=_HEAT_CMAP, norm=norm, aspect="equal")
        rows, cols = grid
        dx, dy = (extent[1] - extent[0]) / cols, (extent[3] - extent[2]) / rows
        for r in range(rows):
            for c in range(cols):
                value = float(image[r, c])
                if value >= 0.005:
                    ax.text(
                        extent[0] + (c + 0.5) * dx,
                        extent[2] + (r + 0.5) * dy,
                        f"{value:.2f}",
                        ha="center",
                        va="center",
                        fontsize=6.5,
                        color="white" if value > 0.6 * top else "black",
                    )
        ax.set_xticks(extent[0] + (np.arange(cols) + 0.5) * dx, [str(c) for c in range(cols)])
        ax.set_yticks(extent[2] + (np.arange(rows) + 0.5) * dy, [str(r) for r in range(rows)])
        ax.set_xticks(np.linspace(extent[0], extent[1], cols + 1), minor=True)
        ax.set_yticks(np.linspace(extent[2], extent[3], rows + 1), minor=True)
        ax.grid(which="minor", color="0.6", lw=0.5)
        ax.tick_params(which="minor", length=0)
        ax.set_title(f"{name}\nsum {cells.sum():.2f} N", fontsize=10)
        if k < 3:
            ax.set(xlabel="column (-y to +y)", ylabel="row (joint to tip)" if k == 0 else "")
        else:
            ax.set(xlabel="column (-x_H to +x_H)", ylabel="row (-y_H to +y_H)")
    fig.colorbar(ScalarMappable(norm, _HEAT_CMAP), ax=list(axes), shrink=0.85, label="force [N]")
    named = zip(_PAD_NAMES, pads, strict=True)
    sums = ", ".join(f"{name} {cells.sum():.2f} N" for name, cells in named)
    return fig, (
        "Normal force [N] read by each of the hand's 96 tactile cells (MuJoCo touch sensors) at "
        "the last tick of the grasp closing, as measured in the simulation (summary.json "
        "grasp.tactile_n). The hand has 24 cells on each of the 3 finger pads and 24 on the "
        "palm, 96 in all. Each finger pad is drawn on its 8 x 3 "
        "grid in the distal link's frame, rows along the link from the distal joint (row 0, "
        "bottom) to the tip (row 7), columns across it from -y (column 0, left) to +y; the palm "
        "on its 4 x 6 grid in the hand frame H, rows from -y_H (row 0, bottom) and columns from "
        "-x_H (column 0, left); each pad with equal scales [mm] on its two axes, one colour scale "
        "for all pads, cells from 0.005 N "
        f"labelled. Summed force per pad: {sums}."
    )


def has_tactile(ts: TimeSeries, opt: FigureOptions) -> bool:
    """Whether ``summary.json`` had the tactile cells of the grasp."""
    return opt.tactile_n is not None


PHYSICS_FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("wall_contact", "Wall force and contact", ("wall_force",), wall_contact, is_physics),
    FigureSpec("slip", "Slip of the instrument in the hand", ("slip_m",), slip, is_physics),
    FigureSpec("torques", "Joint torques against their limits", ("tau1",), torques, is_physics),
    FigureSpec("tactile", "Tactile cells at the grasp", (), tactile, has_tactile),
)
"""The physics-mode figures in report order (each listed only for a run with physics data)."""
