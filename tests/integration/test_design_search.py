"""The search of docs/design.md's budget on the study-like task (config/design/study_plane.yaml):
some Pareto design dominates each of the eleven shipped robots.  Minutes of two Dask workers'
time, so marked long (``pytest --long``); bench/bench_design.py runs the same search in
`make bench` and reports the same figures (docs/benchmarks.md, "design", example_search)."""

import pytest
from conftest import CONFIG

from redelta_studies.design.runner import run_design

EXAMPLE = CONFIG / 'design' / 'study_plane.yaml'


@pytest.mark.long
def test_the_search_dominates_every_table_1_robot(tmp_path):
    """The budget of docs/design.md: population 40, 20 generations, seed 1 (at most 800
    designs) on 2 workers.  Some Pareto design dominates each of the eleven shipped robots on
    the study-like task's four objectives: nowhere worse, better on every one."""
    document, _ = run_design(EXAMPLE, tmp_path, 40, 20, 1, workers=2, plots=False,
                             progress=False)
    assert document['evaluations'] <= 800
    rows = {row['name']: row for row in document['comparison']}
    assert len(rows) == 11
    for name, row in rows.items():
        best = row['best']
        assert best is not None and best['relation'] == 'dominates', (name, row)
        assert min(best['improvement'].values()) > 0.0, (name, best)
