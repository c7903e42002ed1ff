"""``{pysph-registry}`` directive: the table of registered components, read at build time.

The table comes from :mod:`pysph_lite.registry`, i.e. from the entry points of
the installed distributions, so a docs build in an environment with plugins
installed lists them with the distribution they came from.
"""

from __future__ import annotations

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

COLUMNS = (("name", 15), ("class", 30), ("distribution", 15), ("summary", 40))


def _summary(cls: type) -> str:
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    return " ".join(doc.split()).replace("``", "")


def _cell(text: str, literal: bool = False) -> nodes.entry:
    para = nodes.paragraph()
    para += nodes.literal(text=text) if literal else nodes.Text(text)
    entry = nodes.entry()
    entry += para
    return entry


def _table(rows: list[tuple[str, str, str, str]]) -> nodes.table:
    table = nodes.table()
    group = nodes.tgroup(cols=len(COLUMNS))
    table += group
    for _, width in COLUMNS:
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    row = nodes.row()
    for title, _ in COLUMNS:
        row += _cell(title)
    head += row
    group += head
    body = nodes.tbody()
    for name, value, dist, summary in rows:
        row = nodes.row()
        row += _cell(name, literal=True)
        row += _cell(value, literal=True)
        row += _cell(dist)
        row += _cell(summary)
        body += row
    group += body
    return table


class RegistryTable(SphinxDirective):
    """Every registry group as a table: name, class, distribution, first docstring paragraph."""

    def run(self) -> list[nodes.Node]:
        from pysph_lite import registry

        registry.refresh()
        out: list[nodes.Node] = []
        for group in registry.GROUPS:
            out.append(nodes.rubric(text=f"{registry.PREFIX}{group}"))
            entries = registry.entries(group)
            if not entries:
                out.append(nodes.paragraph(text="(none registered)"))
                continue
            out.append(_table([(e.name, e.value, e.distribution, _summary(e.cls) or "-")
                               for e in entries]))
        return out


def setup(app: Sphinx) -> dict[str, object]:
    app.add_directive("pysph-registry", RegistryTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
