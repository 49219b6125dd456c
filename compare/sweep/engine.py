"""Running a sweep's runs on Dask (``dask.distributed``): futures, one per run.

Runs are independent and CPU-bound (Python and NumPy hold the GIL), so every run is one
future (:meth:`distributed.Client.submit`) on a worker *process* with one thread. By default
the cluster is a :class:`distributed.LocalCluster` of this machine (one worker per core);
with ``scheduler="tcp://host:port"`` the runs go to an existing cluster (``dask scheduler``
and ``dask worker``, ``docs/sweeps.md``). Dask's nanny starts workers with single-threaded
BLAS (``distributed.nanny.pre-spawn-environ``), as the ``crosswbc`` command does itself.

Failures: a run that raises comes back as a row with ``status = "error"`` and the error (the
worker wrapper :func:`execute` catches it), and the sweep goes on. A worker that dies (a
crash, the out-of-memory killer) makes the scheduler run its tasks again elsewhere, up to
``distributed.scheduler.allowed-failures`` times: :data:`ALLOWED_FAILURES` (one retry) on the
local cluster, the scheduler's own setting on an existing one; then the run is recorded with
``status = "lost"`` (and ``--resume`` tries it again).

Rows stream to Parquet as runs finish (:class:`compare.sweep.table.BatchWriter`: a file per
``batch`` rows, or per :data:`FLUSH_SECONDS`).
"""

from __future__ import annotations

import logging
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenarios.errors import CrossWBCError

from .run import failed_row, run_one
from .spec import RunSpec
from .table import BatchWriter

ALLOWED_FAILURES = 1  # a task whose worker died is run once more, then recorded as lost
FLUSH_SECONDS = 60.0  # rows waiting longer than this are written even if the batch is short
CONNECT_TIMEOUT = "10s"

Runner = Callable[..., dict[str, Any]]


def execute(spec: RunSpec, runner: Runner = run_one, keep: bool = False) -> dict[str, Any]:
    """On a worker: the row of ``runner(spec)``, or the row of its error (the sweep goes
    on). The worker's address is recorded (``worker``)."""
    import scenarios.environment

    scenarios.environment.configure_environment()  # headless GL for the worst runs' keyframes
    try:
        row = runner(spec, keep=keep)
    except Exception as err:
        row = failed_row(spec, "error", describe_error(err))
    row["worker"] = _worker_address()
    return row


def describe_error(err: BaseException) -> str:
    """``Type: message (at file:line in function)``, the innermost frame."""
    where = ""
    frames = traceback.extract_tb(err.__traceback__)
    if frames:
        last = frames[-1]
        where = f" (at {Path(last.filename).name}:{last.lineno} in {last.name})"
    return f"{type(err).__name__}: {err}{where}"


def _worker_address() -> str | None:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):  # not on a dask worker (a direct call)
        return None


@dataclass
class Cluster(AbstractContextManager):
    """A Dask client and, when crosswbc started it, its local cluster (closed on exit)."""

    client: Any
    local: Any = None
    address: str = ""

    @property
    def workers(self) -> int:
        return len(self.client.scheduler_info(n_workers=-1)["workers"])

    def __exit__(self, *exc) -> None:
        self.client.close()
        if self.local is not None:
            self.local.close()


def connect(*, workers: int | None = None, scheduler: str | None = None) -> Cluster:
    """A :class:`Cluster`: the scheduler at ``scheduler`` (``tcp://host:port``), or a new
    LocalCluster of ``workers`` single-threaded worker processes (default: one per core)."""
    import dask
    from dask.system import CPU_COUNT
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as err:
            raise CrossWBCError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        return Cluster(client, None, scheduler)
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        local = LocalCluster(
            n_workers=workers or CPU_COUNT,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,  # failures are in the rows; no shutdown noise
        )
    return Cluster(Client(local), local, local.scheduler_address)


@dataclass
class Outcome:
    """What one call of :func:`run_all` did: the rows it recorded (in finishing order), how
    long it took, and the Parquet files it wrote."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0
    files: list[Path] = field(default_factory=list)
    interrupted: bool = False


def run_all(
    cluster: Cluster,
    specs: Sequence[RunSpec],
    *,
    out: str | Path,
    batch: int,
    runner: Runner = run_one,
    progress: Callable[[int, int], None] | None = None,
) -> Outcome:
    """Run ``specs`` on the cluster; rows are written to ``out`` as they come in, a file per
    ``batch`` rows. Ctrl-C cancels the remaining runs and keeps the rows that finished;
    raises :class:`CrossWBCError` (the rows so far written) when the cluster goes away."""
    from distributed import CancelledError, as_completed
    from distributed.scheduler import KilledWorker

    started = time.perf_counter()
    writer = BatchWriter(out)
    outcome = Outcome()
    pending: list[dict[str, Any]] = []
    last_flush = time.monotonic()
    token = uuid.uuid4().hex[:8]
    futures = {
        cluster.client.submit(
            execute, spec, runner, key=f"crosswbc-run-{spec.run_id}-{token}", pure=False
        ): spec
        for spec in specs
    }
    try:
        for done, future in enumerate(as_completed(futures), 1):
            spec = futures[future]
            try:
                row = future.result()
            except KilledWorker as err:
                row = failed_row(spec, "lost", f"KilledWorker: {err}")
            except (CancelledError, OSError) as err:  # the scheduler went away
                raise CrossWBCError(
                    f"the cluster stopped answering ({describe_error(err)}) after {done - 1} "
                    f"of {len(futures)} runs; their rows are written, --resume goes on"
                ) from None
            pending.append(row)
            outcome.rows.append(row)
            if len(pending) >= batch or time.monotonic() - last_flush > FLUSH_SECONDS:
                _flush(writer, pending)
                last_flush = time.monotonic()
            if progress is not None:
                progress(done, len(futures))
    except KeyboardInterrupt:
        outcome.interrupted = True
        cluster.client.cancel(list(futures))
    finally:
        _flush(writer, pending)
        outcome.files = list(writer.written)
        outcome.wall_time = time.perf_counter() - started
    return outcome


def _flush(writer: BatchWriter, pending: list[dict[str, Any]]) -> None:
    writer.write(pending)
    pending.clear()


def rerun_kept(
    cluster: Cluster, specs: Iterable[RunSpec], *, runner: Runner = run_one
) -> list[dict[str, Any]]:
    """Run ``specs`` again keeping their report files (the row's ``files``); the rows come
    back in the order of ``specs``."""
    specs = list(specs)
    token = uuid.uuid4().hex[:8]
    futures = [
        cluster.client.submit(
            execute, spec, runner, True, key=f"crosswbc-keep-{spec.run_id}-{token}", pure=False
        )
        for spec in specs
    ]
    out = []
    for spec, future in zip(specs, futures, strict=True):
        try:
            out.append(future.result())
        except Exception as err:  # a lost worker: the run has its row already
            out.append(failed_row(spec, "lost", describe_error(err)))
    return out
