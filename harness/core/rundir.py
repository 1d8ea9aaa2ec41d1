"""The files of a run directory and of a sweep directory (docs/results.md), torch-free.

A run directory holds

    config.yaml     the resolved configuration: ``run`` (RunConfig) and ``params`` (the
                    algorithm's full config); enough to reproduce the run
    metrics.csv     one row per evaluation (columns: see ``Trainer.evaluate``)
    checkpoint.pt   the latest checkpoint, written atomically
    actor.pt        the final policy weights
    provenance.json the code version, CPU, libraries and precision of each stretch of training
                    (``harness.core.provenance``)
    status.json     {"status": "running" | "finished" | "failed", "step": ...} (failed: with
                    "error", the one-line reason)

and, as a sweep's trial, ``trial.json``. A sweep directory holds ``sweep.json`` and one run
directory per trial under ``trials/``. The trainer, the sweep and the reports all take these
names from here.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from datetime import datetime
from pathlib import Path
from typing import Any

from harness.core import validate
from harness.core.files import atomic_write_bytes

CONFIG_FILE = "config.yaml"
METRICS_FILE = "metrics.csv"
CHECKPOINT_FILE = "checkpoint.pt"
ACTOR_FILE = "actor.pt"
STATUS_FILE = "status.json"
PROVENANCE_FILE = "provenance.json"
TRIAL_FILE = "trial.json"
SWEEP_FILE = "sweep.json"
TRIALS_DIR = "trials"
# metric columns that vary run to run
NOT_DETERMINISTIC = ("charts/wall_time", "charts/sps", "charts/eval_time", "charts/checkpoint_time")
UNSAFE_ID_CHARS = re.compile(r"[^A-Za-z0-9_.=,+-]")


def recorded_run_keys(run: dict[str, Any]) -> dict[str, Any]:
    """A run's own recorded ``run`` mapping (the ``run:`` of its config.yaml): one written before
    precision ``auto`` became the default has no precision key, and ran (so goes on) in fp32."""
    return {"precision": "fp32", **run}


def safe_id(parts: list[str]) -> str:
    """Run and trial ids: ``parts`` joined by ``_``, every character that is not a letter, digit
    or one of ``_ . = , + -`` replaced by ``-`` (so ``minari:ns/name-v0`` → ``minari-ns-name-v0``)."""
    return UNSAFE_ID_CHARS.sub("-", "_".join(parts))


RUN_ID = re.compile(r"(?P<algo>[a-z0-9_]+?)_(?P<task>[A-Za-z0-9]+-v\d+)_.+_s\d+_\d{8}-\d{6}")
"""the name ``run_id`` gives a run directory"""


def run_id(algo: str, task: str, demos: str, seed: int, started: datetime) -> str:
    """The default name of a run directory: ``ALGO_TASK_DEMOS_sSEED_YYYYmmdd-HHMMSS``."""
    return safe_id([algo, task, demos_tag(demos), f"s{seed}", started.strftime("%Y%m%d-%H%M%S")])


def named_for(name: str) -> dict[str, str]:
    """The algorithm and task a run directory's name records, when ``run_id`` made it (else {})."""
    match = RUN_ID.fullmatch(name)
    return {"algo": match["algo"], "task": match["task"]} if match else {}


def demos_tag(demos: str) -> str:
    """How a demo spec appears in an id: an ``.npz`` path by its file stem, anything else as is."""
    return Path(demos).stem if demos.endswith(".npz") else demos


def trial_dir(sweep_dir: Path | str, trial_id: str) -> Path:
    return Path(sweep_dir) / TRIALS_DIR / trial_id


class MetricsLog:
    """``metrics.csv``: appended one row per evaluation. A row with a column the header lacks
    rewrites the file with the wider header (earlier rows get blanks there)."""

    def __init__(self, path: Path):
        self.path = path
        self.header: list[str] = []
        self.rows = 0
        if path.exists():
            try:
                with open(path, newline="") as f:
                    reader = csv.reader(f)
                    self.header = next(reader, [])
                    self.rows = sum(1 for _ in reader)
            except (UnicodeDecodeError, csv.Error) as e:
                raise validate.CorruptFile(f"{path} is not a metrics file the harness wrote ({e})") from e

    def read(self) -> list[dict[str, str]]:
        if not self.path.exists():
            return []
        with open(self.path, newline="") as f:
            return list(csv.DictReader(f))

    def _rewrite(self, header: list[str], rows: list[dict[str, Any]]) -> None:
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=header, restval="")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_bytes(self.path, out.getvalue().encode())
        self.header, self.rows = header, len(rows)

    def append(self, row: dict[str, Any]) -> None:
        new_keys = [k for k in row if k not in self.header]
        if new_keys or not self.path.exists():
            self._rewrite(self.header + new_keys, [*self.read(), row])
            return
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self.header, restval="").writerow(row)
            f.flush()
            os.fsync(f.fileno())
        self.rows += 1

    def truncate(self, rows: int) -> None:
        if rows < self.rows:
            self._rewrite(self.header, self.read()[:rows])


def write_status(run_dir: Path, status: str, step: int, error: str | None = None) -> None:
    text = json.dumps({"status": status, "step": step, **({"error": error} if error else {})})
    atomic_write_bytes(Path(run_dir) / STATUS_FILE, text.encode())


STATUSES = ("running", "finished", "failed")


def read_status(run_dir: Path) -> dict[str, Any]:
    """``status.json``, checked: a status the harness writes and a step count ≥ 0."""
    path = Path(run_dir) / STATUS_FILE
    if not path.exists():
        return {"status": "new", "step": 0}
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError) as e:
        raise validate.CorruptFile(f"{path} is not valid JSON ({e})") from e
    data = validate.mapping(data, str(path))
    return {**data, "status": validate.choice(data.get("status"), f"{path}: status", STATUSES),
            "step": validate.integer(data.get("step"), f"{path}: step")}


def is_finished(run_dir: Path, steps: int) -> bool:
    """Whether the run finished a budget of at least ``steps``."""
    status = read_status(run_dir)
    return status["status"] == "finished" and status["step"] >= steps
