"""examples/01-03 run as a user runs them (python examples/NN_*.py) and print what they
promise; examples/04 (the commander) runs against a chain in
tests/integration/test_commander.py."""

import re
import subprocess
import sys

from conftest import REPO

EXAMPLES = REPO / 'examples'


def run(name, *args):
    result = subprocess.run([sys.executable, str(EXAMPLES / name), *args],
                            capture_output=True, text=True, timeout=600, cwd=REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def numbers(line):
    return [float(x) for x in re.findall(r'-?\d+\.\d+(?:e[-+]\d+)?', line)]


def test_force_capability_grows_with_the_arms():
    out = run('01_force_capability.py', '0.05', '0', '-0.8')
    forces = [numbers(line)[-1] for line in out.splitlines() if ' arms:' in line]
    assert len(forces) == 3 and 0 < forces[0] < forces[1] < forces[2], out


def test_the_qp_meets_the_wrench_the_pseudo_inverse_misses():
    out = run('02_torque_distribution.py')
    qp, pinv = (next(line for line in out.splitlines() if line.startswith(m))
                for m in ('qp ', 'pinv'))
    assert qp.endswith('(ok)') and float(re.search(r'= (\S+) N \(', qp).group(1)) < 1e-9
    assert pinv.endswith('(saturated)') and float(re.search(r'= (\S+) N \(', pinv).group(1)) > 1


def test_the_four_arm_robot_moves_faster():
    out = run('03_time_optimal_move.py')
    times = {line.split()[0]: float(re.search(r'in +(\S+) ms', line).group(1))
             for line in out.splitlines() if ' ms;' in line}
    assert set(times) == {'3n', '4n-3'} and times['4n-3'] < times['3n'], out
    assert '100' in out          # some motor at its limit: the optimum is torque-limited
