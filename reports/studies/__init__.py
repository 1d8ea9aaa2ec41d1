"""Evidence studies: each folder of ``evidence/`` that RESULTS.md shows, declared as data.

A study is a folder of runs plus its ``study.yaml`` (``reports.studies.study``): its question, its
runs, the comparison it makes (its *kind*), its windows and whether they were fixed before or after
the data. ``reports.evidence`` renders every study it finds in their declared order. A kind is a
way of comparing runs, written once here; a study is one use of it, written as data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from reports.studies import authors, methods, precision, sweeps, switch, table1_column
from reports.studies.data import Evidence
from reports.studies.study import Schema, Study, find_studies


@dataclass(frozen=True)
class Kind:
    render: Callable[[Study, Evidence], list[str] | None]
    """the section's lines below its heading; None when there is nothing to show yet"""
    schema: Schema
    """the ``study.yaml`` keys it reads beyond the common ones, and which common ones it needs"""
    summary: Callable[[Study, Evidence], list[str]] | None = None
    """its lines of RESULTS.md's summary, if it has any"""
    describes: str = ""


KINDS: dict[str, Kind] = {
    "authors_code": Kind(authors.render, authors.SCHEMA, authors.summary,
                         "ours against runs of the paper authors' code, per window"),
    "switch": Kind(switch.render, switch.SCHEMA, None, "one switch against the same seed without it"),
    "precision": Kind(precision.render, precision.SCHEMA, None, "bf16 against fp32, per task"),
    "methods": Kind(methods.render, methods.SCHEMA, methods.summary, "every method beside A-SILfD on one task"),
    "sweep": Kind(sweeps.render_sweep, sweeps.SWEEP_SCHEMA, sweeps.summary_sweep,
                  "a sweep's methods per task: checkpoints, Table 1's surpass steps, the ranking's orderings"),
    "reruns": Kind(sweeps.render_reruns, sweeps.RERUNS_SCHEMA, None,
                   "a sweep's trials rerun in another precision, under their trials"),
    "sweep_windows": Kind(sweeps.render_windows, sweeps.WINDOWS_SCHEMA, sweeps.summary_windows,
                          "a sweep against another's trials, per window of steps"),
    "table1": Kind(table1_column.render, table1_column.SCHEMA, table1_column.summary,
                   "one method's Table 1 column per task: surpass steps and evaluated performance, per seed"),
}


def find(root: Path) -> list[Study]:
    """Every study declared under ``root``, in order."""
    return find_studies(root, {name: kind.schema for name, kind in KINDS.items()})
