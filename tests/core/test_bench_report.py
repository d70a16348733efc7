"""bench/run.py --merge and bench/report.py: a rerun of some modules on top of a full run keeps
the other modules' figures, and the document names the commit and date of each module that
was measured later."""

import importlib.util
import json
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / 'bench'


def _module(name):
    spec = importlib.util.spec_from_file_location(f'bench_{name}_under_test', BENCH / f'{name}.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_merged_rerun_keeps_the_other_modules_and_names_its_commit(tmp_path):
    run, report = _module('run'), _module('report')
    full = {'commit': 'aaaa111', 'command': 'python bench/run.py --output out',
            'results': {'wire': {'round_trip_p50_us': 175.0}, 'design': {'rate': 3.0}}}
    rerun = {'commit': 'bbbb222', 'date': '2026-12-24',
             'command': 'python bench/run.py --only design --merge', 'results': {},
             'modules': {}}
    merged = run._merged(full, rerun, '2026-12-23')
    merged['results']['design'] = {'rate': 4.0}
    merged['modules']['design'] = {'commit': 'bbbb222', 'date': '2026-12-24'}
    assert list(merged['results']) == ['wire', 'design']
    assert merged['results']['wire'] == {'round_trip_p50_us': 175.0}
    assert (merged['commit'], merged['date']) == ('aaaa111', '2026-12-23')
    assert merged['modules']['wire'] == {'commit': 'aaaa111', 'date': '2026-12-23'}
    (tmp_path / 'summary.json').write_text(json.dumps(merged))
    text = report.write(tmp_path, tmp_path / 'benchmarks.md').read_text()
    assert '- commit: aaaa111' in text and '- date (UTC): 2026-12-23' in text
    assert '- then: `python bench/run.py --only design --merge`' in text
    assert 'measured by the later runs: design (commit bbbb222, 2026-12-24)' in text
    assert 'wire (commit' not in text
    assert '| `round_trip_p50_us` | 175 |' in text and '| `rate` | 4 |' in text
    # the same rerun once more: listed once, after a rerun of another module
    other = dict(rerun, command='python bench/run.py --only wire --merge')
    again = run._merged(run._merged(merged, other, '2026-12-24'), rerun, '2026-12-24')
    assert again['reruns'] == [other['command'], rerun['command']]
