"""Locating robot description files installed by the ``example-robot-data`` wheel.

The wheel ships no Python module, only files under ``<site-packages>/cmeel.prefix/share/
example-robot-data/robots``. They are found from the installed distribution's file list, with
the interpreter's ``purelib`` directory as a fallback; never from a hard-coded machine path.
"""

from __future__ import annotations

import functools
import importlib.metadata
import re
import sysconfig
from pathlib import Path

from .errors import RobotFilesNotFound

_SUFFIX = Path("cmeel.prefix/share/example-robot-data/robots")


@functools.cache
def robots_dir() -> Path:
    """The ``robots`` folder of example-robot-data (holds ``g1_description``, ``talos_data``...)."""
    candidates: list[Path] = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if "robots" in parts and "example-robot-data" in parts:
                base = Path(str(dist.locate_file(f)))
                while base.name != "robots":
                    base = base.parent
                candidates.append(base)
                break
    except importlib.metadata.PackageNotFoundError:
        pass
    candidates.append(Path(sysconfig.get_paths()["purelib"]) / _SUFFIX)
    for c in candidates:
        if c.is_dir():
            return c
    raise RobotFilesNotFound(
        "example-robot-data is not installed (looked in "
        + ", ".join(str(c) for c in candidates)
        + "); run `pip install example-robot-data`"
    )


def resolve_packages(urdf_text: str, urdf_path: Path) -> str:
    """Rewrite ``package://`` mesh URIs of a URDF into absolute file paths.

    ``package://example-robot-data/...`` (also the malformed ``package:/...``) points into the
    installed share folder; any other ``package://NAME/...`` is looked up next to the URDF's
    ancestors (a ``NAME`` folder), which is how ROS workspaces lay packages out. Relative mesh
    paths (and ``file://`` URIs) become absolute, relative to the URDF's folder.
    """
    share = robots_dir().parent

    def repl(match: re.Match[str]) -> str:
        package, rest = match.group(1), match.group(2)
        if package == "example-robot-data":
            return str(share / rest)
        for parent in urdf_path.resolve().parents:
            if parent.name == package:
                return str(parent / rest)
            if (parent / package).is_dir():
                return str(parent / package / rest)
        return match.group(0)

    text = re.sub(r"package:/+([^/\"]+)/([^\"]*)", repl, urdf_text)

    def absolute(match: re.Match[str]) -> str:
        name = match.group(2).removeprefix("file://")
        if name.startswith("package:") or Path(name).is_absolute():
            return match.group(0)
        return f"{match.group(1)}{urdf_path.resolve().parent / name}{match.group(3)}"

    return re.sub(r'(<mesh\b[^>]*?filename=")([^"]+)(")', absolute, text)
