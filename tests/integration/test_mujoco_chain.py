"""The chain on the MuJoCo plant (plant parameter engine: mujoco): the controller, built on
redelta_core's model, drives the real closed-chain linkage simulated by MuJoCo
(docs/mujoco.md) in lockstep at 1 kHz: it tracks, keeps the torques inside the limits,
copes with an unknown payload and a failed motor, and runs deterministically."""

import numpy as np
import pytest
from test_chain import DT, check_clean, run_chain, torques_within_limits

pytest.importorskip('mujoco')


@pytest.fixture(scope='module')
def nominal(tmp_path_factory):
    return run_chain(tmp_path_factory, 'mujoco_nominal', plant_engine='mujoco')


def test_tracks_the_pick_and_place_cycle_on_mujoco(nominal):
    check_clean(nominal)
    assert nominal.diagnostics['delta/plant']['values']['engine'] == 'mujoco'
    assert np.nanmax(nominal.error) < 2e-4, np.nanmax(nominal.error)
    assert torques_within_limits(nominal)


def test_lockstep_on_mujoco_is_deterministic(nominal, tmp_path_factory):
    again = run_chain(tmp_path_factory, 'mujoco_again', plant_engine='mujoco')
    both = np.all(np.isfinite(nominal.command) & np.isfinite(again.command), axis=1)
    assert both.mean() > 0.9
    np.testing.assert_array_equal(again.command[both], nominal.command[both])


def test_unknown_payload_on_mujoco(tmp_path_factory):
    run = run_chain(tmp_path_factory, 'mujoco_payload', plant_engine='mujoco', payload=0.5)
    check_clean(run)
    assert np.nanmax(run.error) < 1e-3, np.nanmax(run.error)
    assert torques_within_limits(run)


def test_actuator_failure_on_mujoco(tmp_path_factory):
    fail_time = 0.4
    run = run_chain(tmp_path_factory, 'mujoco_failure', plant_engine='mujoco',
                    fail_actuator=0, fail_time=fail_time)
    check_clean(run)
    t = np.arange(run.steps + 1) * DT
    after = np.isfinite(run.error) & (t > fail_time + 0.15)
    assert np.max(run.error[after]) < 1e-3, np.max(run.error[after])
    assert run.diagnostics['delta/distributor']['values']['detected_failures'] == '[0]'
    assert torques_within_limits(run)
