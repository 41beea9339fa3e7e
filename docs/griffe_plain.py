"""Griffe extension of the dray docs: the code's plain docstrings read well as Markdown.

dray's docstrings are plain text with reStructuredText habits (pvlib style):
``text::`` before an indented literal block and Sphinx roles such as
``:class:`Route```.  mkdocstrings renders docstrings as Markdown
(``docstring_style: none``), so this extension, for display only:

* turns a paragraph ending in ``::`` into one ending in ``:`` (the indented
  block after it is a code block in Markdown as well);
* turns ``:class:`X``` / ``:func:`X``` / ``:mod:`X``` ... into ``X`` code;
* escapes a ``*`` between two words (``k1*psi``: a product, not emphasis),
  outside code;
* points references to the team's design notes (``../shared/design/*.md``,
  not shipped) to this documentation's model pages.

The source code is not changed.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|obj|data|exc|const):`~?([^`]+)`")
_LITERAL = re.compile(r"(?m)(\S)::[ \t]*$")
_BARE_LITERAL = re.compile(r"(?m)^[ \t]*::[ \t]*$")
_SHARED = re.compile(r"`{0,2}\.\./shared/design/(\w+)\.md`{0,2}")
_PRODUCT = re.compile(r"(?<=[\w)\]])\*(?=[\w(\[])")
_CODE_SPAN = re.compile(r"(`+)(?:.+?)\1")


def _escape_products(text: str) -> str:
    out, in_fence = [], False
    for line in text.split("\n"):
        if line.lstrip().startswith(("```", "~~~")):
            in_fence = not in_fence
        if in_fence or line.startswith(("    ", "\t")):  # code: leave as it is
            out.append(line)
            continue
        pos, parts = 0, []
        for m in _CODE_SPAN.finditer(line):
            parts.append(_PRODUCT.sub(r"\\*", line[pos:m.start()]))
            parts.append(m.group(0))
            pos = m.end()
        parts.append(_PRODUCT.sub(r"\\*", line[pos:]))
        out.append("".join(parts))
    return "\n".join(out)


def plain_to_markdown(text: str) -> str:
    text = _ROLE.sub(lambda m: f"`{m.group(1)}`", text)
    text = _escape_products(text)
    text = _BARE_LITERAL.sub("", text)
    text = _LITERAL.sub(r"\1:", text)
    return _SHARED.sub(lambda m: f"the {m.group(1)} specification (The model pages of this "
                                 "documentation)", text)


class PlainDocstrings(griffe.Extension):
    """Rewrite each object's docstring for Markdown display once the package is loaded."""

    def on_object(self, *, obj, **kwargs) -> None:  # noqa: ARG002
        doc = getattr(obj, "docstring", None)
        if doc is not None and doc.value:
            doc.value = plain_to_markdown(doc.value)
