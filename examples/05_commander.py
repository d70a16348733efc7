"""05: drive a running chain from Python (redelta_bringup.commander): waypoints, a refused
goal, a parameter, the status.  Start the chain first (README, "Run the nodes by hand"),
then

    python examples/05_commander.py [--namespace /delta]
"""

import argparse

import numpy as np

from redelta_bringup.commander import DeltaCommander


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--namespace', default=None,
                        help="the chain's (default: the nodes' default, /delta)")
    args = parser.parse_args(argv)
    with DeltaCommander(args.namespace) as delta:
        delta.wait_until_ready()
        start = delta.platform_pose()
        print(f'platform at {np.round(start, 4).tolist()} m')
        delta.follow([start + [0.05, 0.0, -0.02], start], dwell=0.2)
        while not delta.is_task_complete():
            pass
        print(f'waypoints: {delta.result()}')
        if not delta.go_to([0.0, 0.0, -0.2]):
            print(f'refused, as it should be: {delta.result().reason}')
        print(f"distributor kp = {delta.get_parameters('distributor', 'kp')['kp']}, "
              f"QP solve p50 {delta.diagnostics()['distributor']['solve_time_p50_us']} us")


if __name__ == '__main__':
    main()
