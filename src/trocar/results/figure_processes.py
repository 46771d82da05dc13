"""The report's figures drawn by two processes at once, where a second core is free for it.

Drawing the figures of a physics run is a few seconds of matplotlib, one figure after another,
each independent of the others. :func:`write_figures_shared` forks one helper process (it inherits
the time series and matplotlib, nothing is sent to it) and both processes take the next figure
not yet taken from a shared counter until none is left, so the two halves even out whatever each
figure costs. Each figure is drawn exactly as :func:`~trocar.results.plotting.write_figures` draws
it (same files); the records come back in the order of ``specs``.

One process draws them all (the plain loop) where forking is not for us: not on Linux, in a
daemonic process (a Dask worker of a study: its cluster already has a process per core), with one
usable core, or for fewer than two figures. A helper that fails or says nothing within
:data:`HELPER_TIMEOUT_S` is stopped and its figures are drawn here.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from multiprocessing.connection import Connection
from multiprocessing.sharedctypes import Synchronized
from pathlib import Path

from trocar.results.plotting import (
    FigureFile,
    FigureOptions,
    FigureSpec,
    write_figure,
    write_figures,
)
from trocar.results.series import TimeSeries

#: How long the helper may take for its share of the figures [s] before its share is redrawn here.
HELPER_TIMEOUT_S = 300.0


def figure_processes() -> int:
    """How many processes draw the figures here: 2 where a helper may be forked, else 1."""
    if sys.platform != "linux" or multiprocessing.current_process().daemon:
        return 1
    return 2 if len(os.sched_getaffinity(0)) >= 2 else 1


def _take(
    counter: Synchronized[int],
    ts: TimeSeries,
    out_dir: Path,
    specs: tuple[FigureSpec, ...],
    options: FigureOptions,
) -> dict[int, FigureFile | None]:
    """Draw the next figure not yet taken until none is left; index -> its record."""
    drawn: dict[int, FigureFile | None] = {}
    while True:
        with counter.get_lock():
            index = counter.value
            counter.value = index + 1
        if index >= len(specs):
            return drawn
        drawn[index] = write_figure(ts, out_dir, specs[index], options)


def _helper(
    conn: Connection,
    counter: Synchronized[int],
    ts: TimeSeries,
    out_dir: Path,
    specs: tuple[FigureSpec, ...],
    options: FigureOptions,
) -> None:
    try:
        conn.send(_take(counter, ts, out_dir, specs, options))
    finally:
        conn.close()


def write_figures_shared(
    ts: TimeSeries,
    out_dir: Path,
    specs: tuple[FigureSpec, ...],
    options: FigureOptions,
    *,
    processes: int | None = None,
) -> list[FigureFile]:
    """:func:`~trocar.results.plotting.write_figures`, the figures shared by two processes.

    Args:
        ts: The time series.
        out_dir: Folder for the PNG files (created if missing).
        specs: The figures to draw, in order.
        options: Reference values and limits.
        processes: 1 or 2; default :func:`figure_processes`.

    Returns:
        One record per listed spec, in the order of ``specs``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    n = figure_processes() if processes is None else processes
    if n < 2 or len(specs) < 2:
        return write_figures(ts, out_dir, specs, options)
    ctx = multiprocessing.get_context("fork")
    counter: Synchronized[int] = ctx.Value("i", 0)
    receive, send = ctx.Pipe(duplex=False)
    helper = ctx.Process(
        target=_helper, args=(send, counter, ts, out_dir, specs, options), daemon=True
    )
    helper.start()
    send.close()
    theirs: dict[int, FigureFile | None] = {}
    try:
        drawn = _take(counter, ts, out_dir, specs, options)
        try:
            if receive.poll(HELPER_TIMEOUT_S):
                theirs = receive.recv()
        except (EOFError, OSError):  # the helper died: its figures are drawn below
            theirs = {}
    finally:
        receive.close()
        helper.join(timeout=1.0)
        if helper.is_alive():
            helper.terminate()
            helper.join()
    drawn.update(theirs)
    for index, spec in enumerate(specs):
        if index not in drawn:
            drawn[index] = write_figure(ts, out_dir, spec, options)
    return [file for _, file in sorted(drawn.items()) if file is not None]


__all__ = ["HELPER_TIMEOUT_S", "figure_processes", "write_figures_shared"]
