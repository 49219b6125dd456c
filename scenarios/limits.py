"""The physical limits as constraint items of a stack: the contacts' wrench limits, the
actuators' torques, the joints' ranges and speeds, and the support region a COG goal must stay
inside.

Each is one :class:`~scenarios.constraints.ConstraintSpec` type with the parameters of its rows; a
controller lowers the types it enforces to its own rows and lists the others as unenforced
(``enforcement(stack)`` of each controller). A :class:`~scenarios.Stack` built without
``constraints`` holds :func:`default_constraints`.
"""

from __future__ import annotations

import numbers

from .constraints import ConstraintSpec
from .errors import InvalidParameter
from .validation import check_positive


def _flag(owner: str, key: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise InvalidParameter(owner, key, "true or false", value)
    return value


def _fraction(owner: str, key: str, value: object) -> float:
    x = check_positive(owner, key, value)
    if x > 1:
        raise InvalidParameter(owner, key, "a number in (0, 1]", value)
    return x


class ContactLimits(ConstraintSpec):
    """The contact wrench limits of every contact in force.

    Unilateral normal force ``n·f ≥ f_min`` (``Contact.min_force``), Coulomb friction as a
    pyramid of ``facets`` faces inscribed in the cone (effective μ cos(π/k)), and for surface
    contacts the centre of pressure inside the sole scaled by ``cop_scale`` about its centre
    and the yaw-moment bounds of the contact wrench cone (Caron, Pham, Nakamura, "Stability of
    surface contacts for humanoid robots", ICRA 2015, eq. 13-16). Forces in N, moments in
    N·m, in the contact frame's world-aligned axes.

    Args:
        name: Unique name in the stack.
        friction: Friction pyramid rows.
        unilateral: Normal-force rows.
        cop: Centre-of-pressure rows (surface contacts).
        torsion: Yaw-moment rows (surface contacts).
        facets: Faces of the friction pyramid (an integer ≥ 3).
        cop_scale: Fraction of the sole the CoP is kept in (0 < s ≤ 1).
    """

    kind = "contact_limits"

    def __init__(
        self,
        name: str = "contact_limits",
        *,
        friction: bool = True,
        unilateral: bool = True,
        cop: bool = True,
        torsion: bool = True,
        facets: int = 4,
        cop_scale: float = 0.8,
    ) -> None:
        owner = f"constraint {name!r}"
        self.friction = _flag(owner, "friction", friction)
        self.unilateral = _flag(owner, "unilateral", unilateral)
        self.cop = _flag(owner, "cop", cop)
        self.torsion = _flag(owner, "torsion", torsion)
        if not isinstance(facets, numbers.Integral) or isinstance(facets, bool) or facets < 3:
            raise InvalidParameter(owner, "facets", "an integer >= 3", facets)
        self.facets = int(facets)
        self.cop_scale = _fraction(owner, "cop_scale", cop_scale)
        super().__init__(name)


class TorqueLimits(ConstraintSpec):
    """``|τᵢ| ≤`` the URDF effort limit of every actuated joint (N·m)."""

    kind = "torque_limits"

    def __init__(self, name: str = "torque_limits") -> None:
        super().__init__(name)


class JointBounds(ConstraintSpec):
    """Joint position and velocity limits as acceleration bounds over one control period,
    with the viability bound that keeps a joint able to stop before its position limit
    (Del Prete, "Joint Position and Velocity Bounds in Discrete-Time Acceleration/Torque
    Control of Robot Manipulators", IEEE RA-L 2018). Positions in rad, speeds in rad/s.

    Args:
        name: Unique name in the stack.
        position: Position-limit rows (``q_min ≤ q⁺ ≤ q_max``).
        velocity: Velocity-limit rows (``|v⁺| ≤ v_max``).
        viability: The viability bound (only with ``position``).
        max_deceleration: ā of the viability bound (rad/s², > 0).
    """

    kind = "joint_bounds"

    def __init__(
        self,
        name: str = "joint_bounds",
        *,
        position: bool = True,
        velocity: bool = True,
        viability: bool = True,
        max_deceleration: float = 20.0,
    ) -> None:
        owner = f"constraint {name!r}"
        self.position = _flag(owner, "position", position)
        self.velocity = _flag(owner, "velocity", velocity)
        self.viability = _flag(owner, "viability", viability)
        self.max_deceleration = check_positive(owner, "max_deceleration", max_deceleration)
        super().__init__(name)


class SupportRegion(ConstraintSpec):
    """The horizontal COG acceleration a flat stance gives at nominal load (dissertation eq.
    3.60-3.64): the ZMP and the capture point inside the support polygon of the soles scaled
    by ``scale`` (times the contact limits' ``cop_scale``), and friction at ``scale·μ g``
    (m/s², world x, y). It applies to stacks whose COG task leaves the angular momentum to
    other levels (see :mod:`scenarios.support`).

    Args:
        name: Unique name in the stack.
        scale: Fraction of the contacts' own limits the COG is kept in (0 < s ≤ 1), so that
            a COG level these rows block leaves the contacts room for the levels below.
    """

    kind = "support_region"

    def __init__(self, name: str = "support_region", *, scale: float = 0.95) -> None:
        self.scale = _fraction(f"constraint {name!r}", "scale", scale)
        super().__init__(name)


def default_constraints() -> tuple[ConstraintSpec, ...]:
    """The constraint items of a stack built without ``constraints``: contact wrench limits,
    torque limits, joint bounds and the support region, each with its default parameters
    (fresh objects at every call)."""
    return (ContactLimits(), TorqueLimits(), JointBounds(), SupportRegion())
