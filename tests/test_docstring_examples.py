"""The examples in ptzcal's docstrings run and print what they say (doctest)."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import ptzcal
from tests.conftest import ROOT

# the pan command's modules are tested by their own suite
_OWN_SUITE = {"ptzcal.features", "ptzcal.io.images", "ptzcal.geometry.rotation_fit", "ptzcal.synth.pair",
              "ptzcal.cli.pan", "ptzcal.cli.synth_pair", "ptzcal.__main__"}
MODULES = sorted(m.name for m in pkgutil.walk_packages(ptzcal.__path__, "ptzcal.") if m.name not in _OWN_SUITE)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # examples may name samples/...
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples failed in {name}"
