"""Failures injected into the trials of a real Ray sweep (tests/test_sweep.py), so that the harness
itself carries no test hooks: ``install`` runs in every Ray worker as its process starts (Ray's
``worker_process_setup_hook``) and wraps ``Trainer.evaluate``.

``$HARNESS_TEST_FAILURES`` names a JSON file ``{"once": [trial ids], "always": [trial ids]}``,
read at every evaluation: a trial under "always" crashes at its first evaluation on every attempt;
one under "once" crashes at its second evaluation on its first attempt only (a marker file in its
run directory remembers that attempt). Each crash comes after the evaluation was reported, as a
crash in training code would.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

FAILURES_ENV = "HARNESS_TEST_FAILURES"
FAILED_ONCE_MARKER = ".test_failed_once"


class InjectedFailure(RuntimeError):
    pass


def install() -> None:
    from harness.trial.trainer import Trainer

    evaluate = Trainer.evaluate

    def evaluate_then_fail(self, sps):
        row = evaluate(self, sps)
        spec_file = Path(os.environ.get(FAILURES_ENV, ""))
        spec = json.loads(spec_file.read_text()) if spec_file.is_file() else {}
        trial_id = self.run_dir.name
        if trial_id in spec.get("always", ()) and self.evaluations >= 1:
            raise InjectedFailure(f"injected failure of {trial_id} (always)")
        if trial_id in spec.get("once", ()) and self.evaluations >= 2:
            marker = self.run_dir / FAILED_ONCE_MARKER
            if not marker.exists():
                marker.touch()
                raise InjectedFailure(f"injected failure of {trial_id} (once)")
        return row

    Trainer.evaluate = evaluate_then_fail
