"""Write the benchmarks document (docs/benchmarks.md) from the JSON of one bench/run.py run.

Nothing in it is typed by hand: the date, commit, machine and command of the run, then per
benchmark module its docstring's first paragraph and every figure of its JSON, flattened to
dotted keys (per-run lists, whose medians are reported beside them, are left out).  Usage:
    python bench/report.py output/bench docs/benchmarks.md
(bench/run.py --doc PATH calls it at the end of a run).
"""

import datetime
import json
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKIPPED_SUFFIXES = ('_runs', 'status_counts', 'routes')
MAX_LIST = 6


def _format(value):
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, list):
        return '[' + ', '.join(_format(v) for v in value) + ']'
    return str(value).replace('|', '/')


def flatten(data, prefix=''):
    """(dotted key, value) of every figure in ``data``: nested dicts and lists of dicts are
    walked, lists of at most MAX_LIST scalars kept whole, longer ones and per-run lists
    (SKIPPED_SUFFIXES) left out."""
    rows = []
    for key, value in data.items():
        name = f'{prefix}{key}'
        if any(str(key).endswith(s) for s in SKIPPED_SUFFIXES):
            continue
        if isinstance(value, dict):
            rows += flatten(value, f'{name}.')
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                rows += flatten(item, f'{name}[{i}].')
        elif isinstance(value, list) and len(value) > MAX_LIST:
            continue
        else:
            rows.append((name, value))
    return rows


def _is_table(data):
    """A dict of at least two dicts that hold the same scalar figures (cases of one run)."""
    rows = list(data.values()) if isinstance(data, dict) else []
    if len(rows) < 2 or not all(isinstance(r, dict) and r for r in rows):
        return False
    keys = [k for k, v in rows[0].items() if not isinstance(v, (dict, list))]
    return bool(keys) and all([k for k, v in r.items() if not isinstance(v, (dict, list))]
                              == keys for r in rows)


def _render(result, prefix=''):
    """Markdown lines: the scalar figures of ``result`` as one table of dotted keys, each
    table-shaped dict (``_is_table``) as a table of its own, rows its keys, and so are
    sibling dicts that hold the same scalar figures; dicts that hold such tables deeper down
    are rendered the same way, one level at a time."""
    lines, plain, tables, nested = [], {}, {}, {}
    for key, value in result.items():
        if _is_table(value):
            tables[key] = value
        elif _has_table(value):
            nested[key] = value
        else:
            plain[key] = value
    # sibling dicts of the same scalar figures (cases side by side): one table, rows theirs
    siblings = {}
    for key, value in plain.items():
        if isinstance(value, dict) and value and \
                not any(isinstance(v, (dict, list)) for v in value.values()):
            siblings.setdefault(tuple(value), []).append(key)
    for columns, keys in siblings.items():
        if len(keys) < 2:
            continue
        lines += [', '.join(f'`{prefix}{key}`' for key in keys) + ':', '',
                  '| | ' + ' | '.join(columns) + ' |', '|---' * (len(columns) + 1) + '|']
        rows = {key: plain.pop(key) for key in keys}
        lines += [f'| {key} | ' + ' | '.join(_format(values[c]) for c in columns) + ' |'
                  for key, values in rows.items()]
        lines.append('')
    rows = flatten(plain, prefix)
    if rows:
        lines += ['| figure | value |', '|---|---|']
        lines += [f'| `{key}` | {_format(value)} |' for key, value in rows]
        lines.append('')
    for key, table in tables.items():
        columns = [k for k, v in next(iter(table.values())).items()
                   if not isinstance(v, (dict, list))]
        lines += [f'`{prefix}{key}`:', '', '| | ' + ' | '.join(columns) + ' |',
                  '|---' * (len(columns) + 1) + '|']
        lines += [f'| {row} | ' + ' | '.join(_format(values[c]) for c in columns) + ' |'
                  for row, values in table.items()]
        lines.append('')
    for key, value in nested.items():
        lines += _render(value, f'{prefix}{key}.')
    return lines


def _has_table(data):
    return isinstance(data, dict) and (_is_table(data) or any(_has_table(v)
                                                              for v in data.values()))


def _description(name):
    """The first paragraph of bench/bench_<name>.py's docstring."""
    path = HERE / f'bench_{name}.py'
    if not path.exists():
        return ''
    source = path.read_text()
    start = source.find('"""')
    end = source.find('"""', start + 3)
    if start < 0 or end < 0:
        return ''
    return source[start + 3:end].strip().split('\n\n')[0]


def _cpu_model():
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def _load():
    return f'{os.getloadavg()[0]:.2f}' if hasattr(os, 'getloadavg') else 'unknown'


def write(bench_dir, doc_path):
    """Render the JSON files in ``bench_dir`` (summary.json's module order) to ``doc_path``."""
    bench_dir = Path(bench_dir)
    summary = json.loads((bench_dir / 'summary.json').read_text())
    command = summary.get('command', f'python bench/run.py --output {bench_dir}')
    today = f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d}'
    lines = [
        '# Benchmarks',
        '',
        'Generated by `make bench` from the JSON files it writes to `output/bench/`; do not '
        'edit by hand.',
        'Figures are medians or percentiles measured side by side in one run; they depend on '
        'the machine and its load, and no test asserts them.',
        '',
        f'- date (UTC): {summary.get("date", today)}',
        f'- commit: {summary.get("commit", "not recorded")}',
        f'- machine: {_cpu_model()}, {os.cpu_count()} cores, {platform.platform()}, '
        f'Python {platform.python_version()}',
        f'- command: `{command}`',
    ]
    lines += [f'- then: `{rerun}`' for rerun in summary.get('reruns', [])]
    later = [f'{name} (commit {module["commit"]}, {module["date"]})'
             for name, module in summary.get('modules', {}).items()
             if (module['commit'], module['date']) != (summary.get('commit'),
                                                       summary.get('date', today))]
    if later:
        lines.append(f'- measured by the later runs: {", ".join(later)}')
    lines += [f'- load average (1 min) when this was written: {_load()}', '']
    for name, result in summary['results'].items():
        lines += [f'## {name} (`bench/bench_{name}.py`)', '']
        description = _description(name)
        if description:
            lines += [description, '']
        lines += _render(result)
    Path(doc_path).write_text('\n'.join(lines))
    return Path(doc_path)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = write(argv[0], argv[1])
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
