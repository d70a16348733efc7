"""The README's tour run as written: its shell blocks (the environment, the four nodes by
hand in lockstep, the commander's goal, stopping them) as one bash script, and its Python
block on the core.  The study commands (minutes of computation) and the bag replay (its
plant runs until stopped) are exercised by their own tests (test_study_cli.py,
test_cycle_cli.py, test_bag_replay.py)."""

import os
import re
import subprocess
import sys

from conftest import REPO

README = (REPO / 'README.md').read_text()


def blocks(language):
    """The fenced blocks of ``language`` in the tour section, in order."""
    tour = README[README.index('## A five-minute tour'):README.index('## Layout')]
    return re.findall(rf'```{language}\n(.*?)```', tour, re.S)


def test_the_tour_runs_the_nodes_by_hand_and_sends_a_goal():
    setup, nodes, goal = blocks('bash')[:3]
    assert '$B/plant' in nodes and 'DeltaCommander' in goal and 'kill %1' in goal
    # the test's own domain instead of the README's 42; every job stopped whatever happens
    setup = setup.replace('ROS_DOMAIN_ID=42', f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}')
    script = 'trap \'kill $(jobs -p) 2>/dev/null\' EXIT\n' + setup + nodes + goal + 'wait\n'
    result = subprocess.run(['bash', '-c', script], cwd=REPO, capture_output=True, text=True,
                            timeout=240)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert 'TaskResult(reached at' in result.stdout, result.stdout[-3000:]


def test_the_core_block_runs():
    (code,) = blocks('python')
    check = ('\nassert res.status.value == "ok", res.status\n'
             'assert np.allclose(robot.jacobian(p).T @ res.tau, W, atol=1e-9)\n'
             'print(res.tau.shape, res.status.value)\n')
    result = subprocess.run([sys.executable, '-c', code + check], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    assert '(6,) ok' in result.stdout
