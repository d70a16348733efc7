"""The design search (redelta_studies.design, `redelta design`): the cost of one evaluation on
the study-like task (config/design/study_plane.yaml) split by objective (the checks of reach and
conditioning, the capability over the region, the stiffness, the time-optimal cycle, the
fixed-limit energy; medians over the eleven shipped robots and random feasible designs, in one
process), evaluations per second with 1 and 2 Dask workers measured side by side (interleaved
rounds, each measurement on a LocalCluster started and warmed for it; medians, their ratio and
the median of each round's ratio; the machine's load average before and after them, the CPU
time the workers got per second of wall time, the evaluations per CPU second, and the ratio two
idle workers could reach on the same batches), the Dask overhead per task at the batch lengths
the search uses (wall time less the time inside the evaluations, on the 1-worker cluster, per
task; and an empty task's round trip), the wall time of the pinned small run (population 8, 2
generations, 2 workers), and the example search of docs/design.md (population 40, 20
generations, seed 1, 2 workers): its wall time, its counts and, per Table-1 robot, the Pareto
design that dominates it and the smallest of its improvements (the figure the long test
tests/integration/test_design_search.py asserts; docs/testing.md).  Also the size of the
stiffness's internal-torque term next to J^T diag(k) J for the shipped robots with the
catalogue's motors over the task's region (spectral norms, largest ratio): holding the platform
against gravity, with the largest internal preload the motors allow (a null-space torque whose
largest entry is at its limit) and the bound with every motor at its nominal torque,
sum_i tau_max,i |H_i|.
"""

import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / 'config' / 'design' / 'study_plane.yaml'
RANDOM_DESIGNS = 37
ROUNDS = 5
EMPTY_TASKS = 40
EXAMPLE_POPULATION, EXAMPLE_GENERATIONS = 40, 20


def _empty(task, batch):
    return [None for _ in batch]


def _designs(task):
    """The shipped robots as designs, then random feasible ones (seeded): a fixed set whose
    every member costs a full evaluation.
    """
    from redelta_core import load_robot
    from redelta_studies.design.evaluation import evaluate_design
    from redelta_studies.design.space import decode, design_of_robot, variables
    designs = [design_of_robot(load_robot(path), task)[0] for path in task.references]
    rng = np.random.default_rng(7)
    space = variables(task)
    while len(designs) < len(task.references) + RANDOM_DESIGNS:
        gene = {}
        for name, var in space.items():
            gene[name] = var.sample(1, random_state=rng)[0]
        design = decode(gene, task)
        if evaluate_design(design, task)[0]['feasible']:
            designs.append(design)
    return designs


def _per_objective(task, designs):
    from redelta_studies.design.evaluation import evaluate_design
    for design in designs[:2]:
        evaluate_design(design, task)                  # compile and cache first
    timings = [evaluate_design(design, task)[1] for design in designs]
    return {stage: 1e3 * float(np.median([t[stage] for t in timings]))
            for stage in ('checks', 'capability', 'stiffness', 'cycle', 'energy', 'total')}


def _two_worker_bound(costs, sizes):
    """The most two workers can gain on these evaluations (s each, in order) cut into
    batches of the lengths ``sizes``: their sum over the makespan of the batches handed out in
    order, each to the worker free first (no overhead, no other load).
    """
    from redelta_studies.design.execution import batches
    free = [0.0, 0.0]
    for batch in batches(costs, sizes):
        free[free.index(min(free))] += sum(batch)
    return sum(costs) / max(free)


def _measure(task, designs, workers, warm):
    """One measurement on a LocalCluster of ``workers`` started for it, as a search runs one
    (an idle second cluster beside it takes CPU from the measured workers), warmed on the
    first ``warm`` designs (kernels loaded on every worker): (evaluations per s, the workers'
    CPU time per s of wall time, the results, the batch lengths, and on 1 worker the
    empty-task round trip ms per task, else None).
    """
    from redelta_studies.design.execution import DaskExecutor
    with DaskExecutor(workers=workers) as executor:
        executor.evaluate(task, designs[:warm])
        cpu = executor.client.run(time.process_time)
        started = time.perf_counter()
        results = executor.evaluate(task, designs)
        wall = time.perf_counter() - started
        cpu_after = executor.client.run(time.process_time)
        empty = None
        if workers == 1:
            started = time.perf_counter()
            executor.run(_empty, task, list(range(EMPTY_TASKS)))
            empty = 1e3 * (time.perf_counter() - started) / len(executor.sizes(EMPTY_TASKS))
        sizes = executor.sizes(len(designs))
    cores = sum(cpu_after[w] - cpu[w] for w in cpu) / wall
    return len(designs) / wall, cores, results, sizes, empty


def _throughput(task, designs, warm):
    load_before = os.getloadavg()[0]
    rates, cores = {1: [], 2: []}, {1: [], 2: []}
    overhead, on_worker, bounds, empty, sizes = [], [], [], [], {}
    for round_ in range(ROUNDS):
        for workers in ((1, 2) if round_ % 2 == 0 else (2, 1)):
            rate, used, results, sizes[workers], empty_ms = _measure(task, designs, workers,
                                                                     warm)
            rates[workers].append(rate)
            cores[workers].append(used)
            if workers == 1:
                costs = [timing['total'] for _, timing in results]
                overhead.append(1e3 * (len(designs) / rate - sum(costs)) / len(sizes[1]))
                on_worker.append(1e3 * float(np.mean(costs)))
                empty.append(empty_ms)
        bounds.append(_two_worker_bound(costs, sizes[2]))
    per_1, per_2 = float(np.median(rates[1])), float(np.median(rates[2]))
    paired = [two / one for one, two in zip(rates[1], rates[2])]
    return {'evaluations_per_s_1_worker': per_1, 'evaluations_per_s_2_workers': per_2,
            'speedup_2_over_1_workers': per_2 / per_1,
            'speedup_2_over_1_paired': {'median': float(np.median(paired)),
                                        'min': float(min(paired)), 'max': float(max(paired))},
            'speedup_2_over_1_bound_from_batches': float(np.median(bounds)),
            'cores_used_1_worker': float(np.median(cores[1])),
            'cores_used_2_workers': float(np.median(cores[2])),
            'evaluations_per_cpu_s': {
                f'{w}_worker{"s" if w > 1 else ""}': float(np.median(
                    [r / c for r, c in zip(rates[w], cores[w])])) for w in (1, 2)},
            'evaluation_ms_mean_on_1_worker': float(np.median(on_worker)),
            'dask_overhead_ms_per_task': float(np.median(overhead)),
            'empty_task_round_trip_ms': float(np.median(empty)),
            'batch_sizes_1_worker': sizes[1], 'batch_sizes_2_workers': sizes[2],
            'designs_per_round': len(designs), 'rounds': ROUNDS,
            'load_average_1min': {'before': load_before, 'after': os.getloadavg()[0]}}


def _preload_term(task):
    from redelta_core import load_robot
    from redelta_core.stiffness import stiffness_terms
    from redelta_studies.design.evaluation import holding_torques
    from redelta_studies.design.space import design_of_robot
    points, out = task.points, {}
    for path in task.references:
        robot = load_robot(path)
        _, motors = design_of_robot(robot, task)
        stiffness = np.array([m.stiffness for m in motors])
        elastic, geometric = stiffness_terms(robot, points, stiffness,
                                             holding_torques(robot, points, True))
        size = np.linalg.norm(elastic, ord=2, axis=(1, 2))
        jac, hessian = robot.joint_hessians(points)
        preload = 0.0
        for row in range(points.shape[0]):
            for vector in np.linalg.svd(jac[row].T)[2][3:]:
                tau = vector / np.max(np.abs(vector) / robot.torque_max)
                term = np.einsum('i,iab->ab', tau, hessian[row])
                preload = max(preload, np.linalg.norm(term, ord=2) / size[row])
        bound = np.einsum('i,ki->k', robot.torque_max,
                          np.linalg.norm(hessian, ord=2, axis=(2, 3))) / size
        out[robot.name] = {
            'gravity_held': float(np.max(np.linalg.norm(geometric, ord=2, axis=(1, 2)) / size)),
            'largest_preload': float(preload), 'all_at_nominal_bound': float(np.max(bound)),
            'elastic_N_per_m_min': float(np.min(size))}
    return out


def _small_run(output_dir):
    from redelta_studies.design.runner import run_design
    started = time.perf_counter()
    document, summary = run_design(TASK, Path(output_dir) / 'design_small_run', 8, 2, 1,
                                   workers=2, progress=False)
    return {'wall_time_s': time.perf_counter() - started,
            'evaluations': document['evaluations'] + len(document['references']),
            'pareto_designs': len(document['designs'])}


def _example_search(output_dir):
    from redelta_studies.design.runner import run_design
    started = time.perf_counter()
    document, _ = run_design(TASK, Path(output_dir) / 'design_example', EXAMPLE_POPULATION,
                             EXAMPLE_GENERATIONS, 1, workers=2, plots=False, progress=False)
    wall = time.perf_counter() - started
    rows = {row['name']: row['best'] for row in document['comparison']}
    return {'population': EXAMPLE_POPULATION, 'generations': EXAMPLE_GENERATIONS,
            'wall_time_s': wall, 'evaluations': document['evaluations'],
            'feasible': document['feasible'], 'pareto_designs': len(document['designs']),
            'references_dominated': sum(1 for best in rows.values()
                                        if best and best['relation'] == 'dominates'),
            'dominated_by': {name: {'design': best['name'] if best else None,
                                    'smallest_improvement': (
                                        min(v for v in best['improvement'].values()
                                            if v is not None) if best else None)}
                             for name, best in rows.items()}}


def run(output_dir):
    from redelta_studies.design.task import load_task
    task = load_task(TASK)
    designs = _designs(task)
    result = {'region_points': int(task.points.shape[0]),
              'evaluation_ms': _per_objective(task, designs)}
    result['preload_term_over_elastic'] = _preload_term(task)
    result.update(_throughput(task, designs, len(task.references)))
    result['small_run'] = _small_run(output_dir)
    result['example_search'] = _example_search(output_dir)
    result['ten_thousand_evaluations_min'] = _ten_thousand(result)
    return result


def _ten_thousand(result, count=10_000, workers=32):
    """Minutes for ``count`` evaluations: at the measured 1- and 2-worker rates, on two idle
    workers (the bound from the batches), and on ``workers`` workers by docs/design.md's
    T(W) = N (t + o / b) / W with b = 1, without the generations' tails.
    """
    per_1 = result['evaluations_per_s_1_worker']
    t = result['evaluation_ms_mean_on_1_worker'] / 1e3
    o = result['dask_overhead_ms_per_task'] / 1e3
    return {'1_worker': count / per_1 / 60,
            '2_workers': count / result['evaluations_per_s_2_workers'] / 60,
            '2_idle_workers': count / (result['speedup_2_over_1_bound_from_batches'] * per_1)
            / 60,
            f'{workers}_workers_population_{8 * workers}': count * (t + o) / workers / 60}


if __name__ == '__main__':
    import json
    print(json.dumps(run(Path('output/bench')), indent=2))
