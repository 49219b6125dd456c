"""References in docstrings to names the API reference does not document.

A docstring may name any object of the project (``:func:`scenarios.scenario.scenario_toml```,
``:class:`Trajectory```, relative to the docstring's module or class). When Sphinx finds no
documented target, :func:`missing_reference` looks the name up in the code: an object
documented under another name (``scenarios.stack.Stack`` is ``scenarios.Stack``) gets a link
to it, an object that exists but is not documented is shown as code without a link, and a
name that exists nowhere keeps Sphinx's warning (an error with ``-W``): a renamed or removed
function breaks the build.
"""

from __future__ import annotations

import importlib
import inspect
import re
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

from .api import documented_names
from .theory import all_sites

PACKAGES = ("scenarios", "analytic", "hqp", "compare")
# Names of other libraries in annotations: never the project's (conf.py ignores them).
EXTERNAL = frozenset(
    [
        "np",
        "numpy",
        "npt",
        "mujoco",
        "pin",
        "pinocchio",
        "scipy",
        "proxsuite",
        "daqp",
        "placo",
        "collections",
        "typing",
        "types",
        "pathlib",
        "argparse",
        "logging",
        "contextlib",
        "dataclasses",
        "enum",
        "os",
    ]
)

_MISSING = object()
_SOURCE = re.compile(r"docstring of ([\w.]+)")


@cache
def lookup(dotted: str) -> Any:
    """The object named ``dotted`` (a module, then attributes), or ``_MISSING``."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        except Exception:  # a module that fails to import is not a target
            return _MISSING
        for attr in parts[i:]:
            obj = _attribute(obj, attr)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def _attribute(obj: Any, attr: str) -> Any:
    """``getattr``, or a dataclass field, or an attribute a class's methods assign
    (``self.attr = …``) or its body annotates (``attr: type``)."""
    value = getattr(obj, attr, _MISSING)
    if value is not _MISSING:
        return value
    fields = getattr(obj, "__dataclass_fields__", {})
    if attr in fields:
        return fields[attr]
    if inspect.isclass(obj):
        for cls in obj.__mro__:
            if re.search(rf"self\.{attr}\s*[:=]|^\s+{attr}\s*:", _source(cls), re.M):
                return (cls, attr)
    return _MISSING


@cache
def _source(cls: type) -> str:
    try:
        return inspect.getsource(cls)
    except (OSError, TypeError):
        return ""


@lru_cache(maxsize=4)
def _sites(root: str) -> tuple[str, ...]:
    return tuple(all_sites(Path(root), PACKAGES))


def by_suffix(target: str, root: str, context: str) -> Any:
    """The object whose dotted name ends in ``.target`` (its first part a module, class or
    function of the project), preferring the context's package when several do."""
    head, _, rest = target.partition(".")
    names = [n for n in _sites(root) if n.endswith(f".{head}") or n == head]
    package = context.split(".")[0]
    names.sort(key=lambda n: (not n.startswith(package + "."), n))
    for name in names:
        obj = lookup(f"{name}.{rest}" if rest else name)
        if obj is not _MISSING:
            return obj
    return _MISSING


def _real_name(obj: Any, fallback: str) -> str:
    module, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qual}" if isinstance(module, str) and isinstance(qual, str) else fallback


@lru_cache(maxsize=1)
def _documented() -> dict[str, str]:
    return documented_names()


def candidates(node) -> list[str]:
    """Where the target may live: as written, in the docstring's class and module (the one
    it is documented under, and the one its object is defined in), and their parents."""
    target = node["reftarget"].lstrip("~.")
    scopes = []
    mod, cls = node.get("py:module"), node.get("py:class")
    if mod and cls:
        scopes.append(f"{mod}.{cls}")
    if mod:
        scopes.append(mod)
    source = _SOURCE.search(str(node.source or ""))
    if source:
        name = source.group(1)
        obj = lookup(name)
        real = _real_name(obj, name) if obj is not _MISSING else name
        for dotted in (name, real):
            parts = dotted.split(".")
            scopes += [".".join(parts[:i]) for i in range(len(parts), 0, -1)]
    real_mod = getattr(lookup(f"{mod}.{cls}") if mod and cls else _MISSING, "__module__", None)
    if isinstance(real_mod, str):
        scopes.append(real_mod)
    out = [target]
    for scope in scopes:
        if scope and f"{scope}.{target}" not in out:
            out.append(f"{scope}.{target}")
    return out


def missing_reference(app, env, node, contnode):
    """Sphinx's ``missing-reference`` handler for the Python domain (see the module)."""
    if node.get("refdomain") != "py" or node["reftarget"].split(".")[0] in EXTERNAL:
        return None
    domain = env.domains["py"]
    names = candidates(node)
    root = str(Path(env.srcdir).parent)
    for name in names:
        obj = lookup(name)
        if obj is _MISSING and name == names[-1]:
            obj = by_suffix(names[0], root, node.get("py:module") or "")
        if obj is _MISSING:
            continue
        documented = _documented().get(_real_name(obj, name)) or _documented().get(name)
        if documented:
            ref = domain.resolve_xref(
                env, node["refdoc"], app.builder, "obj", documented, node, contnode
            )
            if ref is not None:
                return ref
        return contnode
    return None
