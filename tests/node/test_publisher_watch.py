"""A second writer on a control topic (a spoofed joint_states beside the plant's, a spoofed
joint_command beside the distributor's) is reported on /diagnostics as ERROR naming the topic
within 1 s, and the report clears once the writer is gone; the nodes keep running."""

import time

import pytest
from node_support import ros_node_fixture  # noqa: F401
from node_support import DiagnosticsCollector, start_node, wait_for_publishers
from ros_support import spin_until

DETECTION_S = 1.0


@pytest.fixture(scope='module')
def nodes(ros_node, tmp_path_factory):
    folder = tmp_path_factory.mktemp('watch')
    plant = start_node('plant', folder)
    distributor = start_node('distributor', folder)
    procs = [plant, distributor]
    wait_for_publishers(ros_node, 'joint_states', 1, 20.0, procs)
    wait_for_publishers(ros_node, 'joint_command', 1, 20.0, procs)
    diags = DiagnosticsCollector(ros_node)
    # the detection time counts from a node that is up: both have reported (their start,
    # imports and model loading, can take a loaded machine's CPU for longer than a second)
    spin_until(ros_node, lambda: diags.latest('plant') and diags.latest('distributor'), 20.0,
               'the first status of both nodes', procs)
    yield {'plant': plant, 'distributor': distributor, 'procs': procs, 'diags': diags}
    for proc in procs:
        assert proc.stop() == 0, proc.output()


@pytest.mark.parametrize('topic, watcher', [('joint_command', 'plant'),
                                            ('joint_states', 'distributor')])
def test_spoofed_writer_reported_within_a_second(ros_node, nodes, topic, watcher):
    from sensor_msgs.msg import JointState
    from redelta_nodes import qos
    diags = nodes['diags']

    def conflict():
        return [st for st in diags.find(watcher, f'/delta/{topic} has 2 publishers')
                if st.level == b'\x02' or st.level == 2]

    assert not conflict()
    started = time.monotonic()
    spoof = ros_node.create_publisher(JointState, topic, qos.CONTROL)
    spin_until(ros_node, conflict, 10.0, f'{watcher} reporting {topic}', nodes['procs'])
    elapsed = time.monotonic() - started
    assert elapsed <= DETECTION_S, f'{watcher} took {elapsed:.3f} s to report {topic}'
    text = conflict()[-1].message
    assert 'test_probe' in text                      # the writers' nodes are named
    ros_node.destroy_publisher(spoof)
    proc = nodes[watcher]
    spin_until(ros_node, lambda: f'/delta/{topic}: back to 1 publisher' in proc.output(),
               10.0, f'{watcher} clearing the report', nodes['procs'])
    assert all(p.alive() for p in nodes['procs'])
