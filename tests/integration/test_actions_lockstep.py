"""The actions against the lockstep chain (four node processes over DDS, the plant stepping
as fast as the chain answers, no task: the trajectory holds until a goal), through the
commander: a MoveTo reached within its tolerance by the plant's ground truth, a cancel
mid-motion that leaves the platform at rest on the straight path and holds it (its
feedback's measured platform tracking the reference), a RunTask of
inline waypoints with feedback per waypoint and cycle, and a rejection with the reason."""

import time

import numpy as np
import pytest
from conftest import CONFIG
from ros_support import chain_processes

ROBOT = CONFIG / 'robots' / '4n-3.yaml'
START = np.array([0.0, 0.0, -0.775])


@pytest.fixture(scope='module')
def chain(tmp_path_factory):
    from redelta_bringup.chain import chain_specs
    logs = tmp_path_factory.mktemp('actions_lockstep')
    # no recording monitor: the plant and the distributor wait for the chain's own readers
    # (and the commander's platform_pose) only
    specs = chain_specs(CONFIG, str(ROBOT), '', start=START, lockstep=True,
                        extra={'plant': {'wait_for_subscribers': 1},
                               'distributor': {'wait_for_subscribers': 1}})
    with chain_processes(specs, logs) as processes:
        yield processes


def test_move_cancel_task_and_rejection_in_lockstep(chain):
    from redelta_bringup.commander import DeltaCommander, TaskResult
    with DeltaCommander() as delta:
        delta.wait_until_ready(timeout=60.0)
        start = delta.platform_pose()
        np.testing.assert_allclose(start, START, atol=2e-3)
        target = START + [0.06, 0.04, -0.03]
        assert delta.go_to(target, tolerance=5e-4)
        reached = delta.wait_until_arrived(timeout=30.0)
        assert delta.result() == TaskResult.REACHED, delta.result()
        assert delta.result().position is not None
        np.testing.assert_allclose(reached, target, atol=5e-4)       # ground truth
        # a slow move (0.1 m/s), cancelled a quarter of the way
        start, target = reached, START + [-0.06, -0.04, -0.02]
        feedback = []
        assert delta.go_to(target, velocity_scaling=0.05, acceleration_scaling=0.2,
                           feedback_callback=feedback.append)
        total = np.linalg.norm(target - start)
        delta.spin_until(lambda: feedback and feedback[-1].distance_left < 0.75 * total
                         or None, 30.0, 'a quarter of the way')
        assert delta.cancel()
        assert delta.result() == TaskResult.CANCELLED, delta.result()
        # the feedback's measured platform (from the plant's joint_states): on the straight
        # path, within the nominal tracking error of the plan at its own stamp (not nil: it
        # is measured, not the reference)
        d = (target - start) / np.linalg.norm(target - start)
        errors = []
        for f in feedback:
            measured = np.array([f.measured_position.x, f.measured_position.y,
                                 f.measured_position.z])
            off = measured - start
            assert np.linalg.norm(off - (off @ d) * d) < 1e-3                  # on the path
            errors.append(f.tracking_error)
        assert 0.0 < max(errors) < 1e-4, errors
        first = delta.platform_pose()
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            delta.executor.spin_once(timeout_sec=0.05)
        rest = delta.platform_pose()
        np.testing.assert_allclose(rest, first, atol=2e-4)              # holds
        off = rest - start
        assert np.linalg.norm(off - (off @ d) * d) < 1e-3                # on the path
        assert 0.2 * total < off @ d < 0.9 * total                       # part of the way
        assert float(delta.diagnostics()['plant']['max_applied_ratio']) <= 1.0
        # a task of inline waypoints, two cycles, feedback per waypoint and cycle
        points = [START + [0.03, 0.0, 0.0], START + [0.0, 0.03, -0.01]]
        seen = []
        assert delta.run_task(waypoints=points, dwell=[0.05, 0.0], cycles=2,
                              feedback_callback=lambda f: seen.append((f.cycle, f.waypoint)))
        delta.wait_until_arrived(timeout=60.0)
        assert delta.result() == TaskResult.REACHED, delta.result()
        np.testing.assert_allclose(delta.platform_pose(), points[-1], atol=1e-3)
        assert {(0, 0), (1, 1)} <= set(seen), seen
        # rejected with the reason, the chain goes on
        assert not delta.go_to([0.0, 0.0, -3.0])
        assert delta.result() == TaskResult.REJECTED and 'reach' in delta.result().reason
    for process in chain:
        assert process.alive(), process.output()[-2000:]
