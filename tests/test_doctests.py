"""The ``>>>`` examples of the public docstrings run (doctest), as the API reference shows
them."""

import doctest
import importlib

import pytest

MODULES = ["polyfem.assembly.operators", "polyfem.mesh.mesh", "polyfem.elements.base", "polyfem.geometry.geodesics",
           "polyfem.cases.schema", "polyfem.cases.problem_types.base", "polyfem.mesh.generate.polyhedral"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE |
                             doctest.IGNORE_EXCEPTION_DETAIL)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0
