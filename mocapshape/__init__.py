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
result types PairResult, Alignment, Closure, DistanceMatrix. Errors subclass MocapshapeError (and the builtin they
resemble). See README.md for the command line.
"""

from .alignment import Alignment, align
from .batch import DistanceMatrix, distance_matrix
from .blending import blend, blend_series
from .bvh import read_bvh, write_bvh
from .closing import Closure, close
from .comparison import PairResult, distance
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
from .metric import Metric
from .motion import Motion
from .skeleton import Skeleton
from .version import __version__

read = read_bvh
write = write_bvh

__all__ = [
    "Alignment",
    "ArgumentError",
    "BvhSyntaxError",
    "Closure",
    "DistanceMatrix",
    "InputNotFoundError",
    "Metric",
    "MocapshapeError",
    "Motion",
    "MotionDataError",
    "NotConvergedError",
    "OutputError",
    "PairResult",
    "Skeleton",
    "SkeletonMismatchError",
    "Warp",
    "__version__",
    "align",
    "blend",
    "blend_series",
    "close",
    "distance",
    "distance_matrix",
    "read",
    "read_bvh",
    "write",
    "write_bvh",
]
