"""Statistics over the rows of a study, each recomputable from ``results.parquet``.

:func:`pooled` joins per-run sample statistics (``<prefix>.mean_m``, ``.std_m``, ``.n``) into
the statistics of all the samples together, as the paper's Table I counts them: with ``n_i``
samples of mean ``m_i`` and standard deviation ``s_i`` in run i, ``N = sum n_i``,
``mean = sum n_i m_i / N`` and ``std = sqrt(sum n_i (s_i^2 + m_i^2) / N - mean^2)``.
:func:`spread` gives mean, standard deviation (ddof 1) and count of one value across runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

Row = Mapping[str, Any]


def number(value: Any) -> float | None:
    """``value`` as a finite float, else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def pooled(rows: Sequence[Row], prefix: str) -> dict[str, Any]:
    """Pooled ``mean_m``, ``std_m``, ``max_m``, ``n`` and ``runs`` of ``prefix`` over the rows."""
    parts = []
    for row in rows:
        n, m, s = (number(row.get(f"{prefix}.{k}")) for k in ("n", "mean_m", "std_m"))
        if n and m is not None and s is not None:
            parts.append((n, m, s, number(row.get(f"{prefix}.max_m"))))
    if not parts:
        return {"mean_m": None, "std_m": None, "max_m": None, "n": 0, "runs": 0}
    n_i, m_i, s_i = (np.array([p[k] for p in parts]) for k in range(3))
    total = float(n_i.sum())
    mean = float((n_i * m_i).sum() / total)
    var = float((n_i * (s_i**2 + m_i**2)).sum() / total - mean**2)
    maxima = [p[3] for p in parts if p[3] is not None]
    return {
        "mean_m": mean,
        "std_m": math.sqrt(max(var, 0.0)),
        "max_m": max(maxima) if maxima else None,
        "n": int(total),
        "runs": len(parts),
    }


def spread(values: Sequence[Any]) -> dict[str, Any]:
    """``mean``, ``std`` (ddof 1; 0 for one value) and ``n`` of the finite numbers in ``values``."""
    v = np.array([x for x in (number(v) for v in values) if x is not None])
    if v.size == 0:
        return {"mean": None, "std": None, "n": 0}
    return {
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "n": v.size,
    }


def succeeded(rows: Sequence[Row]) -> list[Row]:
    """The rows whose run succeeded."""
    return [row for row in rows if row.get("status") == "success"]


__all__ = ["Row", "number", "pooled", "spread", "succeeded"]
