"""Benchmarks that measure speed and accuracy against baselines measured in the same run.

- :func:`run_ik_benchmark`: closed-form IK against damped least squares and TRAC-IK.
- :mod:`trocar.bench.baselines`: the numeric IK baselines themselves.
"""

from trocar.bench.baselines import NumericIKResult, TracIK, dls_ik, iiwa14_urdf
from trocar.bench.ik import run_ik_benchmark

__all__ = ["NumericIKResult", "TracIK", "dls_ik", "iiwa14_urdf", "run_ik_benchmark"]
