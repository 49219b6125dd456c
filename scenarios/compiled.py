"""The numba machinery shared by the compiled kernels of :mod:`analytic` and :mod:`hqp`: a
cache that works wherever the package is installed, and a warm-up that compiles the kernels
before any control step is timed.

**Cache.** Kernels are compiled for the host CPU on their first call and kept on disk. Numba
looks for a writable place in this order: ``NUMBA_CACHE_DIR`` when set; the ``__pycache__``
folder next to the module (a source checkout, an editable install); the user cache folder
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``: a read-only site-packages, a container).
:func:`njit` is ``numba.njit(cache=True)`` with one more step: when none of these is writable,
the kernels compile in memory in every process instead of the import failing, and
:func:`cache_location` says so (set ``NUMBA_CACHE_DIR`` to a writable folder then).

**Warm-up.** A controller calls :func:`warm_up` with its kernels' warm-up function when it is
built: once per process, every kernel is called on a small problem, so that numba compiles
(empty cache) or loads (later runs) them there, never inside a control step. Compiling is
announced to the callbacks of :func:`announce` (the ``crosswbc`` progress output) when it
starts and when it ends; loading from the cache is silent.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numba
from numba.core import event

# numba's message when no cache locator is writable (numba.core.caching._CacheImpl).
_NO_LOCATOR = "no locator available"


def njit(**options):
    """``numba.njit(cache=True, **options)``, compiled in memory when no cache folder is
    writable (see the module docstring)."""

    def decorate(func):
        try:
            return numba.njit(cache=True, **options)(func)
        except RuntimeError as err:
            if _NO_LOCATOR not in str(err):
                raise
            return numba.njit(cache=False, **options)(func)

    return decorate


def cache_location(kernel) -> str | None:
    """The folder where numba keeps ``kernel``'s compiled code, or None when it has no
    writable one (compiled in memory in each process)."""
    path = kernel.stats.cache_path  # None for numba's null cache (cache=False)
    return str(path) if path else None


@dataclass(frozen=True)
class WarmUp:
    """What one controller family's warm-up did in this process.

    Attributes:
        label: Whose kernels (``"analytic"``, ``"hqp"``).
        seconds: Wall time of the warm-up (compiling, or loading from the cache).
        compiled: Kernels numba compiled (not found in its cache); 0 after a cache load.
        cache: :func:`cache_location` of the kernels.
    """

    label: str
    seconds: float
    compiled: int
    cache: str | None


_DONE: dict[str, WarmUp] = {}
_LISTENERS: list[Callable[[str], None]] = []


@contextlib.contextmanager
def announce(callback: Callable[[str], None]) -> Iterator[None]:
    """Within the block, ``callback(line)`` is told when a warm-up starts compiling (the
    line says roughly how long it takes and where the kernels are kept) and when it has
    compiled."""
    _LISTENERS.append(callback)
    try:
        yield
    finally:
        _LISTENERS.remove(callback)


def _tell(line: str) -> None:
    for callback in list(_LISTENERS):
        callback(line)


class _FirstCompile(event.Listener):
    """Counts numba's compilations (``numba:compile`` events: cache misses only) and
    announces the first one."""

    def __init__(self, label: str, about_s: float, cache: str | None) -> None:
        self.label, self.about_s, self.cache = label, about_s, cache
        self.count = 0

    def on_start(self, event) -> None:
        self.count += 1
        if self.count == 1:
            where = (
                f"kept in {self.cache} for later runs"
                if self.cache
                else "no writable cache folder: set NUMBA_CACHE_DIR, or they compile again in "
                "every process"
            )
            _tell(f"{self.label}: compiling the kernels once, about {self.about_s:.0f} s ({where})")

    def on_end(self, event) -> None:
        pass


def warm_up(label: str, calls: Callable[[], None], *, about_s: float, kernel) -> WarmUp:
    """Run ``calls`` (every kernel of ``label`` called once) the first time in this process;
    later calls return the first one's :class:`WarmUp`. ``about_s``: the compile time to
    announce (measured on an empty cache); ``kernel``: one of the kernels (where the cache
    is)."""
    done = _DONE.get(label)
    if done is not None:
        return done
    listener = _FirstCompile(label, about_s, cache_location(kernel))
    started = time.perf_counter()
    with event.install_listener("numba:compile", listener):
        calls()
    done = _DONE[label] = WarmUp(
        label, time.perf_counter() - started, listener.count, listener.cache
    )
    if done.compiled:
        _tell(f"{label}: kernels compiled in {done.seconds:.1f} s")
    return done


def warm_ups() -> tuple[WarmUp, ...]:
    """The warm-ups run in this process so far, in order."""
    return tuple(_DONE.values())
