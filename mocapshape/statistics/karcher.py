"""The Karcher mean of a set of node SRVs on the shape space (warps and headings quotiented out), on arrays.

docs/METHOD.md section 15. The mean is a node SRV q on one grid of M + 1 nodes (the start motion's analysis grid).
One iteration from q:

1. register every motion to q (:class:`~.registration.Registrar`: warp phi_i and heading Q_i, the one comparison
   path; the previous registration, repriced or refined, is kept where it is cheaper);
2. the energy ``E(q) = sum_i d_i^2`` (exact prices of those registrations) and the mean of the registered SRVs
   projected onto the grid, ``q_bar = mean_i P[Q_i (q_i o phi_i) sqrt(phi_i')]`` (:mod:`.projection`);
3. the gradient of ``E / 2n`` in the SRV space is ``q - q_bar``; step to ``q + s (q_bar - q)``.

Step control: s = 1 first, the exact minimizer of the quadratic upper bound ``sum_i || m - r_i ||^2`` the old
registrations give; re-registered, the new energy is at most that bound, ``E - n (2 s - s^2) || q - q_bar ||^2``,
because a registration is never worse than the old one repriced. So s = 1 is accepted in exact arithmetic; the
rule still checks it: a step is accepted when the new energy is not above the old, else s is halved, at most
:data:`HALVINGS` times, and the iteration ends as stalled.

Stopping rule: after an accepted step whose relative energy decrease ``(E_k - E_k+1) / E_k`` is below
``tolerance``, or at an iterate whose relative gradient norm ``|| q - q_bar || / || q ||`` is below
``gradient_tolerance``; at most ``max_iterations`` steps (then not converged). Each iterate's energy, gradient
norm, step and how many registrations were kept are logged.

After each accepted step the mean is retimed so that the warps' mean is the identity, where that does not raise the
energy, and once more at the end (:func:`centred`): the mean warp gamma = mean_i phi_i is the mean's own drift in
time, so the mean is retimed by gamma^-1 and every warp composed with it. Cost per iteration: n elastic comparisons
(each about 1.15 full DPs with the free heading's screen), n refining DPs on equal grids, n projections (a compiled
pass over O(M + N_i) pieces) and one tridiagonal solve.

Public names: KarcherState, karcher_mean, centred, turned_anchors, HALVINGS, CENTRING_SAMPLES.
"""

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..elastic import Warp
from ..geometry.heading import rotate
from .projection import composed, norm, registered_projection, reparametrized
from .registration import Registrar, Registration

HALVINGS = 4  # a step is halved at most this many times (s >= 1/16) before the iteration ends as stalled
CENTRING_SAMPLES = 4  # the mean warp is sampled at this many points per interval of the mean's grid


@dataclass(frozen=True, eq=False)
class KarcherState:
    """Where the iteration got to.

    Attributes
    ----------
    q : ndarray, shape (M + 1, d)
        The mean's node SRV.
    anchors : ndarray, shape (k, 3)
        Its heading anchors (the registered motions' anchors, turned and averaged).
    registrations : list of Registration, (n,)
        Every motion registered to ``q``.
    projections : ndarray, shape (n, M + 1, d)
        Their registered SRVs projected onto the mean's grid (tangent vectors at the mean, plus ``q``).
    history : list of dict
        Per iterate: ``energy``, ``gradient_norm``, ``relative_gradient``, ``step`` (the step taken from it, 0 for
        the last), ``halvings``, ``kept`` (registrations kept from the previous iterate), ``predicted_decrease``
        (``n (2 s - s^2) |q - q_bar|^2``, what the step's upper bound promised).
    converged : bool
    reason : str
        "energy", "gradient", "single" (one motion), "stalled" or "iterations" (the cap; not converged).
    """

    q: np.ndarray
    anchors: np.ndarray
    registrations: list[Registration]
    projections: np.ndarray
    history: list[dict[str, Any]] = field(default_factory=list)
    converged: bool = False
    reason: str = ""

    @property
    def energy(self) -> float:
        """``sum_i d_i^2`` at ``q``."""
        return float(sum(r.distance**2 for r in self.registrations))

    @property
    def iterations(self) -> int:
        """Accepted steps."""
        return max(len(self.history) - 1, 0)


def turned_anchors(anchors: np.ndarray, up: int, angle: float) -> np.ndarray:
    """Vectors (k, 3) turned by ``angle`` radians about axis ``up`` (counter-clockwise seen from above, as
    :func:`~mocapshape.geometry.heading.rotate`)."""
    first, second = (up + 1) % 3, (up + 2) % 3
    turned = np.array(anchors, dtype=float, copy=True)
    cos, sin = np.cos(angle), np.sin(angle)
    turned[:, first] = cos * anchors[:, first] - sin * anchors[:, second]
    turned[:, second] = sin * anchors[:, first] + cos * anchors[:, second]
    return turned


def _projected(registrar: Registrar, registrations: list[Registration], nodes: int) -> list[Registration]:
    """The registrations with their registered SRVs projected onto the mean's grid attached."""
    data = registrar.data
    return [
        r
        if r.projection is not None and len(r.projection) == nodes
        else replace(r, projection=registered_projection(rotate(q, data.heading, r.angle), r.warp, nodes))
        for q, r in zip(data.qs, registrations)
    ]


def _stacked(registrations: list[Registration]) -> np.ndarray:
    return np.stack([r.projection for r in registrations if r.projection is not None])


def _mean_anchors(registrar: Registrar, registrations: list[Registration]) -> np.ndarray:
    data = registrar.data
    return np.mean([turned_anchors(a, data.heading.up, r.angle) for a, r in zip(data.anchors, registrations)], axis=0)


def karcher_mean(
    registrar: Registrar,
    q_start: np.ndarray,
    anchors_start: np.ndarray,
    *,
    tolerance: float = 1e-3,
    gradient_tolerance: float = 1e-3,
    max_iterations: int = 30,
    centre: bool = True,
) -> KarcherState:
    """The Karcher mean of the registrar's SRVs from ``q_start`` (M + 1, d) with anchors ``anchors_start`` (k, 3),
    by the iteration, step control and stopping rule of the module docstring (the warps not yet centred)."""
    diagonal, nodes, n = registrar.data.diagonal, len(q_start), len(registrar.data.qs)
    q, anchors = np.array(q_start, dtype=float), np.array(anchors_start, dtype=float)
    registrations = registrar.register(q, anchors)
    energy = float(sum(r.distance**2 for r in registrations))
    history: list[dict[str, Any]] = []
    kept: dict[str, int] = {"search": len(registrations)}
    converged, reason = False, "iterations"
    while True:
        registrations = _projected(registrar, registrations, nodes)
        projections = _stacked(registrations)
        gradient = q - projections.mean(axis=0)
        size = norm(gradient, diagonal)
        relative = size / max(norm(q, diagonal), 1e-300)
        record = {"energy": energy, "gradient_norm": size, "relative_gradient": relative, "kept": kept}
        history.append(record | {"step": 0.0, "halvings": 0, "predicted_decrease": 0.0})
        if reason == "energy":
            converged = True
            break
        if relative <= gradient_tolerance or energy == 0.0:
            converged, reason = True, "gradient"
            break
        if len(history) > max_iterations:
            break
        step, halvings = 1.0, 0
        while True:
            trial = q - step * gradient
            found = registrar.register(trial, _mean_anchors(registrar, registrations), registrations)
            trial_energy = float(sum(r.distance**2 for r in found))
            if trial_energy <= energy or halvings == HALVINGS:
                break
            step, halvings = step / 2, halvings + 1
        history[-1].update(step=step, halvings=halvings, predicted_decrease=n * (2 * step - step**2) * size**2)
        if trial_energy > energy:
            history[-1]["step"] = 0.0
            converged, reason = True, "stalled"
            break
        decrease = (energy - trial_energy) / energy
        kept = {s: sum(r.source == s for r in found) for s in ("search", "refined", "kept")}
        if centre:
            trial, found, trial_energy = _centred_if_lower(registrar, trial, found, trial_energy)
            history[-1]["centred"] = trial_energy
        q, anchors, registrations, energy = trial, _mean_anchors(registrar, found), found, trial_energy
        if decrease < tolerance:
            reason = "energy"
    return KarcherState(q, anchors, registrations, projections, history, converged, reason)


def centred(registrar: Registrar, state: KarcherState) -> KarcherState:
    """``state`` with the mean retimed so that the warps' mean is the identity: gamma = mean_i phi_i (sampled
    :data:`CENTRING_SAMPLES` times per interval), the mean's SRV reparametrized by gamma^-1, and every motion
    registered once more to the retimed mean, its previous warp composed with gamma^-1 (repriced exactly and
    refined) among the candidates. A reparametrization moves the mean along its orbit; the energy changes only by
    what the grid resolves (the retimed SRV is projected back onto it)."""
    nodes = len(state.q)
    inverse = _centring(state.registrations, nodes)
    q = reparametrized(state.q, inverse)
    previous = [Registration(np.inf, composed(r.warp, inverse), r.angle, r.source) for r in state.registrations]
    registrations = _projected(registrar, registrar.register(q, state.anchors, previous), nodes)
    return replace(state, q=q, registrations=registrations, projections=_stacked(registrations))


def _centring(registrations: list[Registration], nodes: int) -> Warp:
    """gamma^-1 for the mean warp gamma = mean_i phi_i, sampled CENTRING_SAMPLES times per interval of the grid."""
    grid = np.linspace(0.0, 1.0, CENTRING_SAMPLES * (nodes - 1) + 1)
    gamma = np.maximum.accumulate(np.mean([r.warp(grid) for r in registrations], axis=0))
    gamma[0], gamma[-1] = 0.0, 1.0
    return Warp(gamma, grid)


def _centred_if_lower(
    registrar: Registrar, q: np.ndarray, registrations: list[Registration], energy: float
) -> tuple[np.ndarray, list[Registration], float]:
    """The mean retimed by gamma^-1 with every warp composed with it and repriced (no search), where that energy
    is not above ``energy``; else the arguments unchanged."""
    inverse = _centring(registrations, len(q))
    centred_q = reparametrized(q, inverse)
    moved = []
    for i, r in enumerate(registrations):
        warp = composed(r.warp, inverse)
        moved.append(Registration(registrar.price(centred_q, i, warp, r.angle), warp, r.angle, r.source))
    moved_energy = float(sum(r.distance**2 for r in moved))
    return (centred_q, moved, moved_energy) if moved_energy <= energy else (q, registrations, energy)
