"""Run every benchmark module bench/bench_*.py and write one JSON file per module.

Each module defines ``run(output_dir: pathlib.Path) -> dict`` returning its figures (medians,
percentiles, ratios measured side by side in one run); one with ``IN_DEFAULT_RUN = False``
(the soak) runs only when named in --only.  Usage:
    python bench/run.py --output output/bench [--only distributor capability ...]
"""

import argparse
import importlib.util
import json
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--output', default='output/bench', help='folder for the JSON files')
    parser.add_argument('--only', nargs='*', default=None,
                        help='names of the modules to run (bench_<name>.py)')
    args = parser.parse_args(argv)
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    modules = sorted(HERE.glob('bench_*.py'))
    if args.only:
        modules = [m for m in modules if m.stem[len('bench_'):] in args.only]
    summary = {'machine': {'python': platform.python_version(), 'platform': platform.platform()},
               'results': {}}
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
        result = module.run(output)
        result['wall_time_s'] = time.perf_counter() - start
        (output / f'{name}.json').write_text(json.dumps(result, indent=2))
        summary['results'][name] = result
        print(json.dumps(result, indent=2), flush=True)
    (output / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f'wrote {output}/summary.json')
    return 0


if __name__ == '__main__':
    sys.exit(main())
