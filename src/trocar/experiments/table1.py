"""``table1``: the paper's Table I (RCM error while pivoting and inserted-still) over N runs.

N seeded runs of a scenario (rp3b, physics by default), each grasping the instrument
:data:`GRASP_JITTER_M` (standard deviation per horizontal axis, drawn from the seed) from where
it lies, as ``trocar bench sim`` does, so that the runs differ (a physics run without it does not
depend on the seed). The offset applies to the ground-truth pick (:data:`PERCEPTION`): the table is
about the pivot, and a seeded offset of known size stands in for the perception error. The table
shows, for pivoting and still, mean, standard deviation and sample count of all samples together
(:func:`~trocar.experiments.stats.pooled`):

- ours: the distance from the true trocar point to the simulated shaft line (``rcm.*``);
- the paper's one-component metric recomputed from the same logs (``paper_metric.*``,
  :mod:`trocar.experiments.paper_metric`), to show how much of the error it cannot see;
- the paper's published numbers (:data:`~trocar.results.metrics.PAPER_TABLE_I`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from trocar.experiments.spec import RunSpec, StudySpec
from trocar.experiments.stats import Row, pooled, spread, succeeded
from trocar.results.metrics import PAPER_TABLE_I

Table = tuple[str, list[str], list[list[Any]]]
#: Standard deviation of the seeded grasp offset per horizontal axis [m].
GRASP_JITTER_M = 0.002
#: The pick of every run: from the true pose, offset by the seeded grasp error.
PERCEPTION = "ground-truth"


def define(
    *, runs: int = 10, seed: int = 0, scenario: str = "rp3b", mode: str = "physics"
) -> StudySpec:
    """Runs ``seed`` .. ``seed + runs - 1`` of ``scenario`` in ``mode``."""
    specs = tuple(
        RunSpec(
            run_id=f"seed-{s:04d}",
            job="run",
            scenario=scenario,
            seed=s,
            options={"mode": mode, "grasp_jitter_m": GRASP_JITTER_M, "perception": PERCEPTION},
        )
        for s in range(seed, seed + runs)
    )
    options = {
        "runs": runs,
        "seed": seed,
        "scenario": scenario,
        "mode": mode,
        "grasp_jitter_m": GRASP_JITTER_M,
        "perception": PERCEPTION,
    }
    return StudySpec(name="table1", runs=specs, options=options)


def summarise(rows: Sequence[Row]) -> dict[str, Any]:
    """Pooled statistics of ours and of the paper's metric, the paper's numbers, per-run spread."""
    ok = succeeded(rows)
    out: dict[str, Any] = {"paper": PAPER_TABLE_I}
    for part in ("pivoting", "still"):
        out[part] = {
            "ours": pooled(ok, f"rcm.{part}"),
            "paper_metric_on_our_logs": pooled(ok, f"paper_metric.{part}"),
            "run_means_m": spread([row.get(f"rcm.{part}.mean_m") for row in ok]),
        }
    out["wall_time_s"] = spread([row.get("wall_time_s") for row in ok])
    return out


def _um(value: Any) -> str:
    return "-" if value is None else f"{value * 1e6:.3g}"


def tables(summary: dict[str, Any]) -> list[Table]:
    """The report's table: each metric's mean, std [um] and n beside the paper's."""
    paper = summary["paper"]
    body = []
    for part in ("pivoting", "still"):
        ours, theirs = summary[part]["ours"], summary[part]["paper_metric_on_our_logs"]
        body.append(
            [
                part,
                _um(ours["mean_m"]),
                _um(ours["std_m"]),
                ours["n"],
                _um(theirs["mean_m"]),
                _um(theirs["std_m"]),
                theirs["n"],
                _um(paper.get(f"{part}_mean_m")),
                _um(paper.get(f"{part}_std_m")),
                paper.get(f"{part}_n", "-"),
            ]
        )
    headers = [
        "",
        "ours mean [µm]",
        "ours std [µm]",
        "ours n",
        "paper's metric on our logs mean [µm]",
        "std [µm]",
        "n",
        "paper mean [µm]",
        "paper std [µm]",
        "paper n",
    ]
    title = (
        "Table I: RCM error (ours: distance from the trocar point to the shaft line; the paper's "
        "metric: distance to a plane through the shaft, one component)"
    )
    return [(title, headers, body)]


def figures(rows: Sequence[Row], summary: dict[str, Any], out: Path) -> list[tuple[str, str]]:
    """Per-run pivoting RCM mean, ours and the paper's metric (one PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = succeeded(rows)
    if not ok:
        return []
    seeds = [row["seed"] for row in ok]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for key, label in (("rcm", "ours (line)"), ("paper_metric", "paper's metric (plane)")):
        ax.plot(
            seeds, [(row.get(f"{key}.pivoting.mean_m") or 0) * 1e6 for row in ok], "o-", label=label
        )
    ax.axhline(PAPER_TABLE_I["pivoting_mean_m"] * 1e6, color="k", ls="--", label="paper, Table I")
    ax.set(xlabel="seed", ylabel="pivoting RCM error mean [µm]", yscale="log")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "table1_runs.png", dpi=120)
    plt.close(fig)
    return [
        ("table1_runs.png", "Pivoting RCM error mean of each run, both metrics, and the paper's")
    ]


__all__ = ["GRASP_JITTER_M", "PERCEPTION", "define", "figures", "summarise", "tables"]
