# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The ``redelta`` command: topology studies on robot YAMLs.

    redelta capability config/robots/*.yaml [--output output/capability] [--plane-z -0.775]
                       [--spacing 0.04] [--plane-spacing 0.01] [--method both] [--gravity]
    redelta energy config/robots/*.yaml [--output output/energy] [--payload 0]
                   [--v-max 3] [--a-max 30] [--j-max 1000] [--rate 1000]
    redelta cycle config/robots/*.yaml [--output output/cycle] [--payload 0 [0.5 ...]]
                  [--torque-margin 0] [--jerk-max 5000 | --no-jerk] [--blend-radius 0.0125]
                  [--plane-z -0.775] [--heading 0]
    redelta draw ROBOT.yaml... [--pose X Y Z] [--capability] [--output robot.png]
    redelta design TASK.yaml [--output output/design] [--population 40 --generations 25
                   --seed 1] [--scheduler tcp://host:8786 | --workers N] [--resume]
                   [--sweep-rotation ROBOT.yaml]
    redelta mjcf ROBOT.yaml -o robot.xml     (from redelta_mujoco, when installed)

Also runs as ``python -m redelta_studies.cli ...``.  Exit status 0 on success, 2 on bad input
(the message names the file and key).
"""

import argparse
import sys

import numpy as np

from redelta_core.errors import RobotConfigError, UnreachableError
from redelta_core.motion.cycle import CYCLE_LIMITS, PICK_AND_PLACE
from redelta_core.motion.time_optimal import DEFAULT_GRID_SPACING

from .capability_study import run_capability_study
from .cycle_study import DEFAULT_JERK_MAX, run_cycle_study
from .drawing import DEFAULT_POSE
from .energy_study import run_energy_study


def _parser():
    parser = argparse.ArgumentParser(
        prog='redelta', description='redelta topology studies (force capability, energy, '
        'cycle time) and task-oriented design.')
    sub = parser.add_subparsers(dest='command', required=True)

    cap = sub.add_parser('capability', help='force maps and workspace statistics',
                         description='Force capability of each robot: maps on a horizontal '
                         'plane, statistics over the common 3-D workspace grid, both methods.')
    cap.add_argument('robots', nargs='+', help='robot YAML files (e.g. config/robots/*.yaml)')
    cap.add_argument('--output', default='output/capability', help='output folder')
    cap.add_argument('--plane-z', type=float, default=-0.775,
                     help='height of the force-map plane, m (default: mid-workspace -0.775)')
    cap.add_argument('--spacing', type=float, default=0.04,
                     help='3-D workspace grid spacing, m (default 0.04)')
    cap.add_argument('--plane-spacing', type=float, default=0.01,
                     help='force-map grid spacing, m (default 0.01)')
    cap.add_argument('--margin', type=float, default=0.05,
                     help='reachability margin (sin of the arm-forearm angle) that keeps the '
                     'grid away from the arm singularities of the boundary (default 0.05)')
    cap.add_argument('--method', choices=('both', 'optimal', 'scaling'), default='both')
    cap.add_argument('--gravity', action='store_true',
                     help='the actuators also hold the static platform load')
    cap.add_argument('--no-plots', action='store_true', help='write only CSV/JSON/tables')
    cap.add_argument('--quiet', action='store_true', help='no progress bar')

    energy = sub.add_parser('energy', help='copper-loss energy of a pick-and-place cycle',
                            description='25/305/25 mm pick-and-place cycle (ruckig, rest to '
                            'rest), distributed by pinv, qp-energy and qp-capacity.')
    energy.add_argument('robots', nargs='+', help='robot YAML files')
    energy.add_argument('--output', default='output/energy', help='output folder')
    energy.add_argument('--payload', type=float, default=0.0, help='payload mass, kg')
    energy.add_argument('--v-max', type=float, default=CYCLE_LIMITS['v_max'],
                        help='velocity limit per axis, m/s (default 3)')
    energy.add_argument('--a-max', type=float, default=CYCLE_LIMITS['a_max'],
                        help='acceleration limit per axis, m/s^2 (default 30)')
    energy.add_argument('--j-max', type=float, default=CYCLE_LIMITS['j_max'],
                        help='jerk limit per axis, m/s^3 (default 1000)')
    energy.add_argument('--rate', type=float, default=1000.0, help='sample rate, Hz')
    energy.add_argument('--plane-z', type=float, default=-0.775,
                        help='height of the cycle\'s pick and place points, m')
    energy.add_argument('--no-plots', action='store_true')
    energy.add_argument('--quiet', action='store_true')
    cycle = sub.add_parser('cycle', help='torque-limited time-optimal pick-and-place cycle',
                           description='The 25/305/25 mm pick-and-place cycle (corners blended '
                           'by arcs), as fast as the torque limits of all motors at once allow '
                           '(TOPP-RA on the exact torque zonotope), and jerk-limited; cycle '
                           'time and picks per minute per robot and payload.')
    cycle.add_argument('robots', nargs='+', help='robot YAML files')
    cycle.add_argument('--output', default='output/cycle', help='output folder')
    cycle.add_argument('--payload', type=float, nargs='+', default=[0.0], metavar='KG',
                       help='payload mass(es), kg (default 0)')
    cycle.add_argument('--torque-margin', type=float, default=0.0,
                       help='fraction of each torque limit kept in reserve, in [0, 1) '
                       '(default 0)')
    cycle.add_argument('--jerk-max', type=float, default=DEFAULT_JERK_MAX,
                       help=f'path jerk limit of the jerk-limited variant, m/s^3 (default '
                       f'{DEFAULT_JERK_MAX:g})')
    cycle.add_argument('--no-jerk', action='store_true', help='skip the jerk-limited variant')
    cycle.add_argument('--blend-radius', type=float, default=PICK_AND_PLACE['blend_radius'],
                       help='radius of the arcs that blend the corners, m (default 0.0125)')
    cycle.add_argument('--plane-z', type=float, default=PICK_AND_PLACE['centre'][2],
                       help='height of the pick and place points, m (default -0.775)')
    cycle.add_argument('--heading', type=float, default=PICK_AND_PLACE['heading'],
                       help='direction of the traverse, rad from +x (default 0)')
    cycle.add_argument('--spacing', type=float, default=DEFAULT_GRID_SPACING,
                       help=f'grid spacing along the path, m (default {DEFAULT_GRID_SPACING})')
    cycle.add_argument('--rate', type=float, default=1000.0,
                       help='sample rate of the written trajectories, Hz (>= 1000)')
    cycle.add_argument('--no-plots', action='store_true')
    cycle.add_argument('--quiet', action='store_true')
    draw = sub.add_parser('draw', help='a 3-D picture of the robot at a pose',
                          description='The whole linkage (base, motors, upper arms, both rods '
                          'of every parallelogram, platform) at a platform position, '
                          'optionally with its force capability zonotope.')
    draw.add_argument('robot', nargs='+', help='robot YAML file(s); several: one panel each '
                      'in one picture')
    draw.add_argument('--pose', type=float, nargs=3, default=list(DEFAULT_POSE),
                      metavar=('X', 'Y', 'Z'), help='platform position, m (default 0 0 -0.775)')
    draw.add_argument('--capability', action='store_true',
                      help='draw the force capability zonotope around the platform')
    draw.add_argument('--output', default='robot.png', help='PNG file (default robot.png)')
    _design_parser(sub)
    for command in _plugin_commands():
        command(sub)
    return parser


def _design_parser(sub):
    design = sub.add_parser(
        'design', help='search the morphology for a task (pymoo NSGA-II, Dask)',
        description='Search the number of arms, their angles, motors and geometry for the task '
        'of TASK.yaml (docs/design.md): several objectives at once, the evaluations in '
        'batches on a Dask cluster, a checkpoint after every generation.')
    design.add_argument('task', help='design task YAML (e.g. config/design/study_plane.yaml)')
    design.add_argument('--output', default='output/design', help='output folder')
    design.add_argument('--population', type=int, default=40, help='designs per generation')
    design.add_argument('--generations', type=int, default=25, help='generations')
    design.add_argument('--seed', type=int, default=1, help='seed of the search')
    where = design.add_mutually_exclusive_group()
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='use the Dask scheduler at ADDRESS (tcp://host:8786) as it is')
    where.add_argument('--workers', type=int, default=None,
                       help='worker processes of the embedded LocalCluster (default: one per '
                       'core)')
    design.add_argument('--batch-size', type=int, default=None,
                        help='designs per Dask task (default: shrinking batches, each 1 / (2 '
                        'workers) of the designs left)')
    design.add_argument('--resume', action='store_true',
                        help='continue the run whose checkpoint is in --output')
    design.add_argument('--chosen', default=None,
                        help='the Pareto design of force_map.png (default: the largest force '
                        'margin)')
    design.add_argument('--sweep-rotation', metavar='ROBOT.yaml', default=None,
                        help='instead of a search: the force capability over the task region '
                        'with ROBOT\'s arms rotated together from 0 to --sweep-span')
    design.add_argument('--sweep-span', type=float, default=None,
                        help='rad (default pi / n)')
    design.add_argument('--sweep-steps', type=int, default=33)
    design.add_argument('--no-plots', action='store_true')
    design.add_argument('--quiet', action='store_true', help='no progress bar')


def _design(args):
    if args.sweep_rotation is not None:
        from redelta_core.model.config import load_robot
        from .design.sweep import rotation_sweep, write_sweep
        from .design.task import load_task
        sweep = rotation_sweep(load_robot(args.sweep_rotation), load_task(args.task),
                               args.sweep_steps, args.sweep_span)
        path = write_sweep(sweep, args.output, plots=not args.no_plots)
        gain = sweep['gain_end_over_start']
        print(f'{sweep["robot"]} rotated by 0 .. {sweep["rotation"][-1]:.6g} rad: at the '
              'centre ' + ', '.join(f'{p} {100 * gain["centre"][p]:+.1f} %' for p in 'xyz')
              + '; median over the region ' + ', '.join(
                  f'{p} {100 * gain["median"][p]:+.1f} %' for p in 'xyz'))
        print(f'wrote {path}')
        return
    from .design.runner import run_design
    if args.workers is not None and args.workers < 1:
        raise ValueError(f'--workers: expected at least 1, got {args.workers}')
    _, summary = run_design(args.task, args.output, args.population, args.generations,
                            args.seed, scheduler=args.scheduler, workers=args.workers,
                            batch_size=args.batch_size, resume=args.resume,
                            plots=not args.no_plots, progress=not args.quiet,
                            chosen=args.chosen)
    print(summary['report'])
    print(f'{summary["wall_time_s"]:.1f} s on {summary["workers"]} worker(s) at '
          f'{summary["scheduler"]}; files in {args.output}')


def _plugin_commands():
    """Subcommands other packages add (entry point group 'redelta.commands': a function that
    adds its parser to the subparsers and sets ``handler(args) -> exit status``), e.g.
    ``redelta mjcf`` of redelta_mujoco; redelta_studies itself depends on none of them.
    """
    from importlib.metadata import entry_points
    commands = []
    for entry in sorted(entry_points(group='redelta.commands'), key=lambda e: e.name):
        try:
            commands.append(entry.load())
        except Exception as exc:       # a broken plugin must not take the studies down
            print(f'redelta: subcommand {entry.name!r} unavailable: {exc}', file=sys.stderr)
    return commands


def main(argv=None):
    """Entry point of the ``redelta`` console script; returns the exit status."""
    args = _parser().parse_args(argv)
    if getattr(args, 'handler', None) is not None:
        return args.handler(args)
    try:
        if args.command == 'capability':
            methods = ('optimal', 'scaling') if args.method == 'both' else (args.method,)
            for name in ('spacing', 'plane_spacing'):
                if not getattr(args, name) > 0.0:
                    raise ValueError(f'--{name.replace("_", "-")}: must be > 0 m')
            summary = run_capability_study(
                args.robots, args.output, plane_z=args.plane_z, spacing=args.spacing,
                plane_spacing=args.plane_spacing, methods=methods, gravity=args.gravity,
                margin=args.margin, plots=not args.no_plots, progress=not args.quiet)
            print((_read(args.output, 'capability_table.txt')).rstrip())
            print(f'{summary["workspace_points"]} common grid points; '
                  f'{summary["total_time_s"]:.2f} s; files in {args.output}')
        elif args.command == 'draw':
            from redelta_core.model.config import load_robot
            from .drawing import draw_gallery, draw_robot
            robots = [load_robot(path) for path in args.robot]
            if not np.all(np.isfinite(args.pose)):
                raise ValueError(f'--pose: expected 3 finite numbers, got {args.pose}')
            if len(robots) == 1:
                draw_robot(robots[0], args.pose, capability=args.capability, path=args.output)
            else:
                draw_gallery(robots, args.pose, capability=args.capability, path=args.output)
            print(f'wrote {args.output}')
        elif args.command == 'design':
            _design(args)
        elif args.command == 'cycle':
            centre = (PICK_AND_PLACE['centre'][0], PICK_AND_PLACE['centre'][1], args.plane_z)
            summary = run_cycle_study(
                args.robots, args.output, payloads=args.payload,
                torque_margin=args.torque_margin,
                jerk_max=None if args.no_jerk else args.jerk_max,
                blend_radius=args.blend_radius, centre=centre, heading=args.heading,
                spacing=args.spacing, rate=args.rate, plots=not args.no_plots,
                progress=not args.quiet)
            print(summary['table'])
            print(f'files in {args.output}')
        else:
            start = (-0.1525, 0.0, args.plane_z)
            summary = run_energy_study(
                args.robots, args.output, payload=args.payload, v_max=args.v_max,
                a_max=args.a_max, j_max=args.j_max, rate=args.rate, start=start,
                plots=not args.no_plots, progress=not args.quiet)
            print(_read(args.output, 'energy_table.txt').rstrip())
            print(f'files in {args.output}')
    except (RobotConfigError, UnreachableError, ValueError, OSError, RuntimeError) as exc:
        print(f'redelta {args.command}: error: {exc}', file=sys.stderr)
        return 2
    return 0


def _read(folder, name):
    from pathlib import Path
    return (Path(folder) / name).read_text()


if __name__ == '__main__':
    sys.exit(main())
