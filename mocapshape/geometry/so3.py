"""Rotations in SO(3) as arrays of 3x3 matrices, and Euler angles in BVH channel orders.

Conventions
- A rotation is a matrix acting on column vectors: ``v_parent = R @ v_local``.
- Rotation vectors (``rotvec``) are axis * angle in radians, |rotvec| <= pi; ``exp(hat(v)) = R``.
- Euler angles are in radians here (degrees exist only in BVH channel values). An order such as ``"ZXY"`` is
  intrinsic and composes in the listed order: ``R = Rz(a0) @ Rx(a1) @ Ry(a2)``, which is scipy's uppercase ``seq``.
- Arrays broadcast over leading axes: ``rotvec`` has shape (..., 3), matrices (..., 3, 3).

The small-angle series of sin(t)/t, (1 - cos t)/t^2 and (t - sin t)/t^3 live here alone (:func:`_series`), used by
:func:`exp`, :func:`rotate` and :func:`left_jacobian_transpose_apply`.

Public functions: hat, exp, log, rotate, left_jacobian_transpose_apply, axis_rotation, from_euler, to_euler,
geodesic.
"""

import warnings

import numpy as np

from ..errors import ArgumentError

_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def _rotation():
    """scipy's ``Rotation``, imported on first use: reading a file (``mocapshape info``) needs no scipy, whose
    import costs more than the rest of the start-up."""
    from scipy.spatial.transform import Rotation

    return Rotation


def hat(rotvec: np.ndarray) -> np.ndarray:
    """Return the skew matrices, shape (..., 3, 3), with ``hat(v) @ w == cross(v, w)``."""
    rotvec = np.asarray(rotvec, dtype=float)
    x, y, z = rotvec[..., 0], rotvec[..., 1], rotvec[..., 2]
    zero = np.zeros_like(x)
    return np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(rotvec.shape + (3,))


def _series(rotvec: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sin(t)/t``, ``(1 - cos t)/t^2`` and ``(t - sin t)/t^3`` of ``t = |rotvec|``, shape rotvec.shape[:-1].

    Taylor series where t is tiny (t^2 < 1e-8), so every value is accurate to machine precision near 0.
    """
    theta2 = np.einsum("...i,...i->...", rotvec, rotvec)
    small = theta2 < 1e-8
    safe = np.where(small, 1.0, np.sqrt(theta2))
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    c = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (safe - np.sin(safe)) / safe**3)
    return a, b, c


def exp(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: rotation vectors (..., 3) in radians to matrices (..., 3, 3); exact near angle 0."""
    rotvec = np.asarray(rotvec, dtype=float)
    a, b, _ = _series(rotvec)
    k = hat(rotvec)
    return np.eye(3) + a[..., None, None] * k + b[..., None, None] * (k @ k)


def rotate(rotvec: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``exp(rotvec) @ vectors`` without forming matrices, shapes (..., 3) broadcast together."""
    rotvec = np.asarray(rotvec, dtype=float)
    a, b, _ = _series(rotvec)
    cross = np.cross(rotvec, vectors)
    return vectors + a[..., None] * cross + b[..., None] * np.cross(rotvec, cross)


def left_jacobian_transpose_apply(rotvec: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``J_l(x)^T v = v - b x^ v + c x^ x^ v`` (b = (1 - cos t)/t^2, c = (t - sin t)/t^3, t = |x|), shapes (..., 3).

    J_l is the left Jacobian of exp on SO(3): ``exp(x + dx) = exp(J_l(x) dx) exp(x)`` to first order, so the
    gradient of a function of ``exp(x)`` with respect to x is ``J_l(x)^T`` of its right-trivialized gradient.
    """
    _, b, c = _series(rotvec)
    cross = np.cross(rotvec, vectors)
    return vectors - b[..., None] * cross + c[..., None] * np.cross(rotvec, cross)


def log(matrix: np.ndarray) -> np.ndarray:
    """Matrices (..., 3, 3) to rotation vectors (..., 3) with angle in [0, pi].

    Goes through unit quaternions (scipy), which is accurate near angle 0 and stable near pi, where the axis sign
    is ambiguous and either answer is returned.
    """
    matrix = np.asarray(matrix, dtype=float)
    flat = matrix.reshape(-1, 3, 3)
    if flat.shape[0] == 0:
        return np.zeros(matrix.shape[:-2] + (3,))
    rotvec = _rotation().from_matrix(flat, assume_valid=True).as_rotvec()
    return rotvec.reshape(matrix.shape[:-2] + (3,))


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation about the coordinate axis ``"X"``, ``"Y"`` or ``"Z"`` by ``angle`` radians: (...) -> (..., 3, 3)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = {
        "X": [one, zero, zero, zero, c, -s, zero, s, c],
        "Y": [c, zero, s, zero, one, zero, -s, zero, c],
        "Z": [c, -s, zero, s, c, zero, zero, zero, one],
    }[axis]
    return np.stack(rows, axis=-1).reshape(angle.shape + (3, 3))


def from_euler(order: str, angles: np.ndarray) -> np.ndarray:
    """Compose ``R = R_order[0](angles[..., 0]) @ R_order[1](angles[..., 1]) @ ...``.

    ``order`` is any string over ``XYZ`` (one to three or more channels, repeats allowed); ``angles`` has shape
    (..., len(order)) in radians. Returns (..., 3, 3).
    """
    angles = np.asarray(angles, dtype=float)
    result = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for position, axis in enumerate(order):
        result = result @ axis_rotation(axis, angles[..., position])
    return result


def to_euler(
    order: str, matrix: np.ndarray, reference: np.ndarray | None = None, branch_reference: np.ndarray | None = None
) -> np.ndarray:
    """Euler angles (frames, 3) in radians of the rotations ``matrix`` (frames, 3, 3) in a three-axis ``order``.

    A rotation has two Euler triples, ``(a, b, c)`` and ``(a + pi, pi - b, c + pi)``, each up to multiples of 2 pi.
    Frame by frame this picks the triple nearest the previous frame's (so no 360-degree jumps and no flips near
    gimbal lock); frame 0 is matched to ``reference`` (3,) when given, else the triple with ``|b| <= pi/2`` is used.
    Vectorized: the branch choice is the same from either branch (the map between them is an isometry of the angle
    torus), so branch parities are a cumulative sum.
    ``branch_reference`` (frames, 3), e.g. the source motion's angles at the corresponding frames, instead picks in
    each frame the branch nearest it (so the result keeps the source's conventions where the source jumps between
    branches); multiples of 2 pi are still chosen continuous.
    """
    if len(order) != 3 or len(set(order)) != 3:
        raise ArgumentError(f"to_euler needs three distinct axes, got {order!r}")
    matrix = np.asarray(matrix, dtype=float)
    if len(matrix) == 0:
        return np.zeros((0, 3))
    with warnings.catch_warnings():  # scipy warns at gimbal lock; such frames are re-split below
        warnings.simplefilter("ignore")
        first = _rotation().from_matrix(matrix, assume_valid=True).as_euler(order.upper(), degrees=False)
    second = first + np.array([np.pi, 0.0, np.pi])
    second[:, 1] = np.pi - first[:, 1]
    distance_same = _torus_distance(first[1:], first[:-1])
    distance_flip = _torus_distance(second[1:], first[:-1])
    flips = np.concatenate(([0], np.cumsum(distance_flip < distance_same)))
    if branch_reference is not None:
        flips = (_torus_distance(second, branch_reference) < _torus_distance(first, branch_reference)).astype(int)
    elif reference is not None:
        start_flip = _torus_distance(second[:1], reference[None]) < _torus_distance(first[:1], reference[None])
        flips = flips + int(start_flip[0])
    chosen = np.where((flips % 2 == 1)[:, None], second, first)
    unwrapped = np.unwrap(chosen, axis=0)
    if reference is not None:
        unwrapped += 2 * np.pi * np.round((reference - unwrapped[0]) / (2 * np.pi))
    return _resplit_gimbal_lock(order, matrix, unwrapped, reference)


def _resplit_gimbal_lock(order, matrix, angles, reference):
    """At gimbal lock (middle angle +-pi/2) only a +- c is determined; keep c from the previous frame (or the
    reference) and put the rest into a, so locked frames do not spike. Loops over the locked frames only."""
    locked = np.flatnonzero(np.abs(np.cos(angles[:, 1])) < 1e-6)
    for k in locked:
        previous = angles[k - 1] if k > 0 else reference
        if previous is None:
            continue
        options = []
        for sign in (1.0, -1.0):
            candidate = angles[k].copy()
            candidate[0] += sign * (angles[k, 2] - previous[2])
            candidate[2] = previous[2]
            candidate[0] += 2 * np.pi * np.round((previous[0] - candidate[0]) / (2 * np.pi))
            error = np.abs(from_euler(order, candidate) - matrix[k]).max()
            options.append((error, _torus_distance(candidate, previous), sign, candidate))
        best = min(options, key=lambda option: (option[0] > 1e-9, option[1]))
        if best[0] < 1e-6:
            angles[k] = best[3]
            if k + 1 < len(angles):  # keep what follows continuous with the re-split frame
                tail = np.unwrap(np.concatenate([angles[k : k + 1], angles[k + 1 :]]), axis=0)
                angles[k + 1 :] = tail[1:]
    return angles


def _torus_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distance between angle triples (..., 3), each component taken modulo 2 pi."""
    difference = np.remainder(a - b + np.pi, 2 * np.pi) - np.pi
    return np.einsum("...i,...i->...", difference, difference)


def geodesic(start: np.ndarray, end: np.ndarray, fraction: np.ndarray) -> np.ndarray:
    """Points ``exp(s log(end @ start^T)) @ start`` on the geodesics from ``start`` to ``end`` (..., 3, 3)."""
    step = log(end @ np.swapaxes(start, -1, -2))
    return exp(np.asarray(fraction)[..., None] * step) @ start
