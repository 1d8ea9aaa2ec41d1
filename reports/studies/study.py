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

plus the options its kind reads (``against``, ``tasks``, ...). A study is data: adding one is adding
a folder with its runs and this file, no code. The file is untrusted input (YAML only, every key
checked); a bad one is refused with its path and the key named.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from harness.core.errors import HarnessError, shown
from reports.studies.tables import Window

STUDY_FILE = "study.yaml"
COMMON_KEYS = frozenset({"kind", "title", "question", "order", "level", "text", "notes", "when_empty", "runs",
                         "windows", "windows_fixed", "windows_note", "listed_in_header", "optional"})
"""keys every study may have; its kind names the rest (``Kind.options``)"""
FIXED = ("before", "after")


@dataclass(frozen=True)
class Source:
    """Runs a study reads: a folder under the evidence root, filtered by column values."""

    folder: str
    where: dict[str, Any] = field(default_factory=dict)
    """column → value, or list of values (a run keeps its row when its column is one of them)"""
    method: str | None = None
    """a name to show every run of it under, in place of the one its directory gives"""
    described: str = ""
    """how the section's prose names these runs ({n}: how many, {runs}: their names)"""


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
    """the section's text when its kind finds nothing to show; without it the section is left out"""
    runs: tuple[Source, ...] = ()
    windows: tuple[Window, ...] = ()
    windows_fixed: str | None = None
    windows_note: str = ""
    listed_in_header: bool = False
    """RESULTS.md's header lists the finished runs of its folder"""
    optional: bool = False
    """left out while its own folder holds no finished run"""
    options: dict[str, Any] = field(default_factory=dict)
    """the keys its kind reads"""

    @property
    def heading(self) -> str:
        return f"{'#' * self.level} {self.title}"

    def prose(self, key: str = "text", **values: Any) -> str:
        """``text`` (or ``notes``) with its ``{names}`` filled in."""
        try:
            return getattr(self, key).format(**values)
        except (KeyError, IndexError, ValueError) as e:
            raise self.error(key, f"its {{...}} names {sorted(values)} only ({e})") from None

    def option(self, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
        """The kind's option ``key``, which must be of type ``kind``."""
        if key not in self.options:
            if default is ...:
                raise self.error(key, "missing")
            return default
        value = self.options[key]
        if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            raise self.error(key, f"expected {getattr(kind, '__name__', kind)}, got {shown(value)}")
        return value

    def source(self, key: str) -> Source:
        """The kind's option ``key``, a mapping of ``from`` / ``where`` / ``method``."""
        return parse_source(self.option(key, dict), self, key)

    def sources(self, key: str) -> tuple[Source, ...]:
        return tuple(parse_source(v, self, f"{key}[{i}]") for i, v in enumerate(self.option(key, list)))

    def error(self, key: str, problem: str) -> HarnessError:
        return HarnessError(f"{self.path}: {key}: {problem}")


def parse_source(value: Any, study: Study | Path, key: str) -> Source:
    path = study.path if isinstance(study, Study) else study

    def bad(problem: str) -> HarnessError:
        return HarnessError(f"{path}: {key}: {problem}")

    if not isinstance(value, dict):
        raise bad(f"expected a mapping with 'from', got {shown(value)}")
    unknown = set(value) - {"from", "where", "method", "described"}
    if unknown:
        raise bad(f"unknown key {sorted(unknown)[0]!r} (known: from, where, method, described)")
    folder, where = value.get("from"), value.get("where", {})
    if not isinstance(folder, str) or not folder or Path(folder).is_absolute() or ".." in Path(folder).parts:
        raise bad(f"'from' must be a folder under the evidence root, got {shown(folder)}")
    if not isinstance(where, dict) or not all(isinstance(k, str) for k in where):
        raise bad(f"'where' must map column names to values, got {shown(where)}")
    for column, allowed in where.items():
        values = allowed if isinstance(allowed, list) else [allowed]
        if not values or not all(isinstance(v, (str, int, float, bool)) for v in values):
            raise bad(f"where: {column}: expected a value or a list of values, got {shown(allowed)}")
    for name in ("method", "described"):
        if value.get(name) is not None and not isinstance(value[name], str):
            raise bad(f"'{name}' must be text, got {shown(value[name])}")
    return Source(folder, dict(where), value.get("method"), value.get("described") or "")


def read_study(path: Path, root: Path, kinds: dict[str, frozenset[str]]) -> Study:
    """One ``study.yaml``; ``kinds`` maps each kind to the options it reads."""
    def bad(key: str, problem: str) -> HarnessError:
        return HarnessError(f"{path}: {key}: {problem}")

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise HarnessError(f"{path}: not readable YAML ({shown(str(e))})") from None
    if not isinstance(data, dict):
        raise HarnessError(f"{path}: expected a mapping of study keys, got {shown(data)}")
    kind = data.get("kind")
    if kind not in kinds:
        raise bad("kind", f"expected one of {', '.join(sorted(kinds))}, got {shown(kind)}")
    unknown = set(data) - COMMON_KEYS - kinds[kind]
    if unknown:
        raise bad(sorted(map(str, unknown))[0], f"not a key of a {kind} study "
                  f"(known: {', '.join(sorted(COMMON_KEYS | kinds[kind]))})")
    for key in ("title", "question"):
        if not isinstance(data.get(key), str) or not data[key].strip():
            raise bad(key, f"expected text, got {shown(data.get(key))}")
    for key in ("text", "notes", "when_empty", "windows_note"):
        if data.get(key) is not None and not isinstance(data[key], str):
            raise bad(key, f"expected text, got {shown(data[key])}")
    order, level = data.get("order"), data.get("level", 2)
    if not isinstance(order, (int, float)) or isinstance(order, bool):
        raise bad("order", f"expected a number, got {shown(order)}")
    if level not in (2, 3, 4):
        raise bad("level", f"expected 2, 3 or 4, got {shown(level)}")
    windows = data.get("windows", [])
    if not isinstance(windows, list) or not all(
            isinstance(w, list) and len(w) == 2 and all(isinstance(s, int) and not isinstance(s, bool) for s in w)
            and 0 <= w[0] < w[1] for w in windows):
        raise bad("windows", f"expected a list of [first step, last step] pairs, got {shown(windows)}")
    if windows and data.get("windows_fixed") not in FIXED:
        raise bad("windows_fixed", f"say whether the windows were fixed 'before' or 'after' the data was seen, "
                  f"got {shown(data.get('windows_fixed'))}")
    for key in ("listed_in_header", "optional"):
        if not isinstance(data.get(key, False), bool):
            raise bad(key, f"expected true or false, got {shown(data[key])}")
    folder = path.parent.relative_to(root).as_posix()
    runs = data.get("runs", [{"from": folder}])
    if not isinstance(runs, list):
        raise bad("runs", f"expected a list of sources, got {shown(runs)}")
    return Study(path=path, folder=folder, kind=kind, title=data["title"].strip(), question=data["question"].strip(),
                 order=order, level=level, text=data.get("text") or "", notes=data.get("notes") or "",
                 when_empty=data.get("when_empty"), windows=tuple((lo, hi) for lo, hi in windows),
                 windows_fixed=data.get("windows_fixed"), windows_note=data.get("windows_note") or "",
                 runs=tuple(parse_source(s, path, f"runs[{i}]") for i, s in enumerate(runs)),
                 listed_in_header=data.get("listed_in_header", False), optional=data.get("optional", False),
                 options={k: data[k] for k in kinds[kind] if k in data})


def find_studies(root: Path, kinds: dict[str, frozenset[str]]) -> list[Study]:
    """Every ``study.yaml`` under ``root``, in their declared order (then by folder)."""
    studies = [read_study(p, root, kinds) for p in sorted(root.rglob(STUDY_FILE))]
    return sorted(studies, key=lambda s: (s.order, s.folder))
