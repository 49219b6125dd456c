"""The contact wrench limits (:class:`scenarios.limits.ContactLimits`) as hqp's families: the
friction pyramid and unilateral rows of every contact force (:mod:`hqp.families.friction`; a
sliding contact's normal force alone), and
for each sole modelled as one wrench the centre of pressure (:mod:`hqp.families.cop`) and the
yaw moment (:mod:`hqp.families.yaw`) of its contact wrench cone (Caron 2015); the ramp of a
contact being unloaded or loaded (:mod:`hqp.families.ramp`)."""

from __future__ import annotations

from collections.abc import Sequence

from scenarios.contacts import SurfaceContact
from scenarios.limits import ContactLimits

from .base import Family
from .cop import CentreOfPressure
from .friction import FrictionPyramid, NormalForce
from .ramp import ramp_families
from .registry import LoweringContext, lowers
from .yaw import YawMoment


@lowers(ContactLimits, rank=0)
def contact_families(items: Sequence[ContactLimits], context: LoweringContext) -> list[Family]:
    """One set of contact rows per item (a stack normally holds one)."""
    soles = [
        (i, b)
        for i, b in enumerate(context.blocks)
        if not b.corners and isinstance(b.contact, SurfaceContact)
    ]
    out: list[Family] = []
    for c in items:
        if c.friction or c.unilateral:
            out.append(
                FrictionPyramid(
                    context.blocks, facets=c.facets, friction=c.friction, unilateral=c.unilateral
                )
            )
        if c.unilateral and any(b.contact.dim == 1 for b in context.blocks):
            out.append(NormalForce(context.blocks))
        if c.cop and soles:
            out.append(CentreOfPressure(soles, scale=c.cop_scale))
        if c.torsion and soles:
            out.append(YawMoment(soles, scale=c.cop_scale, facets=c.facets))
    if items:
        out += ramp_families(context.blocks)
    return out
