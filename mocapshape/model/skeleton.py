"""The joint tree of a BVH file: names, parents, rest offsets, channel layout and End Sites.

Conventions
- Joints are numbered in the file's depth-first order; ``parents[j] == -1`` marks a root (a file may have several).
- Offsets are in the file's length unit, in the parent's frame.
- ``channels[j]`` lists joint j's channels as in its CHANNELS line, canonical spelling (``"Xposition"``,
  ``"Zrotation"``, ...). Channel values of all joints, in joint order, form one frame row of the MOTION block.
- Position channels replace the joint's OFFSET (Blender, bvhio, pybvh); an axis the joint does not list is 0.

Public names: Skeleton, EndSite, POSITION_CHANNELS, ROTATION_CHANNELS, name_problem.
"""

import unicodedata
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import ArgumentError

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


def name_problem(name: object, *, words: bool = True) -> str | None:
    """Why ``name`` cannot be a joint name written to BVH and read back as itself, or None: it is empty or not
    text, holds a brace or a NUL, or whitespace other than single spaces between words (the reader joins a name's
    words with one space). With ``words=False`` (a name that a joint map gives) also any whitespace and any
    control or format character: a new name is one plain word."""
    if not isinstance(name, str) or not name:
        return "a joint name must be non-empty text"
    if "{" in name or "}" in name:
        return "braces end a BVH joint's name"
    if not words and any(c.isspace() for c in name):
        return "whitespace would split the name into words"
    if "\x00" in name or (not words and any(unicodedata.category(c) in ("Cc", "Cf") for c in name)):
        return "control characters cannot be written in a BVH joint's name"
    if " ".join(name.split()) != name:
        return "only single spaces between words read back in a BVH joint's name"
    return None


@dataclass(frozen=True)
class EndSite:
    """A leaf point: ``offset`` (3,) from joint ``parent`` in that joint's frame."""

    parent: int
    offset: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint forest with its channel layout.

    Attributes
    ----------
    joint_names : tuple of str, (joints,)
    parents : ndarray of int, shape (joints,); -1 for a root
    offsets : ndarray, shape (joints, 3)
    channels : tuple of tuple of str, (joints,)
    end_sites : tuple of EndSite
    """

    joint_names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    end_sites: tuple[EndSite, ...] = field(default=())

    def __post_init__(self):
        parents = np.asarray(self.parents, dtype=np.int64)
        offsets = np.asarray(self.offsets, dtype=float).reshape(len(self.joint_names), 3)
        if parents.shape != (len(self.joint_names),) or len(self.channels) != len(self.joint_names):
            raise ArgumentError("joint_names, parents, offsets and channels must have one entry per joint")
        if np.any(parents >= np.arange(len(parents))):
            raise ArgumentError("every joint's parent must come before it (depth-first order)")
        parents.setflags(write=False)
        offsets.setflags(write=False)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)

    @property
    def joint_count(self) -> int:
        return len(self.joint_names)

    @cached_property
    def channel_count(self) -> int:
        return sum(len(channels) for channels in self.channels)

    @cached_property
    def channel_starts(self) -> np.ndarray:
        """Column of each joint's first channel in a frame row, shape (joints,)."""
        return np.concatenate(([0], np.cumsum([len(c) for c in self.channels])[:-1])).astype(np.int64)

    @cached_property
    def rotation_joints(self) -> np.ndarray:
        """Indices of the joints with at least one rotation channel."""
        return np.array([j for j, c in enumerate(self.channels) if any(n in ROTATION_CHANNELS for n in c)], int)

    @cached_property
    def position_joints(self) -> np.ndarray:
        """Indices of the joints with at least one position channel."""
        return np.array([j for j, c in enumerate(self.channels) if any(n in POSITION_CHANNELS for n in c)], int)

    def rotation_order(self, joint: int) -> str:
        """The joint's rotation axes in channel order, e.g. ``"ZXY"`` (may be shorter than 3)."""
        return "".join(name[0] for name in self.channels[joint] if name in ROTATION_CHANNELS)

    def index(self, name: str) -> int:
        """Index of the joint called ``name``; KeyError if there is none."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}") from None

    def children(self, joint: int) -> list[int]:
        """Indices of the joints whose parent is ``joint``, in file order."""
        return [int(j) for j in np.flatnonzero(self.parents == joint)]

    def first_difference(self, other: "Skeleton") -> str | None:
        """Describe the first way ``other`` differs in joint names or tree; None if they share them."""
        if self.joint_count != other.joint_count:
            return f"{self.joint_count} joints against {other.joint_count}"
        for j, (a, b) in enumerate(zip(self.joint_names, other.joint_names)):
            if a != b:
                return f"joint {j} is {a!r} in one and {b!r} in the other"
            if self.parents[j] != other.parents[j]:
                return f"joint {a!r} has different parents"
        for kind in ("rotation_joints", "position_joints"):
            mine, theirs = getattr(self, kind), getattr(other, kind)
            if mine.shape != theirs.shape or np.any(mine != theirs):
                which = set(mine.tolist()) ^ set(theirs.tolist())
                name = self.joint_names[min(which)] if which else "?"
                return f"joint {name!r} has {kind.split('_')[0]} channels in one and not in the other"
        return None

    def characteristic_length(self) -> float:
        """Largest distance between two points (joints and End Sites) of the rest pose, in file units."""
        points = self.rest_points()
        if len(points) < 2:
            return 1.0
        span = np.max(np.linalg.norm(points[:, None, :] - points[None, :, :], axis=-1))
        return float(span) if span > 0 else 1.0

    def rest_points(self) -> np.ndarray:
        """World positions (joints + end sites, 3) of the rest pose: offsets only, no rotation."""
        joint_positions = np.zeros((self.joint_count, 3))
        for j in range(self.joint_count):
            parent = self.parents[j]
            joint_positions[j] = self.offsets[j] + (joint_positions[parent] if parent >= 0 else 0.0)
        ends = [joint_positions[e.parent] + np.asarray(e.offset) for e in self.end_sites]
        return np.vstack([joint_positions] + ends) if ends else joint_positions

    @cached_property
    def point_parents(self) -> np.ndarray:
        """Parent joint of every point (joints, then End Sites), shape (points,); -1 for a root."""
        return np.concatenate([self.parents, np.array([e.parent for e in self.end_sites], dtype=np.int64)])

    @cached_property
    def point_offsets(self) -> np.ndarray:
        """Rest offset of every point from its parent (joints, then End Sites), shape (points, 3), file units."""
        ends = np.array([e.offset for e in self.end_sites], dtype=float).reshape(-1, 3)
        return np.vstack([self.offsets, ends])

    def leaves(self) -> np.ndarray:
        """Points (joints or End Sites) that are no point's parent, as point indices."""
        has_child = np.zeros(len(self.point_parents), bool)
        has_child[self.point_parents[self.point_parents >= 0]] = True
        return np.flatnonzero(~has_child)

    def path_length(self, a: int, b: int) -> float:
        """Sum of rest offset lengths on the tree path between points a and b (file units)."""

        def chain(point):
            out = []
            while point >= 0:
                out.append(int(point))
                point = self.point_parents[point]
            return out

        first, second = chain(a), chain(b)
        shared = set(first) & set(second)
        lengths = np.linalg.norm(self.point_offsets, axis=1)
        return float(sum(lengths[p] for p in first + second if p not in shared))

    @cached_property
    def point_names(self) -> tuple[str, ...]:
        """Names of the joints, then of the End Sites (``"<parent> End Site"``)."""
        ends = tuple(f"{self.joint_names[e.parent]} End Site" for e in self.end_sites)
        return self.joint_names + ends
