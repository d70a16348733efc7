"""The design tool's pure parts (redelta_studies.design): the task and the motor catalogue
(bad input named by file and key, exit 2), the variables and the robots they decode to, an
evaluation against the project's own studies on the eleven shipped robots (the same numbers),
the written robot YAMLs, and the rotation sweep from 4n-3 to 4n-5 against linear programs."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CONFIG, ROBOTS
from scipy.optimize import linprog

from redelta_core import force_capability, load_robot
from redelta_studies.capability_study import run_capability_study, statistics
from redelta_studies.cli import main
from redelta_studies.cycle_study import run_cycle_study
from redelta_studies.design.evaluation import evaluate_design
from redelta_studies.design.outputs import dominates, pareto_keys, robot_yaml
from redelta_studies.design.schema import TaskError
from redelta_studies.design.space import (Design, build_robot, decode, design_of_robot,
                                          variables)
from redelta_studies.design.sweep import rotation_sweep
from redelta_studies.design.task import load_task
from redelta_studies.energy_study import run_energy_study

SHIPPED = sorted(str(p) for p in ROBOTS.glob('*.yaml'))
EXAMPLE = CONFIG / 'design' / 'study_plane.yaml'
BOX = {'name': 'box', 'motors': str(CONFIG / 'motors.yaml'),
       'references': str(ROBOTS / '*.yaml'),
       'region': {'shape': 'box', 'centre': [0.0, 0.0, -0.775], 'size': [0.4, 0.3, 0.0],
                  'spacing': 0.05},
       'forces': [{'direction': [1, 0, 0], 'force': 20.0},
                  {'direction': [0, -1, 0], 'force': 20.0},
                  {'direction': [0, 0, -1], 'force': 50.0}],
       'gravity': True,
       'search': {'arms': [3, 4, 6], 'patterns': ['symmetric', 'free'],
                  'angle_step': math.pi / 8},
       'limits': {'reach_margin': 0.05, 'conditioning_min': 0.05}}


def write_task(folder, data, name='task.yaml'):
    path = Path(folder) / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope='module')
def box_task(tmp_path_factory):
    return load_task(write_task(tmp_path_factory.mktemp('task'), BOX))


def test_example_task_loads():
    task = load_task(EXAMPLE)
    assert task.name == 'study_plane' and len(task.references) == 11
    assert set(task.motors) >= {'servo_100', 'servo_50', 'servo_10'}
    # the cylinder: the square grid inside, the rim, all on the plane, none outside
    radius = task.region['radius']
    planar = np.linalg.norm(task.points[:, :2], axis=1)
    assert np.all(planar <= radius * (1 + 1e-9)) and np.all(task.points[:, 2] == -0.775)
    assert np.sum(np.isclose(planar, radius)) >= 2 * np.pi * radius / 0.05
    assert len(np.unique(np.round(task.points, 9), axis=0)) == len(task.points)
    np.testing.assert_allclose(np.linalg.norm(task.directions, axis=1), 1.0)
    assert task.energy_cycle.position[0].tolist() == [-0.1525, 0.0, -0.775]


def test_box_region_grid(box_task):
    points = box_task.points
    assert points.shape == (9 * 7, 3)
    np.testing.assert_allclose(points.min(axis=0), [-0.2, -0.15, -0.775])
    np.testing.assert_allclose(points.max(axis=0), [0.2, 0.15, -0.775])


BAD = [
    ({'region': None}, 'region: missing'),
    ({'region': {**BOX['region'], 'spacing': 0}}, 'region.spacing: must be > 0'),
    ({'region': {**BOX['region'], 'shape': 'sphere'}}, 'region.shape: expected one of'),
    ({'region': {**BOX['region'], 'size': [0.1, -0.1, 0]}}, 'region.size[1]: must be >= 0'),
    ({'forces': [{'direction': [0, 0, 0], 'force': 10}]}, 'forces[0].direction: must not be'),
    ({'forces': [{'direction': [0, 0, 1], 'force': -1}]}, 'forces[0].force: must be > 0'),
    ({'forces': [{'direction': [0, 0, 1], 'forse': 1}]}, 'forces[0].forse: unknown key'),
    ({'search': {'arms': [2, 4]}}, 'search.arms[0]: expected an integer >= 3'),
    ({'search': {'arms': [4], 'motors': ['servo_999']}}, "search.motors[0]: 'servo_999' is"),
    ({'search': {'arms': [4], 'patterns': ['spiral']}}, 'search.patterns[0]: expected one'),
    ({'search': {'arms': [4], 'geometry': {'forearm_length': [1.0, 0.5]}}},
     'search.geometry.forearm_length: expected [low, high]'),
    ({'objectives': ['speed']}, 'objectives[0]: expected one of'),
    ({'limits': {'reach_margin': 2}}, 'limits.reach_margin: must be <= 0.99'),
    ({'cycle': {'payload': 'heavy'}}, "cycle.payload: expected a number, got 'heavy'"),
    ({'cycle': {'blend_radius': 0.5}}, 'cycle: blend radius 0.5 m'),
    ({'gravity': 'yes'}, 'gravity: expected true or false'),
    ({'references': 'nowhere/*.yaml'}, "references: 'nowhere/*.yaml' matches no file"),
    ({'motors': 'missing.yaml'}, 'missing.yaml: <file>: cannot read'),
    ({'colour': 'red'}, 'colour: unknown key'),
]


@pytest.mark.parametrize('change, message', BAD)
def test_bad_task_names_file_and_key(tmp_path, change, message):
    data = {**BOX, **change}
    data = {key: value for key, value in data.items() if value is not None}
    path = write_task(tmp_path, data)
    with pytest.raises(TaskError) as error:
        load_task(path)
    assert message in str(error.value)
    if not message.startswith('missing.yaml'):
        assert str(error.value).startswith(f'{path}: ')


def test_bad_motor_catalogue(tmp_path):
    catalogue = yaml.safe_load((CONFIG / 'motors.yaml').read_text())
    catalogue['motors']['servo_50']['stiffness'] = 0.0
    (tmp_path / 'motors.yaml').write_text(yaml.safe_dump(catalogue))
    path = write_task(tmp_path, {**BOX, 'motors': 'motors.yaml'})
    with pytest.raises(TaskError, match=r'motors.yaml: motors.servo_50.stiffness: must be > 0'):
        load_task(path)


def test_malformed_task_exits_2_naming_file_and_key(tmp_path, capsys):
    path = tmp_path / 'broken.yaml'
    path.write_text('name: x\nregion: [1, 2\n')
    assert main(['design', str(path), '--output', str(tmp_path / 'o'), '--quiet']) == 2
    assert f'redelta design: error: {path}: <file>: invalid YAML' in capsys.readouterr().err
    path = write_task(tmp_path, {**BOX, 'forces': [{'direction': [1, 0], 'force': 5}]}, 'b.yaml')
    assert main(['design', str(path), '--output', str(tmp_path / 'o'), '--quiet']) == 2
    assert (f'{path}: forces[0].direction: expected a list of 3 numbers'
            in capsys.readouterr().err)
    assert main(['design', str(EXAMPLE), '--output', str(tmp_path / 'o'), '--resume',
                 '--quiet']) == 2
    assert '--resume: no checkpoint' in capsys.readouterr().err


def test_variables_decode_to_designs(box_task):
    names = variables(box_task)
    assert {'arms', 'pattern', 'rotation', 'angle_5', 'motor_5'} <= set(names)
    gene = {'arms': 4, 'pattern': 'symmetric', 'rotation': 2,
            **{f'angle_{i}': 0 for i in range(6)},
            **{f'motor_{i}': 'servo_100' for i in range(6)}}
    design = decode(gene, box_task)
    assert design.angles == tuple(math.pi / 4 + 2 * math.pi * i / 4 for i in range(4))
    robot = build_robot(design, box_task)
    shipped = load_robot(ROBOTS / '4n-5.yaml')
    np.testing.assert_allclose(robot.angles, shipped.angles, rtol=0, atol=1e-15)
    free = decode({**gene, 'pattern': 'free', 'angle_0': 15, 'angle_1': 1, 'angle_2': 9,
                   'angle_3': 7, 'motor_0': 'servo_50'}, box_task)
    assert free.angles == tuple(k * math.pi / 8 for k in (1, 7, 9, 15))
    assert free.motors == ('servo_100', 'servo_100', 'servo_100', 'servo_50')
    # the same robot whatever the variables: rotated by a whole period, arms relabelled
    turned = decode({**gene, 'rotation': 6}, box_task)
    assert turned.key() == design.key() and free.key() != design.key()


def test_shipped_robots_are_designs(box_task, tmp_path):
    """Every shipped robot is a design of the catalogue: built back from its variables it is
    the same robot, and its YAML as written loads to that robot."""
    for path in SHIPPED:
        shipped = load_robot(path)
        design, motors = design_of_robot(shipped, box_task)
        built = build_robot(design, box_task, shipped.name)
        for field in ('angles', 'torque_max', 'torque_min', 'torque_constant',
                      'winding_resistance', 'upper_arm_inertia', 'upper_arm_mass',
                      'upper_arm_com', 'forearm_rod_mass', 'elbow_mass', 'base_radius',
                      'platform_radius', 'upper_arm_length', 'forearm_length', 'gravity'):
            np.testing.assert_array_equal(getattr(built, field), getattr(shipped, field))
        assert built.platform_mass == shipped.platform_mass
        record, _ = evaluate_design(design, box_task)
        written = tmp_path / f'{shipped.name}.yaml'
        written.write_text(robot_yaml(design, box_task, shipped.name, record))
        again = load_robot(written)
        for field in ('angles', 'torque_max', 'upper_arm_inertia', 'forearm_rod_mass'):
            np.testing.assert_array_equal(getattr(again, field), getattr(shipped, field))


def test_evaluation_equals_the_studies(box_task, tmp_path):
    """The design evaluation of each shipped robot, rebuilt from its variables, gives the
    numbers of `redelta capability` (its force map on the plane, with gravity), `redelta cycle`
    (torque-limited optimum) and `redelta energy` (qp-energy) run on the shipped YAML."""
    run_capability_study(SHIPPED, tmp_path / 'cap', plane_z=-0.775, spacing=0.3,
                         plane_spacing=0.05, methods=('optimal',), gravity=True, margin=0.05,
                         plots=False, progress=False)
    cycle = run_cycle_study(SHIPPED, tmp_path / 'cyc', jerk_max=None, plots=False,
                            progress=False)['results']
    energy = run_energy_study(SHIPPED, tmp_path / 'en', plots=False, progress=False)['results']
    for path in SHIPPED:
        robot = load_robot(path)
        design, _ = design_of_robot(robot, box_task)
        record, timings = evaluate_design(design, box_task)
        assert record['feasible'], record['reasons']
        assert set(timings) >= {'capability', 'stiffness', 'cycle', 'energy'}
        plane = np.load(tmp_path / 'cap' / f'force_map_{robot.name}.npz')
        index = {tuple(np.round(p, 9)): i for i, p in enumerate(plane['points'])}
        rows = [index[tuple(np.round(p, 9))] for p in box_task.points]
        for panel in ('x', 'y', 'z', 'isotropic'):
            values = plane[f'optimal_{panel}'][rows]
            assert np.all(np.isfinite(values))
            mine = record['capability']['statistics'][panel]
            for key, value in statistics(values).items():
                assert mine[key] == pytest.approx(value, rel=1e-9)
        assert record['objectives']['cycle_time'] == pytest.approx(
            cycle[robot.name][0].cycle_time_s, rel=1e-12)
        assert record['cycle']['copper_energy_j'] == pytest.approx(
            cycle[robot.name][0].copper_energy_j, rel=1e-12)
        assert record['objectives']['energy'] == pytest.approx(
            energy[robot.name]['qp-energy']['energy_J'], rel=1e-12)
        for requirement, direction in zip(record['capability']['requirements'],
                                          box_task.directions):
            direct = force_capability(robot, box_task.points, direction, gravity=True)
            assert requirement['worst'] == pytest.approx(direct.min(), rel=1e-12)
        assert record['objectives']['force_margin'] == pytest.approx(
            min(r['worst'] / r['force'] for r in record['capability']['requirements']) - 1.0,
            rel=1e-12)


def test_infeasible_designs_say_why(box_task):
    geometry = dict(box_task.search.geometry)
    crowded = Design('free', None, (0.0, 0.1, 2.0, 4.0), ('servo_100',) * 4, geometry)
    record, _ = evaluate_design(crowded, box_task)
    assert not record['feasible'] and 'apart' in record['reasons'][0]
    assert record['constraints']['arm_gap'] > 0
    weak = Design('symmetric', 0.0, tuple(2 * math.pi * i / 3 for i in range(3)),
                  ('servo_10',) * 3, geometry)
    record, _ = evaluate_design(weak, box_task)
    assert not record['feasible'] and record['constraints']['force'] > 0
    assert any('missed' in reason for reason in record['reasons'])
    assert record['objectives']['cycle_time'] is None          # skipped when infeasible
    short = Design('symmetric', 0.0, tuple(2 * math.pi * i / 3 for i in range(3)),
                   ('servo_100',) * 3, {**geometry, 'forearm_length': 0.45})
    record, _ = evaluate_design(short, box_task)
    assert not record['feasible'] and record['constraints']['reach'] > 0


def test_pareto_filter_and_dominance():
    class State:
        records = {}
    values = {'a': (1.0, 5.0), 'b': (2.0, 2.0), 'c': (2.0, 3.0), 'd': (2.0, 2.0),
              'e': (0.5, 9.0)}
    State.records = {key: {'feasible': key != 'e',
                           'objectives': {'cycle_time': v[0], 'energy': v[1]}}
                     for key, v in values.items()}
    assert pareto_keys(State, ('cycle_time', 'energy')) == ['a', 'b', 'd']
    assert dominates(np.array([1.0, 2.0]), np.array([1.0, 3.0]))
    assert not dominates(np.array([1.0, 2.0]), np.array([1.0, 2.0]))


def test_rotation_sweep_from_4n3_to_4n5(tmp_path):
    """4n-3's arms rotated together by 0 .. pi/4 end at 4n-5; at the centre the x and y
    capability grow by sqrt(2) - 1 at the same z, and every step of the curve is the linear
    program's optimum."""
    task = load_task(write_task(tmp_path, {**BOX, 'gravity': False}))
    sweep = rotation_sweep(load_robot(ROBOTS / '4n-3.yaml'), task, steps=9,
                           span=math.pi / 4)
    gain = sweep['gain_end_over_start']['centre']
    assert gain['x'] == pytest.approx(math.sqrt(2) - 1, rel=1e-9)
    assert gain['y'] == pytest.approx(math.sqrt(2) - 1, rel=1e-9)
    assert gain['z'] == pytest.approx(0.0, abs=1e-9)
    four3 = rotation_sweep(load_robot(ROBOTS / '4n-3.yaml'), task, steps=2, span=1e-300)
    four5 = rotation_sweep(load_robot(ROBOTS / '4n-5.yaml'), task, steps=2, span=1e-300)
    for kind in ('centre', 'median', 'worst'):
        for panel in ('x', 'y', 'z'):
            assert sweep[kind][panel][0] == pytest.approx(four3[kind][panel][0], rel=1e-12)
            assert sweep[kind][panel][-1] == pytest.approx(four5[kind][panel][0], rel=1e-9)
    assert np.all(np.diff(sweep['centre']['x']) > 0)
    robot = load_robot(ROBOTS / '4n-3.yaml')
    centre = np.array(task.region['centre'])
    for theta, expected in zip(sweep['rotation'], sweep['centre']['x']):
        turned = replace(robot, angles=robot.angles + theta)
        jac = turned.jacobian(centre)
        # max lambda: J^T tau = lambda e (e = +x and -x), |tau_i| <= tau_max_i
        best = []
        for sense in (1.0, -1.0):
            result = linprog(np.r_[np.zeros(turned.n), -1.0],
                             A_eq=np.c_[jac.T, -sense * np.eye(3)[:, [0]]], b_eq=np.zeros(3),
                             bounds=[(lo, hi) for lo, hi in zip(turned.torque_min,
                                                                turned.torque_max)]
                             + [(0, None)], method='highs')
            best.append(-result.fun)
        assert expected == pytest.approx(min(best), rel=1e-7)


def test_sweep_command(tmp_path, capsys):
    path = write_task(tmp_path, {**BOX, 'gravity': False})
    assert main(['design', str(path), '--sweep-rotation', str(ROBOTS / '4n-3.yaml'),
                 '--sweep-steps', '5', '--output', str(tmp_path / 'sweep')]) == 0
    out = capsys.readouterr().out
    assert 'at the centre x +41.4 %, y +41.4 %, z +0.0 %' in out
    data = json.loads((tmp_path / 'sweep' / 'sweep_4n-3.json').read_text())
    assert len(data['rotation']) == 5 and data['rotation'][-1] == pytest.approx(math.pi / 4)
    assert (tmp_path / 'sweep' / 'sweep_4n-3.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('count, workers', [(1, 1), (7, 2), (40, 2), (48, 2), (256, 32),
                                            (5, 8), (1000, 3)])
def test_guided_batches_cover_the_items_in_order_and_end_in_single_items(count, workers):
    from redelta_studies.design.execution import GUIDED_SHARE, batches, guided_sizes
    sizes = guided_sizes(count, workers)
    items = list(range(count))
    assert [i for batch in batches(items, sizes) for i in batch] == items
    assert all(size >= 1 for size in sizes) and sizes == sorted(sizes, reverse=True)
    # the last batch of every worker holds one item: no worker is left with a long tail
    assert sizes[-min(workers, count):] == [1] * min(workers, count)
    share = GUIDED_SHARE * workers
    left = count
    for size in sizes:                 # no batch takes more than its share of what is left
        assert size <= max(1, math.ceil(left / share))
        left -= size
    if count > share:                  # few tasks: about share * (ln(count / share) + 1)
        assert len(sizes) <= share * (math.log(count / share) + 1) + 1, sizes


def test_fixed_batches_and_the_serial_executor_keep_the_order():
    from redelta_studies.design.execution import SerialExecutor, batches, fixed_sizes
    assert fixed_sizes(10, 4) == [4, 4, 2] and fixed_sizes(0, 3) == []
    assert batches(list('abcdefghij'), [4, 4, 2]) == [list('abcd'), list('efgh'), list('ij')]
    calls = []

    def square(task, batch):
        calls.append(len(batch))
        return [task * item ** 2 for item in batch]
    assert SerialExecutor(batch_size=3).run(square, 2, range(7)) == [2 * i * i for i in range(7)]
    assert calls == [3, 3, 1]
