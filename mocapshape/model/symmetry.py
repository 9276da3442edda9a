"""Left and right from the skeleton's tree: which joints mirror each other, which side each is on, and the body's
lateral direction (the normal of its sagittal plane).

Partners (:func:`mirror_partners`) come from the tree's symmetry, names only breaking ties:

- two subtrees are *mirror images* when they hang from the same parent, or from partner parents, their bones have
  the same lengths (within ``LENGTH_TOLERANCE`` of the longer bone, or ``SHORT_BONE_TOLERANCE`` of the skeleton's
  size for short bones such as fingers: CMU's differ by 15 %, SFU's wrist ends by 27 %), and their
  children (End Sites included) pair off as mirror images again; a joint on the middle is its own partner, its
  children pairing off among themselves or staying on the middle. Bone *lengths*, not offset vectors, are compared,
  because many rigs (Bandai-Namco, some Maya exports) give each side its own bone axes, so that the rest pose (every
  rotation zero) is not a symmetric posture even where the body is;
- where the tree allows several pairings (zero-length hip joints, a hand's fingers, a chain that could stay on the
  middle or pair with a twin), the one chosen agrees with the most explicit ``pairs``, then with the most name
  pairs (:func:`name_partners`: Left/Right words, L/R or l/r prefixes and suffixes with or without a separator), then
  pairs the most joints, then keeps file order.

Sides (:func:`joint_sides`) are the one rule for "left" and "right" (mirroring and foot contacts use it): of two
partners, the one whose name turns into the other's by a left-to-right pattern is left; a joint without a partner is
left or right when its own name says so by a whole word or a separated letter (``Left``, ``_l``, ``L_``, ``.l``).

Lateral direction (:func:`lateral_direction`): the principal direction of the rest-pose position differences of
partners when the rest pose is mirror-symmetric about the plane normal to it (every partner offset the reflection of
its partner's, every middle bone in the plane, to ``REST_TOLERANCE`` of the summed bone lengths) and that direction
is nearer horizontal than vertical in the world; otherwise the horizontal world axis along which partners lie apart
most on average over the frames. Never the walking direction.

Public names: name_partners, mirror_partners, joint_sides, lateral_direction, LENGTH_TOLERANCE, SHORT_BONE_TOLERANCE,
REST_TOLERANCE.
"""

import itertools
import re
from collections.abc import Mapping

import numpy as np

from ..errors import MotionDataError
from .motion import Motion
from .skeleton import Skeleton

LENGTH_TOLERANCE = 0.1  # of the longer bone: left and right legs and arms of real captures differ by up to 5 %
SHORT_BONE_TOLERANCE = 0.03  # of the skeleton's size: short bones (fingers, wrist ends) differ by up to 1.5 %
REST_TOLERANCE = 0.1  # of the summed bone lengths (CMU rest poses: 0.04-0.06; Bandai-Namco's, no posture: 0.3-0.5)
_SEPARATORS = r"[_.\-: ]"

# (pattern on the left name, replacement giving the right name); tried in order, the first that applies wins
_LEFT_TO_RIGHT = (
    ("Left", "Right"),
    ("left", "right"),
    ("LEFT", "RIGHT"),
    (r"^L(?=.)", "R"),  # LHipJoint, L_Hip, L.hip
    (r"^l(?=.)", "r"),  # lHip, l_hip, lhand
    (rf"(?<={_SEPARATORS})L(?={_SEPARATORS})", "R"),  # Hip_L_end
    (rf"(?<={_SEPARATORS})l(?={_SEPARATORS})", "r"),
    (r"(?<=.)L$", "R"),  # Hip.L, Hip_L, HipL
    (r"(?<=.)l$", "r"),  # hip_l, hip.l
)
_RIGHT_TO_LEFT = (
    ("Right", "Left"),
    ("right", "left"),
    ("RIGHT", "LEFT"),
    (r"^R(?=.)", "L"),
    (r"^r(?=.)", "l"),
    (rf"(?<={_SEPARATORS})R(?={_SEPARATORS})", "L"),
    (rf"(?<={_SEPARATORS})r(?={_SEPARATORS})", "l"),
    (r"(?<=.)R$", "L"),
    (r"(?<=.)r$", "l"),
)
# a joint alone says its side only by a whole word or a letter set off by a separator
_ALONE = (
    ("left", re.compile(rf"left|(^|{_SEPARATORS})l({_SEPARATORS}|$)", re.IGNORECASE)),
    ("right", re.compile(rf"right|(^|{_SEPARATORS})r({_SEPARATORS}|$)", re.IGNORECASE)),
)


def _other_side(name: str) -> list[tuple[str, str]]:
    """Names the pattern table turns ``name`` into, with the side ``name`` is on ("left" or "right")."""
    out = []
    for table, side in ((_LEFT_TO_RIGHT, "left"), (_RIGHT_TO_LEFT, "right")):
        for pattern, replacement in table:
            other = re.sub(pattern, replacement, name, count=1)
            if other != name:
                out.append((other, side))
    return out


def _given_pairs(skeleton: Skeleton, pairs: Mapping[str, str] | None) -> dict[int, int]:
    """Explicit pairs as joint indices, both ways round; unknown names raise :class:`MotionDataError`."""
    index = {n: k for k, n in enumerate(skeleton.joint_names)}
    given: dict[int, int] = {}
    for a, b in (pairs or {}).items():
        for name in (a, b):
            if name not in index:
                raise MotionDataError(f"mirror map: no joint named {name!r}")
        given[index[a]], given[index[b]] = index[b], index[a]
    return given


def name_partners(skeleton: Skeleton, pairs: Mapping[str, str] | None = None) -> np.ndarray:
    """Each joint's partner by name alone, shape (joints,): from ``pairs`` (name to name, either way round), then
    the first name pattern that turns it into another joint's name; -1 where the names say nothing."""
    names = skeleton.joint_names
    index = {n: k for k, n in enumerate(names)}
    partner = np.full(skeleton.joint_count, -1)
    given = _given_pairs(skeleton, pairs)
    for k, name in enumerate(names):
        if k in given:
            partner[k] = given[k]
            continue
        for other, _ in _other_side(name):
            if other in index:
                partner[k] = index[other]
                break
    return partner


class _Search:
    """The best mirror pairing of a skeleton's subtrees (see the module docstring), memoized per pair."""

    def __init__(self, skeleton: Skeleton, named: np.ndarray, given: dict[int, int]):
        self.skeleton = skeleton
        self.named, self.given = named, given
        self.lengths = np.linalg.norm(skeleton.offsets, axis=1)
        self.floor = SHORT_BONE_TOLERANCE * skeleton.characteristic_length()
        self.children = [skeleton.children(j) for j in range(skeleton.joint_count)]
        self.ends: list[list[float]] = [[] for _ in range(skeleton.joint_count)]
        for end in skeleton.end_sites:
            self.ends[end.parent].append(float(np.linalg.norm(end.offset)))
        self.memo: dict[tuple[int, int], tuple[tuple[int, int, int], dict[int, int]] | None] = {}

    def same_length(self, a: float, b: float) -> bool:
        return abs(a - b) <= max(LENGTH_TOLERANCE * max(a, b), self.floor)

    def score(self, a: int, b: int) -> tuple[int, int, int]:
        """What pairing a with b (b == a: the middle) agrees with: explicit pairs, name pairs, joints paired."""
        explicit = (1 if self.given[a] == b else -1) if a in self.given else 0
        named = (1 if self.named[a] == b else -1) if self.named[a] >= 0 else 0
        return explicit, named, int(a != b)

    def match(self, a: int, b: int) -> tuple[tuple[int, int, int], dict[int, int]] | None:
        """The best pairing of the subtrees of a and b as mirror images (a == b: a on the middle), with its score
        summed over the subtrees and the partners it gives (both ways round); None when they are not."""
        key = (a, b)
        if key in self.memo:
            return self.memo[key]
        result = self._match(a, b)
        self.memo[key] = result
        return result

    def _match(self, a: int, b: int) -> tuple[tuple[int, int, int], dict[int, int]] | None:
        own = self.score(a, b)
        if a != b:
            own = tuple(2 * v for v in own)  # type: ignore[assignment]  # both joints of the pair agree
            if not self.same_length(self.lengths[a], self.lengths[b]) and self.skeleton.parents[a] >= 0:
                return None
            ends_a, ends_b = sorted(self.ends[a]), sorted(self.ends[b])
            if len(ends_a) != len(ends_b) or not all(map(self.same_length, ends_a, ends_b)):
                return None
            mine, theirs = self.children[a], self.children[b]
            if len(mine) != len(theirs):
                return None
            best = None
            for order in itertools.permutations(theirs) if len(theirs) <= 6 else [tuple(theirs)]:
                found = [self.match(c, d) for c, d in zip(mine, order)]
                if any(f is None for f in found):
                    continue
                total = tuple(map(sum, zip(own, *(f[0] for f in found if f))))
                if best is None or total > best[0]:
                    partners = {a: b, b: a}
                    for f in found:
                        partners.update(f[1])  # type: ignore[index]
                    best = (total, partners)
            return best  # type: ignore[return-value]
        return self._middle(a, own)

    def _middle(self, a: int, own: tuple[int, int, int]) -> tuple[tuple[int, int, int], dict[int, int]] | None:
        """a on the middle: its children paired off among themselves or on the middle too, the best way."""
        kids = self.children[a]

        def partitions(rest: list[int]):
            if not rest:
                yield []
                return
            first, others = rest[0], rest[1:]
            yield from ([(first, first)] + tail for tail in partitions(others))
            for k, other in enumerate(others):
                yield from ([(first, other)] + tail for tail in partitions(others[:k] + others[k + 1 :]))

        best = None
        for partition in partitions(kids) if len(kids) <= 8 else [[(c, c) for c in kids]]:
            found = [self.match(c, d) for c, d in partition]
            if any(f is None for f in found):
                continue
            total = tuple(map(sum, zip(own, *(f[0] for f in found if f))))
            if best is None or total > best[0]:
                partners = {a: a}
                for f in found:
                    partners.update(f[1])  # type: ignore[index]
                best = (total, partners)
        return best  # type: ignore[return-value]


def mirror_partners(skeleton: Skeleton, pairs: Mapping[str, str] | None = None) -> np.ndarray:
    """Each joint's left/right partner (its own index for a joint on the middle), shape (joints,), from the tree's
    symmetry with names and ``pairs`` (name to name, either way round) breaking ties (see the module docstring).

    Raises :class:`MotionDataError` when no two subtrees mirror each other, or when an explicit pair is not a
    mirror pair of the tree.
    """
    given = _given_pairs(skeleton, pairs)
    search = _Search(skeleton, name_partners(skeleton, pairs), given)
    partner = np.arange(skeleton.joint_count)
    for root in np.flatnonzero(skeleton.parents < 0):
        found = search.match(int(root), int(root))
        assert found is not None  # a joint on the middle always is, its children on the middle too
        for k, p in found[1].items():
            partner[k] = p
    wrong = [k for k, p in given.items() if partner[k] != p]
    if wrong:
        names = skeleton.joint_names
        k = wrong[0]
        raise MotionDataError(
            f"cannot mirror: {names[k]!r} and {names[given[k]]!r} are not mirror images in the tree "
            "(same depth, partner parents, bones of the same lengths)"
        )
    if np.all(partner == np.arange(len(partner))):
        raise MotionDataError(
            "cannot mirror: the skeleton has no left/right partners (no two subtrees of the tree mirror each "
            "other in structure and bone lengths)"
        )
    return partner


def joint_sides(skeleton: Skeleton, partner: np.ndarray | None = None) -> tuple[str | None, ...]:
    """Per joint "left", "right", "middle" (a joint that is its own partner and whose name says no side) or None
    (a partner whose side the names do not say), from ``partner`` (default :func:`mirror_partners`; a skeleton
    without partners has only name-given sides)."""
    if partner is None:
        try:
            partner = mirror_partners(skeleton)
        except MotionDataError:
            partner = np.arange(skeleton.joint_count)
    names = skeleton.joint_names
    sides: list[str | None] = []
    for k, name in enumerate(names):
        p = int(partner[k])
        side = None
        if p != k:
            side = next((s for other, s in _other_side(name) if other == names[p]), None)
            if side is None:  # explicit or structural pairs whose names differ otherwise: the partner may say
                theirs = next((s for other, s in _other_side(names[p]) if other == name), None)
                side = {"left": "right", "right": "left"}.get(theirs or "")
        if side is None:
            said = [s for s, pattern in _ALONE if pattern.search(name)]
            side = said[0] if len(said) == 1 else None
        if side is None and p == k:
            side = "middle"
        sides.append(side)
    return tuple(sides)


def lateral_direction(motion: Motion, partner: np.ndarray) -> np.ndarray:
    """The body's lateral direction, a unit vector (3,) in world (= rest) coordinates, its largest component
    positive (see the module docstring)."""
    skeleton = motion.skeleton
    pairs = [(k, int(p)) for k, p in enumerate(partner) if p > k]
    if not pairs:
        raise MotionDataError("cannot mirror: the skeleton has no left/right partners")
    rest = skeleton.rest_points()[: skeleton.joint_count]
    gaps = np.array([rest[a] - rest[b] for a, b in pairs])
    if np.any(np.abs(gaps) > 0):
        direction = np.linalg.svd(gaps)[2][0]
        if _rest_is_symmetric(skeleton, partner, direction) and abs(direction[motion.up_axis()]) < np.sqrt(0.5):
            return direction * np.sign(direction[np.argmax(np.abs(direction))])
    # a rest pose that is no symmetric posture: the horizontal world axis partners lie apart along in the motion
    up = motion.up_axis()
    points = motion.world_transforms()[0]
    spread = np.abs(points - points[:, partner]).mean(axis=(0, 1))
    spread[up] = -1.0
    out = np.zeros(3)
    out[int(np.argmax(spread))] = 1.0
    return out


def _rest_is_symmetric(skeleton: Skeleton, partner: np.ndarray, direction: np.ndarray) -> bool:
    """Whether reflecting every offset through the plane normal to ``direction`` gives its partner's offset (the
    root's own offset, its place in the world, excepted), to ``REST_TOLERANCE`` of the summed bone lengths."""
    reflect = np.eye(3) - 2.0 * np.outer(direction, direction)
    offsets = skeleton.offsets.copy()
    offsets[skeleton.parents < 0] = 0.0
    error = np.linalg.norm(offsets @ reflect - offsets[partner], axis=1).sum()
    total = np.linalg.norm(offsets, axis=1).sum()
    return bool(error <= REST_TOLERANCE * max(total, 1e-12))
