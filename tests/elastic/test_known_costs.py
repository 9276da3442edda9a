"""Known answers for the DP and the warp pricing: costs worked out by hand, and a warp the DP must find exactly."""

import numpy as np
import pytest

from mocapshape.elastic import (
    FIXED,
    Ends,
    Warp,
    elastic_distance,
    interpolate,
    parametrized_distance,
    pinned,
    turning_sums,
    warp_cost,
    warp_distance,
)
from mocapshape.errors import ArgumentError

# a pause (t moves, phi stays), a pass-over (phi jumps at t = 0.5), then a pause again
PAUSE_JUMP_PAUSE = Warp(np.array([0.0, 0.5, 0.5, 1.0]), np.array([0.0, 0.0, 1.0, 1.0]))
# slope 1/2 on [0, 1/2], then 3/2: phi(1/2) = 1/4
BENT = Warp(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.25, 1.0]))


def constant(value, nodes: int) -> np.ndarray:
    return np.tile(np.asarray(value, float), (nodes, 1))


def test_warp_cost_of_pauses_jumps_and_bends_of_constant_srvs_by_hand():
    """q0 = c, q1 = d (constants), weights w. The identity costs w (c - d)^2. Pause - jump - pause matches nothing
    with nothing: w c^2 over the pauses (1/2 + 1/2) plus w d^2 over the jump (all of q1). The bent warp costs
    w [1/2 (c - sqrt(1/2) d)^2 + 1/2 (c - sqrt(3/2) d)^2] per coordinate. The same holds on any node grids."""
    c, d, w = np.array([1.5, -0.5]), np.array([0.4, 2.0]), np.array([2.0, 0.5])
    for nodes0, nodes1 in ((2, 2), (8, 5), (13, 21)):
        q0, q1 = constant(c, nodes0), constant(d, nodes1)
        np.testing.assert_allclose(warp_cost(q0, q1, w, Warp.identity()), w * (c - d) ** 2, rtol=1e-12)
        np.testing.assert_allclose(warp_cost(q0, q1, w, PAUSE_JUMP_PAUSE), w * (c**2 + d**2), rtol=1e-12)
        bent = w * (0.5 * (c - np.sqrt(0.5) * d) ** 2 + 0.5 * (c - np.sqrt(1.5) * d) ** 2)
        np.testing.assert_allclose(warp_cost(q0, q1, w, BENT), bent, rtol=1e-12)
        # priced from the other side (q1 against q0, the inverse warp) it costs the same
        np.testing.assert_allclose(warp_cost(q1, q0, w, BENT.inverse()), bent, rtol=1e-12)


def test_warp_cost_of_linear_srvs_along_a_bent_warp_by_hand():
    """q0(t) = t, q1(u) = 1 (one coordinate, weight 1) along BENT: on [0, 1/2] the integrand is (t - sqrt(1/2))^2,
    on [1/2, 1] (t - sqrt(3/2))^2; int_a^b (t - s)^2 dt = ((b - s)^3 - (a - s)^3) / 3."""
    q0, q1 = np.linspace(0.0, 1.0, 11)[:, None], np.ones((7, 1))

    def part(a, b, s):
        return ((b - s) ** 3 - (a - s) ** 3) / 3

    expected = part(0.0, 0.5, np.sqrt(0.5)) + part(0.5, 1.0, np.sqrt(1.5))
    assert warp_cost(q0, q1, np.ones(1), BENT)[0] == pytest.approx(expected, rel=1e-12)


def test_turning_sums_of_constant_srvs_by_hand():
    """q0 = (1, 0), q1 = (cos b, sin b) in the turning plane: A = cos b int sqrt(phi'), B = -sin b int sqrt(phi'),
    so the best turn of q1 is atan2(B, A) = -b; int sqrt(phi') is 1 for the identity and (sqrt(1/2) + sqrt(3/2)) / 2
    along BENT."""
    b = 0.9
    q0, q1 = constant([1.0, 0.0, 5.0], 6), constant([np.cos(b), np.sin(b), -3.0], 9)
    for warp, root_integral in ((Warp.identity(), 1.0), (BENT, (np.sqrt(0.5) + np.sqrt(1.5)) / 2)):
        along, across = turning_sums(q0, q1, np.array([2.0, 2.0, 7.0]), warp, np.array([0]), np.array([1]))
        assert along == pytest.approx(2.0 * np.cos(b) * root_integral, rel=1e-12)
        assert across == pytest.approx(-2.0 * np.sin(b) * root_integral, rel=1e-12)


def retimed_pair(n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """q0 with nodes at t_i = i / n, and q1 with q1(gamma(t)) sqrt(gamma'(t)) = q0(t) exactly, for gamma of slope 2
    on [0, 1/4] (gamma(1/4) = 1/2) and 2/3 after: grid steps (1, 2) then (3, 2). q0 is linear between the t-nodes
    10 + 3 m (so q1 is linear between its own nodes) and 0 at the kink (so q1 is continuous there)."""
    rng = np.random.default_rng(4)
    knots = np.concatenate([[0, 5], np.arange(10, n + 1, 3)])
    values = rng.normal(size=(len(knots), 3))
    values[knots == 10] = 0.0
    t = np.arange(n + 1) / n
    q0 = np.stack([np.interp(t * n, knots, values[:, k]) for k in range(3)], axis=1)
    u = np.arange(n + 1) / n
    back = np.where(u <= 0.5, u / 2, 0.25 + 1.5 * (u - 0.5))  # gamma^-1
    slope = np.where(u <= 0.5, 2.0, 2.0 / 3.0)
    q1 = np.stack([np.interp(back * n, knots, values[:, k]) for k in range(3)], axis=1) / np.sqrt(slope)[:, None]
    return q0, q1


def gamma(t: np.ndarray) -> np.ndarray:
    return np.where(t <= 0.25, 2 * t, 0.5 + (t - 0.25) * 2 / 3)


def test_the_dp_finds_a_known_piecewise_linear_warp_at_distance_zero():
    """q1 o gamma sqrt(gamma') = q0 exactly, so d_S = 0 and the warp found is gamma, though d_P is not 0; pinned
    through the kink as a landmark it is the same, and pinned off it, it costs more."""
    q0, q1 = retimed_pair()
    weights = np.array([1.0, 2.0, 0.5])
    known = Warp(np.array([0.0, 0.25, 1.0]), np.array([0.0, 0.5, 1.0]))
    assert warp_cost(q0, q1, weights, known).sum() == pytest.approx(0.0, abs=1e-24)
    assert parametrized_distance(q0, q1, weights) > 0.3
    for coarse_to_fine in (False, True):
        found = elastic_distance(q0, q1, weights, coarse_to_fine=coarse_to_fine)
        assert found.distance == pytest.approx(0.0, abs=1e-12) and not found.fallback
        t = np.linspace(0, 1, 201)
        np.testing.assert_allclose(found.warp(t), gamma(t), atol=1e-12)
    pinned = elastic_distance(q0, q1, weights, landmarks=[(10, 20)])
    assert pinned.distance == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(pinned.warp(np.linspace(0, 1, 201)), gamma(np.linspace(0, 1, 201)), atol=1e-12)
    assert elastic_distance(q0, q1, weights, landmarks=[(20, 20)]).distance > 0.1


@pytest.mark.parametrize("window", [False, True])
def test_a_landmark_splits_the_distance_into_two_whole_problems(window):
    """Through a landmark (t*, phi*) the best warp is the best of each side: substituting t = t0 + dt tau, phi =
    phi0 + dphi psi(tau), a side costs dt int |q0~ - sqrt(dphi / dt) sqrt(psi') q1~ o psi|^2 d tau, which is dt
    times the squared distance of its own curves on [0, 1] with q1~ scaled by sqrt(dphi / dt). Random curves on 40
    and 50 intervals, pinned at nodes (10, 25): sides of slopes 5/2 and 5/6. With fixed ends the scale cannot move
    the optimum (every path covers all of both curves, so only the cross term depends on it); with a window of the
    second curve (its start free on the first side, its end on the second) it does."""
    rng = np.random.default_rng(9)
    q0, q1, weights = rng.normal(size=(41, 3)), rng.normal(size=(51, 3)), np.array([1.0, 0.5, 2.0])
    ends = Ends.window(1) if window else FIXED
    pinned = elastic_distance(q0, q1, weights, landmarks=[(10, 25)], coarse_to_fine=False, ends=ends)
    sides = [
        (q0[:11], q1[:26], 10 / 40, 25 / 50, ends.piece(True, False)),
        (q0[10:], q1[25:], 30 / 40, 25 / 50, ends.piece(False, True)),
    ]
    expected = sum(
        dt * elastic_distance(a, np.sqrt(dphi / dt) * b, weights, coarse_to_fine=False, ends=side).distance ** 2
        for a, b, dt, dphi, side in sides
    )
    assert pinned.distance**2 == pytest.approx(expected, rel=1e-9)
    assert np.interp(0.25, pinned.warp.t, pinned.warp.phi) == pytest.approx(0.5, abs=1e-12)
    if window:
        assert pinned.warp.window(1)[0] > 0 or pinned.warp.window(1)[1] < 1


def test_equal_constant_srvs_on_grids_no_step_joins_fall_back_to_the_identity_at_distance_zero():
    """q0 = q1 = c on 11 and 8 intervals: the identity (slope 8/11, not a grid step) costs 0 and every grid path
    costs c^2 int (1 - sqrt(phi'))^2 > 0, so the identity is returned, flagged as the fallback."""
    q0, q1 = constant([0.7, -1.2], 12), constant([0.7, -1.2], 9)
    found = elastic_distance(q0, q1, np.ones(2), coarse_to_fine=False)
    assert found.fallback and found.distance == 0.0
    np.testing.assert_array_equal(found.warp.t, [0.0, 1.0])
    np.testing.assert_array_equal(found.warp.phi, [0.0, 1.0])
    assert not elastic_distance(q0, q0, np.ones(2)).fallback  # the grid holds the identity of equal grids


def test_pinned_moves_each_piece_affinely_onto_the_exact_points():
    """Knots (0, 0), (0.1, 0.3), (0.25, 0.5), (0.6, 0.55), (1, 1) pinned from (0.25, 0.5) to (0.3, 0.45): on the
    first piece t -> 1.2 t and phi -> 0.9 phi, on the second t -> 0.3 + (t - 0.25) 0.7 / 0.75 and phi -> 0.45 +
    (phi - 0.5) 1.1 (by hand)."""
    warp = Warp(np.array([0.0, 0.1, 0.25, 0.6, 1.0]), np.array([0.0, 0.3, 0.5, 0.55, 1.0]))
    moved = pinned(warp, [(0.25, 0.5)], [(0.3, 0.45)])
    np.testing.assert_allclose(moved.t, [0.0, 0.12, 0.3, 0.3 + 0.35 * 0.7 / 0.75, 1.0], atol=1e-15)
    np.testing.assert_allclose(moved.phi, [0.0, 0.27, 0.45, 0.45 + 0.05 * 1.1, 1.0], atol=1e-15)
    # a vertical piece (no span in t) is spread by its share of the piece's length: t 0.5 -> 0.5 .. 0.52
    vertical = Warp(np.array([0.0, 0.5, 0.5, 1.0]), np.array([0.0, 0.2, 0.6, 1.0]))
    moved = pinned(vertical, [(0.5, 0.2), (0.5, 0.6)], [(0.5, 0.25), (0.52, 0.6)])
    np.testing.assert_allclose(moved.t, [0.0, 0.5, 0.52, 1.0], atol=1e-15)
    np.testing.assert_allclose(moved.phi, [0.0, 0.25, 0.6, 1.0], atol=1e-15)
    # two pins on one knot become a straight segment between their exact points
    moved = pinned(Warp.identity(), [(1.0, 1.0)], [(1.0, 1.0)])
    np.testing.assert_allclose(np.column_stack([moved.t, moved.phi]), [[0, 0], [1, 1], [1, 1]], atol=0)
    with pytest.raises(ValueError, match=r"^the warp does not pass through the grid point \(0\.3, 0\.3\)$"):
        pinned(warp, [(0.3, 0.3)], [(0.3, 0.3)])


def test_windows_and_ends_by_hand():
    free = Warp(np.array([0.2, 0.5, 0.8]), np.array([0.0, 0.4, 1.0]))
    assert free.window(0) == (0.2, 0.8) and free.window(1) == (0.0, 1.0) and free.window() == (0.0, 1.0)
    assert Warp.identity().window(0) == (0.0, 1.0) and free.inverse().window(1) == (0.2, 0.8)
    assert Ends.window() == Ends((False, True), (False, True)) and Ends.window(0) == Ends((True, False), (True, False))
    ends = Ends((True, False), (False, True))
    assert ends.piece(True, False) == Ends((True, False), (False, False))
    assert ends.piece(False, True) == Ends((False, False), (False, True)) and ends.piece(True, True) == ends
    assert FIXED.fixed and not ends.fixed and not Ends((False, False), (False, True)).fixed


def test_interpolation_at_the_nodes_between_them_and_at_the_last():
    q = np.arange(6.0)[:, None] ** 2  # nodes 0, 1, 4, 9, 16, 25
    np.testing.assert_allclose(interpolate(q, np.array([0.0, 2.5, 4.0, 4.75, 5.0]))[:, 0], [0, 6.5, 16, 22.75, 25])
    np.testing.assert_allclose(interpolate(q[:2], np.array([0.0, 0.5, 1.0]))[:, 0], [0.0, 0.5, 1.0])


def test_turning_sums_and_distances_of_ramps_against_quadrature():
    """q0(t) = (t, 1 - t) and q1(u) = (u^2 ... as nodes, linear between them) along BENT, against scipy's quad."""
    from scipy.integrate import quad

    q0 = np.column_stack([np.linspace(0, 1, 9), 1 - np.linspace(0, 1, 9)])
    nodes1 = np.linspace(0, 1, 6)
    q1 = np.column_stack([nodes1**2, np.sin(3 * nodes1)])

    def q1_at(u):
        return np.array([np.interp(u, nodes1, q1[:, 0]), np.interp(u, nodes1, q1[:, 1])])

    def integrand(t, which):
        slope = 0.5 if t < 0.5 else 1.5
        a0, b0 = t, 1 - t
        a1, b1 = np.sqrt(slope) * q1_at(float(BENT(t)))
        return a0 * a1 + b0 * b1 if which == "along" else b0 * a1 - a0 * b1

    points = [0.5] + list(np.interp(nodes1, BENT.phi, BENT.t))
    along = sum(quad(integrand, a, b, args=("along",), points=points, epsabs=1e-13)[0] for a, b in ((0, 0.5), (0.5, 1)))
    across = sum(
        quad(integrand, a, b, args=("across",), points=points, epsabs=1e-13)[0] for a, b in ((0, 0.5), (0.5, 1))
    )
    found = turning_sums(q0, q1, np.array([3.0, 3.0]), BENT, np.array([0]), np.array([1]))
    assert found[0] == pytest.approx(3 * along, rel=1e-9) and found[1] == pytest.approx(3 * across, rel=1e-9)
    assert warp_distance(q0, q0, np.ones(2), Warp.identity()) == 0.0
    assert warp_distance(q0, 0.5 * q0, np.ones(2), Warp.identity()) == pytest.approx(0.5 * np.sqrt(2 / 3), rel=1e-12)


def test_landmarks_that_cross_are_one_clear_error():
    q = np.random.default_rng(1).normal(size=(41, 2))
    with pytest.raises(ArgumentError, match=r"^landmarks \(10, 30\) and \(20, 25\) cross: a warp cannot pass through"):
        elastic_distance(q, q, np.ones(2), landmarks=[(10, 30), (20, 25)])
    with pytest.raises(ArgumentError, match=r"cross"):
        elastic_distance(q, q, np.ones(2), landmarks=[(50, 20)])


def test_pure_pause_and_pass_over_pieces_cost_their_own_energy():
    """Landmarks (10, 20), (10, 30), (15, 30): a pass-over of q1 from node 20 to 30 at t = 10/40 (it costs int |q1|^2
    there) and a pause of q0 from node 10 to 15 (int |q0|^2); with the pieces before and after solved on their own.
    A landmark at a corner with a free end there makes that end fixed; one inside a window's free axis makes the
    piece before it a single point (the window starts there, at no cost)."""
    rng = np.random.default_rng(12)
    q0, q1, weights = rng.normal(size=(41, 2)), rng.normal(size=(41, 2)), np.array([1.0, 2.0])
    found = elastic_distance(q0, q1, weights, landmarks=[(10, 20), (10, 30), (15, 30)], coarse_to_fine=False)
    energy0 = warp_cost(q0[10:16], np.zeros((2, 2)), weights, Warp.identity()).sum() * 5 / 40
    energy1 = warp_cost(np.zeros((2, 2)), q1[20:31], weights, Warp.identity()).sum() * 10 / 40
    sides = [(q0[:11], q1[:21], 10 / 40, 20 / 40), (q0[15:], q1[30:], 25 / 40, 10 / 40)]
    rest = sum(
        dt * elastic_distance(a, np.sqrt(dphi / dt) * b, weights, coarse_to_fine=False).distance ** 2
        for a, b, dt, dphi in sides
    )
    assert found.distance**2 == pytest.approx(energy0 + energy1 + rest, rel=1e-9)
    assert found.refinements == 0 and found.fallback is False and found.to_dict()["fallback"] is False
    window = Ends.window(1)
    start_pinned = elastic_distance(q0, q1, weights, landmarks=[(0, 0)], ends=window, coarse_to_fine=False)
    fixed_start = elastic_distance(q0, q1, weights, ends=Ends((False, False), (False, True)), coarse_to_fine=False)
    assert start_pinned.warp.phi[0] == 0.0 and start_pinned.distance == pytest.approx(fixed_start.distance, rel=1e-12)
    entered = elastic_distance(q0, q1, weights, landmarks=[(0, 12)], ends=window, coarse_to_fine=False)
    rest = elastic_distance(q0, np.sqrt(28 / 40) * q1[12:], weights, ends=Ends((False, False), (False, True)))
    assert entered.warp.phi[0] == pytest.approx(12 / 40) and entered.warp.t[0] == 0.0
    assert entered.distance == pytest.approx(rest.distance, rel=1e-9)


def test_the_default_slopes_are_those_up_to_7():
    """Equal constants on 8 and 1 intervals: the identity is the one step (8, 1), costing 0 with slopes up to 8;
    with the default 7 every grid path costs more (a landmark at the start keeps the off-grid identity out)."""
    q0, q1 = constant([1.0], 9), constant([1.0], 2)
    assert elastic_distance(q0, q1, np.ones(1), landmarks=[(0, 0)], max_step=8).distance == pytest.approx(0, abs=1e-15)
    default = elastic_distance(q0, q1, np.ones(1), landmarks=[(0, 0)]).distance
    assert default > 0.1 and default == elastic_distance(q0, q1, np.ones(1), landmarks=[(0, 0)], max_step=7).distance


def test_an_elastic_result_is_reported_under_its_documented_keys():
    q = constant([1.0, 2.0], 4)
    found = elastic_distance(q, q, np.ones(2), coarse_to_fine=False)
    assert found.to_dict() == {
        "distance": 0.0,
        "warp": {"t": [0.0, 1 / 3, 2 / 3, 1.0], "phi": [0.0, 1 / 3, 2 / 3, 1.0]},
        "refinements": 0,
        "fallback": False,
    }
    assert repr(found) == "ElasticResult(distance=0, warp nodes=4, refinements=0, fallback=False)"
