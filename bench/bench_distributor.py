"""Torque distributor solve time along a trajectory: p50/p99 for n = 3, 4, 6, pinv and qp.

For each robot, 10^4 consecutive solves along repeated 25/305/25 mm pick-and-place cycles
(ruckig, 1 kHz, W = robot.task_wrench(p, v, a)), the Jacobian computed beforehand (as the
kinematics node provides it).  Cases:
  pinv        min-norm torques
  qp          energy-weighted QP (closed-form fast path when no bound is active)
  qp_preload  QP with a preload band of +-5 % of the smallest motor (alternating signs): a
              bound is active on every call, so every solve goes through the QP solver;
              n = 3 has no null space, so there the band is never realisable and every
              call is the two-stage best effort
  qp_overload QP with W x 4: part of the samples exceed the torque box (best effort)
  qp_with_ik  as qp but solve(p, W) computes J(p) itself (adds robot.jacobian)
The qp cases use the default QP solver, dual_newton (Newton's method on the 3-D dual,
compiled and warm-started, then the compiled best effort of redelta_core.best_effort, and
DAQP where neither answers), and the compiled route: the closed form, the dual Newton and
the best effort with the checks between them in one compiled call
(redelta_core.distribution_kernel); qp_python_route, qp_preload_python_route and
qp_overload_python_route repeat qp, qp_preload and qp_overload with that route off (the
same steps in Python around the kernels, DAQP's two stages for the best effort, as before
it existed), side by side.  Each *_daqp case repeats the case with DAQP alone (exact active
set) and each *_osqp with OSQP (warm-started ADMM), side by side.  ``routes`` counts which
route answered each solve.  solve_time is the wall time measured by the distributor
(time.perf_counter) per call.
"""

import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOLVES = 10_000
WARMUP = 200
REPEATS = 3


def _percentiles(times):
    us = np.asarray(times) * 1e6
    return {'p50_us': float(np.percentile(us, 50)), 'p99_us': float(np.percentile(us, 99)),
            'max_us': float(np.max(us)), 'mean_us': float(np.mean(us))}


def _trajectory(robot, count):
    from redelta_core.energy_study import pick_and_place_cycle
    cycle = pick_and_place_cycle()
    reps = int(np.ceil(count / cycle.t.size))
    pos = np.tile(cycle.position, (reps, 1))[:count]
    vel = np.tile(cycle.velocity, (reps, 1))[:count]
    acc = np.tile(cycle.acceleration, (reps, 1))[:count]
    return pos, robot.task_wrench(pos, vel, acc), robot.jacobian(pos)


def _run_case(robot, pos, wrench, jac, use_jacobian=True, compiled_route=True, **kwargs):
    """REPEATS runs of the same 10^4 solves (fresh distributor each); the figures are the
    medians over the runs (a shared 2-core machine: one run's p99 can catch another
    process), the per-run p99 is kept as well."""
    from redelta_core import TorqueDistributor
    runs = []
    for _ in range(REPEATS):
        dist = TorqueDistributor(robot, **kwargs)
        dist.compiled_route = compiled_route
        for k in range(WARMUP):
            dist.solve(pos[k], wrench[k], jacobian=jac[k])
        dist.reset()
        times, through_solver, statuses, routes = np.empty(len(pos)), 0, {}, {}
        gc.collect()
        wall = time.perf_counter()
        for k in range(len(pos)):
            res = dist.solve(pos[k], wrench[k], jacobian=jac[k] if use_jacobian else None)
            times[k] = res.solve_time
            through_solver += res.solver in ('dual_newton', 'daqp', 'osqp', 'active_set',
                                             'best_effort', 'fallback')
            statuses[res.status.value] = statuses.get(res.status.value, 0) + 1
            routes[res.solver] = routes.get(res.solver, 0) + 1
        wall = time.perf_counter() - wall
        run = _percentiles(times)
        run.update({'solver_fraction': through_solver / len(pos), 'status_counts': statuses,
                    'routes': routes, 'loop_wall_s': wall})
        runs.append(run)
    out = {key: float(np.median([r[key] for r in runs]))
           for key in ('p50_us', 'p99_us', 'max_us', 'mean_us', 'loop_wall_s')}
    out.update({'solves': int(len(pos)), 'repeats': REPEATS,
                'p99_us_runs': [r['p99_us'] for r in runs],
                'p99_us_best_run': float(min(r['p99_us'] for r in runs)),
                'solver_fraction': runs[0]['solver_fraction'],
                'qp_solver': kwargs.get('qp_solver', 'dual_newton')
                if kwargs.get('method') == 'qp' else None,
                'dual_newton_fraction': runs[0]['routes'].get('dual_newton', 0) / len(pos),
                'status_counts': runs[0]['status_counts'], 'routes': runs[0]['routes']})
    return out


def run(output_dir):
    sys.path.insert(0, str(ROOT / 'ros2_ws' / 'src' / 'redelta_core'))
    from redelta_core import load_robot
    results = {'solves_per_case': SOLVES, 'cases': {}}
    for name in ('3n', '4n-1', '6n-3'):
        robot = load_robot(ROOT / 'config' / 'robots' / f'{name}.yaml')
        pos, wrench, jac = _trajectory(robot, SOLVES)
        preload = 0.05 * np.min(robot.torque_max) * (-1.0) ** np.arange(robot.n)
        cases = {
            'pinv': _run_case(robot, pos, wrench, jac, method='pinv'),
            'qp': _run_case(robot, pos, wrench, jac, method='qp'),
            'qp_preload': _run_case(robot, pos, wrench, jac, method='qp', preload=preload),
            'qp_overload': _run_case(robot, pos, 4.0 * wrench, jac, method='qp'),
            'qp_with_ik': _run_case(robot, pos, wrench, jac, use_jacobian=False, method='qp'),
            'qp_python_route': _run_case(robot, pos, wrench, jac, compiled_route=False,
                                         method='qp'),
            'qp_preload_python_route': _run_case(robot, pos, wrench, jac, compiled_route=False,
                                                 method='qp', preload=preload),
            'qp_overload_python_route': _run_case(robot, pos, 4.0 * wrench, jac,
                                                  compiled_route=False, method='qp'),
            'qp_daqp': _run_case(robot, pos, wrench, jac, method='qp', qp_solver='daqp'),
            'qp_preload_daqp': _run_case(robot, pos, wrench, jac, method='qp', preload=preload,
                                         qp_solver='daqp'),
            'qp_overload_daqp': _run_case(robot, pos, 4.0 * wrench, jac, method='qp',
                                          qp_solver='daqp'),
            'qp_osqp': _run_case(robot, pos, wrench, jac, method='qp', qp_solver='osqp'),
            'qp_preload_osqp': _run_case(robot, pos, wrench, jac, method='qp', preload=preload,
                                         qp_solver='osqp'),
            'qp_overload_osqp': _run_case(robot, pos, 4.0 * wrench, jac, method='qp',
                                          qp_solver='osqp'),
        }
        results['cases'][f'n{robot.n}_{name}'] = cases
        for case, figures in cases.items():
            print(f'{name:5s} n={robot.n} {case:12s} p50 {figures["p50_us"]:7.1f} us  p99 '
                  f'{figures["p99_us"]:7.1f} us (best run {figures["p99_us_best_run"]:7.1f})  '
                  f'solver {100 * figures["solver_fraction"]:5.1f}%  {figures["status_counts"]}',
                  flush=True)
    six = results['cases']['n6_6n-3']
    results['qp_p99_us_n6'] = six['qp']['p99_us']
    results['qp_preload_p99_us_n6'] = six['qp_preload']['p99_us']
    results['qp_p99_us_n6_best_run'] = six['qp']['p99_us_best_run']
    results['qp_overload_p99_us_n6'] = six['qp_overload']['p99_us']
    qp_cases = ('qp', 'qp_preload', 'qp_overload', 'qp_with_ik')
    results['qp_p99_us_worst_case'] = max(cases[c]['p99_us'] for cases in
                                          results['cases'].values() for c in qp_cases)
    results['qp_p99_us_worst_case_daqp'] = max(
        cases[c]['p99_us'] for cases in results['cases'].values()
        for c in ('qp_daqp', 'qp_preload_daqp', 'qp_overload_daqp'))
    results['qp_p99_us_worst_case_python_route'] = max(
        cases[c]['p99_us'] for cases in results['cases'].values()
        for c in ('qp_python_route', 'qp_preload_python_route', 'qp_overload_python_route'))
    results['qp_p99_us_worst_case_osqp'] = max(
        cases[c]['p99_us'] for cases in results['cases'].values()
        for c in ('qp_osqp', 'qp_preload_osqp', 'qp_overload_osqp'))
    if hasattr(os, 'getloadavg'):
        results['load_average_1min_at_end'] = os.getloadavg()[0]
    results['target'] = 'qp p99 <= 100 us in every case (qp_p99_us_worst_case)'
    return results


if __name__ == '__main__':
    import json
    print(json.dumps(run(Path('output/bench')), indent=2))
