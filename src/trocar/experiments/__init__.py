"""Studies on Dask: the paper's Tables I and II, port placement and parameter sweeps.

- :mod:`~trocar.experiments.spec`: what a study runs (:class:`RunSpec`, :class:`StudySpec`);
- :mod:`~trocar.experiments.jobs`: what a worker does for one run;
- :mod:`~trocar.experiments.execute`: Dask execution (local cluster or ``--scheduler``);
- :mod:`~trocar.experiments.directory`: the resumable study directory;
- :mod:`~trocar.experiments.table1`, :mod:`~trocar.experiments.table2`,
  :mod:`~trocar.experiments.ports`, :mod:`~trocar.experiments.sweep`: the studies;
- :mod:`~trocar.experiments.studies`: summary and report of a finished study.
"""
