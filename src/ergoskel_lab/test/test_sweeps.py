"""One sweep, three ways: serial, a process pool, a real Dask cluster over loopback.

The runs are the experiments' (a bundled lift at each assist level); the
serial results are the reference and every other way must give them bit for
bit, in the order of the tasks.
"""

import gc
import threading
from pathlib import Path

import numpy as np
import pytest

from ergoskel_lab.experiments import ASSISTS, run_one
from ergoskel_runtime.bagio import BagError
from ergoskel_runtime.graph import GraphParams, run
from ergoskel_runtime.replay import at_bag_rate
from ergoskel_runtime.report import summarize
from ergoskel_runtime import sweep
from ergoskel_runtime.sweep import Runner, run_all, trial_inputs

BAGS = Path(__file__).resolve().parents[3] / 'bags'
TASKS = [(BAGS / b, 'dynamic', a, GraphParams()) for b in ('squat_15kg', 'stoop_10kg')
         for a in ASSISTS]


@pytest.fixture(scope='module')
def serial():
    return run_all(run_one, TASKS, jobs=1)


def same(a, b):
    assert [row for row, _, _ in a] == [row for row, _, _ in b]
    assert [strict for _, strict, _ in a] == [strict for _, strict, _ in b]
    for (_, _, sa), (_, _, sb) in zip(a, b):
        assert sa.keys() == sb.keys()
        for k in sa:
            np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)


def test_serial_runs_are_the_graph_itself_in_task_order(serial):
    assert [(r.bag, r.assist_percent) for r, _, _ in serial] == [
        (b.name, a) for b, _, a, _ in TASKS]
    inputs, dt = trial_inputs(BAGS / 'stoop_10kg')
    p = at_bag_rate(GraphParams(), BAGS / 'stoop_10kg', dt).updated(
        'required_torque', {'assist_percent': 50.0})
    s = summarize(run(inputs, p), p)
    row = serial[5][0]
    assert row.tracking_rmse_nm == s['tracking_rmse_nm'] and row.peak_current_a == \
        s['peak_current_a']
    # The setpoint scales with assist exactly, so the rows differ where they must.
    assert serial[4][0].peak_command_torque_nm == pytest.approx(
        0.25 * serial[7][0].peak_command_torque_nm, rel=1e-12)


def test_a_pool_of_two_gives_the_serial_results(serial):
    # The serial sweep before it left no thread behind (its progress bar has no monitor),
    # so this pool forks, workers starting with the stack imported.
    assert sweep._start_method().get_start_method() == 'fork'
    same(run_all(run_one, TASKS, jobs=2), serial)


def test_a_pool_freezes_what_this_process_holds_while_it_runs_and_no_longer(serial):
    assert gc.get_freeze_count() <= sweep._FROZEN_BY_PYTHON  # Python 3.12's own, if any
    with Runner(jobs=2) as runner:
        assert gc.get_freeze_count() > 1000  # the workers' collector leaves it alone
        same(runner.map(run_one, TASKS), serial)
    assert gc.get_freeze_count() == 0
    gc.freeze()                              # frozen by someone else: left as it was
    try:
        held = gc.get_freeze_count()
        with Runner(jobs=2) as runner:
            runner.map(run_one, TASKS[:2])
        assert gc.get_freeze_count() > held // 2   # not unfrozen (a frozen object may die)
    finally:
        gc.unfreeze()


def test_the_cached_trial_is_read_only_and_read_once():
    a, _ = trial_inputs(BAGS / 'stoop_10kg')
    b, _ = trial_inputs(BAGS / 'stoop_10kg')
    assert a is b
    with pytest.raises(ValueError, match='read-only'):
        a['/exo/joint_states']['torso_flexion_rad'][0] = 1.0


def test_runner_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match='--jobs 0: must be at least 1'):
        Runner(jobs=0)
    with pytest.raises(ValueError, match='not both'):
        Runner(jobs=2, scheduler='tcp://127.0.0.1:8786')


@pytest.fixture(scope='module')
def cluster():
    distributed = pytest.importorskip('distributed')
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host='127.0.0.1', dashboard_address=None,
                                  silence_logs=40) as c:
        assert len(c.workers) == 2
        yield c.scheduler_address


def test_a_local_dask_cluster_gives_the_serial_results(serial, cluster):
    assert cluster.startswith('tcp://127.0.0.1:')
    with Runner(scheduler=cluster) as runner:
        got = runner.map(run_one, TASKS)
    same(got, serial)


def test_a_failing_run_on_the_cluster_raises_its_own_error(cluster, tmp_path):
    tasks = [TASKS[0], (tmp_path / 'nope', 'dynamic', 50.0, GraphParams())]
    with pytest.raises(BagError, match='nope: no such bag'):
        run_all(run_one, tasks, scheduler=cluster)


def test_a_pool_beside_other_threads_starts_fresh_and_gives_the_serial_results(serial, cluster):
    # The in-process scheduler runs threads here: forking now could deadlock a child on a
    # lock one of them held, so the pool's workers come from a fork server instead.
    assert threading.active_count() > 1
    assert sweep._start_method().get_start_method() in ('forkserver', 'spawn')
    same(run_all(run_one, TASKS, jobs=2), serial)
