"""Figures shared by two processes: the same files and records as one process drawing them all."""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from trocar.results.figure_processes import figure_processes, write_figures_shared
from trocar.results.plotting import FigureFile, FigureOptions, FigureSpec, write_figures
from trocar.results.series_types import TimeSeries


def _draw(ts: TimeSeries, options: FigureOptions) -> tuple[Figure, str]:
    fig = Figure(figsize=(3.0, 2.0))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(ts.t, ts["y"])
    time.sleep(0.05)  # long enough that both processes get figures
    return fig, f"pid {os.getpid()}"


def _broken(ts: TimeSeries, options: FigureOptions) -> tuple[Figure, str]:
    raise ValueError("no such data")


def _specs() -> tuple[FigureSpec, ...]:
    drawn = tuple(FigureSpec(f"f{k}", f"figure {k}", ("y",), _draw) for k in range(8))
    return (
        *drawn[:3],
        FigureSpec("hidden", "not listed", (), _draw, listed=lambda ts, o: False),
        FigureSpec("broken", "fails", ("y",), _broken),
        FigureSpec("missing", "needs z", ("z",), _draw),
        *drawn[3:],
    )


def _records(files: list[FigureFile]) -> list[tuple[object, ...]]:
    return [
        (
            f.name,
            f.reason,
            None if f.path is None else (f.path.name, hashlib.md5(f.path.read_bytes()).hexdigest()),
        )
        for f in files
    ]


def test_two_processes_draw_the_files_and_records_of_one(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 200)
    ts = TimeSeries(columns={"t": t, "y": np.sin(7.0 * t)}, phase=np.array(["pivot"] * 200))
    options = FigureOptions()
    alone = write_figures(ts, tmp_path / "alone", _specs(), options)
    shared = write_figures_shared(ts, tmp_path / "shared", _specs(), options, processes=2)
    assert _records(shared) == _records(alone)
    assert [f.name for f in shared] == [f"f{k}" for k in range(3)] + ["broken", "missing"] + [
        f"f{k}" for k in range(3, 8)
    ]
    assert shared[3].reason is not None
    assert "ValueError" in shared[3].reason
    drawers = {f.caption for f in shared if f.path is not None}
    assert f"pid {os.getpid()}" in drawers
    assert len(drawers) == 2  # the helper drew some of them
    one = write_figures_shared(ts, tmp_path / "one", _specs(), options, processes=1)
    assert _records(one) == _records(alone)
    assert {f.caption for f in one if f.path is not None} == {f"pid {os.getpid()}"}


def test_figures_are_shared_only_where_a_helper_process_may_be_forked() -> None:
    expected = 2 if len(os.sched_getaffinity(0)) >= 2 else 1
    assert figure_processes() == expected


def _report_processes(conn: Connection) -> None:
    conn.send(figure_processes())
    conn.close()


def test_a_daemonic_process_draws_its_figures_itself() -> None:
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    worker = ctx.Process(target=_report_processes, args=(send,), daemon=True)
    worker.start()
    assert receive.recv() == 1  # a Dask worker of a study is daemonic
    worker.join()
