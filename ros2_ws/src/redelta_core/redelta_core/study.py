# Copyright 2026 The redelta authors
# SPDX-License-Identifier: Apache-2.0
"""The topology studies behind ``redelta capability`` and ``redelta energy``.

Capability study: force maps on a horizontal plane and statistics over a common 3-D workspace
grid, for several robots, both methods of :mod:`redelta_core.capability`.
Energy study: a jerk-limited pick-and-place cycle (:func:`pick_and_place_cycle`, ruckig),
its task wrench W(t) = robot.task_wrench(p, v, a), distributed by pinv, qp-energy and
qp-capacity (:class:`redelta_core.distribution.TorqueDistributor`): copper-loss energy per
cycle and peak torque utilisation.

Plots use matplotlib with the Agg backend (files only, no display).
"""

import csv
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .capability import capability_profile
from .config import load_robot
from .distribution import DistributionStatus, TorqueDistributor

#: The six study directions (unit vectors of the base frame) and their labels.
DIRECTIONS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0],
                       [0, 0, 1.0], [0, 0, -1.0]])
DIRECTION_LABELS = ('+x', '-x', '+y', '-y', '+z', '-z')
#: Reduced quantities shown in the maps and box plots: min over +-axis, and the isotropic force.
PANELS = ('x', 'y', 'z', 'isotropic')
METHODS = ('optimal', 'scaling')
STAT_KEYS = ('min', 'p5', 'q25', 'median', 'q75', 'max', 'mean')

#: Default pick-and-place limits per Cartesian axis: v 3 m/s, a 30 m/s^2, j 1000 m/s^3
#: (a fast but plausible industrial Delta; ~3 g peak acceleration).
CYCLE_LIMITS = {'v_max': 3.0, 'a_max': 30.0, 'j_max': 1000.0}


class Progress:
    """A plain-text progress bar on stderr: ``label [#####.....] 3/11 4.2 s``."""

    def __init__(self, total, label, enabled=True, stream=None, width=30):
        self.total, self.label, self.enabled = max(int(total), 1), label, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.width, self.count, self.start = width, 0, time.perf_counter()
        self._draw()

    def step(self, what=''):
        self.count += 1
        self._draw(what)
        if self.count >= self.total and self.enabled:
            self.stream.write('\n')
            self.stream.flush()

    def _draw(self, what=''):
        if not self.enabled:
            return
        filled = int(self.width * self.count / self.total)
        bar = '#' * filled + '.' * (self.width - filled)
        self.stream.write(f'\r{self.label} [{bar}] {self.count}/{self.total} '
                          f'{time.perf_counter() - self.start:5.1f} s {what:<12}')
        self.stream.flush()


def load_robots(paths):
    """Robots from YAML paths (order kept); duplicate names are rejected (they name files)."""
    robots = [load_robot(path) for path in paths]
    names = [robot.name for robot in robots]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f'robot names must be unique (they name the output files): '
                         f'{duplicates} appear twice in {list(map(str, paths))}')
    return robots


# ---------------------------------------------------------------------------- capability
def common_workspace_grid(robots, spacing=0.04, margin=0.05, z_max=0.0):
    """Points of one regular grid (spacing m, covering the union of the robots' bounding
    boxes below z_max) that EVERY robot reaches with ``margin`` (see Robot.reachable): the
    common workspace on which robots are compared fairly.  (k, 3) m.
    """
    lower = np.min([robot.workspace_bounds()[0] for robot in robots], axis=0)
    upper = np.max([robot.workspace_bounds()[1] for robot in robots], axis=0)
    upper[2] = min(upper[2], z_max)
    axes = [np.arange(lo, hi + 0.5 * spacing, spacing) for lo, hi in zip(lower, upper)]
    grid = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, 3)
    keep = np.ones(grid.shape[0], dtype=bool)
    for robot in robots:
        keep[keep] = robot.reachable(grid[keep], margin)
    return grid[keep]


def plane_grid(robots, z, spacing=0.01):
    """Axes (xs, ys) and points (len(ys) * len(xs), 3) of the plane z, covering the robots'
    boxes; row-major in y then x (reshape to (len(ys), len(xs)) for images).
    """
    lower = np.min([robot.workspace_bounds()[0] for robot in robots], axis=0)
    upper = np.max([robot.workspace_bounds()[1] for robot in robots], axis=0)
    xs = np.arange(lower[0], upper[0] + 0.5 * spacing, spacing)
    ys = np.arange(lower[1], upper[1] + 0.5 * spacing, spacing)
    points = _plane_points(xs, ys, z)
    reach = np.zeros(points.shape[0], dtype=bool)
    for robot in robots:
        reach |= robot.reachable(points)
    if reach.any():
        # Crop to the part of the plane some robot reaches (one cell of border).
        lo, hi = points[reach, :2].min(axis=0) - spacing, points[reach, :2].max(axis=0) + spacing
        xs = xs[(xs >= lo[0] - 1e-9) & (xs <= hi[0] + 1e-9)]
        ys = ys[(ys >= lo[1] - 1e-9) & (ys <= hi[1] + 1e-9)]
        points = _plane_points(xs, ys, z)
    return xs, ys, points


def _plane_points(xs, ys, z):
    gx, gy = np.meshgrid(xs, ys, indexing='xy')
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, float(z))], axis=1)


def capability_panels(robot, points, method, gravity=False, margin=0.0):
    """Per point: the six directional capabilities (k, 6) and the panels x, y, z (min over
    the +- pair) and isotropic, as a dict of (k,) arrays (N; NaN where not reachable with
    ``margin``).
    """
    forces, iso = capability_profile(robot, points, DIRECTIONS, method=method,
                                     gravity=gravity)
    if margin > 0.0:
        outside = ~robot.reachable(points, margin)
        forces[outside] = np.nan
        iso[outside] = np.nan
    panels = {'x': np.minimum(forces[:, 0], forces[:, 1]),
              'y': np.minimum(forces[:, 2], forces[:, 3]),
              'z': np.minimum(forces[:, 4], forces[:, 5]), 'isotropic': iso}
    return forces, panels


def statistics(values):
    """min, 5th percentile, quartiles, median, max, mean of the finite values (N)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {key: float('nan') for key in STAT_KEYS}
    p = np.percentile(v, [0, 5, 25, 50, 75, 100])
    return dict(zip(STAT_KEYS, [float(x) for x in p] + [float(np.mean(v))]))


def _series(forces, panels):
    """label -> (k,) values: the six directions, then x, y, z, isotropic."""
    series = {label: forces[:, i] for i, label in enumerate(DIRECTION_LABELS)}
    series.update(panels)
    return series


def run_capability_study(paths, output='output/capability', plane_z=-0.775, spacing=0.04,
                         plane_spacing=0.01, methods=METHODS, gravity=False, margin=0.05,
                         plots=True, progress=True, stream=None):
    """Run the capability study and write its files into ``output``.

    Files: force_map_<robot>.png (rows: methods; panels x, y, z, isotropic; colour scale per
    panel common to all robots and methods), force_map_<robot>.npz (plane points and values),
    capability_stats.csv / .json (per robot, method and series: min, p5, q25, median, q75,
    max, mean over the common workspace grid), capability_boxplot.png, capability_table.txt.
    Returns the summary dict written to the JSON.
    """
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    robots = load_robots(paths)
    methods = tuple(methods)
    for method in methods:
        if method not in METHODS:
            raise ValueError(f"method: expected 'optimal', 'scaling' or 'both', got {method!r}")
    bar = Progress(2 * len(robots), 'capability', enabled=progress)
    start = time.perf_counter()
    grid = common_workspace_grid(robots, spacing=spacing, margin=margin)
    if grid.shape[0] == 0:
        raise ValueError(f'no grid point of spacing {spacing} m is reachable by every robot '
                         f'with margin {margin}: use a finer --spacing or a smaller --margin')
    xs, ys, plane = plane_grid(robots, plane_z, plane_spacing)
    stats, maps, gains, workspace_panels = {}, {}, {}, {}
    workspace_time = 0.0
    for robot in robots:
        t0 = time.perf_counter()
        per_method = {}
        for method in methods:
            forces, panels = capability_panels(robot, grid, method, gravity)
            per_method[method] = _series(forces, panels)
        workspace_panels[robot.name] = {m: {p: per_method[m][p] for p in PANELS}
                                        for m in methods}
        workspace_time += time.perf_counter() - t0
        stats[robot.name] = {method: {label: statistics(values)
                                      for label, values in per_method[method].items()}
                             for method in methods}
        if 'optimal' in methods and 'scaling' in methods:
            gains[robot.name] = _gains(per_method['optimal'], per_method['scaling'])
        bar.step(robot.name)
        maps[robot.name] = {method: capability_panels(robot, plane, method, gravity, margin)[1]
                            for method in methods}
        np.savez(output / f'force_map_{robot.name}.npz', points=plane, xs=xs, ys=ys,
                 **{f'{method}_{panel}': maps[robot.name][method][panel]
                    for method in methods for panel in PANELS})
        bar.step(robot.name)
    summary = {
        'robots': [{'name': r.name, 'n': r.n, 'source': str(r.source)} for r in robots],
        'settings': {'plane_z': plane_z, 'spacing': spacing, 'plane_spacing': plane_spacing,
                     'margin': margin, 'gravity': gravity, 'methods': list(methods),
                     'directions': dict(zip(DIRECTION_LABELS, DIRECTIONS.tolist()))},
        'workspace_points': int(grid.shape[0]),
        'workspace_time_s': workspace_time,
        'statistics': stats, 'gain_optimal_over_scaling': gains,
    }
    _write_stats_csv(output / 'capability_stats.csv', stats)
    table = capability_table(robots, stats, gains, grid.shape[0])
    (output / 'capability_table.txt').write_text(table + '\n')
    if plots:
        _plot_force_maps(output, robots, xs, ys, maps, methods, plane_z)
        _plot_boxplot(output / 'capability_boxplot.png', robots, grid.shape[0], methods,
                      workspace_panels)
    summary['total_time_s'] = time.perf_counter() - start
    (output / 'capability_stats.json').write_text(json.dumps(summary, indent=2))
    return summary


def _gains(optimal, scaling):
    """Gain of optimal over scaling per series: median over points of optimal/scaling - 1
    and the ratio of the medians - 1 (fractions).
    """
    out = {}
    for label in optimal:
        o, s = optimal[label], scaling[label]
        ok = np.isfinite(o) & np.isfinite(s) & (s > 0.0)
        out[label] = {
            'median_ratio_minus_1': float(np.median(o[ok] / s[ok]) - 1.0) if ok.any() else 0.0,
            'ratio_of_medians_minus_1': float(np.median(o[ok]) / np.median(s[ok]) - 1.0)
            if ok.any() else 0.0}
    return out


def _write_stats_csv(path, stats):
    with open(path, 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(['robot', 'method', 'series', *STAT_KEYS])
        for robot, per_method in stats.items():
            for method, per_series in per_method.items():
                for label, values in per_series.items():
                    writer.writerow([robot, method, label,
                                     *[f'{values[key]:.9g}' for key in STAT_KEYS]])


def capability_table(robots, stats, gains, points):
    """The printed comparison (medians over the common workspace, N; gains in %)."""
    lines = [f'force capability over the common workspace ({points} grid points), median N',
             f'{"robot":<8} {"n":>2} {"x":>8} {"y":>8} {"z":>8} {"iso":>8} {"iso p5":>8} '
             f'{"iso min":>8} {"scal iso":>9} {"gain iso":>9} {"gain xyz":>9}']
    for robot in robots:
        per = stats[robot.name]
        main = per.get('optimal', per.get('scaling'))
        row = (f'{robot.name:<8} {robot.n:>2} {main["x"]["median"]:8.1f} '
               f'{main["y"]["median"]:8.1f} {main["z"]["median"]:8.1f} '
               f'{main["isotropic"]["median"]:8.1f} {main["isotropic"]["p5"]:8.1f} '
               f'{main["isotropic"]["min"]:8.1f}')
        if robot.name in gains:
            gain = gains[robot.name]
            xyz = np.median([gain[a]['median_ratio_minus_1'] for a in ('x', 'y', 'z')])
            row += (f' {per["scaling"]["isotropic"]["median"]:9.1f}'
                    f' {100 * gain["isotropic"]["median_ratio_minus_1"]:8.1f}%'
                    f' {100 * xyz:8.1f}%')
        lines.append(row)
    lines.append('gain = median over points of optimal / scaling - 1 (iso: isotropic force; '
                 'xyz: median of the x, y, z gains)')
    return '\n'.join(lines)


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _plot_force_maps(output, robots, xs, ys, maps, methods, plane_z):
    plt = _pyplot()
    vmax = {}
    for panel in PANELS:
        values = np.concatenate([maps[r.name][m][panel] for r in robots for m in methods])
        values = values[np.isfinite(values)]
        vmax[panel] = float(np.percentile(values, 99)) if values.size else 1.0
    extent = [xs[0], xs[-1], ys[0], ys[-1]]
    for robot in robots:
        fig, axes = plt.subplots(len(methods), len(PANELS), squeeze=False,
                                 figsize=(3.2 * len(PANELS), 0.6 + 3.0 * len(methods)))
        # A fixed layout (no constrained layout: it costs ~1 s per figure here).
        fig.subplots_adjust(left=0.05, right=0.97, bottom=0.08, top=0.88, wspace=0.35,
                            hspace=0.35)
        for col, panel in enumerate(PANELS):
            for row, method in enumerate(methods):
                ax = axes[row, col]
                image = maps[robot.name][method][panel].reshape(len(ys), len(xs))
                im = ax.imshow(image, origin='lower', extent=extent, vmin=0.0,
                               vmax=vmax[panel], cmap='viridis')
                title = panel if panel == 'isotropic' else f'{panel}: min(+{panel}, -{panel})'
                ax.set_title(f'{method} {title}', fontsize=9)
                ax.set_xlabel('x (m)', fontsize=8)
                ax.set_ylabel('y (m)', fontsize=8)
                ax.tick_params(labelsize=7)
            fig.colorbar(im, ax=list(axes[:, col]), shrink=0.9, label='N', pad=0.03)
        fig.suptitle(f'{robot.name}: force capability on z = {plane_z:g} m (colour scale '
                     f'per panel common to all robots)', fontsize=10)
        fig.savefig(output / f'force_map_{robot.name}.png', dpi=80)
        plt.close(fig)


def _plot_boxplot(path, robots, points, methods, workspace_panels):
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.0 * len(PANELS), 4.0),
                             constrained_layout=True)
    names = [r.name for r in robots]
    width = 0.8 / len(methods)
    colours = {'optimal': 'tab:blue', 'scaling': 'tab:orange'}
    data = {m: [workspace_panels[r.name][m] for r in robots] for m in methods}
    for ax, panel in zip(axes, PANELS):
        for j, method in enumerate(methods):
            values = [d[panel][np.isfinite(d[panel])] for d in data[method]]
            positions = np.arange(len(robots)) + (j - (len(methods) - 1) / 2) * width
            box = ax.boxplot(values, positions=positions, widths=0.9 * width, whis=(5, 95),
                             showfliers=False, patch_artist=True)
            for patch in box['boxes']:
                patch.set_facecolor(colours[method])
            ax.plot([], [], color=colours[method], lw=6, label=method)
        ax.set_xticks(np.arange(len(robots)))
        ax.set_xticklabels(names, rotation=60, fontsize=8)
        ax.set_title(panel if panel == 'isotropic' else f'{panel}: min(+{panel}, -{panel})')
        ax.set_ylabel('force capability (N)')
        ax.grid(axis='y', alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f'force capability over the common workspace ({points} points); '
                 f'box: quartiles, whiskers: 5th-95th percentile')
    fig.savefig(path, dpi=80)
    plt.close(fig)


# ---------------------------------------------------------------------------- energy
@dataclass
class Cycle:
    """A sampled trajectory: t (k,) s, position/velocity/acceleration (k, 3) in m, m/s, m/s^2
    (base frame), waypoints (w, 3) m, segment_durations (w - 1,) s.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    waypoints: np.ndarray
    segment_durations: np.ndarray

    @property
    def duration(self):
        return float(np.sum(self.segment_durations))


def pick_and_place_waypoints(start=(-0.1525, 0.0, -0.775), up=0.025, across=0.305,
                             heading=0.0):
    """The 25 / 305 / 25 mm test cycle: up, across (along heading, rad from +x), down, then
    back the same way.  (7, 3) m, starting and ending at ``start``.
    """
    a = np.asarray(start, dtype=float)
    lift = np.array([0.0, 0.0, up])
    step = across * np.array([np.cos(heading), np.sin(heading), 0.0])
    b = a + step
    return np.array([a, a + lift, b + lift, b, b + lift, a + lift, a])


def pick_and_place_cycle(waypoints=None, v_max=CYCLE_LIMITS['v_max'],
                         a_max=CYCLE_LIMITS['a_max'], j_max=CYCLE_LIMITS['j_max'], rate=1000.0):
    """Jerk-limited rest-to-rest segments through ``waypoints`` (default
    :func:`pick_and_place_waypoints`), time-optimal per segment with ruckig under the per-axis
    limits (m/s, m/s^2, m/s^3), sampled at ``rate`` Hz on one global clock (t = k / rate,
    plus the final instant).

    The community ruckig cannot blend through intermediate waypoints (a cloud feature), so
    the cycle is a chain of state-to-state segments that each start and stop at rest.  Every
    ruckig Result is checked; an error raises RuntimeError naming the segment.
    """
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    points = pick_and_place_waypoints() if waypoints is None else np.asarray(waypoints, float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
        raise ValueError(f'waypoints: expected (w >= 2, 3), got {points.shape}')
    if not rate > 0.0:
        raise ValueError(f'rate: expected > 0 Hz, got {rate}')
    otg = Ruckig(3)
    trajectories = []
    for index in range(points.shape[0] - 1):
        inp = InputParameter(3)
        inp.current_position = points[index].tolist()
        inp.current_velocity = [0.0] * 3
        inp.current_acceleration = [0.0] * 3
        inp.target_position = points[index + 1].tolist()
        inp.target_velocity = [0.0] * 3
        inp.target_acceleration = [0.0] * 3
        inp.max_velocity = [float(v_max)] * 3
        inp.max_acceleration = [float(a_max)] * 3
        inp.max_jerk = [float(j_max)] * 3
        trajectory = Trajectory(3)
        result = otg.calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f'ruckig: segment {index} ({points[index].tolist()} -> '
                               f'{points[index + 1].tolist()}) failed with {result}')
        trajectories.append(trajectory)
    durations = np.array([tr.duration for tr in trajectories])
    ends = np.cumsum(durations)
    t = np.arange(0.0, ends[-1], 1.0 / rate)
    t = np.append(t, ends[-1]) if ends[-1] - t[-1] > 1e-12 else t
    segment = np.minimum(np.searchsorted(ends, t, side='right'), len(trajectories) - 1)
    local = t - np.concatenate([[0.0], ends[:-1]])[segment]
    samples = np.empty((t.size, 3, 3))
    for k, (seg, tau) in enumerate(zip(segment, local)):
        pos, vel, acc = trajectories[seg].at_time(min(tau, durations[seg]))[:3]
        samples[k] = (pos, vel, acc)
    return Cycle(t, samples[:, 0], samples[:, 1], samples[:, 2], points, durations)


ENERGY_METHODS = {'pinv': ('pinv', 'energy'), 'qp-energy': ('qp', 'energy'),
                  'qp-capacity': ('qp', 'capacity')}


def cycle_energy(robot, cycle, method='qp-energy'):
    """Distribute W(t) of ``cycle`` with ``method`` ('pinv', 'qp-energy', 'qp-capacity').

    Returns a dict: energy_J (copper-loss energy of one cycle, trapezoidal rule, J),
    peak_utilisation (max over t and i of |tau_i| / tau_max_i), mean_power_W,
    saturated_fraction (samples whose status is not OK), max_residual_N, and the arrays
    tau (k, n) and copper_loss (k,) W.
    """
    kind, weighting = ENERGY_METHODS[method]
    wrench = robot.task_wrench(cycle.position, cycle.velocity, cycle.acceleration)
    jac = robot.jacobian(cycle.position)
    dist = TorqueDistributor(robot, method=kind, weighting=weighting)
    tau = np.empty((cycle.t.size, robot.n))
    loss = np.empty(cycle.t.size)
    residual = np.empty(cycle.t.size)
    not_ok = 0
    for k in range(cycle.t.size):
        res = dist.solve(cycle.position[k], wrench[k], jacobian=jac[k])
        tau[k], loss[k] = res.tau, res.copper_loss
        residual[k] = np.max(np.abs(res.residual))
        not_ok += res.status is not DistributionStatus.OK
    utilisation = np.max(np.abs(tau) / robot.torque_max)
    energy = float(np.trapezoid(loss, cycle.t))
    return {'energy_J': energy, 'peak_utilisation': float(utilisation),
            'mean_power_W': energy / cycle.duration,
            'saturated_fraction': not_ok / cycle.t.size,
            'max_residual_N': float(np.max(residual)), 'tau': tau, 'copper_loss': loss}


def run_energy_study(paths, output='output/energy', payload=0.0, v_max=CYCLE_LIMITS['v_max'],
                     a_max=CYCLE_LIMITS['a_max'], j_max=CYCLE_LIMITS['j_max'], rate=1000.0,
                     start=(-0.1525, 0.0, -0.775), plots=True, progress=True):
    """Energy per pick-and-place cycle for each robot and distribution method.

    Writes energy.csv, energy.json, energy_table.txt and energy.png into ``output``; returns
    the summary dict of the JSON.
    """
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    robots = [robot.with_payload(payload) if payload else robot for robot in load_robots(paths)]
    cycle = pick_and_place_cycle(pick_and_place_waypoints(start=start), v_max, a_max, j_max,
                                 rate)
    bar = Progress(len(robots) * len(ENERGY_METHODS), 'energy', enabled=progress)
    results = {}
    for robot in robots:
        reachable = robot.reachable(cycle.position)
        if not np.all(reachable):
            raise ValueError(f'{robot.source}: the cycle leaves the workspace of {robot.name} '
                             f'at t = {cycle.t[~reachable][0]:.3f} s')
        results[robot.name] = {}
        for method in ENERGY_METHODS:
            row = cycle_energy(robot, cycle, method)
            results[robot.name][method] = {k: v for k, v in row.items()
                                           if k not in ('tau', 'copper_loss')}
            bar.step(robot.name)
    summary = {'cycle': {'waypoints_m': cycle.waypoints.tolist(), 'duration_s': cycle.duration,
                         'samples': int(cycle.t.size), 'rate_Hz': rate,
                         'limits': {'v_max': v_max, 'a_max': a_max, 'j_max': j_max},
                         'payload_kg': payload},
               'robots': [{'name': r.name, 'n': r.n} for r in robots], 'results': results}
    (output / 'energy.json').write_text(json.dumps(summary, indent=2))
    keys = ('energy_J', 'peak_utilisation', 'mean_power_W', 'saturated_fraction',
            'max_residual_N')
    with open(output / 'energy.csv', 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(['robot', 'method', *keys])
        for name, per in results.items():
            for method, row in per.items():
                writer.writerow([name, method, *[f'{row[k]:.9g}' for k in keys]])
    table = energy_table(robots, results, cycle)
    (output / 'energy_table.txt').write_text(table + '\n')
    if plots:
        _plot_energy(output / 'energy.png', robots, results, cycle)
    return summary


def energy_table(robots, results, cycle):
    lines = [f'pick-and-place cycle 25/305/25 mm, {cycle.duration:.3f} s, {cycle.t.size} '
             f'samples: copper energy per cycle (J) / peak torque utilisation (%) / '
             f'samples not OK (%)',
             f'{"robot":<8} {"n":>2} ' + ' '.join(f'{m:>24}' for m in ENERGY_METHODS)
             + f' {"qp-energy saves":>16}']
    for robot in robots:
        per = results[robot.name]
        cells = [f'{per[m]["energy_J"]:8.3f} {100 * per[m]["peak_utilisation"]:6.1f}% '
                 f'{100 * per[m]["saturated_fraction"]:6.1f}%' for m in ENERGY_METHODS]
        saving = 1.0 - per['qp-energy']['energy_J'] / per['pinv']['energy_J']
        lines.append(f'{robot.name:<8} {robot.n:>2} ' + ' '.join(f'{c:>24}' for c in cells)
                     + f' {100 * saving:15.1f}%')
    return '\n'.join(lines)


def _plot_energy(path, robots, results, cycle):
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
    x = np.arange(len(robots))
    width = 0.8 / len(ENERGY_METHODS)
    for j, method in enumerate(ENERGY_METHODS):
        energy = [results[r.name][method]['energy_J'] for r in robots]
        peak = [100 * results[r.name][method]['peak_utilisation'] for r in robots]
        offset = (j - (len(ENERGY_METHODS) - 1) / 2) * width
        axes[0].bar(x + offset, energy, width, label=method)
        axes[1].bar(x + offset, peak, width, label=method)
    for ax, label in zip(axes, ('copper-loss energy per cycle (J)',
                                'peak torque utilisation (%)')):
        ax.set_xticks(x)
        ax.set_xticklabels([r.name for r in robots], rotation=45)
        ax.set_ylabel(label)
        ax.grid(axis='y', alpha=0.3)
    axes[1].axhline(100.0, color='k', lw=0.8, ls='--')
    axes[0].legend()
    fig.suptitle(f'pick-and-place cycle 25/305/25 mm ({cycle.duration:.3f} s)')
    fig.savefig(path, dpi=80)
    plt.close(fig)
