"""Property-based tests (hypothesis) of TorqueDistributor.solve under hostile input, every robot.

Each example draws a distributor (method, weighting, rate limit, preload, disabled actuators) and
inputs of every kind: reachable, unreachable and non-finite positions, wrenches of any magnitude,
non-finite or malformed ones, caller Jacobians that are true, rescaled, rank-deficient, random,
non-finite or malformed.  Independent routes: whether an input is invalid is known from how it
was drawn, never asked of the module; whether a point is reachable comes from each arm's geometry
(the distance from the platform joint to the circle of the elbow); a realisable wrench is built
as W = J^T tau0 with tau0 strictly inside the box the call has to respect (torque limits,
preload band, rate window around the previous result), for 'pinv' in the range of J so that
the minimum-norm solution is tau0 itself.
"""

from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

from property_support import reachable_point, robot
from redelta_core import DistributionStatus, TorqueDistributor
from robot_reference import ROBOT_IDS

pytestmark = pytest.mark.parametrize('name', ROBOT_IDS)

OK, INVALID = DistributionStatus.OK, DistributionStatus.INVALID_INPUT
# Half-width of the band around the exact workspace boundary where the reachability of a drawn
# point is left undecided (rounding in the closure equation), m.
BOUNDARY_BAND = 1e-9

JUNK = st.sampled_from([None, 'abc', {'x': 1.0}, [[1.0, 2.0], [3.0]], ['a', 'b', 'c'],
                        np.array([1.0 + 1.0j, 0.0, 0.0]), object()])
NON_FINITE = st.sampled_from([np.nan, np.inf, -np.inf])


def _with_non_finite(draw, values):
    values = np.array(values, dtype=float)
    flat = values.reshape(-1)
    flat[draw(st.integers(0, flat.size - 1))] = draw(NON_FINITE)
    return values


def oracle_reachable(rob, point):
    """True/False whether every arm closes its loop at ``point``, None within BOUNDARY_BAND.

    Arm i reaches iff the forearm length lies between the least and the greatest distance from
    its platform joint C_i to the circle of its elbow (centre A_i, radius l1, in the plane
    normal to the joint axis u_i)."""
    if np.max(np.abs(point)) > 10.0:
        return False
    verdict = True
    for i in range(rob.n):
        cos_a, sin_a = np.cos(rob.angles[i]), np.sin(rob.angles[i])
        radial, axis = np.array([cos_a, sin_a, 0.0]), np.array([-sin_a, cos_a, 0.0])
        offset = point + rob.platform_radius[i] * radial - rob.base_radius[i] * radial
        along = offset @ axis
        in_plane = np.linalg.norm(offset - along * axis)
        near = np.hypot(along, in_plane - rob.upper_arm_length[i])
        far = np.hypot(along, in_plane + rob.upper_arm_length[i])
        gap = min(rob.forearm_length[i] - near, far - rob.forearm_length[i])
        if gap < -BOUNDARY_BAND:
            return False
        if gap <= BOUNDARY_BAND:
            verdict = None
    return verdict


@st.composite
def positions(draw, name):
    """(p, valid): valid True/False, or None where the point is within the boundary band."""
    rob = robot(name)
    kind = draw(st.sampled_from(['reachable', 'box', 'far', 'non_finite', 'shape', 'junk']))
    if kind == 'reachable':
        return draw(reachable_point(name, 0.0)), True
    if kind in ('box', 'far'):
        bound = 3.0 if kind == 'box' else 1e300
        point = np.array(draw(st.lists(st.floats(-bound, bound), min_size=3, max_size=3)))
        return point, oracle_reachable(rob, point)
    if kind == 'non_finite':
        return _with_non_finite(draw, draw(reachable_point(name, 0.0))), False
    if kind == 'shape':
        return np.zeros(draw(st.sampled_from([(0,), (2,), (4,), (1, 3), (3, 1)]))), False
    return draw(JUNK), False


@st.composite
def jacobians(draw, name):
    """(jacobian argument, valid, physical): None means 'use p'; physical: a Jacobian of the
    robot at some pose, at any scale."""
    rob = robot(name)
    n = rob.n
    kind = draw(st.sampled_from(['none', 'none', 'true', 'scaled', 'rank', 'random',
                                 'non_finite', 'shape', 'junk']))
    if kind == 'none':
        return None, True, True
    if kind in ('true', 'scaled', 'rank', 'non_finite'):
        jac = rob.jacobian(draw(reachable_point(name, 0.02)))
        if kind == 'scaled':
            jac = jac * 10.0 ** draw(st.integers(-300, 300))
        elif kind == 'rank':
            jac = jac.copy()
            jac[:, draw(st.integers(0, 2))] = 0.0
        elif kind == 'non_finite':
            return _with_non_finite(draw, jac), False, False
        return jac, True, kind != 'rank'
    if kind == 'random':
        entries = st.floats(-1e6, 1e6, allow_subnormal=False)
        jac = np.array(draw(st.lists(entries, min_size=3 * n, max_size=3 * n))).reshape(n, 3)
        return jac, True, False
    if kind == 'shape':
        shape = draw(st.sampled_from([(n - 1, 3), (n, 2), (n + 1, 3), (3 * n,)]))
        return np.ones(shape), False, False
    return draw(JUNK), False, False


@dataclass
class Setup:
    """What a distributor was built or reconfigured with: the test's own record of it."""

    method: str
    weighting: object
    rate_limit: object
    preload: object
    disabled: frozenset

    def build(self, rob):
        return TorqueDistributor(rob, method=self.method, weighting=self.weighting,
                                 rate_limit=self.rate_limit, preload=self.preload,
                                 disabled=self.disabled)


def effective_box(rob, setup, prev):
    """(lo, hi, working): the box the call must keep tau in, per actuator, from the setup and
    the previous result; lo > hi where the rate limit cannot reach the preload band."""
    lo, hi = rob.torque_min.astype(float), rob.torque_max.astype(float)
    if setup.method == 'qp' and setup.preload is not None:
        lo = np.where(setup.preload > 0.0, np.maximum(lo, setup.preload), lo)
        hi = np.where(setup.preload < 0.0, np.minimum(hi, setup.preload), hi)
    if setup.rate_limit is not None and prev is not None:
        lo, hi = np.maximum(lo, prev - setup.rate_limit), np.minimum(hi, prev + setup.rate_limit)
    working = np.ones(rob.n, bool)
    working[list(setup.disabled)] = False
    return np.where(working, lo, 0.0), np.where(working, hi, 0.0), working


@st.composite
def wrenches(draw, rob, setup, jac, prev, physical):
    """(W, valid, tau0): tau0 is the realising torque vector of a realisable W, else None.

    Realisable W are drawn where ``jac`` (None: no usable J) is known, and tau0 is returned
    (the call must then succeed) only for Jacobians of the robot: for arbitrary ones, badly
    scaled and against thin rate windows, OSQP may stop at its iteration limit, and they are
    held to the other guarantees only."""
    kinds = ['finite', 'huge', 'non_finite', 'shape', 'junk']
    if jac is not None:
        kinds += ['realisable'] * 3
    kind = draw(st.sampled_from(kinds))
    if kind == 'finite':
        return np.array(draw(st.lists(st.floats(allow_nan=False, allow_infinity=False),
                                      min_size=3, max_size=3))), True, None
    if kind == 'huge':
        sign = np.array(draw(st.lists(st.sampled_from([-1.0, 0.0, 1.0]), min_size=3,
                                      max_size=3)))
        return sign * 10.0 ** draw(st.floats(6.0, 308.0)), True, None
    if kind == 'non_finite':
        return _with_non_finite(draw, np.ones(3)), False, None
    if kind == 'shape':
        return np.zeros(draw(st.sampled_from([(0,), (2,), (4,), (1, 3), (3, 3)]))), False, None
    if kind == 'junk':
        return draw(JUNK), False, None
    lo, hi, working = effective_box(rob, setup, prev)
    fraction = np.array(draw(st.lists(st.floats(0.05, 0.95), min_size=rob.n,
                                      max_size=rob.n)))
    usable = np.count_nonzero(working) >= 3 and np.all(lo[working] < hi[working])
    if setup.method == 'qp':
        tau0 = lo + (hi - lo) * fraction
    else:
        # The minimum-norm torques lie in the range of J (working rows): tau0 = J x, scaled
        # into the box, which must then contain 0 strictly.
        x = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)))
        direction = np.where(working, jac @ x, 0.0)
        usable = usable and np.all(lo[working] < 0.0) and np.all(hi[working] > 0.0)
        with np.errstate(divide='ignore', invalid='ignore'):
            room = np.where(direction > 0.0, hi / direction,
                            np.where(direction < 0.0, lo / direction, np.inf))
        scale = np.min(room[working]) * fraction[0] if usable else 0.0
        usable = usable and np.isfinite(scale)
        tau0 = direction * (scale if usable else 0.0)
    tau0 = np.where(working, tau0, 0.0)
    wrench = jac.T @ tau0
    if usable:
        sv = np.linalg.svd(jac[working], compute_uv=False)
        usable = physical and sv[-1] > 1e-6 * sv[0]
    return wrench, True, (tau0 if usable else None)


@st.composite
def setups(draw, name):
    rob = robot(name)
    n = rob.n
    decades = st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n)
    weighting = draw(st.one_of(st.sampled_from(['energy', 'capacity']),
                               st.lists(st.floats(-6.0, 6.0), min_size=n, max_size=n).map(
                                   lambda e: 10.0 ** np.array(e))))
    rate = draw(st.one_of(st.none(), st.floats(-3.0, 3.0), decades))
    preload = draw(st.one_of(st.none(), st.lists(st.floats(-0.9, 0.9), min_size=n,
                                                 max_size=n).map(np.array)))
    if preload is not None:
        preload = np.where(preload > 0, preload * rob.torque_max, -preload * rob.torque_min)
    setup = Setup(draw(st.sampled_from(['qp', 'pinv'])), weighting,
                  None if rate is None else np.broadcast_to(10.0 ** np.array(rate), (n,)),
                  preload, frozenset(draw(st.sets(st.integers(0, n - 1)))))
    note(repr(setup))
    return setup


def check_call(rob, dist, setup, data):
    """One solve with drawn inputs, asserting every property of the result; returns the
    inputs and the result."""
    prev = dist.tau_prev
    p, p_valid = data.draw(positions(rob.name), label='p')
    jac_arg, jac_valid, physical = data.draw(jacobians(rob.name), label='jacobian')
    if jac_arg is None:
        valid = p_valid
        jac = rob.jacobian(p) if p_valid else None
    else:
        valid = jac_valid
        jac = jac_arg if jac_valid else None
    W, w_valid, tau0 = data.draw(wrenches(rob, setup, jac, prev, physical), label='W')
    if not w_valid:
        valid = False
    lo, hi, working = effective_box(rob, setup, prev)
    result = dist.solve(p, W, jacobian=jac_arg)

    tau, status = result.tau, result.status
    assert isinstance(status, DistributionStatus)
    assert tau.shape == (rob.n,) and np.all(np.isfinite(tau))
    assert np.all(tau >= rob.torque_min) and np.all(tau <= rob.torque_max)
    assert np.all(tau[~working] == 0.0)
    assert bool(result.message) == (status is not OK), (status, result.message)
    np.testing.assert_array_equal(dist.tau_prev, tau)
    if valid is not None:
        assert (status is INVALID) == (not valid), result.message
    inputs = (p, W, jac_arg)
    if status is INVALID:
        assert np.all(tau == 0.0) and np.all(np.isnan(result.residual))
        return inputs, result
    if jac is None:
        jac = rob.jacobian(p)       # p in the boundary band, and the distributor reached it
    assert np.isfinite(result.copper_loss)
    assert result.copper_loss == pytest.approx(rob.copper_loss(tau), rel=1e-12)
    achieved = jac.T @ tau
    # rounding of a sum is relative to its terms |J_ij tau_i|, not to the sum (W = 0 gives
    # a near-zero J^T tau of large terms)
    np.testing.assert_allclose(result.residual, achieved - W, rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(jac).T @ np.abs(tau)))
    if status is OK:
        assert np.max(np.abs(achieved - W)) <= 1e-6 + 1e-10 * np.max(np.abs(W))
    if np.count_nonzero(working) < 3:
        assert status is DistributionStatus.INFEASIBLE
    reach = lo <= hi
    assert np.all(tau[reach] >= lo[reach]) and np.all(tau[reach] <= hi[reach])
    if np.any(~reach[working]):
        assert status is DistributionStatus.INFEASIBLE
    if setup.rate_limit is not None and prev is not None:
        # The window ends are prev +- rate in floating point: one rounding of prev's size.
        window = setup.rate_limit + 4e-16 * (np.abs(prev) + setup.rate_limit)
        assert np.all(np.abs(tau - prev)[working] <= window[working])
    # |J^T tau|_inf <= box_force for every tau in the box.
    box_force = np.abs(jac).max(axis=1) @ np.maximum(np.abs(lo), np.abs(hi))
    if (setup.method == 'qp' and np.max(np.abs(W)) / 1e7 > box_force and physical
            and np.all(reach)):
        # Far beyond the box, the least-squares best effort pushes along W nearly as far as
        # the box allows: F* maximises u . F - |F|^2 / (2 |W|) over the box's forces, so
        # u . F* falls short of the support value sum_i max(lo_i (J u)_i, hi_i (J u)_i) by at
        # most |F|_max^2 / (2 |W|) <= 3 box_force / 2e6 at the distance the distributor
        # brings such wrenches back to (1e6 times its force bound, documented).  1e-5 of
        # box_force leaves room for OSQP; only for Jacobians of the robot, as for arbitrary
        # ones OSQP's accuracy at that distance is not to be had.
        u = W / np.max(np.abs(W))
        u = u / np.linalg.norm(u)
        along = jac @ u
        support = np.sum(np.maximum(lo * along, hi * along))
        assert u @ achieved >= support - 1e-5 * box_force, result.message
    if tau0 is not None:
        assert status is OK, result.message
        if setup.method == 'pinv':
            np.testing.assert_allclose(tau, tau0, rtol=1e-9, atol=1e-9 * np.max(np.abs(tau0)))
    return inputs, result


@settings(max_examples=60)
@given(data=st.data())
def test_solve_keeps_every_guarantee_for_any_input_robustness(name, data):
    rob = robot(name)
    setup = data.draw(setups(name), label='setup')
    check_call(rob, setup.build(rob), setup, data)


@settings(max_examples=15)
@given(data=st.data(), steps=st.integers(2, 8))
def test_solve_keeps_every_guarantee_over_a_sequence_statefulness(name, data, steps):
    """One distributor through a sequence of calls and reconfigurations: tau_prev and the OSQP
    warm starts carry over, and without a rate limit (the only state the result may depend
    on) every call must give what a fresh distributor set up the same way gives."""
    rob = robot(name)
    setup = data.draw(setups(name), label='setup')
    dist = setup.build(rob)
    for _ in range(steps):
        change = data.draw(st.sampled_from(['none'] * 5 + ['disabled', 'method', 'weighting',
                                                           'reset']))
        if change == 'disabled':
            setup = replace(setup, disabled=frozenset(data.draw(st.sets(
                st.integers(0, rob.n - 1)))))
            dist.set_disabled(setup.disabled)
        elif change == 'method':
            setup = replace(setup, method=data.draw(st.sampled_from(['qp', 'pinv'])))
            dist.set_method(setup.method)
        elif change == 'weighting':
            setup = replace(setup, weighting=data.draw(st.sampled_from(['energy', 'capacity'])))
            dist.set_weighting(setup.weighting)
        elif change == 'reset':
            dist.reset()
        (p, W, jac), result = check_call(rob, dist, setup, data)
        if setup.rate_limit is None:
            fresh = setup.build(rob).solve(p, W, jacobian=jac)
            assert fresh.status is result.status, (fresh.message, result.message)
            if result.status is OK:
                # The QP optimum is unique.
                np.testing.assert_allclose(result.tau, fresh.tau, rtol=0,
                                           atol=1e-6 * np.max(rob.torque_max))
            elif result.status is not INVALID:
                # The best-effort force is unique; OSQP finds it to its relative tolerance
                # (1e-9) of the data, the wrench and the force achieved.
                scale = max(np.max(np.abs(W)), np.max(np.abs(result.residual + W)))
                np.testing.assert_allclose(result.residual, fresh.residual, rtol=0,
                                           atol=1e-6 + 1e-8 * scale)
