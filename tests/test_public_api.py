"""The public API of ``ncf/__init__.py``: every name it lists resolves, ``import ncf`` stays
light, and the examples of its docstring run (doctest)."""

import doctest
import subprocess
import sys

import pytest

import ncf


def test_every_public_name_resolves_to_the_object_its_module_defines():
    import importlib

    for name in ncf.__all__:
        module = importlib.import_module(ncf._EXPORTS[name])
        assert getattr(ncf, name) is getattr(module, name), name
    assert set(ncf.__all__) <= set(dir(ncf))


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = ncf.nothing


def test_import_ncf_imports_neither_torch_nor_the_library():
    code = ("import sys, ncf; "
            "print(sorted(m for m in sys.modules if m.startswith(('ncf.', 'torch'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_docstring_examples_run():
    """Shipped runs on two fresh renders, a BOP split scored, two training steps: ~10 s."""
    failed, attempted = doctest.testmod(ncf, optionflags=doctest.ELLIPSIS, verbose=False)
    assert attempted > 10 and failed == 0
