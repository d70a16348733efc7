"""``redelta mjcf ROBOT.yaml -o robot.xml``: the MJCF of a robot, for MuJoCo's own viewer
(``python -m mujoco.viewer --mjcf robot.xml``; the keyframe 'assembled' holds the linkage
assembled).  A subcommand of the ``redelta`` command (entry point group 'redelta.commands')."""

import sys
from pathlib import Path

from .mjcf import DEFAULT_PARALLELOGRAM_WIDTH, build_mjcf


def register_mjcf(subparsers):
    """Add the 'mjcf' subcommand to the ``redelta`` parser's ``subparsers``."""
    parser = subparsers.add_parser(
        'mjcf', help='write the MJCF (MuJoCo model) of a robot',
        description='The MJCF of the real closed-chain linkage of a robot YAML: upper arms, '
        'both rods of each parallelogram, platform, loop closure as equality constraints.')
    parser.add_argument('robot', help='robot YAML (e.g. config/robots/4n-3.yaml)')
    parser.add_argument('-o', '--output', required=True, help='the MJCF file to write')
    parser.add_argument('--payload', type=float, default=0.0, help='payload mass, kg')
    parser.add_argument('--timestep', type=float, default=0.001, help='MuJoCo timestep, s')
    parser.add_argument('--parallelogram-width', type=float,
                        default=DEFAULT_PARALLELOGRAM_WIDTH,
                        help=f'distance between the two rods, m (default '
                        f'{DEFAULT_PARALLELOGRAM_WIDTH})')
    parser.set_defaults(handler=write_mjcf)


def write_mjcf(args):
    """Handler of ``redelta mjcf``; returns the exit status."""
    from redelta_core import RobotConfigError, UnreachableError, load_robot
    try:
        if not (args.timestep > 0.0):
            raise ValueError(f'--timestep: must be > 0 s, got {args.timestep}')
        if not (args.payload >= 0.0):
            raise ValueError(f'--payload: must be >= 0 kg, got {args.payload}')
        robot = load_robot(args.robot)
        text = build_mjcf(robot, args.timestep, args.parallelogram_width, args.payload)
        path = Path(args.output)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except (RobotConfigError, UnreachableError, ValueError, OSError) as exc:
        print(f'redelta mjcf: error: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {path} ({robot.name}: {robot.n} arms, {2 * robot.n} rods, '
          f'{2 * robot.n} loop-closure constraints)')
    return 0
