"""crosswbc's Sphinx extension: pages generated from the code, and the checks that fail the
build when the documentation drifts from it.

* ``{crosswbc-api} MODULE`` — the API reference of a module (:mod:`.api`);
* ``{crosswbc-theory}`` — the theory-to-code table (:mod:`.theory`, :mod:`.theory_page`);
* ``{crosswbc-experiments}`` — the dissertation's figures and the library scenarios that
  reproduce them (:mod:`.experiments`);
* ``{crosswbc-gallery}`` — the gallery's pictures, where ``docs/gallery.py`` made them;
* inline code naming a file or a name of the project must name one that exists
  (:mod:`.literals`);
* every page is in a toctree and every module of ``compare`` in the API reference or
  declared internal (:mod:`.coverage`).
"""

from __future__ import annotations

from sphinx.application import Sphinx

from . import api, coverage, docstrings, experiments, literals, resolve, theory_page


def setup(app: Sphinx) -> dict:
    app.add_directive("crosswbc-api", api.ApiDirective)
    app.add_directive("crosswbc-theory", theory_page.TheoryDirective)
    app.add_directive("crosswbc-experiments", experiments.ExperimentsDirective)
    app.add_directive("crosswbc-gallery", experiments.GalleryDirective)
    app.add_directive("crosswbc-agreement", experiments.AgreementDirective)
    app.connect("doctree-read", literals.check_literals)
    app.connect("env-check-consistency", coverage.check_toctrees)
    app.connect("env-check-consistency", coverage.check_api_modules)
    app.connect("autodoc-process-signature", _dataclass_defaults)
    app.connect("missing-reference", resolve.missing_reference)
    # Before napoleon (priority 500) reads the docstrings.
    app.connect("autodoc-process-docstring", docstrings.escape_math, priority=400)
    app.connect("autodoc-process-docstring", docstrings.no_property_type, priority=400)
    app.connect("autodoc-process-docstring", docstrings.note_described_properties, priority=400)
    app.connect("autodoc-skip-member", docstrings.skip_described)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}


def _dataclass_defaults(app, what, name, obj, options, signature, return_annotation):
    """A dataclass field's ``default_factory`` shows as ``<factory>``, which is no Python
    expression (the signature would not parse): show ``...`` instead."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None
