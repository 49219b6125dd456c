"""Peer whole-body controllers for benchmarks and comparisons.

* :class:`PlacoController` — PlaCo's ``DynamicsSolver`` behind crosswbc's controller interface
  (``compute(state, stack) -> scenarios.Command``).
* :func:`run_tsid_benchmark` — TSID 1.7.1 timed in its own virtual environment (TSID needs
  pin 3.4.0 and cannot share crosswbc's interpreter), or the reason it was skipped.
* :func:`standard_stack` — the benchmark stack of ``crosswbc bench``; :func:`time_placo` times PlaCo on it
  in closed loop.

Neither peer is a hard dependency: this package imports without placo, and TSID is only
ever run as a subprocess.
"""

from .placo_adapter import PlacoController, placo_available
from .stacks import standard_stack
from .timing import time_placo
from .tsid_bench import run_tsid_benchmark, setup_tsid_venv, tsid_python

__all__ = [
    "PlacoController",
    "placo_available",
    "run_tsid_benchmark",
    "setup_tsid_venv",
    "standard_stack",
    "time_placo",
    "tsid_python",
]
