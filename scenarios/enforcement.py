"""What a controller does with a stack's constraint items: the ones it enforces and, for the
others, why not. Each controller keeps its own registry of the types it lowers to its rows;
this module only reads a registry against a stack, so that both say it the same way.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

from .constraints import ConstraintSpec


@dataclass(frozen=True)
class Unenforced:
    """A constraint item a controller does not enforce: its name, kind and the reason."""

    name: str
    kind: str
    reason: str


@dataclass(frozen=True)
class Enforcement:
    """A controller's reading of a stack's constraint items.

    Attributes:
        enforced: Names of the items the controller lowers to its rows, in stack order.
        unenforced: The others, each with the reason.
    """

    enforced: tuple[str, ...]
    unenforced: tuple[Unenforced, ...]

    def to_dict(self) -> dict[str, list]:
        """``{"enforced": [name, …], "unenforced": [{name, kind, reason}, …]}`` (JSON)."""
        return {
            "enforced": list(self.enforced),
            "unenforced": [
                {"name": u.name, "kind": u.kind, "reason": u.reason} for u in self.unenforced
            ],
        }


def enforcement_of(
    constraints: Sequence[ConstraintSpec],
    registry: Collection[type],
    declined: Mapping[type, str],
    *,
    controller: str,
) -> Enforcement:
    """The :class:`Enforcement` of ``constraints`` by a controller whose registry holds the
    types ``registry`` and declines those of ``declined`` (type → reason); an item of a type
    in neither is unenforced because ``controller`` has no lowering for it."""
    enforced, unenforced = [], []
    for item in constraints:
        kind = type(item)
        if kind in registry:
            enforced.append(item.name)
        else:
            reason = declined.get(kind, f"{controller} has no lowering for {kind.__name__}")
            unenforced.append(Unenforced(item.name, item.kind, reason))
    return Enforcement(tuple(enforced), tuple(unenforced))
