"""Runners the sweep tests inject into workers (importable by worker processes: picklable by
reference). Each wraps :func:`compare.sweep.run.run_one`."""

from __future__ import annotations

import os

from compare.sweep.run import run_one

FAILING_INDEX = 3  # the run that raises
DYING_INDEX = 5  # the run whose worker dies, every time


class InjectedFailure(RuntimeError):
    pass


def failing(spec, *, keep: bool = False):
    if spec.index == FAILING_INDEX:
        raise InjectedFailure(f"injected failure in run {spec.index}")
    return run_one(spec, keep=keep)


def dying(spec, *, keep: bool = False):
    if spec.index == DYING_INDEX:
        os._exit(17)  # the worker process dies at once, as when the OOM killer takes it
    return run_one(spec, keep=keep)
