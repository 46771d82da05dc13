"""``sweep KEY=V1,V2,...``: any scenario key over a list of values, ``runs`` seeds per value.

Each run is the scenario with ``KEY`` set to one value and a seed (``seed`` .. ``seed + runs -
1``); the summary gives, for every value, the mean, std and count over the successful runs of
each metric of :data:`METRICS`, and the success fraction; a figure plots each against the value.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from trocar.experiments.spec import RunSpec, StudySpec
from trocar.experiments.stats import Row, number, spread

#: Metrics of the summary, by column of ``results.parquet``, and their axis labels.
METRICS = {
    "rcm.pivoting.mean_m": "pivoting RCM mean [m]",
    "rcm.pivoting.max_m": "pivoting RCM max [m]",
    "rcm.still.mean_m": "still RCM mean [m]",
    "wall_force_max_n": "wall force max [N]",
    "tip_error_max_m": "tip error max [m]",
    "manipulability.min": "manipulability min",
    "wall_time_s": "wall time [s]",
}


def _label(value: Any) -> str:
    """A value as it names a run (letters, digits, ``. _ -``)."""
    text = json.dumps(value) if not isinstance(value, str) else value
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_")[:40] or "value"


def define(
    *,
    key: str,
    values: Sequence[Any],
    runs: int = 1,
    seed: int = 0,
    scenario: str = "rp3b",
    mode: str = "physics",
) -> StudySpec:
    """One run per value and seed of ``scenario`` with ``key`` set to the value."""
    specs = tuple(
        RunSpec(
            run_id=f"v{k:02d}-{_label(value)}-seed-{s:04d}",
            job="run",
            scenario=scenario,
            seed=s,
            overrides={key: value},
            options={"mode": mode},
        )
        for k, value in enumerate(values)
        for s in range(seed, seed + runs)
    )
    options = {
        "key": key,
        "values": list(values),
        "runs": runs,
        "seed": seed,
        "scenario": scenario,
        "mode": mode,
    }
    return StudySpec(name="sweep", runs=specs, options=options)


def summarise(rows: Sequence[Row], *, key: str, values: Sequence[Any]) -> dict[str, Any]:
    """Per value: success fraction and each metric's spread over the successful runs."""
    per_value = []
    for value in values:
        cell = json.dumps(value) if isinstance(value, (list, tuple, dict)) else value
        mine = [row for row in rows if row.get(f"param.{key}") == cell]
        ok = [row for row in mine if row.get("status") == "success"]
        per_value.append(
            {
                "value": value,
                "runs": len(mine),
                "success": len(ok) / len(mine) if mine else None,
                "metrics": {m: spread([row.get(m) for row in ok]) for m in METRICS},
            }
        )
    return {"key": key, "per_value": per_value}


def _g(value: Any) -> str:
    return "-" if value is None else f"{value:.3g}"


def tables(summary: dict[str, Any]) -> list[tuple[str, list[str], list[list[Any]]]]:
    """One row per value: success, then each metric's mean ± std."""
    headers = [summary["key"], "runs", "success", *METRICS.values()]
    body = [
        [
            json.dumps(v["value"]),
            v["runs"],
            _g(v["success"]),
            *(f"{_g(v['metrics'][m]['mean'])} ± {_g(v['metrics'][m]['std'])}" for m in METRICS),
        ]
        for v in summary["per_value"]
    ]
    return [(f"Sweep of {summary['key']} (mean ± std over the successful runs)", headers, body)]


def figures(rows: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Each metric (and the success fraction) against the value (one PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = [v["value"] for v in summary["per_value"]]
    numeric = all(number(v) is not None for v in values)
    x = values if numeric else list(range(len(values)))
    names = [*METRICS, "success"]
    fig, axes = plt.subplots(2, 4, figsize=(14, 6))
    for ax, name in zip(axes.flat, names, strict=False):
        if name == "success":
            ys, es = [v["success"] for v in summary["per_value"]], None
        else:
            ys = [v["metrics"][name]["mean"] for v in summary["per_value"]]
            es = [v["metrics"][name]["std"] or 0.0 for v in summary["per_value"]]
        ax.errorbar(x, [float("nan") if y is None else y for y in ys], yerr=es, fmt="o-")
        ax.set(xlabel=summary["key"], ylabel=METRICS.get(name, "success fraction"))
        if not numeric:
            ax.set_xticks(x, [json.dumps(v) for v in values], rotation=30)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "sweep.png", dpi=110)
    plt.close(fig)
    return [("sweep.png", f"Each metric against {summary['key']}")]


__all__ = ["METRICS", "define", "figures", "summarise", "tables"]
