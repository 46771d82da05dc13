"""Run a study on Dask: a local cluster by default, or an existing cluster by its address.

The local cluster has one worker process per core, one thread each, bound to 127.0.0.1 with no
dashboard (unless a dashboard address is given). ``scheduler="tcp://host:8786"`` sends the same
runs to a cluster started by the user (``dask scheduler``, ``dask worker tcp://host:8786``);
nothing else changes. The workers must see the study directory at the same path (the same
machine, or a shared file system): each ``run`` job writes its run directory there.

Runs are submitted at once and gathered as they finish: each row is saved to
``runs/<run_id>/row.json`` when it arrives (so an interrupted study resumes with the rest only),
then ``results.parquet`` is written, also when the study is interrupted.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from trocar.experiments.directory import StudyDirectory
from trocar.experiments.jobs import execute
from trocar.experiments.spec import StudyError, StudySpec

#: Told each gathered row, the number finished and the number of runs.
OnRow = Callable[[Mapping[str, Any], int, int], None]
#: Told the rows already finished (a resumed study) and the number of runs.
OnStart = Callable[[tuple[Mapping[str, Any], ...], int], None]


@dataclass(frozen=True)
class StudyRun:
    """A study that ran (or resumed).

    Attributes:
        directory: The study directory.
        rows: One row per run, in the study's order.
        resumed: Runs found finished in the directory and not run again.
        workers: Number of workers the cluster had.
    """

    directory: StudyDirectory
    rows: tuple[Mapping[str, Any], ...]
    resumed: int
    workers: int


@contextmanager
def open_client(
    scheduler: str | None = None, workers: int | None = None, dashboard: str | None = None
) -> Iterator[Any]:
    """A ``distributed.Client`` of a new local cluster, or of the cluster at ``scheduler``.

    Args:
        scheduler: Address of an existing scheduler (``tcp://host:8786``); None: a local cluster.
        workers: Worker processes of the local cluster (default: the number of cores).
        dashboard: Dashboard address of the local cluster (``127.0.0.1:8787``); None: none.

    Raises:
        StudyError: dask.distributed is not installed, or ``workers`` given with ``scheduler``.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:
        raise StudyError(
            "studies run on Dask: install the extra with `pip install 'trocar[cluster]'`"
        ) from error
    if scheduler is not None:
        if workers is not None:
            raise StudyError(
                "--workers sizes the local cluster; an existing --scheduler has its own"
            )
        with Client(scheduler) as client:  # type: ignore[no-untyped-call]
            yield client
        return
    n = workers or os.cpu_count() or 1
    # A worker still finishing its imports when the cluster closes is killed with a warning.
    logging.getLogger("distributed.nanny").setLevel(logging.ERROR)
    # distributed's constructors carry no annotations.
    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=dashboard,
            # Without a dashboard the scheduler still serves /health: on a free loopback port.
            scheduler_kwargs=None
            if dashboard is not None
            else {"dashboard": False, "dashboard_address": "127.0.0.1:0"},
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        yield client


def run_study(
    spec: StudySpec,
    out: Path | str,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    on_row: OnRow | None = None,
    limit: int | None = None,
    dashboard: str | None = None,
    on_start: OnStart | None = None,
) -> StudyRun:
    """Run the unfinished runs of ``spec`` in the study directory ``out`` and gather every row.

    Args:
        spec: The study.
        out: The study directory (new, or one of the same study to resume).
        scheduler: See :func:`open_client`.
        workers: See :func:`open_client`.
        on_row: Told each row as it is gathered.
        limit: Run at most this many of the unfinished runs (None: all), for staged studies.
        dashboard: See :func:`open_client`.
        on_start: Told the rows found finished in the directory and the number of runs, before
            any run starts (a progress bar starts there on a resume).

    Returns:
        The :class:`StudyRun`; ``results.parquet`` holds the rows gathered so far.

    Raises:
        StudyError: ``out`` holds another study, or Dask is missing.
    """
    from distributed import as_completed

    directory = StudyDirectory(out)
    directory.prepare(spec)
    rows: dict[str, Mapping[str, Any]] = dict(directory.finished())
    resumed = len(rows)
    if on_start is not None:
        on_start(tuple(rows.values()), len(spec.runs))
    pending = [r for r in spec.runs if r.run_id not in rows]
    if limit is not None:
        pending = pending[:limit]
    n_workers = 0
    try:
        if pending:
            with open_client(scheduler, workers, dashboard) as client:
                n_workers = len(client.scheduler_info().get("workers", {}))
                futures = {
                    client.submit(execute, r, str(directory.runs), pure=False): r for r in pending
                }
                for future in as_completed(futures):  # type: ignore[no-untyped-call]
                    run = futures[future]
                    try:
                        row: Mapping[str, Any] = future.result()
                    except Exception as error:  # the worker died or the task was lost
                        row = {
                            "run_id": run.run_id,
                            "job": run.job,
                            "seed": run.seed,
                            "status": "error",
                            "error": f"{type(error).__name__}: {error}",
                            "worker": None,
                        }
                    directory.save_row(row)
                    rows[run.run_id] = row
                    if on_row is not None:
                        on_row(row, len(rows), len(spec.runs))
    finally:
        ordered = tuple(rows[r.run_id] for r in spec.runs if r.run_id in rows)
        if ordered:
            directory.write_results(ordered)
    return StudyRun(directory=directory, rows=ordered, resumed=resumed, workers=n_workers)


__all__ = ["OnRow", "OnStart", "StudyRun", "open_client", "run_study"]
