"""A sweep's trials get their demonstrations from the driver, not from the node they run on."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_trials_train_on_demos_the_driver_shipped_even_where_the_node_sees_none(tmp_path, demos_dir,
                                                                                 monkeypatch):
    import ray

    from harness.core.rundir import is_finished, trial_dir
    from harness.sweep.driver import SweepOptions, run_sweep
    from tests.test_sweep import BUDGET, write_sweep

    # The driver finds the demos through its environment only (no --demos-dir in the trials' config);
    # every Ray worker sees another HARNESS_DEMOS_DIR, empty, and fetches go to a dead port.
    monkeypatch.setenv("HARNESS_DEMOS_DIR", str(demos_dir))
    empty = tmp_path / "node_has_no_demos"
    empty.mkdir()
    ray.init(address="local", num_cpus=1, include_dashboard=False, object_store_memory=100 * 1024**2,
             logging_level="WARNING", log_to_driver=False,
             runtime_env={"env_vars": {"HARNESS_DEMOS_DIR": str(empty), "HARNESS_DEMOS_URL": "http://127.0.0.1:9"}})
    try:
        sweep_file = write_sweep(tmp_path / "nodes.yaml", name="nodes", seeds=[1], variants=None,
                                 algorithms=["asilfd"], budgets={"tiny": {**BUDGET, "steps": 300}})
        outcome = run_sweep(str(sweep_file), SweepOptions(storage=str(tmp_path / "results"), tracking=False,
                                                          refresh=60))
    finally:
        ray.shutdown()
    assert not outcome.failed, outcome.failed
    assert len(outcome.finished) == 1
    run_dir = trial_dir(tmp_path / "results" / "nodes", outcome.finished[0])
    assert is_finished(run_dir, 300)
    assert not any(empty.iterdir()), "the worker never looked for (or fetched) demos itself"
