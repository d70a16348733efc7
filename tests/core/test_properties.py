"""Property-based tests (hypothesis) of the kinematics and the force capability, every robot.

Independent routes: forward kinematics undoes inverse kinematics (single-point and batch paths);
the Jacobian equals central finite differences of inverse kinematics; capability is checked
against the order relations the mathematics guarantees (the scaling-factor torques are feasible
for the linear program, so scaling <= optimal; enlarging the torque box can only enlarge the
force zonotope) and against relabelling the arms, which changes every array but not the robot.
The exact value of 'optimal' against HiGHS is in test_capability.py.
"""

from dataclasses import fields, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from property_support import reachable_point, reachable_points, robot, unit_direction
from redelta_core import force_capability, isotropic_force
from robot_reference import ROBOT_IDS, attachments, elbows

pytestmark = pytest.mark.parametrize('name', ROBOT_IDS)

# Kinematics near (not at) the workspace boundary: sin 0.02 of the arm-forearm angle.
SMALL_MARGIN = 0.02


def _assert_forward_kinematics_recovers(rob, point, q, back):
    """``back`` = FK(q) must be ``point``, or the other assembly mode: equally consistent with
    every arm and its mirror image, below it, across the plane of the sphere centres (three
    arms always have two; n > 3 only where the centres happen to be coplanar)."""
    centres = elbows(rob, q) - (attachments(rob, point) - point)
    lengths = np.linalg.norm(back - centres, axis=1)
    np.testing.assert_allclose(lengths, rob.forearm_length, rtol=0, atol=1e-9)
    if np.max(np.abs(back - point)) <= 1e-9:
        return
    _, _, vt = np.linalg.svd(centres - centres.mean(axis=0))
    normal = vt[-1] * np.sign(vt[-1][2])
    mirror = point - 2.0 * ((point - centres.mean(axis=0)) @ normal) * normal
    np.testing.assert_allclose(back, mirror, rtol=0, atol=1e-7)
    assert (mirror - point) @ normal < 0.0


@settings(max_examples=40)
@given(data=st.data())
def test_forward_kinematics_inverts_inverse_kinematics_roundtrip(name, data):
    rob = robot(name)
    point = data.draw(reachable_point(name, SMALL_MARGIN))
    q = rob.inverse_kinematics(point)
    assert q.shape == (rob.n,)
    back = rob.forward_kinematics(q, full_output=True)
    _assert_forward_kinematics_recovers(rob, point, q, back.position)
    assert np.max(np.abs(back.residual)) < 1e-9
    points = data.draw(reachable_points(name, SMALL_MARGIN))
    q = rob.inverse_kinematics(points)
    assert q.shape == (len(points), rob.n)
    back = rob.forward_kinematics(q)
    for row in range(len(points)):
        _assert_forward_kinematics_recovers(rob, points[row], q[row], back[row])


# Central difference of a smooth q(p): D(h) = J + c h^2 + O(h^4), plus rounding eps |q| / h.
# Near the workspace boundary c grows without bound (6 c = d3q/dp3 reached 2e7 rad/m^3 at
# margin 0.05), so no fixed tolerance fits every point; D(h) - D(2h) = -3 c h^2 measures the
# truncation error of D(h) at the point, and the bound allows all of it (3x headroom) plus
# 1e-8 of the row's largest entry for rounding (eps |q| / h ~ 1e-10 rad/m at h = 1e-5 m).  A
# wrong term in J (a sign, a factor, a swapped component) is an O(1) error no step hides.
FD_STEP = 1e-5
FD_MARGIN = 0.05


def _central_difference(rob, point, step):
    return np.stack([(rob.inverse_kinematics(point + step * e)
                      - rob.inverse_kinematics(point - step * e)) / (2 * step)
                     for e in np.eye(3)], axis=1)


@settings(max_examples=25)
@given(data=st.data())
def test_jacobian_matches_central_differences_oracle(name, data):
    rob = robot(name)
    point = data.draw(reachable_point(name, FD_MARGIN))
    jac = rob.jacobian(point)
    numeric = _central_difference(rob, point, FD_STEP)
    truncation = np.abs(numeric - _central_difference(rob, point, 2 * FD_STEP))
    scale = np.max(np.abs(numeric), axis=1, keepdims=True)
    assert np.all(np.abs(jac - numeric) <= truncation + 1e-8 * scale)
    np.testing.assert_allclose(rob.jacobian(point[None, :])[0], jac, rtol=1e-13, atol=0)


def _capability(rob, point, direction, gravity):
    return {method: (force_capability(rob, point, direction, method, gravity)[0],
                     isotropic_force(rob, point, method, gravity))
            for method in ('optimal', 'scaling')}


@settings(max_examples=20)
@given(data=st.data(), gravity=st.booleans())
def test_scaling_capability_never_exceeds_optimal_order(name, data, gravity):
    rob = robot(name)
    point = data.draw(reachable_point(name, SMALL_MARGIN))
    direction = data.draw(unit_direction())
    cap = _capability(rob, point, direction, gravity)
    (optimal, iso_optimal), (scaling, iso_scaling) = cap['optimal'], cap['scaling']
    assert np.isfinite(optimal) and np.isfinite(scaling)
    assert 0.0 <= scaling <= optimal * (1 + 1e-12) + 1e-9
    assert 0.0 <= iso_scaling <= iso_optimal * (1 + 1e-12) + 1e-9
    assert iso_optimal <= optimal * (1 + 1e-12) + 1e-9


def _enlarged(rob, factor_max, factor_min):
    return replace(rob, torque_max=rob.torque_max * factor_max,
                   torque_min=rob.torque_min * factor_min)


@settings(max_examples=20)
@given(data=st.data(), gravity=st.booleans())
def test_capability_is_monotone_in_the_torque_limits(name, data, gravity):
    rob = robot(name)
    point = data.draw(reachable_point(name, SMALL_MARGIN))
    direction = data.draw(unit_direction())
    factors = st.lists(st.floats(1.0, 4.0), min_size=rob.n, max_size=rob.n).map(np.array)
    bigger = _enlarged(rob, data.draw(factors), data.draw(factors))
    before = _capability(rob, point, direction, gravity)
    after = _capability(bigger, point, direction, gravity)
    for method in ('optimal', 'scaling'):
        for small, large in zip(before[method], after[method]):
            assert large >= small * (1 - 1e-12) - 1e-9, method


PER_ARM = ('angles', 'base_radius', 'platform_radius', 'upper_arm_length', 'forearm_length',
           'upper_arm_mass', 'upper_arm_com', 'upper_arm_inertia', 'forearm_rod_mass',
           'elbow_mass', 'torque_max', 'torque_min', 'torque_constant', 'winding_resistance',
           'parallelogram_width', 'velocity_max')


def test_relabelling_permutes_every_per_arm_field_completeness(name):
    """The relabelling below must permute every per-arm field of Robot (a field added later
    included), or the invariance it checks would hold only in part."""
    rob = robot(name)
    per_arm = {f.name for f in fields(rob)
               if isinstance(getattr(rob, f.name), (np.ndarray, tuple))
               and len(getattr(rob, f.name)) == rob.n and f.name != 'gravity'}
    assert per_arm == set(PER_ARM) | {'joint_names'}


@settings(max_examples=20)
@given(data=st.data(), gravity=st.booleans())
def test_capability_is_invariant_under_relabelling_the_arms(name, data, gravity):
    rob = robot(name)
    order = list(data.draw(st.permutations(range(rob.n))))
    permuted = replace(rob, joint_names=tuple(rob.joint_names[i] for i in order),
                       **{key: getattr(rob, key)[order] for key in PER_ARM})
    point = data.draw(reachable_point(name, SMALL_MARGIN))
    direction = data.draw(unit_direction())
    # The per-arm quantities follow their arm.
    np.testing.assert_allclose(permuted.inverse_kinematics(point),
                               rob.inverse_kinematics(point)[order], rtol=0, atol=1e-12)
    np.testing.assert_allclose(permuted.jacobian(point), rob.jacobian(point)[order],
                               rtol=1e-12, atol=0)
    original = _capability(rob, point, direction, gravity)
    relabelled = _capability(permuted, point, direction, gravity)
    for method in ('optimal', 'scaling'):
        np.testing.assert_allclose(relabelled[method], original[method], rtol=1e-9, atol=1e-9)
