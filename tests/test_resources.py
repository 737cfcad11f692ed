"""Built-in rule files are found through the package (source tree and wheel alike)."""

import pytest
from afford.engine import load_rules
from afford.resources import builtin_rules


@pytest.mark.parametrize(
    "name",
    ["table1.aff", "whole_body.aff", "ontology.aff", "robots/talos.aff", "robots/armar3.aff"],
)
def test_builtin_rule_files_load(name):
    path = builtin_rules(name)
    assert path.is_file()
    if name != "ontology.aff":
        assert load_rules(path).affordances


def test_missing_builtin_names_the_file():
    with pytest.raises(FileNotFoundError, match=r"nope\.aff"):
        builtin_rules("nope.aff")
