"""mocapshape: elastic (square-root-velocity) shape analysis of BVH motion capture.

A motion is a curve on a product of Lie groups and homogeneous spaces (root path in R^3, joint rotations in SO(3));
its SRV turns time warping into an L2 problem, which gives reparametrization-invariant distances, time alignment,
blends along the SRV geodesic and loop closing (Celledoni, Eslitzbichler and Schmeding, arXiv:1506.00783).

>>> import mocapshape
>>> walk = mocapshape.read("data/fixtures/cmu_131_01_walk.bvh")[1:]
>>> hop = mocapshape.read("data/fixtures/cmu_131_03_hop.bvh")[1:]
>>> result = mocapshape.distance(walk[:300], hop[:300])
>>> result.distance <= result.unaligned
True

Library: read, write, distance, align, blend, close, distance_matrix, nearest (exact k nearest neighbours by
lower bounds), with Metric, Motion, Skeleton and the result types PairResult, Alignment, Closure, DistanceMatrix,
Neighbours; long takes: cycles (Cycles) and search (Matches of Match); feet: detect_contacts (Contacts),
measure_feet (FootQuality), landmarks (Landmark, read_landmarks) and transitions (Transition, WeightCurve) for
blend; statistics of motion sets: mean (MeanResult, the elastic Karcher mean) and modes (ModeModel, tangent
PCA). Errors subclass MocapshapeError (and the builtin they resemble). See README.md for the command line.

Names are imported on first use (PEP 562), so ``import mocapshape`` and the command line's ``--help`` load no
numerical library beyond numpy until a name that needs one is used.
"""

from typing import TYPE_CHECKING

from .version import __version__

# public name -> (module, name in it); one place for the facade
_NAMES = {
    "DistanceMatrix": ("batch.matrix", "DistanceMatrix"),
    "distance_matrix": ("batch.matrix", "distance_matrix"),
    "Neighbours": ("batch.nearest", "Neighbours"),
    "nearest": ("batch.nearest", "nearest"),
    "Warp": ("elastic", "Warp"),
    "ArgumentError": ("errors", "ArgumentError"),
    "BvhSyntaxError": ("errors", "BvhSyntaxError"),
    "InputNotFoundError": ("errors", "InputNotFoundError"),
    "MocapshapeError": ("errors", "MocapshapeError"),
    "MotionDataError": ("errors", "MotionDataError"),
    "NotConvergedError": ("errors", "NotConvergedError"),
    "OutputError": ("errors", "OutputError"),
    "SkeletonMismatchError": ("errors", "SkeletonMismatchError"),
    "Contacts": ("feet.contacts", "Contacts"),
    "detect_contacts": ("feet.contacts", "detect_contacts"),
    "FootQuality": ("feet.footskate", "FootQuality"),
    "measure_feet": ("feet.footskate", "measure_feet"),
    "Landmark": ("feet.landmarks", "Landmark"),
    "read_landmarks": ("feet.landmarks", "read_landmarks"),
    "read_bvh": ("io.bvh", "read_bvh"),
    "write_bvh": ("io.bvh", "write_bvh"),
    "read": ("io.bvh", "read_bvh"),
    "write": ("io.bvh", "write_bvh"),
    "Metric": ("model.metric", "Metric"),
    "Motion": ("model.motion", "Motion"),
    "Skeleton": ("model.skeleton", "Skeleton"),
    "Alignment": ("operations.alignment", "Alignment"),
    "align": ("operations.alignment", "align"),
    "BlendResult": ("operations.blend_results", "BlendResult"),
    "BlendSeries": ("operations.blend_results", "BlendSeries"),
    "blend": ("operations.blending", "blend"),
    "blend_series": ("operations.blending", "blend_series"),
    "Transition": ("operations.transitions", "Transition"),
    "WeightCurve": ("operations.transitions", "WeightCurve"),
    "Closure": ("operations.closing", "Closure"),
    "close": ("operations.closing", "close"),
    "PairResult": ("operations.comparison", "PairResult"),
    "distance": ("operations.comparison", "distance"),
    "MeanResult": ("statistics.mean", "MeanResult"),
    "mean": ("statistics.mean", "mean"),
    "ModeModel": ("statistics.modes", "ModeModel"),
    "modes": ("statistics.modes", "modes"),
    "Cycles": ("takes.cycles", "Cycles"),
    "cycles": ("takes.cycles", "cycles"),
    "search": ("takes.engine", "search"),
    "Match": ("takes.matches", "Match"),
    "Matches": ("takes.matches", "Matches"),
}

__all__ = [
    "Alignment",
    "ArgumentError",
    "BlendResult",
    "BlendSeries",
    "BvhSyntaxError",
    "Closure",
    "Contacts",
    "Cycles",
    "DistanceMatrix",
    "FootQuality",
    "InputNotFoundError",
    "Landmark",
    "Match",
    "Matches",
    "MeanResult",
    "Metric",
    "MocapshapeError",
    "ModeModel",
    "Motion",
    "MotionDataError",
    "Neighbours",
    "NotConvergedError",
    "OutputError",
    "PairResult",
    "Skeleton",
    "SkeletonMismatchError",
    "Transition",
    "Warp",
    "WeightCurve",
    "__version__",
    "align",
    "blend",
    "blend_series",
    "close",
    "cycles",
    "detect_contacts",
    "distance",
    "distance_matrix",
    "mean",
    "measure_feet",
    "modes",
    "nearest",
    "read",
    "read_bvh",
    "read_landmarks",
    "search",
    "write",
    "write_bvh",
]


def __getattr__(name: str):
    """A facade name, imported from its module on first use."""
    if name not in _NAMES:
        raise AttributeError(f"module 'mocapshape' has no attribute {name!r}")
    from importlib import import_module

    module, attribute = _NAMES[name]
    value = getattr(import_module(f".{module}", __name__), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_NAMES))


if TYPE_CHECKING:
    from .batch.matrix import DistanceMatrix, distance_matrix
    from .batch.nearest import Neighbours, nearest
    from .elastic import Warp
    from .errors import (
        ArgumentError,
        BvhSyntaxError,
        InputNotFoundError,
        MocapshapeError,
        MotionDataError,
        NotConvergedError,
        OutputError,
        SkeletonMismatchError,
    )
    from .feet.contacts import Contacts, detect_contacts
    from .feet.footskate import FootQuality, measure_feet
    from .feet.landmarks import Landmark, read_landmarks
    from .io.bvh import read_bvh, write_bvh
    from .model.metric import Metric
    from .model.motion import Motion
    from .model.skeleton import Skeleton
    from .operations.alignment import Alignment, align
    from .operations.blend_results import BlendResult, BlendSeries
    from .operations.blending import blend, blend_series
    from .operations.closing import Closure, close
    from .operations.comparison import PairResult, distance
    from .operations.transitions import Transition, WeightCurve
    from .statistics.mean import MeanResult, mean
    from .statistics.modes import ModeModel, modes
    from .takes.cycles import Cycles, cycles
    from .takes.engine import search
    from .takes.matches import Match, Matches

    read = read_bvh
    write = write_bvh
