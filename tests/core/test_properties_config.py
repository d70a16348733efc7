"""Property-based tests (hypothesis) of the robot YAML loader against corrupted files.

Each example takes the parsed dict of a shipped robot file, applies ONE corruption (a drawn
field and a drawn kind: wrong type, negative, zero, larger, NaN, inf, missing, unknown extra
key, too few arms, duplicate joint name, duplicate angle), writes it out and loads it.  The
expected outcome is worked out here from the schema in docs/config.md ("Robot YAML schema"), not
from the loader: either a RobotConfigError whose key is the offending field and whose message
names the file, or a robot that carries the new value.  Any other exception fails.
"""

import math
from itertools import count

import pytest
import yaml
from hypothesis import given, note, settings
from hypothesis import strategies as st

from redelta_core import RobotConfigError, load_robot
from robot_reference import ROBOT_FILES, ROBOT_IDS

pytestmark = pytest.mark.parametrize('name', ROBOT_IDS)

GEOMETRY = ('base_radius', 'platform_radius', 'upper_arm_length', 'forearm_length')
ARM_INERTIA = ('upper_arm_mass', 'upper_arm_com', 'upper_arm_inertia', 'forearm_rod_mass',
               'elbow_mass')
ACTUATOR = ('angle', 'torque_max', 'torque_constant', 'winding_resistance')
POSITIVE = {'torque_max', 'torque_constant', 'winding_resistance', *GEOMETRY}
NON_NEGATIVE = {'platform_mass', *ARM_INERTIA}
# Couples with upper_arm_inertia >= upper_arm_mass upper_arm_com^2.
COUPLED = ('upper_arm_inertia', 'upper_arm_mass', 'upper_arm_com')
ALLOWED = {'': {'name', 'arms', 'geometry', 'inertia', 'gravity'},
           'geometry.': set(GEOMETRY), 'inertia.': {'platform_mass', *ARM_INERTIA},
           'arm': {*ACTUATOR, 'torque_min', 'joint_name', *GEOMETRY, *ARM_INERTIA}}
WRONG_TYPES = st.sampled_from(['0.5', 'abc', [], [1.0], {}, {'a': 1.0}, None, True, False])
ANGLE_TOLERANCE = 1e-9
FILE_NUMBER = count()


def source(name):
    return yaml.safe_load(ROBOT_FILES[ROBOT_IDS.index(name)].read_text())


def shared_or_own(data, index, key):
    """(label, value) that arm ``index`` uses for a geometry or inertia key."""
    arm = data['arms'][index]
    if key in arm:
        return f'arms[{index}].{key}', arm[key]
    block = 'geometry' if key in GEOMETRY else 'inertia'
    return f'{block}.{key}', data[block][key]


def joint_names(data):
    return [arm.get('joint_name', f'arm_{i + 1}_joint') for i, arm in enumerate(data['arms'])]


def first_duplicate(values, changed, same):
    """(later, earlier) indices of the first pair the loader meets (outer loop over the later
    index, inner over the earlier) among those involving ``changed``, or None."""
    for later in range(len(values)):
        for earlier in range(later):
            if changed in (later, earlier) and same(values[later], values[earlier]):
                return later, earlier
    return None


def same_angle(a, b):
    return abs(math.remainder(a - b, 2.0 * math.pi)) < ANGLE_TOLERANCE


def inertia_violation(data):
    """Label of upper_arm_inertia of the first arm whose inertia about the joint is below
    m r_c^2 (impossible for a body), or None."""
    for index in range(len(data['arms'])):
        label, inertia = shared_or_own(data, index, 'upper_arm_inertia')
        mass, com = (shared_or_own(data, index, key)[1] for key in COUPLED[1:])
        if inertia < mass * com**2 * (1.0 - 1e-12):
            return label
    return None


def numeric(draw, data, container, key, label, schema_key, kind, original):
    """Corrupt the number container[key] (a copy of ``data``'s) by ``kind``; returns the
    schema's verdict for ``schema_key``: ('reject', key, fragments) or ('accept', new value),
    for the caller to turn into a read-back check."""
    if kind == 'wrong_type':
        container[key] = draw(WRONG_TYPES)
        return ('reject', label, ('expected a number',))
    if kind in ('nan', 'inf'):
        container[key] = draw(st.sampled_from([math.nan] if kind == 'nan'
                                              else [math.inf, -math.inf]))
        return ('reject', label, ('finite',))
    magnitude = draw(st.floats(1e-3, 1e3))
    value = {'negative': -magnitude, 'zero': 0.0,
             'larger': original * draw(st.floats(1.0, 10.0))}[kind]
    if schema_key == 'torque_min' and kind == 'negative':
        value = magnitude          # the wrong sign for a lower limit
    container[key] = value
    if schema_key in POSITIVE and value <= 0.0:
        return ('reject', label, ('> 0',))
    if schema_key in NON_NEGATIVE and value < 0.0:
        return ('reject', label, ('>= 0',))
    if schema_key == 'torque_min' and value > 0.0:
        return ('reject', label, ('<= 0',))
    if schema_key in COUPLED:
        violated = inertia_violation(data)
        if violated is not None:
            return ('reject', violated, (label,))
    return ('accept', value)


@st.composite
def corruptions(draw, name):
    """(data, expected): expected is ('reject', key, fragments the message must hold) or
    ('accept', check) with check(robot) true when the change arrived in the robot."""
    data = source(name)
    n = len(data['arms'])
    field = draw(st.sampled_from(['name', 'arm', 'arm', 'arm', 'geometry', 'inertia',
                                  'gravity', 'container', 'unknown', 'arms_short',
                                  'drop_arm', 'duplicate_joint_name', 'duplicate_angle']))
    if field == 'container':
        where = draw(st.sampled_from(['<root>', 'arms', 'arms[i]', 'geometry', 'inertia',
                                      'gravity']))
        # Every type but the right one: a list is right for arms and gravity, a mapping for
        # the rest.
        wrong = {} if where in ('arms', 'gravity') else []
        value = draw(st.sampled_from(['abc', None, True, 3.0, wrong]))
        if where == '<root>':
            return value, ('reject', '<root>', ())
        if where == 'arms[i]':
            index = draw(st.integers(0, n - 1))
            data['arms'][index] = value
            return data, ('reject', f'arms[{index}]', ())
        data[where] = value
        return data, ('reject', where, ())
    if field == 'unknown':
        prefix = draw(st.sampled_from(['', 'geometry.', 'inertia.', 'arm']))
        key = draw(st.text('abcdefghijklmnopqrstuvwxyz_', min_size=1, max_size=12))
        key = key if key not in ALLOWED[prefix] else key + '_x'
        if prefix == 'arm':
            index = draw(st.integers(0, n - 1))
            data['arms'][index][key] = 1.0
            return data, ('reject', f'arms[{index}].{key}', ('unknown key',))
        (data if prefix == '' else data[prefix[:-1]])[key] = 1.0
        return data, ('reject', f'{prefix}{key}', ('unknown key',))
    if field == 'arms_short':
        data['arms'] = data['arms'][:draw(st.integers(0, 2))]
        return data, ('reject', 'arms', ('at least 3',))
    if field == 'drop_arm':
        # One arm fewer is a valid robot while three remain; the joint names are explicit so
        # that the others keep theirs.
        names = joint_names(data)
        index = draw(st.integers(0, n - 1))
        for arm, joint in zip(data['arms'], names):
            arm['joint_name'] = joint
        del data['arms'][index]
        if n - 1 < 3:
            return data, ('reject', 'arms', ('at least 3',))
        rest = tuple(names[:index] + names[index + 1:])
        return data, ('accept', lambda robot: robot.joint_names == rest)
    if field == 'duplicate_joint_name':
        first, second = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2,
                                      unique=True))
        data['arms'][second]['joint_name'] = joint_names(data)[first]
        return data, ('reject', f'arms[{max(first, second)}].joint_name', ('duplicate',))
    if field == 'duplicate_angle':
        first, second = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2,
                                      unique=True))
        turns = draw(st.integers(-2, 2))
        data['arms'][second]['angle'] = data['arms'][first]['angle'] + 2.0 * math.pi * turns
        return data, ('reject', f'arms[{max(first, second)}].angle',
                      (f'arms[{min(first, second)}]',))
    if field == 'name':
        kind = draw(st.sampled_from(['wrong_type', 'text', 'blank', 'missing']))
        if kind == 'missing':
            del data['name']
            return data, ('reject', 'name', ('missing',))
        if kind == 'wrong_type':
            data['name'] = draw(st.one_of(WRONG_TYPES.filter(lambda v: not isinstance(v, str)),
                                          st.floats()))
            return data, ('reject', 'name', ())
        if kind == 'blank':
            data['name'] = draw(st.sampled_from(['', ' ', '\t ']))
            return data, ('reject', 'name', ())
        text = draw(st.text(st.characters(codec='utf-8', exclude_categories=(
            'Cs', 'Cc', 'Zl', 'Zp', 'Zs')), min_size=1, max_size=20))
        data['name'] = ' ' + text + ' '
        return data, ('accept', lambda robot: robot.name == text)
    if field == 'gravity':
        index = draw(st.integers(0, 2))
        kind = draw(st.sampled_from(['wrong_type', 'nan', 'inf', 'missing', 'extra', 'negative',
                                     'zero', 'larger']))
        if kind in ('missing', 'extra'):
            data['gravity'] = (data['gravity'][:index] + data['gravity'][index + 1:]
                               if kind == 'missing' else data['gravity'] + [0.0])
            return data, ('reject', 'gravity', ('3 numbers',))
        outcome = numeric(draw, data, data['gravity'], index, f'gravity[{index}]', 'gravity',
                          kind, data['gravity'][index])
        if outcome[0] == 'accept':
            return data, ('accept', lambda robot: robot.gravity[index] == outcome[1])
        return data, outcome
    if field in ('geometry', 'inertia'):
        keys = GEOMETRY if field == 'geometry' else ('platform_mass', *ARM_INERTIA)
        key = draw(st.sampled_from(keys))
        label = f'{field}.{key}'
        kinds = ['wrong_type', 'nan', 'inf', 'missing', 'negative', 'zero']
        # A larger length may leave no point that every arm reaches: that error names the
        # geometry as a whole, no single key being at fault.
        kind = draw(st.sampled_from(kinds if field == 'geometry' else kinds + ['larger']))
        if kind == 'missing':
            del data[field][key]
            return data, ('reject', label, ('missing',))
        shadowed = key != 'platform_mass' and draw(st.booleans())
        if shadowed:
            # Every arm overrides the shared value with the number it had: the same robot,
            # and the shared value still has to be valid.
            for arm in data['arms']:
                arm.setdefault(key, data[field][key])
        outcome = numeric(draw, data, data[field], key, label, key, kind, data[field][key])
        if outcome[0] == 'reject':
            return data, outcome
        value = outcome[1]
        if key == 'platform_mass':
            return data, ('accept', lambda robot: robot.platform_mass == value)
        expected = [arm.get(key, value) for arm in data['arms']]
        return data, ('accept', lambda robot: list(getattr(robot, key)) == expected)
    # One entry of one arm.
    index = draw(st.integers(0, n - 1))
    arm = data['arms'][index]
    key = draw(st.sampled_from(sorted(ALLOWED['arm'])))
    label = f'arms[{index}].{key}'
    if key == 'joint_name':
        kind = draw(st.sampled_from(['wrong_type', 'missing', 'text']))
    else:
        kinds = ['wrong_type', 'missing', 'nan', 'inf', 'negative', 'zero']
        kind = draw(st.sampled_from(kinds if key in GEOMETRY else kinds + ['larger']))
    if kind == 'missing':
        arm.pop(key, None)
        if key in ACTUATOR:
            return data, ('reject', label, ('missing',))
        if key in COUPLED and inertia_violation(data) is not None:
            return data, ('reject', inertia_violation(data), ())
        default = {'joint_name': f'arm_{index + 1}_joint',
                   'torque_min': -arm['torque_max']}.get(key)
        attribute = {'joint_name': 'joint_names'}.get(key, key)
        if default is None:
            default = shared_or_own(data, index, key)[1]
        return data, ('accept', lambda robot: getattr(robot, attribute)[index] == default)
    if key == 'joint_name':
        if kind == 'wrong_type':
            arm[key] = draw(st.one_of(WRONG_TYPES.filter(lambda v: not isinstance(v, str)),
                                      st.just('')))
            return data, ('reject', label, ())
        text = draw(st.text('abcdefghijklmnopqrstuvwxyz_0123456789', min_size=1, max_size=12))
        arm[key] = text
        pair = first_duplicate(joint_names(data), index, lambda a, b: a == b)
        if pair is not None:
            return data, ('reject', f'arms[{pair[0]}].joint_name', ('duplicate',))
        return data, ('accept', lambda robot: robot.joint_names[index] == text)
    if key in arm:
        original = arm[key]
    elif key == 'torque_min':
        original = -arm['torque_max']
    else:
        original = shared_or_own(data, index, key)[1]
    outcome = numeric(draw, data, arm, key, label, key, kind, original)
    if outcome[0] == 'reject':
        return data, outcome
    value = outcome[1]
    if key == 'angle':
        angles = [entry['angle'] for entry in data['arms']]
        pair = first_duplicate(angles, index, same_angle)
        if pair is not None:
            return data, ('reject', f'arms[{pair[0]}].angle', (f'arms[{pair[1]}]',))
    attribute = 'angles' if key == 'angle' else key
    return data, ('accept', lambda robot: getattr(robot, attribute)[index] == value)


@settings(max_examples=40)
@given(data=st.data())
def test_corrupted_robot_file_is_rejected_by_key_or_loaded_as_written_validation(
        name, data, tmp_path_factory):
    corrupted, expected = data.draw(corruptions(name), label='corruption')
    text = yaml.safe_dump(corrupted)
    # The test's own serialisation must be faithful, or the loader would see another file.
    assert yaml.safe_dump(yaml.safe_load(text)) == text
    path = tmp_path_factory.getbasetemp() / f'corrupt-{name}-{next(FILE_NUMBER)}.yaml'
    path.write_text(text)
    note(f'{path}:\n{text}')
    if expected[0] == 'reject':
        _, key, fragments = expected
        with pytest.raises(RobotConfigError) as info:
            load_robot(path)
        message = str(info.value)
        assert info.value.key == key, message
        assert message.startswith(f'{path}: {key}: ')
        for fragment in fragments:
            assert fragment in message, message
    else:
        robot = load_robot(path)
        assert expected[1](robot), robot
