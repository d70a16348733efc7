"""Process layouts of the chain (redelta_bringup.chain.LAYOUTS): the nodes in one process
per node, all in one process, or the control pair (plant + distributor) and the feed-forward
pair in two.  In lockstep every layout computes the same commands, bit for bit: which nodes
share a process changes the transport, never the numbers."""

import numpy as np
import pytest
from test_chain import check_clean, run_chain

from redelta_bringup.chain import LAYOUTS


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    return {layout: run_chain(tmp_path_factory, f'layout_{layout}', layout=layout)
            for layout in LAYOUTS}


def test_every_layout_runs_cleanly_in_its_processes(runs):
    for layout, run in runs.items():
        check_clean(run)
        shared = ['+'.join(group) for group in LAYOUTS[layout]]
        labels = set(run.exit_codes)
        assert set(shared) <= labels, (layout, labels)
        assert len(labels) == 4 - sum(len(g) - 1 for g in LAYOUTS[layout]), (layout, labels)
        assert np.nanmax(run.error) < 1e-4, (layout, np.nanmax(run.error))


def test_lockstep_commands_are_bit_identical_in_every_layout(runs):
    baseline = runs['processes']
    for layout, run in runs.items():
        both = np.all(np.isfinite(baseline.command) & np.isfinite(run.command), axis=1)
        assert both.mean() > 0.9, (layout, both.mean())
        np.testing.assert_array_equal(run.command[both], baseline.command[both],
                                      err_msg=layout)
        np.testing.assert_array_equal(run.pose[both], baseline.pose[both], err_msg=layout)


def test_layout_names_are_checked(tmp_path):
    from redelta_bringup.chain import ChainRun
    with pytest.raises(ValueError, match='layout'):
        ChainRun([], 4, 10, tmp_path, layout='threads')
