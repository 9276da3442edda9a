"""The plan of a blend: what every fraction of two motions' blend shares (docs/METHOD.md section 4).

The second motion is read through the joint correspondence into the first's layout, both motions' contacts are
found, the optimal warp of the second onto the first is found on their analysis curves (through the landmarks),
and with a free heading the second is turned and shifted onto the first (registration); both raw curves and their
SRVs are then sampled on the lambda grid of the warp path, which has a node at every frame of each.

Public names: BlendPlan, plan_blend, path_nodes, same_motion, BLEND_METRIC.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from ..elastic import Warp
from ..errors import MotionDataError
from ..feet.contacts import Contacts, detect_contacts
from ..feet.landmarks import Landmark, LandmarkSpec, landmark_parameters, residuals, resolve_landmarks
from ..geometry import so3
from ..geometry.manifold import Curve
from ..geometry.srv import srv_on_grid
from ..model.configuration import body_root
from ..model.correspondence import Matching, in_layout
from ..model.metric import Metric
from ..model.motion import Motion
from .comparison import JointMap, compare_prepared, corresponding
from .prepared import PreparedMotion, configuration_for, prepare

BLEND_METRIC = Metric(geometry="rotations")  # blends and loops interpolate joint rotations unless told otherwise


@dataclass(frozen=True, eq=False)
class BlendPlan:
    """What every fraction of a blend shares: the warp path and both raw curves on its lambda grid.

    Attributes
    ----------
    first, second : PreparedMotion
    warp : Warp
        The optimal warp path (theta, phi) of the second motion onto the first, on [0, 1].
    theta, phi : ndarray, shape (nodes,)
        Both motions' parameters at the nodes of the lambda grid (every frame of each is a node).
    lengths : ndarray, shape (nodes - 1,)
        The lambda length of each interval (positive).
    first_on_path, second_on_path : Curve
        The raw curves at the nodes.
    q_first, q_second : ndarray, shape (nodes - 1, dimension)
        Their SRVs on the lambda grid.
    contacts : (Contacts or None, Contacts or None)
        Both motions' foot contacts (None where the skeleton has no feet).
    landmarks : tuple of Landmark
        The frame pairs the warp passes through.
    residuals : tuple of float
        Per landmark, where the warp sends its frame of the first motion, minus its frame of the second.
    matching : Matching
        How the second motion's joints were read against the first's (with ``common_joints``, the joints left out).
    inputs : (Motion, Motion)
        Both motions as read through the correspondence, before the second is written in the first's layout and
        heading (what a blend is drawn against).
    """

    first: PreparedMotion
    second: PreparedMotion
    warp: Warp
    theta: np.ndarray
    phi: np.ndarray
    lengths: np.ndarray
    first_on_path: Curve
    second_on_path: Curve
    q_first: np.ndarray
    q_second: np.ndarray
    contacts: tuple[Contacts | None, Contacts | None] = (None, None)
    landmarks: tuple[Landmark, ...] = ()
    residuals: tuple[float, ...] = ()
    matching: Matching = field(default_factory=Matching)
    inputs: tuple[Motion, ...] = ()


def path_nodes(warp: Warp, frames0: int, frames1: int) -> tuple[np.ndarray, np.ndarray]:
    """(theta, phi) at the nodes of the lambda grid along the warp path: its knots and the crossings of every frame
    of both motions, in path order (``frames0``, ``frames1`` frames on [0, 1])."""
    t, phi = np.asarray(warp.t, float), np.asarray(warp.phi, float)
    along = np.concatenate([[0.0], np.cumsum(np.diff(t) + np.diff(phi))])  # an L1 length along the path
    grid0, grid1 = np.linspace(0, 1, frames0), np.linspace(0, 1, frames1)

    def crossings(values, grid):  # path positions where the coordinate ``values`` passes each grid value
        rising = np.flatnonzero(np.diff(values) > 0)
        segment = np.clip(np.searchsorted(values[rising + 1], grid, side="left"), 0, len(rising) - 1)
        k = rising[segment]
        fraction = (grid - values[k]) / (values[k + 1] - values[k])
        return along[k] + np.clip(fraction, 0.0, 1.0) * (along[k + 1] - along[k])

    nodes = np.unique(np.concatenate([along, crossings(t, grid0), crossings(phi, grid1)]))
    # crossings that land on a knot up to rounding (held frames) would make intervals of zero length: merge them
    tolerance = 1e-12 * max(float(along[-1]), 1.0)
    keep = np.concatenate([[True], np.diff(nodes) > tolerance])
    keep[-1] = True  # the path's end, in place of an interior node within the tolerance of it
    keep[1:-1] &= nodes[-1] - nodes[1:-1] > tolerance
    nodes = nodes[keep]
    return np.interp(nodes, along, t), np.interp(nodes, along, phi)


def _registered(a: PreparedMotion, b: PreparedMotion, angle: float) -> PreparedMotion:
    """b turned about the up axis by ``angle`` (radians, the free heading's) and shifted along the floor so that
    the joints carrying both bodies start at one place (as registration curves align coordinate frames); b's
    analysis curve and SRV are kept (they are what found the angle). Unchanged when b's root cannot be moved."""
    motion, up = b.motion, a.configuration.up
    skeleton = motion.skeleton
    root = int(np.flatnonzero(skeleton.parents < 0)[0])
    if root not in skeleton.position_joints or root not in skeleton.rotation_joints:
        return b
    turn = so3.axis_rotation("XYZ"[up], np.array(angle))
    carrier = body_root(a.motion)[-1]
    gap = a.motion.world_transforms()[0][0, carrier] - turn @ motion.world_transforms()[0][0, carrier]
    gap[up] = 0.0
    # a static reference root (Bandai-Namco's joint_Root) stays as it is: the body under it is moved
    movable = carrier in skeleton.position_joints and carrier in skeleton.rotation_joints
    moved = motion.moved(turn, gap, joint=carrier if movable and carrier in body_root(motion) else None)
    return replace(b, motion=moved, raw=b.configuration.curve(moved))


def same_motion(a: Motion, b: Motion) -> bool:
    """Whether two motions of one layout are the same samples (a blend of a motion with itself is the motion)."""
    return (
        a.frame_time == b.frame_time
        and a.channel_values.shape == b.channel_values.shape
        and np.array_equal(a.channel_values, b.channel_values)
        and np.array_equal(a.skeleton.offsets, b.skeleton.offsets)
    )


def _contacts_or_none(motion: Motion) -> Contacts | None:
    try:
        return detect_contacts(motion)
    except MotionDataError:  # no two feet in the tree
        return None


def plan_blend(
    first: Motion,
    second: Motion,
    metric: Metric | None = None,
    *,
    joint_map: JointMap = None,
    common_joints: bool = False,
    landmarks: LandmarkSpec = "auto",
) -> BlendPlan:
    """Prepare blends of ``first`` and ``second``: the second read through the joint correspondence into the
    first's layout (its rotations by name, translations scaled by the ratio of leg lengths; with
    ``common_joints``, both restricted to the joints they share first), both motions' contacts,
    the optimal warp of the second onto the first (found on their analysis curves, through the landmarks: by
    default both motions' footstrikes when both show some), and both raw curves and their SRVs on the warp path's
    lambda grid."""
    first, read_second, matching = corresponding(first, second, joint_map, common_joints)
    second = in_layout(read_second, first)
    configuration = configuration_for(first, metric or BLEND_METRIC)
    a = prepare(first, configuration=configuration)
    b = prepare(second, configuration=configuration)
    space, diagonal = configuration.space, configuration.diagonal
    contacts = _contacts_or_none(first), _contacts_or_none(second)
    if not configuration.metric.align and landmarks == "auto":
        landmarks = None
    marks = resolve_landmarks(landmarks, first, second, contacts=contacts)
    frames = first.frame_count, second.frame_count
    comparison = compare_prepared(a, b, landmarks=landmark_parameters(marks, *frames))
    warp = comparison.forward.warp
    if configuration.metric.heading == "free" and not same_motion(first, second):
        b = _registered(a, b, comparison.angle)
    theta, phi = path_nodes(warp, first.frame_count, second.frame_count)
    lengths = np.diff(theta) + np.diff(phi)
    on_path = (
        space.sample(a.raw, theta * (first.frame_count - 1)),
        space.sample(b.raw, phi * (second.frame_count - 1)),
    )
    q_first, q_second = (srv_on_grid(curve, space, lengths, diagonal) for curve in on_path)
    return BlendPlan(
        a,
        b,
        warp,
        theta,
        phi,
        lengths,
        *on_path,
        q_first,
        q_second,
        contacts,
        tuple(marks),
        tuple(residuals(warp, marks, *frames)),
        matching,
        (first, read_second),
    )
