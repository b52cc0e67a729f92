"""rotmath's docstring examples run as tests, and every public function of rotmath has one.

The examples print rounded values (``np.round(...) + 0.0`` and ``.tolist()``), so that they read the
same under numpy 1.26 and 2.x and no -0.0 appears.
"""

import doctest
import importlib
import inspect
import pkgutil

import pytest

from rotation_doctor import rotmath

MODULES = sorted(info.name for info in pkgutil.iter_modules(rotmath.__path__))


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_in_rotmath_docstrings_give_what_they_show(name):
    module = importlib.import_module(f"{rotmath.__name__}.{name}")
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)  # prints what failed
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in rotmath.{name} failed"


def test_every_public_function_of_rotmath_shows_an_example():
    functions = {name: getattr(rotmath, name) for name in rotmath.__all__}
    functions = {name: f for name, f in functions.items() if inspect.isfunction(f)}
    assert len(functions) > 40
    without = sorted(name for name, function in functions.items() if ">>>" not in (function.__doc__ or ""))
    assert without == []
