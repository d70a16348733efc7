"""redelta_bringup.commander against the real-time chain (four node processes, no task: the
trajectory holds until a goal): goals accepted and reached (the platform's own pose and the
forward kinematics of joint_states agree), an unreachable goal refused with the node's
reason, parameters set and refused, resume refused when nothing holds, and an actuator
disabled by parameter with the platform still reaching a goal on the other three."""

import numpy as np
import pytest
from conftest import CONFIG
from ros_support import REAL_TIME_OVERRIDES, REAL_TIME_RATE

ROBOT = CONFIG / 'robots' / '4n-3.yaml'
START = np.array([0.0, 0.0, -0.775])


@pytest.fixture(scope='module')
def chain(tmp_path_factory):
    from redelta_bringup.chain import NodeProcess, chain_specs
    logs = tmp_path_factory.mktemp('commander')
    specs = chain_specs(CONFIG, str(ROBOT), '', start=START, lockstep=False,
                        rate=REAL_TIME_RATE, extra=REAL_TIME_OVERRIDES)
    processes = [NodeProcess(spec.command(), logs / f'{spec.executable}.log',
                             spec.executable).start() for spec in specs]
    yield processes
    codes = {p.label: p.stop() for p in processes}
    assert all(code == 0 for code in codes.values()), (codes, [p.output()[-2000:]
                                                               for p in processes])


def test_goals_parameters_and_status(chain):
    from redelta_bringup.commander import DeltaCommander, GoalRejected
    with DeltaCommander(robot=str(ROBOT)) as delta, DeltaCommander() as truth:
        delta.wait_until_ready(timeout=60.0)
        np.testing.assert_allclose(truth.position(), START, atol=2e-3)
        goal = START + [0.05, -0.03, -0.02]
        delta.go_to(goal)
        p = delta.wait_until_arrived(goal, tolerance=1e-3, timeout=30.0)
        np.testing.assert_allclose(p, goal, atol=1e-3)
        np.testing.assert_allclose(truth.position(), p, atol=1e-3)   # FK vs ground truth
        with pytest.raises(GoalRejected, match='reach'):
            delta.go_to([0.0, 0.0, -0.2])
        with pytest.raises(RuntimeError, match='not holding'):
            delta.resume()
        # parameters: refused with the node's reason, or set and read back
        with pytest.raises(ValueError, match='kp'):
            delta.set_parameters('distributor', kp=-1.0)
        delta.set_parameters('distributor', disabled_actuators=[1])
        assert delta.get_parameters('distributor', 'disabled_actuators', 'kp') == {
            'disabled_actuators': [1], 'kp': REAL_TIME_OVERRIDES['distributor']['kp']}
        delta.spin_until(lambda: delta.status('distributor')['disabled_actuators'] == '[1]'
                         or None, 5.0, 'disabled actuator 1 reported')
        goal = START + [-0.04, 0.04, 0.01]
        delta.go_to(goal)
        delta.wait_until_arrived(goal, tolerance=1e-3, timeout=30.0)
        plant = truth.status('plant')
        assert float(plant['max_applied_ratio']) <= 1.0
    for process in chain:
        assert process.alive(), process.output()[-2000:]


def test_the_commander_example_drives_the_chain(chain):
    import runpy
    from conftest import REPO
    example = runpy.run_path(str(REPO / 'examples' / '04_commander.py'))
    example['main']([])
    for process in chain:
        assert process.alive(), process.output()[-2000:]
