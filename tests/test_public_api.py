"""Every public function and method of the package has type hints and a docstring (numpydoc, with shapes)."""

import importlib
import inspect
import pkgutil

import pytest

import mocapshape


def public_modules():
    for info in pkgutil.walk_packages(mocapshape.__path__, "mocapshape."):
        if info.name.split(".")[-1].startswith("_") or info.name == "mocapshape.cli":
            continue  # the CLI's commands are documented by their --help
        yield importlib.import_module(info.name)


def public_callables():
    for module in public_modules():
        for name, thing in vars(module).items():
            if name.startswith("_") or getattr(thing, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(thing):
                yield f"{module.__name__}.{name}", thing
            elif inspect.isclass(thing):
                for method_name, method in vars(thing).items():
                    if inspect.isfunction(method) and not method_name.startswith("_"):
                        yield f"{module.__name__}.{name}.{method_name}", method


CALLABLES = sorted(public_callables(), key=lambda item: item[0])


def test_there_are_public_callables_to_check():
    names = [name for name, _ in CALLABLES]
    assert "mocapshape.operations.comparison.distance" in names and "mocapshape.model.metric.Metric.to_json" in names


@pytest.mark.parametrize("name, function", CALLABLES, ids=[name for name, _ in CALLABLES])
def test_public_callable_has_hints_and_a_docstring(name, function):
    assert inspect.getdoc(function), f"{name} has no docstring"
    signature = inspect.signature(function)
    unannotated = [
        p.name
        for p in signature.parameters.values()
        if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty
    ]
    assert not unannotated, f"{name}: parameters without hints: {unannotated}"
    assert signature.return_annotation is not inspect.Signature.empty, f"{name} has no return hint"


def test_the_facade_exports_the_library():
    for name in ("read", "write", "distance", "align", "blend", "close", "distance_matrix", "Metric", "Motion"):
        assert name in mocapshape.__all__ and hasattr(mocapshape, name)
