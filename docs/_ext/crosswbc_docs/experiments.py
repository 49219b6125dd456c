from sphinx.util.docutils import SphinxDirective


class ExperimentsDirective(SphinxDirective):
    def run(self):
        return []


class GalleryDirective(SphinxDirective):
    def run(self):
        return []
