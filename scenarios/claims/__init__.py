"""Claims: checkable statements a scenario makes about its runs (``[[expect.claims]]``).

A claim has a kind, names the controllers it applies to and, optionally, a time window
``[t0, t1]`` (s, scenario time; default: the whole duration the file declares). What it
expects is either a bound on a measured number (``min`` and/or ``max``) or a yes/no (a fall,
an engaged lock, an active repulsion) or a sequence (the poses a switching posture went
through). The harness measures each claim on the run the named controller drove
(:mod:`compare.claims`) and says whether it holds.

Each kind is a small frozen dataclass registered in :data:`CLAIM_KINDS` by :func:`register`
(:mod:`.base`): its fields are its TOML keys, their annotations drive the parsing
(:mod:`.reader`; the errors name the file, the dotted key such as ``expect.claims[2].max`` and
the expected type). A new kind
is one dataclass in the module of its family (:mod:`.tasks`, :mod:`.contacts`, :mod:`.body`,
:mod:`.runs`) and one measurement in :mod:`compare.claims` — no switch to edit.

A claim is *prefix-safe* when it holds on every beginning of a run it holds on (an upper
bound on a maximum, a lower bound on a minimum, "never"): a run shortened with a duration
override checks it over the part that was run. Any other claim is checked only when its
whole window was run ("not applicable" otherwise).
"""

from __future__ import annotations

from .base import CLAIM_KINDS, LIMIT_TOLERANCE, Bounded, Claim, ClaimValueError, register
from .body import (
    AngularMomentum,
    Fall,
    JointAcceleration,
    JointLimits,
    JointLock,
    JointVelocity,
    LinkDistance,
    ObstacleDistance,
    Repulsion,
    Tilt,
    TorqueUsage,
)
from .contacts import (
    ContactLoad,
    ContactPosition,
    CopUsage,
    FrictionUsage,
    ObjectDisplacement,
    TorsionUsage,
)
from .reader import check_claim_names, parse_claims
from .runs import ActionSequence, Agreement, ExpectedEqual, SolveTime, SolveTimeRatio
from .tasks import (
    MAX_SMOOTH,
    Condition,
    ConditionRatio,
    EffortDecrease,
    FullCondition,
    PoseSequence,
    TaskError,
)

__all__ = [
    "CLAIM_KINDS",
    "LIMIT_TOLERANCE",
    "MAX_SMOOTH",
    "ActionSequence",
    "Agreement",
    "AngularMomentum",
    "Bounded",
    "Claim",
    "ClaimValueError",
    "Condition",
    "ConditionRatio",
    "ContactLoad",
    "ContactPosition",
    "CopUsage",
    "EffortDecrease",
    "ExpectedEqual",
    "Fall",
    "FrictionUsage",
    "FullCondition",
    "JointAcceleration",
    "JointLimits",
    "JointLock",
    "JointVelocity",
    "LinkDistance",
    "ObjectDisplacement",
    "ObstacleDistance",
    "PoseSequence",
    "Repulsion",
    "SolveTime",
    "SolveTimeRatio",
    "TaskError",
    "Tilt",
    "TorqueUsage",
    "TorsionUsage",
    "check_claim_names",
    "parse_claims",
    "register",
]
