"""02: how much force each robot can push in every direction at once: at one pose, and as a
map over a horizontal slice of the workspace.

    python examples/02_force_capability.py [x y z] [--map map.png]

The exact force capability is the zonotope Z(p) = {J^T tau : tau_min <= tau <= tau_max}
(docs/model.md); the isotropic force is the radius of the largest ball around zero inside it.
"""

import argparse
from pathlib import Path

import numpy as np

from redelta_core import isotropic_force, load_robot

ROBOTS = Path(__file__).resolve().parents[1] / 'config' / 'robots'
NAMES = ('3n', '4n-3', '6n-4')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('point', nargs='*', type=float, default=[0.0, 0.0, -0.775])
    parser.add_argument('--map', help='also draw the maps of the slice into this PNG')
    args = parser.parse_args(argv)
    p = np.array(args.point)
    robots = [load_robot(ROBOTS / f'{name}.yaml') for name in NAMES]
    print(f'isotropic force at p = {p.tolist()} m (the largest force in every direction)')
    for robot in robots:
        print(f'  {robot.name:5s} {robot.n} arms: {float(isotropic_force(robot, p)):8.1f} N')
    # the slice z = p_z, 2 cm grid: one batch call per robot, NaN where it cannot reach
    axis = np.arange(-0.4, 0.4001, 0.02)
    x, y = np.meshgrid(axis, axis, indexing='xy')
    grid = np.stack([x.ravel(), y.ravel(), np.full(x.size, p[2])], axis=1)
    print(f'over the slice z = {p[2]} m (2 cm grid):')
    maps = []
    for robot in robots:
        force = isotropic_force(robot, grid).reshape(x.shape)
        maps.append(force)
        reach = np.isfinite(force)
        print(f'  {robot.name:5s} reaches {reach.sum():4d} points; isotropic force median '
              f'{np.median(force[reach]):6.1f} N, max {np.max(force[reach]):6.1f} N')
    if args.map:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, len(robots), figsize=(4 * len(robots), 3.6))
        top = max(np.nanmax(m) for m in maps)
        for ax, robot, force in zip(axes, robots, maps):
            image = ax.pcolormesh(x, y, force, vmin=0.0, vmax=top, shading='auto')
            ax.set(title=robot.name, xlabel='x (m)', ylabel='y (m)', aspect='equal')
        fig.colorbar(image, ax=axes, label='isotropic force (N)')
        fig.savefig(args.map, dpi=80)
        print(f'wrote {args.map}')


if __name__ == '__main__':
    main()
