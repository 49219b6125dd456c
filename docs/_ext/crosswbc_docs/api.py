"""The API reference: one page per package, generated from the code at build time.

The public names of a package are its ``__all__`` (``scenarios``, ``analytic``, ``hqp``); a
package without one (``compare``) lists the modules whose public names (those not starting
with ``_``) are its API. Each public name is documented with autodoc; a public name, or a
public method or property a public class defines, without a docstring is a build warning
(an error with ``-W``).
"""

from __future__ import annotations

import functools
import importlib
import inspect
import re
from collections.abc import Iterator
from types import ModuleType

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)


def public_names(module: ModuleType) -> list[str]:
    """``__all__``, or the public classes and functions defined in the module itself."""
    names = getattr(module, "__all__", None)
    if names is not None:
        return list(names)
    return [
        name
        for name, obj in vars(module).items()
        if not name.startswith("_")
        and (inspect.isclass(obj) or inspect.isfunction(obj))
        and getattr(obj, "__module__", None) == module.__name__
    ]


def _members(cls: type) -> Iterator[tuple[str, object]]:
    """The public methods and properties ``cls`` defines itself (not inherited, not
    dataclass-generated)."""
    for name, obj in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(obj, staticmethod | classmethod):
            obj = obj.__func__
        if inspect.isfunction(obj) or isinstance(obj, property | functools.cached_property):
            yield name, obj


def undocumented(qualified: str, obj: object) -> list[str]:
    """The dotted names of ``obj`` and its public members that have no docstring."""
    out = []
    if not _own_doc(obj):
        out.append(qualified)
    if inspect.isclass(obj):
        described = described_attributes(obj)
        for name, member in _members(obj):
            if name not in described and not _member_doc(obj, name, member):
                out.append(f"{qualified}.{name}")
    return out


_ATTRIBUTE = re.compile(r"^\s+(\w+)(?: \(.*\))?:")


def described_attributes(cls: type) -> set[str]:
    """The names the ``Attributes:`` sections of ``cls`` and its bases describe."""
    out: set[str] = set()
    for owner in cls.__mro__:
        inside = False
        for line in (inspect.cleandoc(vars(owner).get("__doc__") or "")).splitlines():
            if line.strip() == "Attributes:":
                inside = True
            elif inside and line.strip() and not line.startswith(" "):
                inside = False
            elif inside and (match := _ATTRIBUTE.match(line)):
                out.add(match.group(1))
    return out


def _member_doc(cls: type, name: str, member: object) -> str:
    """A member's docstring, or that of the member it overrides (autodoc shows it)."""
    for owner in cls.__mro__:
        value = vars(owner).get(name)
        if value is None:
            continue
        fn = value.fget if isinstance(value, property) else getattr(value, "func", value)
        doc = getattr(fn, "__doc__", None) or getattr(value, "__doc__", None)
        if doc and doc.strip() and not isinstance(value, type):
            return doc
    return ""


def _own_doc(obj: object) -> bool:
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if inspect.isclass(obj) and doc and _is_generated_dataclass_doc(obj, doc):
        return False
    return bool(doc and doc.strip())


def _is_generated_dataclass_doc(cls: type, doc: str) -> bool:
    """dataclasses writes ``Name(field: type, …)`` as the docstring of a class without one."""
    return doc.startswith(f"{cls.__name__}(")


def _directive(obj: object) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if callable(obj):
        return "autofunction"
    return "autodata"


class ApiDirective(SphinxDirective):
    """``{crosswbc-api} MODULE``: autodoc for every public name of the module (its
    ``__all__``, or the public classes and functions it defines), and a warning for each one
    without a docstring."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        target = self.arguments[0]
        module = importlib.import_module(target)
        names = public_names(module)
        if not names:
            logger.warning(f"{target} has no public names", location=self.get_location())
        documented = documented_names()
        lines = ["```{eval-rst}"]
        for name in names:
            obj = getattr(module, name)
            first = documented.get(_real(obj, f"{target}.{name}"), f"{target}.{name}")
            if first != f"{target}.{name}":
                lines += _alias(target, name, obj, first)
                continue
            for missing in undocumented(f"{target}.{name}", obj):
                logger.warning(
                    f"public name {missing} has no docstring", location=self.get_location()
                )
            lines += [f".. {_directive(obj)}:: {target}.{name}", ""]
        lines += ["```", ""]
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="<crosswbc-api>"), 0, container)
        return container.children


# The modules the API reference documents (docs/api/*.md): the packages' ``__all__`` and the
# modules of compare, which has none.
API_MODULES = (
    "scenarios",
    "analytic",
    "hqp",
    "compare.controllers",
    "compare.harness",
    "compare.claims",
    "compare.metrics",
    "compare.centroidal",
    "compare.outputs",
    "compare.report",
    "compare.keyframes",
    "compare.timeline",
    "compare.behavior",
    "compare.plots",
    "compare.timing",
    "compare.bench",
    "compare.backend_bench",
    "compare.yardstick",
    "compare.cli",
    "compare.sweep",
)


def documented_names() -> dict[str, str]:
    """Where each documented object is defined (``scenarios.stack.Stack``) → the name it is
    documented under (``scenarios.Stack``); methods and properties with a docstring too."""
    out: dict[str, str] = {}
    for target in API_MODULES:
        module = importlib.import_module(target)
        for name in public_names(module):
            obj = getattr(module, name)
            real = _real(obj, f"{target}.{name}")
            out.setdefault(real, f"{target}.{name}")
            if inspect.isclass(obj):
                for member, value in _members(obj):
                    if _member_doc(obj, member, value):
                        out.setdefault(f"{real}.{member}", f"{target}.{name}.{member}")
    return out


def _real(obj: object, fallback: str) -> str:
    module, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qual}" if isinstance(module, str) and isinstance(qual, str) else fallback


def _alias(target: str, name: str, obj: object, first: str) -> list[str]:
    """A re-exported name: a short entry pointing at where it is documented."""
    if inspect.isclass(obj):
        kind = "exception" if issubclass(obj, BaseException) else "class"
    else:
        kind = "function"
    return [
        f".. py:{kind}:: {name}",
        f"   :module: {target}",
        "   :no-index:",
        "",
        f"   The same {'function' if kind == 'function' else 'class'} as :py:obj:`{first}`,"
        " re-exported here.",
        "",
    ]
