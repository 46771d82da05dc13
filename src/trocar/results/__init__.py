"""What a run measures and how it is shown: metrics, statistics, figures, the HTML report.

- :mod:`trocar.results.metrics`: RCM error, tip error, wall force, manipulability per sample,
  statistics per phase, the paper's Table I.
- :mod:`trocar.results.report`: ``write_report(run_dir)`` -> ``report.html`` and its figures.
"""
