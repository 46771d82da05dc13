"""Plotting helpers of the run report: phase shading, figure records and PNG output.

Figures are :class:`matplotlib.figure.Figure` objects built without pyplot (no global state, so
they are thread safe and need no GUI backend) and saved as 150 dpi PNG files.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from trocar.geometry.arrays import FloatArray
from trocar.results.metrics import PAPER_TABLE_I
from trocar.results.series import TimeSeries

FLOOR_M = 1e-15
"""Values below this floor [m] (exact zeros included) are drawn at it on log axes."""
TOLERANCE_M = 1e-9
"""The pivot planner's default RCM tolerance [m] (scenario ``[planner] tolerance``), drawn as a
reference line."""
PAPER_PIVOTING_MEAN_M = PAPER_TABLE_I["pivoting_mean_m"]
"""The paper's mean RCM error while pivoting [m] (its Table I, Section IV)."""
DPI = 150
#: zlib level of the PNG files: 3 writes the figures of a run in about 80 % of the CPU time of
#: PIL's default 6, for files about 10 % larger (lossless either way).
PNG_COMPRESS_LEVEL = 3

PHASE_COLOURS: Mapping[str, str] = {
    "approach": "#d6e6f5",
    "insertion": "#dcf0d5",
    "pivot": "#fde0c0",
    "still": "#e6e6e6",
    "pivot_reverse": "#e3dcf0",
    "retraction": "#fbf3c2",
}
_SPARE_COLOURS = ("#f6d5e5", "#d3f0ee", "#efe4d2")


def format_length(value_m: float) -> str:
    """A length [m] with 3 significant digits in a readable unit (m, mm, µm, nm, pm, fm, else m)."""
    if not np.isfinite(value_m):
        return "n/a"
    for scale, unit in (
        (1.0, "m"),
        (1e-3, "mm"),
        (1e-6, "µm"),
        (1e-9, "nm"),
        (1e-12, "pm"),
        (1e-15, "fm"),
    ):
        if abs(value_m) >= scale:
            return f"{value_m / scale:.3g} {unit}"
    return "0 m" if value_m == 0 else f"{value_m:.3g} m"


def phase_colour(name: str) -> str:
    """The light shading colour of a phase."""
    if name in PHASE_COLOURS:
        return PHASE_COLOURS[name]
    return _SPARE_COLOURS[sum(name.encode()) % len(_SPARE_COLOURS)]


def shade_phases(ax: Axes, ts: TimeSeries, *, labels: bool = True) -> None:
    """Shade each phase span of ``ts`` on ``ax`` and write its name at the top.

    A name is written across its span when the span is wide enough, else rotated upright.
    """
    spans = ts.spans()
    t0, t1 = float(ts.t[0]), max(span.end_s for span in spans)
    for span in spans:
        ax.axvspan(span.start_s, span.end_s, color=phase_colour(span.name), lw=0, zorder=0)
        if labels:
            wide = (span.end_s - span.start_s) >= 0.0095 * len(span.name) * (t1 - t0)
            ax.text(
                0.5 * (span.start_s + span.end_s),
                0.985,
                span.name,
                transform=ax.get_xaxis_transform(),
                rotation=0 if wide else 90,
                ha="center",
                va="top",
                fontsize=8,
                color="0.3",
                clip_on=True,
            )
    ax.set_xlim(t0, t1 if t1 > t0 else t0 + 1e-3)
    ax.grid(True, alpha=0.35, lw=0.6)
    ax.set_axisbelow(True)


def headroom(ax: Axes, fraction: float = 0.1) -> None:
    """Raise the top of the y axis by ``fraction`` of its span (in decades on a log axis).

    This keeps the curves clear of the phase names written at the top.
    """
    lo, hi = ax.get_ylim()
    if ax.get_yscale() == "log":
        a, b = np.log10(lo), np.log10(hi)
        ax.set_ylim(lo, 10 ** (b + fraction * (b - a)))
    else:
        ax.set_ylim(lo, hi + fraction * (hi - lo))


def time_figure(ts: TimeSeries, rows: int = 1, *, height: float = 4.2) -> tuple[Figure, list[Axes]]:
    """A figure of ``rows`` stacked time axes sharing x, phases shaded, the last labelled."""
    fig = Figure(figsize=(9.0, height), layout="constrained")
    axes = [fig.add_subplot(rows, 1, 1)]
    axes += [fig.add_subplot(rows, 1, k + 1, sharex=axes[0]) for k in range(1, rows)]
    for ax in axes:
        shade_phases(ax, ts)
    axes[-1].set_xlabel("time t [s]")
    return fig, axes


@dataclass(frozen=True)
class FigureOptions:
    """What the figures need besides the time series, taken from ``summary.json`` if there.

    Attributes:
        paper_pivoting_mean_m: The paper's pivoting mean RCM error [m].
        paper_still_mean_m: The paper's inserted-and-still mean RCM error [m], if known.
        q_min: Lower joint position limits [rad] (7,), if known.
        q_max: Upper joint position limits [rad] (7,), if known.
        qd_max: The scenario's joint speed limits [rad/s] (7,), if known.
        qd_datasheet: The data-sheet joint speed limits [rad/s] (7,), if known.
        tau_max: Joint torque limits [N m] (7,), if known.
        tau_max_source: Where ``tau_max`` comes from, for the caption.
        tactile_n: The hand's 96 tactile cells [N] at the end of the grasp closing
            (``trocar.robots.bh282.TACTILE_SENSORS`` order), if logged.
    """

    paper_pivoting_mean_m: float = PAPER_PIVOTING_MEAN_M
    paper_still_mean_m: float | None = None
    q_min: FloatArray | None = None
    q_max: FloatArray | None = None
    qd_max: FloatArray | None = None
    qd_datasheet: FloatArray | None = None
    tau_max: FloatArray | None = None
    tau_max_source: str = "from the iiwa 14 data sheet (trocar.robots.iiwa14.TAU_MAX)"
    tactile_n: FloatArray | None = None


@dataclass(frozen=True)
class FigureFile:
    """A figure of the report: the PNG written, or why it was not drawn.

    Attributes:
        name: File stem, e.g. ``"rcm_error"``.
        title: Short title.
        caption: One sentence saying what is plotted and where the numbers come from.
        path: The PNG written, None if not drawn.
        reason: Why it was not drawn (missing columns, no rows), None if drawn.
    """

    name: str
    title: str
    caption: str
    path: Path | None = None
    reason: str | None = None


Drawer = Callable[[TimeSeries, FigureOptions], tuple[Figure, str]]
Listed = Callable[[TimeSeries, FigureOptions], bool]


@dataclass(frozen=True)
class FigureSpec:
    """How to draw one figure: its name, title, the columns it needs and the drawing function.

    ``listed`` (None: always) says whether the run has the kind of data the figure is about (the
    physics figures for a physics run); a figure not listed is left out of the report without a
    word, while one listed whose ``needs`` are missing is reported as not drawn. A figure that
    needs no columns is drawn even from a time series without rows.
    """

    name: str
    title: str
    needs: tuple[str, ...]
    draw: Drawer
    listed: Listed | None = None


def write_figures(
    ts: TimeSeries, out_dir: Path, specs: tuple[FigureSpec, ...], options: FigureOptions
) -> list[FigureFile]:
    """Draw each figure of ``specs`` whose columns were logged and save it as ``out_dir/NAME.png``.

    Args:
        ts: The time series.
        out_dir: Folder for the PNG files (created if missing).
        specs: The figures to draw, in order.
        options: Reference values and limits.

    Returns:
        One :class:`FigureFile` per listed spec, in order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [write_figure(ts, out_dir, spec, options) for spec in specs]
    return [file for file in files if file is not None]


def write_figure(
    ts: TimeSeries, out_dir: Path, spec: FigureSpec, options: FigureOptions
) -> FigureFile | None:
    """Draw one figure of :func:`write_figures` into ``out_dir`` (None: not listed for ``ts``)."""
    if spec.listed is not None and not spec.listed(ts, options):
        return None
    missing = [name for name in spec.needs if not ts.has(name)]
    if (len(ts) == 0 and spec.needs) or missing:
        why = f"columns {', '.join(missing)} not logged" if missing else "no rows logged"
        return FigureFile(spec.name, spec.title, "", reason=why)
    path = out_dir / f"{spec.name}.png"
    try:
        fig, caption = spec.draw(ts, options)
        fig.savefig(path, dpi=DPI, format="png", pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    except Exception as exc:  # the report of a broken run must still be written: say why
        why = f"drawing failed: {type(exc).__name__}: {exc}"
        return FigureFile(spec.name, spec.title, "", reason=why)
    return FigureFile(spec.name, spec.title, caption, path=path)
