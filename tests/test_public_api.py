"""Every public function and method of the package has type hints and a docstring (numpydoc, with shapes)."""

import importlib
import inspect
import pkgutil

import pytest

import mocapshape
from mocapshape.batch.index import build_index


def public_modules():
    for info in pkgutil.walk_packages(mocapshape.__path__, "mocapshape."):
        if info.name.split(".")[-1].startswith("_") or info.name.split(".")[:2] == ["mocapshape", "cli"]:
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
    for name in (
        "read",
        "write",
        "distance",
        "align",
        "blend",
        "close",
        "distance_matrix",
        "Metric",
        "Motion",
        "mean",
        "modes",
        "MeanResult",
        "ModeModel",
    ):
        assert name in mocapshape.__all__ and hasattr(mocapshape, name)


def test_every_result_type_has_a_strict_to_dict_and_a_short_repr():
    import json

    from mocapshape.batch.index import build_index
    from mocapshape.feet.contacts import detect_contacts
    from mocapshape.feet.footskate import measure_feet
    from mocapshape.operations.blending import blend_with_plan, plan_blend
    from mocapshape.operations.comparison import compare_prepared, distance, prepare_pair
    from mocapshape.operations.concat import concatenate_with_seams
    from mocapshape.operations.transitions import Transition

    from conftest import FIXTURES

    walk = mocapshape.read(FIXTURES / "cmu_131_01_walk.bvh").frames(1, 200)
    hop = mocapshape.read(FIXTURES / "cmu_131_03_hop.bvh").frames(1, 200)
    pair = distance(walk, hop)
    blended = blend_with_plan(plan_blend(walk, hop), 0.5)
    closed = mocapshape.close(mocapshape.read(FIXTURES / "cmu_12_01_walk.bvh").frames(1, 200))
    results = {
        "PairResult": (pair, pair.to_dict()),
        "Alignment": (aligned := mocapshape.align(walk, hop), aligned.to_dict()),
        "Closure": (closed, closed.to_dict()),
        "BlendResult": (blended, blended.to_dict()),
        "Footplants": (blended.footplants, blended.footplants.to_dict()),
        "FootQuality": (measure_feet(walk), measure_feet(walk).to_dict()),
        "Contacts": (detect_contacts(walk), detect_contacts(walk).to_dict()),
        "BlendSeries": (series := mocapshape.blend_series(walk, hop, [0.25, 0.75]), series.to_dict()),
        "Comparison": (comparison := compare_prepared(*prepare_pair(walk, hop, None)[:2]), comparison.to_dict()),
        "ElasticResult": (comparison.forward, comparison.forward.to_dict()),
        "Concatenation": (joined := concatenate_with_seams([walk, hop]), joined.to_dict()),
        "Transition": (Transition(1.0, 0.5), Transition(1.0, 0.5).to_dict()),
        "Motion": (walk, {}),
        "DistanceMatrix": (matrix := mocapshape.distance_matrix([walk, hop, walk[:150]]), matrix.to_dict()),
        "MeanResult": (average := mocapshape.mean([walk[:120], walk[60:180], walk[40:160]]), average.to_dict()),
        "ModeModel": (model := mocapshape.modes(average), model.to_dict()),
        "Matches": (found := mocapshape.search(walk[40:110], [walk, hop], k=2), found.to_dict(warp=True)),
        "Match": (found[0], found[0].to_dict(warp=True)),
        "Cycles": (cycled := mocapshape.cycles(walk), cycled.to_dict()),
        "Neighbours": (near := mocapshape.nearest([walk, hop, walk[:150]], labels=["a", "b", "a"]), near.to_dict()),
        "LibraryIndex": (index := build_index([walk, hop]), index.to_dict()),
    }
    for name, (result, document) in results.items():
        assert isinstance(document, dict) and json.dumps(document, allow_nan=False), name
        shown = repr(result)
        assert shown.startswith(name + "(") and len(shown) < 200 and "\n" not in shown, shown
    assert pair.to_dict(["a.bvh", "b.bvh"])["files"] == ["a.bvh", "b.bvh"] and "files" not in pair.to_dict()
    assert aligned.report() == aligned.to_dict() and closed.report() == closed.to_dict()
    assert blended.footplants.report() == blended.footplants.to_dict()
    assert len(series) == 2 and series.to_dict()["blends"][1] == series[1].to_dict()["blends"][0]
    assert repr(walk).endswith("cmu_131_01_walk.bvh': 199 frames at 120 fps, 31 joints, from file frame 1)")


WALK = "data/fixtures/cmu_131_01_walk.bvh"


@pytest.mark.parametrize(
    "call",
    [
        lambda walk: mocapshape.distance(walk, walk, common_joint=True),
        lambda walk: mocapshape.align(walk, walk, landmark="contacts"),
        lambda walk: mocapshape.blend(walk, walk, 0.5, frame=10),
        lambda walk: mocapshape.distance_matrix([walk, walk[:50]], frames_range=(0, 10)),
        lambda walk: mocapshape.nearest([walk, walk[:50]], cache="x"),
        lambda walk: build_index([walk, walk[:50]], joints_map="cmu-mb"),
    ],
    ids=["distance", "align", "blend", "distance_matrix", "nearest", "build_index"],
)
def test_a_misspelt_shared_keyword_is_a_type_error_not_ignored(call):
    # the shared keyword sets (PairOptions, BlendOptions, Reading) are **kwargs: a typo must still fail loudly
    walk = mocapshape.read(WALK)[1:60]
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        call(walk)
