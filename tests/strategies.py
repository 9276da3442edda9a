"""Hypothesis strategies shared by the property tests, reaching the hard cases on purpose: rotation angles up to
and exactly pi (the antipodal branch, where log's axis sign is ambiguous) and near 0 (the small-angle series),
antipodal and equal directions, clips of 2 to a dozen frames with repeated frames, and frame times from the smallest
to the largest the bounds allow (mocapshape/limits.py)."""

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mocapshape.limits import MAX_FRAME_TIME, MIN_FRAME_TIME

# angles (radians) where the maths changes branch: the series below 1e-4, the half turn at pi
ANGLE_EDGES = (0.0, 1e-12, 1e-8, 9.9e-5, 1e-4, np.pi / 2, np.pi - 1e-6, np.pi - 1e-12, np.pi)

angles = st.one_of(st.sampled_from(ANGLE_EDGES), st.floats(0.0, np.pi))
unit_vectors = (
    arrays(np.float64, 3, elements=st.floats(-1.0, 1.0))
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: v / np.linalg.norm(v))
)
# axis times angle: |rotvec| covers [0, pi] with its ends and branch points
rotation_vectors = st.builds(lambda axis, angle: axis * angle, unit_vectors, angles)
# a pair of directions that are equal, antipodal, nearly antipodal or anything
direction_pairs = st.builds(
    lambda u, v, kind: (u, {"equal": u, "antipodal": -u, "near": -u + 1e-9 * v, "any": v}[kind]),
    unit_vectors,
    unit_vectors,
    st.sampled_from(["equal", "antipodal", "near", "any"]),
)
frame_times = st.one_of(
    st.sampled_from([MIN_FRAME_TIME, 1 / 120, 1 / 30, 1.0, MAX_FRAME_TIME]), st.floats(MIN_FRAME_TIME, MAX_FRAME_TIME)
)


def frame_lists(frames: int, max_size: int = 12):
    """Frame indices of a clip of 2 to ``max_size`` frames cut from ``frames``: in order, with repeats (holds)
    and jumps."""
    return st.lists(st.integers(0, frames - 1), min_size=2, max_size=max_size).map(sorted)
