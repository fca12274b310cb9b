"""The parameter list as a Markdown table (docs/parameters.md's, ``tools.param_docs``)."""

from __future__ import annotations

from .bindings import BY_NAME, EXCLUDED_FIELDS
from .encoding import format_value
from .table import ParamTable


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def markdown_table(table: ParamTable, *, with_exclusions: bool = False) -> str:
    """The parameter list as a Markdown table, one row per parameter in index order:
    name, default, range, unit, type, description, what a change does. With
    ``with_exclusions``, a list of the fields that are not parameters follows it."""
    lines = ["| Parameter | Default | Range | Unit | Type | Description | On change |",
             "|---|---|---|---|---|---|---|"]
    for s in table.specs:
        b = BY_NAME.get(s.name)
        default = format_value(s.default)
        if b is not None and b.kind == "enum":
            default = f"{s.default} ({b.choices[int(s.default)]})"
        rng = f"{format_value(s.min)} .. {format_value(s.max)}"
        lines.append(f"| `{s.name}` | {default} | {rng} | {_cell(s.unit) or '-'} | {s.type.name} | "
                     f"{_cell(s.description)} | {_cell(s.reset) or '-'} |")
    text = "\n".join(lines) + "\n"
    if with_exclusions:
        text += "\nNot parameters:\n\n" + "".join(
            f"- `{cls}.{fname}`: {reason}\n" for (cls, fname), reason in EXCLUDED_FIELDS.items())
    return text
