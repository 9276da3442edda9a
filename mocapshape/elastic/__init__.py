"""Elastic (reparametrization-invariant) distances between SRVs, by dynamic programming.

Setting (docs/METHOD.md sections 3 and 8): an SRV is given by its values at N + 1 nodes t_k = k / N of [0, 1] and is
linear between them (node values, shape (N + 1, d); see :func:`mocapshape.geometry.srv.srv_nodes`). Sampled
piecewise-linear
SRVs keep the error of a reparametrization O(h^2) in the node spacing h, where piecewise-constant ones (one value per
frame interval) leave an O(h) floor: two piecewise-constant functions whose breakpoints are shifted differ by their
jumps, which at 30 Hz costs about as much as the retiming being measured. The inner product has per-coordinate
weights ``diagonal``. The elastic distance is

    d_S = inf over warps phi of || q0 - (q1 o phi) sqrt(phi') ||_L2,

the infimum over the closure of Diff+(I): non-decreasing absolutely continuous warps, which may pause (Bruveris
2016; Lahiri, Robinson and Klassen 2015). The dynamic program (DP) searches warps through grid points
(i / N0, j / N1) made of steps (a, b) with gcd(a, b) = 1 and a, b <= max_step (max_step 7 gives 35 slopes), plus
the flat steps (1, 0) (phi stays: that stretch of q0 is matched to nothing and costs ``int |q0|^2``) and (0, 1)
(phi jumps: a stretch of q1 is passed over at the cost ``int |q1|^2``). So a hold in one motion costs only its own
(near zero) energy, and frame counts of any ratio are aligned.

Edge costs are exact: ``int |q0|^2 + int |q1|^2 - 2 sqrt(m) int <q0, q1 o phi>``. The first two are prefix sums;
the cross term of a step is a fixed stencil of weighted entries of the node Gram matrix ``G = Q0 W Q1^T`` (the
integrals of products of hat functions over the step, by Simpson's rule, which is exact for them), so the cost of
the table does not grow with the dimension. Steps and costs are symmetric under (a, b) -> (b, a), so the full DP
gives d_S(q0, q1) = d_S(q1, q0) and the warp acts on q1 (the second argument) without loss.

Long curves use a coarse-to-fine scheme that ends at the optimum of its band: solve on curves with half the
nodes, then the full problem in a band of ``band`` cells around the coarse path; wherever the optimal path touches
the band's edge, the band is doubled around it and the problem solved again, until the path is inside it (or the
band is the whole table). Landmarks (pairs of grid points the warp must pass through) split the problem into
independent pieces.

Boundary conditions (:class:`Ends`, docs/METHOD.md section 13) are fixed by default: phi(0) = 0 and phi(1) = 1. Freeing
both ends of one curve's axis finds the best window of it for the other (subsequence matching): in the DP, every
cell of that axis's first line starts a path at cost 0 and the path ends at the cheapest cell of its last line.

The modules: :mod:`.warp` (Warp, Ends, exact pricing), :mod:`.table` (slopes, stencils, one table),
:mod:`._kernel` (the compiled DP), :mod:`.band` (coarse-to-fine), :mod:`.driver` (landmarks, the distance).

Public names: Warp, Ends, FIXED, ElasticResult, slopes, elastic_distance, warp_cost, warp_distance,
parametrized_distance, warp_pieces, turning_sums, interpolate, pinned, FULL_TABLE_CELLS, BAND.
"""

from .band import BAND, FULL_TABLE_CELLS
from .driver import ElasticResult, elastic_distance
from .table import slopes
from .warp import (
    FIXED,
    Ends,
    Warp,
    interpolate,
    parametrized_distance,
    pinned,
    turning_sums,
    warp_cost,
    warp_distance,
    warp_pieces,
)

__all__ = [
    "BAND",
    "FIXED",
    "FULL_TABLE_CELLS",
    "ElasticResult",
    "Ends",
    "Warp",
    "elastic_distance",
    "interpolate",
    "parametrized_distance",
    "pinned",
    "slopes",
    "turning_sums",
    "warp_cost",
    "warp_distance",
    "warp_pieces",
]
