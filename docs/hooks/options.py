"""Griffe extensions for the API page. A config field written ``name: T = option(DEFAULT, HELP)``
(``groundwork.options.option``) shows its default, as a plain dataclass field would, in the
class's signature and beside the attribute, instead of the ``option(...)`` call."""
from __future__ import annotations

import re
from typing import Any

import griffe


class OptionDefaults(griffe.Extension):
    def on_attribute_instance(self, *, attr: griffe.Attribute, **kwargs: Any) -> None:
        value = attr.value
        if not (isinstance(value, griffe.ExprCall) and str(value.function).split(".")[-1] == "option"):
            return
        positional = [a for a in value.arguments if not isinstance(a, griffe.ExprKeyword)]
        factory = next((a.value for a in value.arguments if isinstance(a, griffe.ExprKeyword) and a.name == "factory"),
                       None)
        if positional:
            attr.value = positional[0]
        elif factory is not None:
            attr.value = griffe.ExprCall(function=factory, arguments=[])


#: a Sphinx role in a docstring: :func:`name`, :class:`~pkg.mod.Name`, ...
ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|exc|obj|const):`(~?)([\w.]+)`")


def _autoref(match: re.Match) -> str:
    short, path = match.group(1), match.group(2)
    text = path.rsplit(".", 1)[-1] if short else path
    # an optional cross-reference: a link where autorefs knows the target, plain code elsewhere
    return f'<autoref identifier="{path}" optional><code>{text}</code></autoref>'


class SphinxRoles(griffe.Extension):
    """Docstrings' Sphinx roles (``:func:`x```) as cross-references, not literal text."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = ROLE.sub(_autoref, obj.docstring.value)
