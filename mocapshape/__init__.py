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

Library: read, write, distance, align, blend, close, distance_matrix, with Metric, Motion, Skeleton and the
result types PairResult, Alignment, Closure, DistanceMatrix; feet: detect_contacts (Contacts),
measure_feet (FootQuality), landmarks (Landmark, read_landmarks) and transitions (Transition, WeightCurve) for
blend. Errors subclass MocapshapeError (and the builtin they
resemble). See README.md for the command line.
"""

from .batch import DistanceMatrix, distance_matrix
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
from .operations.blending import Transition, WeightCurve, blend, blend_series
from .operations.closing import Closure, close
from .operations.comparison import PairResult, distance
from .version import __version__

read = read_bvh
write = write_bvh

__all__ = [
    "Alignment",
    "ArgumentError",
    "BvhSyntaxError",
    "Closure",
    "Contacts",
    "DistanceMatrix",
    "FootQuality",
    "InputNotFoundError",
    "Landmark",
    "Metric",
    "MocapshapeError",
    "Motion",
    "MotionDataError",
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
    "detect_contacts",
    "distance",
    "distance_matrix",
    "measure_feet",
    "read",
    "read_bvh",
    "read_landmarks",
    "write",
    "write_bvh",
]
