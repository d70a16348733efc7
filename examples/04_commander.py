"""04: drive a running chain from Python (redelta_bringup.commander): two goals, a parameter,
the status.  Start the chain in real time first (README, "Run the nodes by hand"), then

    python examples/04_commander.py [--namespace /delta]
"""

import argparse

import numpy as np

from redelta_bringup.commander import DeltaCommander, GoalRejected


def main(argv=None, namespace='/delta'):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--namespace', default=namespace)
    args = parser.parse_args(argv)
    with DeltaCommander(args.namespace) as delta:
        delta.wait_until_ready()
        start = delta.position()
        print(f'platform at {np.round(start, 4).tolist()} m')
        for offset in ([0.05, 0.0, -0.02], [0.0, 0.0, 0.0]):
            goal = start + offset
            delta.go_to(goal)
            reached = delta.wait_until_arrived(goal, tolerance=1e-3)
            print(f'reached {np.round(reached, 4).tolist()} m')
        try:
            delta.go_to([0.0, 0.0, -0.2])
        except GoalRejected as exc:
            print(f'refused, as it should be: {exc}')
        print(f"distributor kp = {delta.get_parameters('distributor', 'kp')['kp']}, "
              f"QP solve p50 {delta.status('distributor')['solve_time_p50_us']} us")


if __name__ == '__main__':
    main()
