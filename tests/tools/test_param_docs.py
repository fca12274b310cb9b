"""docs/parameters.md's generated tables match the field declarations."""

from tools import param_docs


def test_parameters_md_is_current():
    text = param_docs.DOC.read_text()
    assert param_docs.render(text) == text, "docs/parameters.md is stale: run python -m tools.param_docs"


def test_every_parameter_and_controller_table_is_documented():
    text = param_docs.DOC.read_text()
    from autopilot.control import registry
    from autopilot.params.bindings import BINDINGS

    for b in BINDINGS:
        assert f"| `{b.name}` |" in text
    for table in registry.tables():
        assert f"### `[controller.{table}]`" in text
