"""Run every benchmark module bench/bench_*.py and write one JSON file per module.

Each module defines ``run(output_dir: pathlib.Path) -> dict`` returning its figures (medians,
percentiles, ratios measured side by side in one run); one with ``IN_DEFAULT_RUN = False``
(the soak) runs only when named in --only; one whose run() takes ``long`` gets --long.  Usage:
    python bench/run.py --output output/bench [--only distributor capability ...] [--long]
        [--merge] [--doc docs/benchmarks.md]
--doc writes the benchmarks document from the run's JSON (bench/report.py).  --merge reruns
the modules of --only into an output folder that holds a run already: the other modules'
figures stay, and the summary (and the document) names the commit and date of each module.
"""

import argparse
import datetime
import importlib.util
import inspect
import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _commit():
    """The checked-out commit (``git describe --always --dirty``) the run measures."""
    import subprocess
    try:
        return subprocess.run(['git', 'describe', '--always', '--dirty'], cwd=HERE,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def _merged(previous, summary, written):
    """``summary`` of a rerun on top of the ``previous`` run's (whose summary was written on
    the date ``written``, for a summary that names none): its results and, per module, the
    commit and date it ran at; a command run again is listed once, at its latest place.
    """
    base = {'commit': previous.get('commit', 'unknown'), 'date': previous.get('date', written)}
    modules = {name: previous.get('modules', {}).get(name, base)
               for name in previous.get('results', {})}
    return dict(summary, results=dict(previous.get('results', {})), modules=modules, **base,
                command=previous.get('command', ''),
                reruns=[command for command in previous.get('reruns', [])
                        if command != summary['command']] + [summary['command']])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--output', default='output/bench', help='folder for the JSON files')
    parser.add_argument('--only', nargs='*', default=None,
                        help='names of the modules to run (bench_<name>.py)')
    parser.add_argument('--long', action='store_true',
                        help='longer runs where a module has them (chain: 60 s real time)')
    parser.add_argument('--doc', default=None,
                        help='write the benchmarks document (markdown) here after the run')
    parser.add_argument('--merge', action='store_true',
                        help='keep the other modules of the run in --output (its summary.json)')
    args = parser.parse_args(argv if argv is not None else sys.argv[1:])
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    modules = sorted(HERE.glob('bench_*.py'))
    if args.only:
        modules = [m for m in modules if m.stem[len('bench_'):] in args.only]
    commit, date = _commit(), f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d}'
    summary = {'machine': {'python': platform.python_version(), 'platform': platform.platform()},
               'commit': commit, 'date': date,
               'command': ' '.join(['python bench/run.py'] + list(argv if argv is not None
                                                                  else sys.argv[1:])),
               'results': {}, 'modules': {}}
    previous = output / 'summary.json'
    if args.merge and previous.exists():
        written = datetime.datetime.fromtimestamp(previous.stat().st_mtime,
                                                  datetime.timezone.utc)
        summary = _merged(json.loads(previous.read_text()), summary, f'{written:%Y-%m-%d}')
    for path in modules:
        name = path.stem[len('bench_'):]
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        if not args.only and not getattr(module, 'IN_DEFAULT_RUN', True):
            print(f'== bench {name}: only on request (--only {name})', flush=True)
            continue
        print(f'== bench {name}', flush=True)
        start = time.perf_counter()
        takes_long = 'long' in inspect.signature(module.run).parameters
        result = module.run(output, long=args.long) if takes_long else module.run(output)
        result['wall_time_s'] = time.perf_counter() - start
        (output / f'{name}.json').write_text(json.dumps(result, indent=2))
        summary['results'][name] = result
        summary['modules'][name] = {'commit': commit, 'date': date}
        print(json.dumps(result, indent=2), flush=True)
    (output / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f'wrote {output}/summary.json')
    if args.doc:
        sys.path.insert(0, str(HERE))
        import report
        print(f'wrote {report.write(output, args.doc)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
