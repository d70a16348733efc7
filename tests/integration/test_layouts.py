"""Process layouts of the chain (redelta_bringup.chain.LAYOUTS): the nodes in one process
per node, all in one process, or the control pair (plant + distributor) and the feed-forward
pair in two, the control pair's loop over DDS or wired inside its process (control_loop,
redelta_nodes.transport.bus).  In lockstep every layout computes the same commands, bit for
bit: which nodes share a process changes the transport, never the numbers.  In real time the
wired loop answers every state with the command stamped with it."""

import numpy as np
import pytest
from conftest import CONFIG
from ros_support import REAL_TIME_OVERRIDES, REAL_TIME_RATE, exit_report
from test_chain import TASK, check_clean, plan_for, run_chain, torques_within_limits

from redelta_bringup.chain import INTRA_PROCESS_LAYOUTS, LAYOUTS


@pytest.fixture(scope='module')
def runs(tmp_path_factory, nominal):
    """A lockstep run of each layout; 'processes' is the nominal run (tests/conftest.py)."""
    return {layout: nominal if layout == 'processes' else
            run_chain(tmp_path_factory, f'layout_{layout}', layout=layout)
            for layout in LAYOUTS}


def test_taking_the_feed_forward_per_sample_commands_the_same(runs, tmp_path_factory):
    """feedforward_batches false (one executor dispatch per reference and feedforward) in
    the wired layout: the same commands, bit for bit, as every layout with the batches."""
    run = run_chain(tmp_path_factory, 'per_sample', layout='control_loop',
                    extra={'distributor': {'feedforward_batches': False}})
    check_clean(run)
    baseline = runs['processes']
    both = np.all(np.isfinite(baseline.command) & np.isfinite(run.command), axis=1)
    assert both.mean() > 0.9, both.mean()
    np.testing.assert_array_equal(run.command[both], baseline.command[both])


def test_every_layout_runs_cleanly_in_its_processes(runs):
    for layout, run in runs.items():
        check_clean(run)
        shared = ['+'.join(group) for group in LAYOUTS[layout]]
        labels = set(run.exit_codes)
        assert set(shared) <= labels, (layout, labels)
        assert len(labels) == 4 - sum(len(g) - 1 for g in LAYOUTS[layout]), (layout, labels)
        assert np.nanmax(run.error) < 1e-4, (layout, np.nanmax(run.error))


def test_lockstep_commands_are_bit_identical_in_every_layout(runs):
    baseline = runs['processes']
    for layout, run in runs.items():
        both = np.all(np.isfinite(baseline.command) & np.isfinite(run.command), axis=1)
        assert both.mean() > 0.9, (layout, both.mean())
        np.testing.assert_array_equal(run.command[both], baseline.command[both],
                                      err_msg=layout)
        np.testing.assert_array_equal(run.pose[both], baseline.pose[both], err_msg=layout)


def test_wired_layouts_wire_the_loop_and_the_feed_forward_inside_their_processes(runs):
    for layout in INTRA_PROCESS_LAYOUTS:
        logs = runs[layout].logs()
        for process, topic, publishing, subscribing in [
                ('plant+distributor', 'joint_states', 'plant', 'distributor'),
                ('plant+distributor', 'joint_command', 'distributor', 'plant'),
                ('kinematics+trajectory', 'reference', 'trajectory', 'kinematics')]:
            line = f'intra-process: /delta/{topic} from {publishing} to {subscribing}'
            assert line in logs[process], (layout, process, logs[process][-2000:])
    for layout in set(LAYOUTS) - INTRA_PROCESS_LAYOUTS:
        assert not any('intra-process' in log for log in runs[layout].logs().values())


def test_layout_names_are_checked(tmp_path):
    from redelta_bringup.chain import ChainRun
    with pytest.raises(ValueError, match='layout'):
        ChainRun([], 4, 10, tmp_path, layout='threads')


def test_the_wired_loop_over_ros2_control_commands_the_joint_command_torques(
        runs, tmp_path_factory):
    """control_loop over the ros2_control topics (/joint_states, Float64MultiArray on
    /effort_controller/commands, the controller's joints in another order): wired inside the
    process as joint_states and joint_command are, the same torques bit for bit."""
    from redelta_nodes.command_interface import CommandInterface
    baseline = runs['processes']
    joints = [baseline.robot.joint_names[i] for i in (1, 3, 0, 2)]
    interface = CommandInterface.from_parameters(baseline.robot.joint_names, {
        'command_interface': 'ros2_control', 'controller_name': 'effort_controller',
        'controller_joints': joints})
    layout = sorted(INTRA_PROCESS_LAYOUTS)[0]
    run = run_chain(tmp_path_factory, f'{layout}_ros2_control', layout=layout,
                    interface=interface)
    check_clean(run)
    assert 'intra-process: /effort_controller/commands from distributor to plant' in \
        run.logs()['plant+distributor']
    assert len(run.series['command']) == run.steps + 1      # one per state, none re-sent
    both = np.all(np.isfinite(baseline.command) & np.isfinite(run.command), axis=1)
    assert both.mean() > 0.9
    np.testing.assert_array_equal(run.command[both], baseline.command[both])
    assert torques_within_limits(run)


@pytest.mark.real_time
@pytest.mark.parametrize('layout', sorted(INTRA_PROCESS_LAYOUTS))
def test_real_time_wired_loop_answers_every_state_with_its_stamp(tmp_path, layout):
    from redelta_bringup.chain import ChainRun, chain_specs
    robot, plan = plan_for('4n-3')
    rate, seconds = REAL_TIME_RATE, 2.0
    specs = chain_specs(CONFIG, str(CONFIG / 'robots' / '4n-3.yaml'), str(TASK), cycles=20,
                        start=plan.start, lockstep=False, rate=rate, extra=REAL_TIME_OVERRIDES)
    run = ChainRun(specs, robot.n, int(seconds * rate), tmp_path / 'logs', rate=rate,
                   lockstep=False, joint_names=robot.joint_names, layout=layout)
    run.run(timeout=120.0)
    assert all(code == 0 for code in run.exit_codes.values()), exit_report(run)
    log = run.logs()['plant+distributor']
    assert 'intra-process: /delta/joint_states from plant to distributor' in log
    assert 'intra-process: /delta/joint_command from distributor to plant' in log
    states = [stamp for stamp, _ in run.series['state']]
    # the monitor may join after the plant's first states (real time does not wait for it)
    commands = [stamp for stamp, _ in run.series['command'] if stamp >= states[0]]
    # each command is for a state the plant published, once; from the first command on
    # every state was answered (the trajectory covers each with a reference)
    assert len(commands) == len(set(commands)) and set(commands) <= set(states)
    answered = [stamp for stamp in states if stamp >= commands[0]]
    assert len(commands) >= 0.98 * len(answered) > 0.5 * seconds * rate, (
        len(commands), len(answered))
    # the plant timed the answer to each of its states (its last report may be up to 0.5 s,
    # 100 states, older than the monitor's last sample)
    plant = run.diagnostics['delta/plant']['values']
    assert int(plant['command_latency_samples']) >= len(commands) - 0.5 * rate - 10, plant
    assert float(plant['max_applied_ratio']) <= 1.0 + 1e-12
