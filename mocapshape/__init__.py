"""mocapshape: elastic (square-root-velocity) shape analysis of BVH motions as curves on R^3 x SO(3)^n.

Library entry points: read_bvh, write_bvh, Motion, Skeleton. See README.md for the command line.
"""

from .bvh import read_bvh, write_bvh
from .errors import MocapshapeError
from .motion import Motion
from .skeleton import Skeleton

__version__ = "0.1.0"
__all__ = ["read_bvh", "write_bvh", "Motion", "Skeleton", "MocapshapeError", "__version__"]
