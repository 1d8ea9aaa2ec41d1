"""A study's declaration: the ``study.yaml`` beside its runs.

Every folder under ``evidence/`` that RESULTS.md shows declares what it is in a ``study.yaml``:

```yaml
kind: switch                 # how its section is computed: a kind of ``reports.studies.KINDS``
title: Time-limit truncation as terminal, seed by seed
question: Does storing the time limit as terminal, as the authors' code does, change learning?
order: 12                    # where its section sits in RESULTS.md (ascending)
level: 3                     # its heading's level (2: a section, 3: under the one before)
runs:                        # its runs: folders of run directories, each filtered by ``where``
  - from: truncation_terminal
    where: {task: Hopper-v5, algo: asilfd, precision: fp32}
windows: [[10000, 20000], [20000, 31100]]
windows_fixed: before        # were the windows chosen before the data was seen, or after?
text: >-                     # the section's prose; {names} are filled in by its kind
  ...
```

plus the options its kind reads (``against``, ``tasks``, ...: ``Kind.options``). A study is data:
adding one is adding a folder with its runs and this file, no code. The file is untrusted input
(YAML only): every key, common or the kind's, is checked when it is read, and a bad one is refused
with the file and the key named. Prose is filled in with ``str.format``: a literal brace is
written twice.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from harness.core.errors import HarnessError, shown
from harness.core.tasks import TASKS

STUDY_FILE = "study.yaml"
FIXED = ("before", "after")
Window = tuple[int, int]
"""steps ``lo``–``hi`` (inclusive) over which each run's evaluation returns are averaged"""


class StudyError(HarnessError, ValueError):
    """A study that cannot be computed: its declaration or its data, named."""


def problem(path: Path, key: str, text: str) -> StudyError:
    return StudyError(f"{path}: {key}: {text}")


# ---------------------------------------------------------------------- option checks
Bad = Callable[[str], StudyError]
Check = Callable[[Any, Bad], Any]
"""an option's check: its value from the file → the value the kind reads, or ``bad(problem)`` raised"""
REQUIRED = object()


@dataclass(frozen=True)
class Option:
    check: Check
    default: Any = REQUIRED


def is_text(value: Any, bad: Bad) -> str:
    if not isinstance(value, str) or not value.strip():
        raise bad(f"expected text, got {shown(value)}")
    return value


def is_flag(value: Any, bad: Bad) -> bool:
    if not isinstance(value, bool):
        raise bad(f"expected true or false, got {shown(value)}")
    return value


def integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def is_positive_int(value: Any, bad: Bad) -> int:
    if not integer(value) or value <= 0:
        raise bad(f"expected a positive whole number, got {shown(value)}")
    return value


def distinct_list(item: Check, least: int = 1) -> Check:
    """A list of at least ``least`` distinct values, each passing ``item``."""
    def check(value: Any, bad: Bad) -> list:
        if not isinstance(value, list) or len(value) < least:
            raise bad(f"expected a list of at least {least}, got {shown(value)}")
        items = [item(v, lambda p, i=i: bad(f"[{i}]: {p}")) for i, v in enumerate(value)]
        if len(set(items)) != len(items):
            raise bad(f"lists a value twice: {shown(value)}")
        return items
    return check


def is_task(value: Any, bad: Bad) -> str:
    if value not in TASKS:
        raise bad(f"expected a task ({', '.join(TASKS)}), got {shown(value)}")
    return value


def is_seed(value: Any, bad: Bad) -> int:
    if not integer(value):
        raise bad(f"expected a seed (a whole number), got {shown(value)}")
    return value


def one_of(names: tuple[str, ...]) -> Check:
    def check(value: Any, bad: Bad) -> str:
        if value not in names:
            raise bad(f"expected one of {', '.join(names)}, got {shown(value)}")
        return value
    return check


def is_folder(value: Any, bad: Bad) -> str:
    if not isinstance(value, str) or not value or Path(value).is_absolute() or ".." in Path(value).parts:
        raise bad(f"expected a folder under the evidence root, got {shown(value)}")
    return value


task_list = distinct_list(is_task)
seed_list = distinct_list(is_seed)
name_list = distinct_list(is_text)
ranking_list = distinct_list(is_text, least=2)
positive_int_list = distinct_list(is_positive_int)


# ---------------------------------------------------------------------- sources
@dataclass(frozen=True)
class Source:
    """Runs a study reads: a folder under the evidence root, filtered by column values."""

    folder: str
    where: dict[str, Any] = field(default_factory=dict)
    """column → value, or list of values (a run keeps its row when its column is one of them); the
    columns of a folder of run directories are ``reports.studies.data.RUN_COLUMNS``, those of a
    sweep's trials ``reports.load.SweepResults.trials``'"""
    method: str | None = None
    """a name to show every run of it under, in place of the one its directory gives"""
    described: str = ""
    """how the section's prose names these runs ({n}: how many, {runs}: their names)"""
    key: str = ""
    """where it was declared (``runs[0]``, ``against``), for messages"""


def source_check(*, method: bool = False, described: bool = False) -> Check:
    """A mapping of ``from`` and ``where``, with ``method`` (required when ``method``) and
    ``described`` where the kind reads them."""
    known = {"from", "where", *(("method",) if method else ()), *(("described",) if described else ())}

    def check(value: Any, bad: Bad) -> Source:
        if not isinstance(value, dict):
            raise bad(f"expected a mapping with 'from', got {shown(value)}")
        unknown = sorted(set(map(str, value)) - known)
        if unknown:
            raise bad(f"unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})")
        where = value.get("where", {})
        if not isinstance(where, dict) or not all(isinstance(k, str) for k in where):
            raise bad(f"'where' must map column names to values, got {shown(where)}")
        for column, allowed in where.items():
            values = allowed if isinstance(allowed, list) else [allowed]
            if not values or not all(isinstance(v, (str, int, float, bool)) for v in values):
                raise bad(f"where: {column}: expected a value or a list of values, got {shown(allowed)}")
        return Source(is_folder(value.get("from"), lambda p: bad(f"from: {p}")), dict(where),
                      is_text(value.get("method"), lambda p: bad(f"method: {p}")) if method else None,
                      is_text(value.get("described"), lambda p: bad(f"described: {p}")) if described else "")
    return check


def source_list(**kinds: bool) -> Check:
    one = source_check(**kinds)

    def check(value: Any, bad: Bad) -> tuple[Source, ...]:
        if not isinstance(value, list) or not value:
            raise bad(f"expected a list of sources, got {shown(value)}")
        return tuple(one(v, lambda p, i=i: bad(f"[{i}]: {p}")) for i, v in enumerate(value))
    return check


# ---------------------------------------------------------------------- the declaration
@dataclass(frozen=True)
class Study:
    path: Path
    """its ``study.yaml``"""
    folder: str
    """its folder, relative to the evidence root (posix)"""
    kind: str
    title: str
    question: str
    order: float
    level: int = 2
    text: str = ""
    """prose above the kind's tables"""
    notes: str = ""
    """prose below them, where the kind has a place for it"""
    when_empty: str | None = None
    """the section's text while its kind finds nothing to show (a sweep not committed yet); without it
    the section is left out. Kinds that always have something to show never use it."""
    runs: tuple[Source, ...] = ()
    windows: tuple[Window, ...] = ()
    """the kinds that score a run on one window use the last; the first is the early one"""
    windows_fixed: str | None = None
    windows_note: str = ""
    listed_in_header: bool = False
    """RESULTS.md's header lists the finished runs of its folder"""
    optional: bool = False
    """left out while its own folder holds no finished run"""
    options: dict[str, Any] = field(default_factory=dict)
    """the kind's options, checked, with their defaults filled in"""

    @property
    def heading(self) -> str:
        return f"{'#' * self.level} {self.title}"

    def prose(self, key: str = "text", **values: Any) -> str:
        """``text`` (or ``notes``) with its ``{names}`` filled in."""
        return fill(getattr(self, key), f"{self.path}: {key}:", **values)

    def option(self, key: str) -> Any:
        return self.options[key]

    def source(self, key: str) -> Source:
        return self.options[key]

    def sources(self, key: str) -> tuple[Source, ...]:
        return self.options[key]

    def error(self, key: str, text: str) -> StudyError:
        return problem(self.path, key, text)


def fill(template: str, where: str, **values: Any) -> str:
    """``template.format(**values)``; a ``{name}`` it cannot fill is refused, ``where`` naming the key."""
    try:
        return template.format(**values)
    except (KeyError, IndexError, ValueError, AttributeError, TypeError) as e:
        raise StudyError(f"{where} its {{...}} may name {', '.join(sorted(values)) or 'nothing'} only "
                         f"({type(e).__name__}: {shown(str(e))})") from None


@dataclass(frozen=True)
class Schema:
    """What a kind reads from a study beyond the common keys."""

    options: dict[str, Option]
    reads_runs: bool = True
    """whether it reads the study's ``runs`` (else ``runs`` is refused: it would say what is not done)"""
    needs_windows: bool = False
    needs_fixed: bool = False
    """whether ``windows_fixed`` is required even without ``windows`` (its windows come from options)"""


COMMON = {"kind", "title", "question", "order", "level", "text", "notes", "when_empty", "runs", "windows",
          "windows_fixed", "windows_note", "listed_in_header", "optional"}


def read_study(path: Path, root: Path, schemas: dict[str, Schema]) -> Study:
    """One ``study.yaml``, every key checked against the common ones and its kind's ``Schema``."""
    def bad(key: str) -> Bad:
        return lambda text: problem(path, key, text)

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise StudyError(f"{path}: not readable YAML ({shown(str(e))})") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path}: expected a mapping of study keys, got {shown(data)}")
    kind = data.get("kind")
    if not isinstance(kind, str) or kind not in schemas:
        raise bad("kind")(f"expected one of {', '.join(sorted(schemas))}, got {shown(kind)}")
    schema = schemas[kind]
    known = (COMMON - ({"runs"} if not schema.reads_runs else set())) | set(schema.options)
    unknown = sorted(set(map(str, data)) - known)
    if unknown:
        raise bad(unknown[0])(f"not a key of a {kind} study (known: {', '.join(sorted(known))})")
    title, question = is_text(data.get("title"), bad("title")).strip(), is_text(data.get("question"), bad("question"))
    prose = {k: is_text(data[k], bad(k)) if data.get(k) is not None else "" for k in ("text", "notes", "windows_note")}
    when_empty = is_text(data["when_empty"], bad("when_empty")) if data.get("when_empty") is not None else None
    order, level = data.get("order"), data.get("level", 2)
    if not isinstance(order, (int, float)) or isinstance(order, bool):
        raise bad("order")(f"expected a number, got {shown(order)}")
    if not integer(level) or level not in (2, 3, 4):
        raise bad("level")(f"expected 2, 3 or 4, got {shown(level)}")
    windows = data.get("windows", [])
    if not isinstance(windows, list) or not all(
            isinstance(w, list) and len(w) == 2 and all(integer(s) for s in w) and 0 <= w[0] < w[1] for w in windows):
        raise bad("windows")(f"expected a list of [first step, last step] pairs, got {shown(windows)}")
    if schema.needs_windows and not windows:
        raise bad("windows")(f"a {kind} study scores its runs over windows: declare at least one")
    fixed = data.get("windows_fixed")
    if fixed is not None or windows or schema.needs_fixed:
        one_of(FIXED)(fixed, lambda p: bad("windows_fixed")(
            f"say whether the windows were fixed 'before' or 'after' the data was seen ({p})"))
    flags = {k: is_flag(data.get(k, False), bad(k)) for k in ("listed_in_header", "optional")}
    here = path.parent.relative_to(root).as_posix()
    runs = source_list()(data.get("runs", [{"from": here}]), bad("runs"))
    options = {}
    for key, option in schema.options.items():
        if key in data:
            options[key] = option.check(data[key], bad(key))
        elif option.default is REQUIRED:
            raise bad(key)(f"missing (a {kind} study needs it)")
        else:
            options[key] = option.default
    return Study(path=path, folder=here, kind=kind, title=title, question=question.strip(), order=order, level=level,
                 when_empty=when_empty, windows=tuple((lo, hi) for lo, hi in windows), windows_fixed=fixed,
                 runs=runs, options=options, **prose, **flags)


def find_studies(root: Path, schemas: dict[str, Schema]) -> list[Study]:
    """Every ``study.yaml`` under ``root``, in their declared order (then by folder)."""
    if not root.is_dir():
        raise StudyError(f"{root}: not a folder of evidence")
    studies = [read_study(p, root, schemas) for p in sorted(root.rglob(STUDY_FILE))]
    if not studies:
        raise StudyError(f"{root}: no {STUDY_FILE} under it, so no study to render (docs/extending.md, "
                         "\"An evidence study\")")
    return sorted(studies, key=lambda s: (s.order, s.folder))
