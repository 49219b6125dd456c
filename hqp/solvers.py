"""QP backends chosen by name.

Every level of the cascade that needs a QP solves, in the reduced coordinates ``w`` of the
current null-space basis (see :mod:`hqp.cascade`),

.. math::  \\min_w \\tfrac12 w^T H w + g^T w \\quad \\text{s.t.}\\quad l \\le C w \\le u,

with no equality constraints (they are eliminated by the basis). Backends:

* ``"proxqp"`` — the direct ProxSuite path (default): one ``proxsuite.proxqp.dense.QP`` per
  cascade level kept alive across control steps, refreshed with ``update()`` and
  warm-started (primal projected on the new basis, dual of the previous step; or
  ``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT`` with ``warm_start="previous"``).
* every solver of :data:`qpsolvers.available_solvers`, by its qpsolvers name, prefixed
  ``"qpsolvers:"`` when the name clashes with a direct path (``"qpsolvers:proxqp"``).

The registry is filled at import time with the backends whose import succeeds.

Accuracy: a backend solves only the cascade's levels whose start is not feasible (the first
level an inequality binds), and its point is then made exact on its active set by the exact
active-set method (:mod:`hqp.active_set`); the levels below start from that exact point and
are solved by the same method, whatever the backend. Every backend therefore returns the same
command to ``κ·ε`` (measured on pushed, COP-limited and Talos states in
``tests/test_backend_agreement.py``; what each costs per control step: docs/equivalence.md),
except where the certificate names an ill-determined optimum (:mod:`hqp.certificate`) and
those :data:`ALONE_INACCURATE` lists for the cases where, used alone, a backend cannot solve
its level at all.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from scenarios.errors import InvalidInput

from .errors import SolverNotFound

_BIG = 1e20  # ProxSuite's "infinite" bound

# Per-level backends that, alone (no exact fallback), do not reach 1e-5 on the thin lower
# levels of a low-friction stack. The levels that start from a feasible point are solved by
# the exact active-set method whatever the backend (hqp.cascade), so only the first level an
# inequality binds is the backend's: OSQP (first order) does not converge there in 2·10⁴
# iterations on a μ = 0.1 floor. Backend → such cases ("stiff": μ = 0.1, see tests/test_hqp.py).
ALONE_INACCURATE: dict[str, tuple[str, ...]] = {
    "osqp": ("stiff",),
}


@dataclass
class QPResult:
    """Result of one QP: ``x`` (None on failure), ``ok``, backend ``status`` string,
    ``iterations`` and wall ``time`` (s)."""

    x: np.ndarray | None
    ok: bool
    status: str
    iterations: int
    time: float


class Backend:
    """Interface of a QP backend (one instance per controller)."""

    name = ""
    needs_pd = False  # True: the Hessian must be positive definite (quadprog, daqp)

    def solve(
        self,
        key: int,
        H: np.ndarray,
        g: np.ndarray,
        C: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        w0: np.ndarray | None,
    ) -> QPResult:
        """Solve the QP of cascade level ``key`` (the key lets a backend keep state)."""
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the state kept between solves (warm starts); stateless backends: nothing."""


# -- ProxSuite direct ---------------------------------------------------------------------------
class ProxQPDirect(Backend):
    """ProxSuite dense QP objects kept alive per level and warm-started.

    Settings: any attribute of ``proxsuite.proxqp.Settings`` (``eps_abs``, ``eps_rel``,
    ``max_iter``, ``verbose``...) plus ``warm_start``: ``"projected"`` (default: previous
    step's primal solution projected on this step's basis, previous dual) or ``"previous"``
    (``WARM_START_WITH_PREVIOUS_RESULT``: the stored primal/dual as they are).
    """

    name = "proxqp"
    DEFAULTS: Mapping[str, Any] = {
        # The polishing step (hqp.cascade) makes the active-set solution exact, so a
        # moderate tolerance suffices; tighter ones stall at ProxSuite's residual floor
        # (~1e-8 on these problems) and burn max_iter × max_iter_in iterations.
        "eps_abs": 1e-7,
        "eps_rel": 0.0,
        "max_iter": 300,
        "max_iter_in": 30,
    }
    # Note: ProxSuite 0.8.0's default eps_primal_inf = 1e-4 declares some thin (but feasible)
    # lower levels infeasible; lowering it makes solve() hang on some of them (max_iter is
    # not honoured), so the cascade retries such levels relaxed, then with a fallback backend.

    def __init__(self, settings: Mapping[str, Any]) -> None:
        import proxsuite

        self._px = proxsuite.proxqp
        self._qps: dict[int, Any] = {}
        settings = {**self.DEFAULTS, **settings}
        self.warm_start = settings.pop("warm_start", "projected")
        if self.warm_start not in ("projected", "previous"):
            raise InvalidInput(
                f"proxqp setting warm_start must be 'projected' or 'previous', got "
                f"{self.warm_start!r}"
            )
        probe = self._px.dense.QP(1, 0, 0)
        for key, value in settings.items():
            if key == "initial_guess" or not hasattr(probe.settings, key):
                valid = sorted(
                    k for k in dir(probe.settings) if not k.startswith("_") and k != "initial_guess"
                )
                raise InvalidInput(
                    f"unknown proxqp setting {key!r}; valid: {', '.join(valid)}, warm_start"
                )
            _check_number(key, value)
        self.settings = settings
        self._solved = self._px.QPSolverOutput.PROXQP_SOLVED

    def reset(self) -> None:
        """Drop the warm-started QP objects (the next solve of each level starts cold)."""
        self._qps.clear()

    def _make(self, n: int, m: int) -> Any:
        qp = self._px.dense.QP(n, 0, m)
        for key, value in self.settings.items():
            setattr(qp.settings, key, value)
        return qp

    def solve(self, key, H, g, C, lower, upper, w0):
        t0 = time.perf_counter()
        n, m = H.shape[0], C.shape[0]
        lo = np.maximum(lower, -_BIG)
        up = np.minimum(upper, _BIG)
        qp = self._qps.get(key)
        fresh = qp is None or qp.model.dim != n or qp.model.n_in != m
        if fresh:
            qp = self._make(n, m)
            qp.settings.initial_guess = self._px.InitialGuess.NO_INITIAL_GUESS
            qp.init(H, g, None, None, C, lo, up)
            self._qps[key] = qp
            qp.solve()
        else:
            qp.update(H, g, None, None, C, lo, up)
            if self.warm_start == "previous" or w0 is None:
                qp.settings.initial_guess = self._px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                qp.solve()
            else:
                qp.settings.initial_guess = self._px.InitialGuess.WARM_START
                qp.solve(w0, None, qp.results.z.copy())
        info = qp.results.info
        ok = info.status == self._solved
        x = qp.results.x.copy() if ok else None
        if ok and not np.all(np.isfinite(x)):
            ok, x = False, None
        if not ok:  # a stale warm start must not poison the next step
            self._qps.pop(key, None)
        return QPResult(
            x, ok, str(info.status).split(".")[-1], int(info.iter), time.perf_counter() - t0
        )


# -- qpsolvers ------------------------------------------------------------------------------------
class QPSolversBackend(Backend):
    """Any solver of qpsolvers, called through ``qpsolvers.solve_problem`` (two-sided rows are
    split into ``G x ≤ h``). Settings are passed to the solver as keyword arguments."""

    # Tight defaults so that every backend agrees to ~1e-8 on well-scaled problems.
    DEFAULTS: Mapping[str, Mapping[str, Any]] = {
        "osqp": {
            "eps_abs": 1e-9,
            "eps_rel": 1e-9,
            "max_iter": 20000,
            "polishing": True,
            "verbose": False,
        },
        "proxqp": {"eps_abs": 1e-10, "eps_rel": 0.0, "max_iter": 5000},
        "piqp": {"eps_abs": 1e-10, "eps_rel": 1e-12},
        "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    }

    def __init__(self, solver: str, settings: Mapping[str, Any]) -> None:
        import qpsolvers

        self._qps = qpsolvers
        self.solver = solver
        self.name = solver
        self.needs_pd = solver in ("quadprog", "daqp", "qpoases", "cvxopt", "qpswift")
        self._sparse = solver in ("clarabel", "osqp", "scs", "gurobi", "mosek", "highs")
        for key, value in settings.items():
            _check_number(key, value)
        self.settings = {**self.DEFAULTS.get(solver, {}), **settings}
        self._probe()

    def _probe(self) -> None:
        """Validate the settings on a one-variable QP (unknown keywords raise here)."""
        try:
            res = self._call(np.eye(1), np.array([-1.0]), np.array([[1.0]]), np.array([0.5]))
        except Exception as exc:
            raise InvalidInput(
                f"settings {dict(self.settings)} rejected by qpsolvers solver {self.solver!r}: "
                f"{exc}"
            ) from None
        if res.x is None or abs(float(res.x[0]) - 0.5) > 1e-4:
            raise InvalidInput(
                f"qpsolvers solver {self.solver!r} with settings {dict(self.settings)} failed on "
                "a trivial QP (tolerances or iteration limits too loose?)"
            )

    def _call(self, H, g, G, h, w0=None):
        if self._sparse:
            from scipy import sparse

            H = sparse.csc_matrix(H)
            G = sparse.csc_matrix(G)
        problem = self._qps.Problem(H, g, G if G.shape[0] else None, h if G.shape[0] else None)
        return self._qps.solve_problem(problem, solver=self.solver, initvals=w0, **self.settings)

    def solve(self, key, H, g, C, lower, upper, w0):
        t0 = time.perf_counter()
        up = np.isfinite(upper)
        lo = np.isfinite(lower)
        G = np.vstack([C[up], -C[lo]])
        h = np.concatenate([upper[up], -lower[lo]])
        try:
            sol = self._call(H, g, G, h, w0)
        except Exception as exc:  # backend errors become a failed level, not a crash
            return QPResult(None, False, f"error: {exc}", 0, time.perf_counter() - t0)
        x = sol.x
        extras = getattr(sol, "extras", {}) or {}
        ok = bool(sol.found) and x is not None and bool(np.all(np.isfinite(x)))
        status = "solved" if ok else "not solved"
        almost = "almost" in str(extras.get("status", "")).lower()
        if not ok and almost and x is not None and np.all(np.isfinite(x)) and G.shape[0]:
            # Inaccurate but usable (e.g. Clarabel's AlmostSolved): accept a feasible point.
            viol = float(np.max(G @ x - h) / (1.0 + float(np.max(np.abs(h)))))
            if viol <= 1e-7:
                ok, status = True, "solved inaccurately"
        iters = extras.get("iter", extras.get("iterations", 0))
        try:
            iters = int(iters)
        except (TypeError, ValueError):
            iters = 0
        return QPResult(
            np.asarray(x, float) if ok else None, ok, status, iters, time.perf_counter() - t0
        )


def _check_number(key: str, value: Any) -> None:
    if isinstance(value, bool | str):
        return
    if isinstance(value, int | float):
        if not math.isfinite(value):
            raise InvalidInput(f"solver setting {key}={value!r} must be finite")
        if value < 0:
            raise InvalidInput(f"solver setting {key}={value!r} must be >= 0")


# -- registry -------------------------------------------------------------------------------------
_REGISTRY: dict[str, Callable[[Mapping[str, Any]], Backend]] = {}
# Solvers of the whole hierarchy in one call (the controller's default), by name.
HIERARCHICAL: dict[str, Callable[[Mapping[str, Any] | None], Any]] = {}


def _fill_registry() -> None:
    try:
        import daqp  # noqa: F401

        from .hidaqp import HierarchicalDaqp

        HIERARCHICAL[HierarchicalDaqp.name] = HierarchicalDaqp
    except ImportError:  # pragma: no cover - depends on the installation
        pass
    try:
        import proxsuite  # noqa: F401

        _REGISTRY["proxqp"] = ProxQPDirect
    except ImportError:  # pragma: no cover - depends on the installation
        pass
    try:
        import qpsolvers
    except ImportError:  # pragma: no cover
        return
    for name in qpsolvers.available_solvers:
        key = name if name not in _REGISTRY else f"qpsolvers:{name}"

        def make(settings, _name=name):
            return QPSolversBackend(_name, settings)

        _REGISTRY[key] = make


_fill_registry()


# What a backend suits where constraints bind (measured per control step on a pushed run:
# docs/equivalence.md, `crosswbc bench --sections backends`). Every backend gives the same
# torques (its first binding level made exact, the levels below solved by the exact
# active-set method); they differ in cost, mostly in the tail.
_CONTROL_LOOP = "for a control loop"
_HEAVY_TAIL = "for a control loop, with a heavier tail"
_OFFLINE = "offline (first-order: slow to converge where constraints bind)"
LOOP_FIT: dict[str, str] = {
    "hidaqp": _CONTROL_LOOP,
    "quadprog": _CONTROL_LOOP,
    "daqp": _CONTROL_LOOP,
    "piqp": _CONTROL_LOOP,
    "proxqp": _HEAVY_TAIL,
    "qpsolvers:proxqp": _HEAVY_TAIL,
    "clarabel": _HEAVY_TAIL,
    "osqp": _OFFLINE,
}


def loop_fit(name: str) -> str:
    """Whether backend ``name`` suits a control loop where constraints bind
    (:data:`LOOP_FIT`; ``"not measured"`` for the other qpsolvers backends)."""
    return LOOP_FIT.get(name, "not measured")


def available_solvers() -> tuple[str, ...]:
    """Names accepted by ``HQPController(solver=...)``: ``"hidaqp"`` (the whole hierarchy in
    one DAQP call, the default), ``"proxqp"`` (the cascade with direct ProxSuite) and each
    installed qpsolvers backend for the cascade (``"qpsolvers:proxqp"`` for ProxQP through
    qpsolvers)."""
    return (*HIERARCHICAL, *_REGISTRY)


def cascade_solvers() -> tuple[str, ...]:
    """The per-level QP backends of the cascade (:func:`available_solvers` without the
    one-call hierarchical solvers)."""
    return tuple(_REGISTRY)


def make_backend(name: str, settings: Mapping[str, Any] | None = None) -> Backend:
    """Instantiate a per-level backend; raises :class:`SolverNotFound` listing the installed
    solvers."""
    try:
        factory = _REGISTRY[name]
    except (KeyError, TypeError):
        raise SolverNotFound(str(name), available_solvers()) from None
    return factory(dict(settings or {}))
