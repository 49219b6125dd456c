"""Inline code that names a file or a Python name of the project must name one that exists."""

from __future__ import annotations


def check_literals(app, doctree) -> None:
    """(placeholder, filled below)"""
