"""The perception part of a run report: the hand's images, the IBVS error, a perception table.

It reads the ``perception`` block of ``summary.json`` (written by the vision pick) and the images
the run wrote next to its figures (:data:`IMAGES`: the scan view with the detection and the
reprojected estimate, the last servo frame with the goal and seen handle corners). The IBVS
figure is the servo's largest pixel error against time (log scale) with the tolerance, as in the
paper's servoing figure. A run without the block (ground-truth pick, kinematic mode) gets "".
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from trocar.results.html_format import as_dict, as_number, quantity_table, sig3, text

#: The perception images of a run, by file stem, with their captions.
IMAGES = {
    "perception_scan": "The left stereo image at the scan pose: the detected contour (yellow), the "
    "estimated handle and shaft reprojected (green), the true handle top face (white).",
    "perception_servo": "The last IBVS frame: the handle corners wanted (magenta) and seen (cyan), "
    "the true handle top face (white).",
}
#: The IBVS figure's file stem.
IBVS_FIGURE = "ibvs_error"


def write_images(images: dict[str, npt.NDArray[np.uint8]], out_dir: Path) -> list[Path]:
    """Save the run's images (H, W, 3) uint8 as ``out_dir/NAME.png``; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, image in images.items():
        path = out_dir / f"{name}.png"
        plt.imsave(path, np.asarray(image, dtype=np.uint8))
        paths.append(path)
    return paths


def _ibvs_figure(ibvs: dict[str, object], out_dir: Path) -> Path | None:
    t, e = ibvs.get("t_s"), ibvs.get("error_px")
    if not isinstance(t, list) or not isinstance(e, list) or not t or len(t) != len(e):
        return None
    times = np.array([as_number(v) or 0.0 for v in t])
    errors = np.array([np.nan if as_number(v) is None else as_number(v) for v in e], dtype=float)
    fig, ax = plt.subplots(figsize=(7.0, 3.2), layout="constrained")
    ax.semilogy(times, errors, "o-", ms=3, label="largest corner error")
    tol = as_number(ibvs.get("tolerance_px"))
    if tol is not None:
        ax.axhline(tol, color="k", ls="--", lw=1, label=f"tolerance {tol:g} px")
    ax.set_xlabel("time from the first servo frame [s]")
    ax.set_ylabel("pixel error [px]")
    ax.set_title("IBVS: image error against simulated time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{IBVS_FIGURE}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _vector(value: object) -> str | None:
    """A list of numbers as ``[x, y, z]`` with 4 decimals (None when it is not one)."""
    if not isinstance(value, list) or not value:
        return None
    numbers = [as_number(v) for v in value]
    return "[" + ", ".join("?" if v is None else f"{v:.4f}" for v in numbers) + "]"


def _estimate_rows(label: str, block: dict[str, object]) -> list[tuple[str, str | None]]:
    errors = as_dict(block.get("errors"))
    est = as_dict(block.get("estimate"))
    truth = as_dict(block.get("truth"))
    return [
        (f"{label}: position estimate [m]", _vector(est.get("position_m"))),
        (f"{label}: true position [m]", _vector(truth.get("position_m"))),
        (f"{label}: position error", sig3(as_number(errors.get("position_m")), 1e-3) + " mm"),
        (
            f"{label}: shaft axis error",
            sig3(as_number(errors.get("axis_rad")), np.pi / 180) + " deg",
        ),
        (f"{label}: roll error", sig3(as_number(errors.get("roll_rad")), np.pi / 180) + " deg"),
        (f"{label}: stereo residual", sig3(as_number(est.get("residual_m")), 1e-3) + " mm"),
    ]


def perception_section(summary: dict[str, object], figure_dir: Path, link_dir: str) -> str:
    """The report's perception section ("" without a ``perception`` block).

    Args:
        summary: The run's summary.
        figure_dir: Where the images are and the IBVS figure is drawn.
        link_dir: The same folder relative to the report, for the links.
    """
    block = as_dict(summary.get("perception"))
    if not block:
        return ""
    ibvs = as_dict(block.get("ibvs"))
    offset = as_dict(block.get("grasp_offset"))
    rows: list[tuple[str, str | None]] = [
        ("instrument", text(block.get("instrument"))),
        ("failure", text(block.get("failure")) if block.get("failure") else None),
        ("frames used (stereo pairs)", text(block.get("frames_used"))),
    ]
    for key, label in (("scan", "scan"), ("pregrasp", "pre-grasp view")):
        if key in block:
            rows += _estimate_rows(label, as_dict(block[key]))
    if ibvs:
        rows += [
            ("IBVS outcome", text(ibvs.get("state"))),
            ("IBVS time to tolerance [s]", sig3(as_number(ibvs.get("time_s")))),
            ("IBVS final error [px]", sig3(as_number(ibvs.get("final_error_px")))),
            (
                "IBVS frames (rate [Hz])",
                f"{text(ibvs.get('frames'))} ({sig3(as_number(ibvs.get('rate_hz')))})",
            ),
        ]
    if offset:
        rows += [
            (
                "grasp offset from the true-pose plan",
                sig3(as_number(offset.get("position_m")), 1e-3) + " mm",
            ),
            ("grasp yaw offset", sig3(as_number(offset.get("yaw_rad")), np.pi / 180) + " deg"),
        ]
    intro = (
        "The pick on vision: errors against the simulator's pose of the instrument body. "
        "The pre-grasp estimate is the one the grasp was planned from."
    )
    parts = [quantity_table("Perception", intro, rows)]
    figure = _ibvs_figure(ibvs, figure_dir) if ibvs else None
    shown = [(IBVS_FIGURE, "The IBVS error against simulated time (log scale).")] if figure else []
    shown += [(n, c) for n, c in IMAGES.items() if (figure_dir / f"{n}.png").is_file()]
    for name, caption in shown:
        parts.append(
            f'<figure><img src="{link_dir}/{name}.png" alt="{text(name)}">'
            f"<figcaption>{text(caption)}</figcaption></figure>\n"
        )
    return "".join(parts)


__all__ = ["IBVS_FIGURE", "IMAGES", "perception_section", "write_images"]
