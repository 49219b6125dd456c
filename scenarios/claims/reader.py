"""Reading ``[[expect.claims]]``: each table becomes the registered kind it names, its keys
converted by the dataclass fields' annotations, with errors that name the file, the dotted
key and the expected type (:func:`parse_claims`), and checked against the robot
(:func:`check_claim_names`)."""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, fields
from typing import Any, Literal

from ..errors import ScenarioError
from .base import CLAIM_KINDS, Claim, ClaimValueError

if typing.TYPE_CHECKING:
    from ..robot import Robot


def parse_claims(
    raw: Any,
    *,
    file: str,
    tasks: Mapping[str, str],
    contacts: Sequence[str],
    objects: Sequence[str] = (),
    prefix: str = "expect.claims",
) -> tuple[Claim, ...]:
    """Validate ``[[expect.claims]]`` (a list of tables) into claims.

    Args:
        raw: The TOML value.
        file: The scenario file, for errors.
        tasks: ``{task name: task kind}`` of the scenario (claims naming a task are checked).
        contacts: The scenario's contact frames (claims listing contacts are checked).
        objects: The scenario's free world objects (claims naming an object are checked).
    """
    if not isinstance(raw, list):
        raise ScenarioError(file, prefix, "an array of tables [[expect.claims]]", raw)
    return tuple(
        _parse_claim(
            item, file=file, key=f"{prefix}[{i}]", tasks=tasks, contacts=contacts, objects=objects
        )
        for i, item in enumerate(raw)
    )


def _closest(word: object, valid: Sequence[str]) -> str:
    if not isinstance(word, str):
        return ""  # a number, list or table is no misspelt name
    close = difflib.get_close_matches(word, valid, n=3, cutoff=0.5)
    return f" (closest: {', '.join(close)})" if close else ""


def _parse_claim(
    raw: Any,
    *,
    file: str,
    key: str,
    tasks: Mapping[str, str],
    contacts: Sequence[str],
    objects: Sequence[str],
) -> Claim:
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, key, "a table { kind = ..., controllers = [...], ... }", raw)
    kinds = sorted(CLAIM_KINDS)
    kind = raw.get("kind")
    # A name is looked up only once it is a string: a list or table is unhashable.
    if not isinstance(kind, str) or kind not in CLAIM_KINDS:
        raise ScenarioError(
            file, f"{key}.kind", "a claim kind: " + ", ".join(kinds) + _closest(kind, kinds), kind
        )
    cls = CLAIM_KINDS[kind]
    hints = typing.get_type_hints(cls)
    names = [f.name for f in fields(cls)]
    for k in raw:
        if k != "kind" and k not in names:
            raise ScenarioError(
                file,
                f"{key}.{k}",
                f"one of the keys of a {kind} claim: kind, "
                + ", ".join(names)
                + _closest(k, names),
                k,
            )
    values = {}
    for f in fields(cls):
        if f.name in raw:
            values[f.name] = _convert(raw[f.name], hints[f.name], file, f"{key}.{f.name}")
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ScenarioError(
                file, f"{key}.{f.name}", _describe_type(hints[f.name]) + " (required)"
            )
    task = values.get("task")
    if task is not None:
        _check_task(cls, task, tasks, file, f"{key}.task")
    for field_name, frames in (
        ("contacts", values.get("contacts") or ()),
        ("contact", [values["contact"]] if "contact" in values else []),
    ):
        for frame in frames:
            if frame not in contacts:
                raise ScenarioError(
                    file,
                    f"{key}.{field_name}",
                    "contact frames of [[contacts]]: "
                    + ", ".join(contacts)
                    + _closest(frame, contacts),
                    frame,
                )
    obj = values.get("object")
    if obj is not None and obj not in objects:
        raise ScenarioError(
            file,
            f"{key}.object",
            "a free world object (one with a mass): "
            + (", ".join(objects) or "none")
            + _closest(obj, objects),
            obj,
        )
    try:
        return cls(**values)
    except ClaimValueError as err:
        raise ScenarioError(file, f"{key}.{err.key}", err.expected, err.got) from err


def _check_task(cls: type[Claim], task: str, tasks: Mapping[str, str], file: str, key: str) -> None:
    wanted = cls.task_kinds
    valid = sorted(n for n, k in tasks.items() if not wanted or k in wanted)
    if task not in valid:
        what = f"a task of kind {' or '.join(wanted)}" if wanted else "a task"
        raise ScenarioError(
            file,
            key,
            f"{what} of [[tasks]]: " + (", ".join(valid) or "none") + _closest(task, valid),
            task,
        )


def _describe_type(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return _describe_type(inner[0])
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return "a list of strings" if args[0] is str else "a list of numbers"
        return f"a list of {len(args)} numbers"
    return {str: "a string", bool: "true or false", float: "a number", int: "an integer"}.get(
        hint, str(hint)
    )


def _convert(value: Any, hint: Any, file: str, key: str) -> Any:
    """``value`` as the annotated type, or a ScenarioError naming the key and the type."""
    expected = _describe_type(hint)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return _convert(value, inner[0], file, key)
    ok: Any = None
    if origin is Literal:
        if value in args:
            ok = value
        else:
            expected += _closest(value, [str(a) for a in args])
    elif origin is tuple:
        if isinstance(value, list):
            item = args[0]
            if len(args) == 2 and args[1] is Ellipsis:
                items = [_scalar(v, item) for v in value]
                ok = tuple(items) if all(v is not None for v in items) else None
            elif len(value) == len(args):
                items = [_scalar(v, a) for v, a in zip(value, args, strict=True)]
                ok = tuple(items) if all(v is not None for v in items) else None
    else:
        ok = _scalar(value, hint)
    if ok is None:
        raise ScenarioError(file, key, expected, value)
    return ok


def _scalar(value: Any, kind: Any) -> Any:
    if kind is bool:
        return value if isinstance(value, bool) else None
    if isinstance(value, bool):
        return None
    if kind is float:
        return float(value) if isinstance(value, int | float) and math.isfinite(value) else None
    if kind is str:
        return value if isinstance(value, str) and value else None
    return None


def check_claim_names(claims: Sequence[Claim], robot: Robot, *, file: str) -> None:
    """Raise a ScenarioError for a claim naming a joint, frame or pose ``robot`` does not
    have."""
    for i, claim in enumerate(claims):
        key = f"expect.claims[{i}]"
        named = {
            "joint": [getattr(claim, "joint", None)],
            "joints": list(getattr(claim, "joints", None) or ()),
        }
        for field_name, joints in named.items():
            for joint in joints:
                if joint is not None and joint not in robot.joint_names:
                    raise ScenarioError(
                        file,
                        f"{key}.{field_name}",
                        f"a joint of {robot.name}" + _closest(joint, robot.joint_names),
                        joint,
                    )
        frame = getattr(claim, "frame", None)
        if frame is not None and frame not in robot.frame_names:
            raise ScenarioError(
                file,
                f"{key}.frame",
                f"a frame of {robot.name}" + _closest(frame, robot.frame_names),
                frame,
            )
        for pose in getattr(claim, "poses", ()):
            if pose not in robot.poses:
                raise ScenarioError(
                    file,
                    f"{key}.poses",
                    f"poses of {robot.name}: " + ", ".join(robot.poses),
                    pose,
                )
