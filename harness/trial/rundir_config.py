"""A run directory's ``config.yaml`` (``harness.core.rundir``) as typed configs: the run's
``RunConfig`` and its algorithm's own config, written by the trainer and read back by a resume,
``harness eval`` and ``harness run --resume --dry-run``.

Not in ``harness.trial.config``: reading one needs the registry (which class the ``params`` are
of), and the registry builds configs with ``harness.trial.config``. Importing this module imports
no torch; reading a config imports its algorithm's class.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harness.core.errors import ConfigError, HarnessError
from harness.core.files import atomic_write_bytes
from harness.core.rundir import CONFIG_FILE, recorded_run_keys
from harness.trial.config import RunConfig, build, config_text, read_yaml
from harness.trial.registry import get_algo


def write_config(run_dir: Path, run: RunConfig, params: Any) -> None:
    atomic_write_bytes(run_dir / CONFIG_FILE, config_text(run, params).encode())


def read_run_config(run_dir: Path) -> tuple[RunConfig, Any]:
    run_dir = Path(run_dir)
    config = run_dir / CONFIG_FILE
    if not run_dir.is_dir() or not config.is_file():
        raise HarnessError(f"{run_dir} is not a run directory (no {CONFIG_FILE} in it)")
    data = read_yaml(config)
    if not isinstance(data.get("run"), dict) or not isinstance(data.get("params"), dict):
        raise ConfigError(f"{config} is not a run config: it needs 'run' and 'params' mappings")
    run = build(RunConfig, recorded_run_keys(data["run"]), where=str(config))
    params = build(get_algo(run.algo).cls.Config, data["params"], where=f"{config} params")
    return run, params
