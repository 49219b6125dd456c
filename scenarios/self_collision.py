"""Self-collision avoidance as a constraint item: pairs of robot links kept apart, each link
approximated by a sphere about one of its frames (dissertation §5.1, eq. 5.34-5.36).

:meth:`SelfCollision.proximities` gives, per pair, the distance between the two spheres'
surfaces, its Jacobian and its drift; the analytic controller turns a pair closer than the
safety distance into a repulsion task above every level, the QP controller into an inequality.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .constraints import ConstraintSpec, Proximity
from .errors import InvalidParameter, UnknownFrame
from .kinematics import Kinematics
from .policies import Gains
from .robot import Robot
from .validation import check_name, check_positive

_COINCIDENT = 1e-9  # m: closer centres have no direction; the pair is pushed apart along z


@dataclass(frozen=True)
class CollisionPair:
    """Two robot links, each approximated by a sphere about a frame.

    Attributes:
        frame_a, frame_b: Frame names (the spheres' centres).
        radius_a, radius_b: Sphere radii (m, ≥ 0).
    """

    frame_a: str
    frame_b: str
    radius_a: float = 0.05
    radius_b: float = 0.05

    def __post_init__(self) -> None:
        for key in ("frame_a", "frame_b"):
            check_name("collision pair frame", getattr(self, key))
        for key in ("radius_a", "radius_b"):
            object.__setattr__(
                self, key, check_positive("collision pair", key, getattr(self, key), zero=True)
            )
        if self.frame_a == self.frame_b:
            raise InvalidParameter(
                "collision pair", "frame_b", "another frame than frame_a", self.frame_b
            )

    @property
    def label(self) -> str:
        """``frame_a|frame_b``, the pair's name in row names and reports."""
        return f"{self.frame_a}|{self.frame_b}"


class SelfCollision(ConstraintSpec):
    """Keep pairs of links ``safety`` metres apart (eq. 5.34-5.36).

    For a pair with centres p_a, p_b (world, m): ``r = p_a − p_b``, ``n = r/‖r‖``, the
    distance ``d = ‖r‖ − r_a − r_b``, its Jacobian ``J_d = nᵀ(J_a − J_b)`` (linear rows,
    LOCAL_WORLD_ALIGNED) and ``d̈ = J_d q̈ + nᵀ(J̇_a v − J̇_b v) + ‖ṙ_⊥‖²/‖r‖`` (m/s²).

    Args:
        name: Unique name in the stack.
        pairs: The link pairs watched (a non-empty sequence of :class:`CollisionPair`).
        safety: Distance between the spheres' surfaces to keep (m, > 0).
        deceleration: ā of the QP controller's viability bound on the distance (m/s², > 0).
        gains: Gains of the analytic controller's repulsion policy (default kp = 400).
    """

    kind = "self_collision"

    def __init__(
        self,
        name: str = "self_collision",
        *,
        pairs: Sequence[CollisionPair],
        safety: float = 0.05,
        deceleration: float = 5.0,
        gains: Gains | None = None,
    ) -> None:
        owner = f"constraint {name!r}"
        pairs = tuple(pairs) if isinstance(pairs, Sequence) and not isinstance(pairs, str) else ()
        if not pairs or not all(isinstance(p, CollisionPair) for p in pairs):
            raise InvalidParameter(owner, "pairs", "a non-empty list of CollisionPair", pairs)
        self.pairs = pairs
        self.safety = check_positive(owner, "safety", safety)
        self.deceleration = check_positive(owner, "deceleration", deceleration)
        self._fids: list[tuple[int, int]] = []
        super().__init__(name, gains=gains)

    def bind(self, robot: Robot) -> None:
        try:
            self._fids = [
                (robot.frame_id(p.frame_a), robot.frame_id(p.frame_b)) for p in self.pairs
            ]
        except UnknownFrame as err:
            raise err.at("pairs") from None
        super().bind(robot)

    @property
    def labels(self) -> tuple[str, ...]:
        """The pairs' labels (``frame_a|frame_b``), in order."""
        return tuple(p.label for p in self.pairs)

    def proximities(self, kin: Kinematics, t: float = 0.0) -> list[Proximity]:
        """Distance, Jacobian and drift of every pair (time-invariant: ``t`` unused)."""
        out = []
        for pair, (fa, fb) in zip(self.pairs, self._fids, strict=True):
            r = kin.placement(fa).translation - kin.placement(fb).translation
            dist = float(np.linalg.norm(r))
            n = r / dist if dist > _COINCIDENT else np.array([0.0, 0.0, 1.0])
            Jr = kin.jacobian(fa)[:3] - kin.jacobian(fb)[:3]
            rel_v = Jr @ kin.v
            perp = rel_v - n * float(n @ rel_v)
            drift = float(n @ (kin.drift(fa)[:3] - kin.drift(fb)[:3]))
            drift += float(perp @ perp) / max(dist, _COINCIDENT)
            out.append(
                Proximity(
                    pair.label,
                    dist - pair.radius_a - pair.radius_b,
                    n,
                    (n @ Jr)[None, :],
                    drift,
                    float(n @ rel_v),
                )
            )
        return out
