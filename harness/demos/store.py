"""The demos directory as a store: fetch-on-demand, import, and an inventory of what is there.

``ensure_demos`` is what ``harness run`` (``harness.trial.trainer.load_run_demos``) and ``harness sweep`` call: it
loads a demo set and, when one of the paper's sets is missing, fetches it first (one line on
stderr). The directory's layout and names: ``naming.py``.
"""

from __future__ import annotations

import io
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from algorithms.base import Demonstrations
from harness.core.files import atomic_write_bytes
from harness.core.locks import locked
from harness.core.tasks import FAMILIES, TASKS, TaskSpec
from harness.demos.canonical import is_canonical, read_header, save_canonical
from harness.demos.errors import DemoError, FetchError, MissingDemos
from harness.demos.fetch import fetch_source, sha256_of
from harness.demos.loading import load_demo_file, load_demos, read_arrays
from harness.demos.naming import (
    ANY_FILE_GLOB,
    FILE_PATTERN,
    FOLDERS,
    PAPER_QUALITIES,
    file_glob,
    file_name,
    folder_set_name,
    is_set_name,
    resolve_demos_dir,
    set_dir,
)
from harness.demos.paper_format import READ_KEYS
from harness.demos.sources import KNOWN_SHA256, paper_source, resolve_base_url


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def alternatives(task: TaskSpec, quality: str) -> str:
    """The other ways to get a demo set, for error messages."""
    return (f"bring a file in with `harness demos import FILE --task {task.env_id} --quality {quality}`, "
            f"or make one with `harness demos generate --task {task.env_id}`")


def fetch_fix_hint(task: TaskSpec, quality: str) -> str:
    """What to do when a fetch fails (``harness run``, ``sweep`` and ``demos fetch`` all say it)."""
    return (f"to fix: check the network, or use a mirror (`harness demos fetch --task {task.env_id} "
            f"--base-url URL`, or $HARNESS_DEMOS_URL), or {alternatives(task, quality)}")


def ensure_demos(spec: str, task: TaskSpec, demos_dir: Path | str | None = None, fetch: bool = True,
                 base_url: str | None = None,
                 log: Callable[[str], None] | None = _stderr) -> Demonstrations | None:
    """``load_demos(spec, task, demos_dir)``, fetching any of the paper's files it needs first
    (``fetch=False`` forbids that). ``spec='none'`` gives None."""
    if spec == "none":
        return None
    demos_dir = resolve_demos_dir(demos_dir)
    fetched: set[str] = set()
    while True:
        try:
            return load_demos(spec, task, demos_dir)
        except MissingDemos as missing:
            source = paper_source(missing.quality, task.family)
            if source is None:
                raise MissingDemos(f"{missing}; import a file with `harness demos import FILE --task "
                                   f"{task.env_id} --quality expert|imperfect --name {missing.quality}`",
                                   missing.quality, task, demos_dir) from None
            if not fetch:
                raise MissingDemos(f"{missing}; fetching is off (--no-fetch): run `harness demos fetch "
                                   f"--task {task.env_id}`, or {alternatives(task, missing.quality)}",
                                   missing.quality, task, demos_dir) from None
            if missing.quality in fetched:  # fetched, yet still missing: do not loop
                raise
            if log is not None:
                log(f"demos: fetching the paper's {missing.quality} demonstrations for {task.env_id} "
                    f"({source.filename}) from {resolve_base_url(base_url)} into {demos_dir}")
            try:
                fetch_source(source, demos_dir, base_url, log)
            except FetchError as e:
                raise FetchError(f"{e}; {fetch_fix_hint(task, missing.quality)}") from None
            fetched.add(missing.quality)


# ---------------------------------------------------------------------- import
def check_set_name(name: str) -> None:
    if not is_set_name(name):
        raise DemoError(f"demo set name {name!r} must be a plain word (letters, digits, _ . -), "
                        "not mixed, none or a folder name of the paper's sets")


def store_file(demos_dir: Path, name: str, task: TaskSpec, data_from: Path | None, demos: Demonstrations,
               metadata: dict[str, Any] | None, replace: bool) -> Path:
    """Put a set's file for ``task`` into ``demos_dir/<set folder>/``: ``data_from``'s bytes as
    they are (paper layout), or ``demos`` written in the canonical format with ``metadata``."""
    with locked(demos_dir, "demos store"):  # one writer: two imports never race on a set's file
        return _store_file(demos_dir, name, task, data_from, demos, metadata, replace)


def _store_file(demos_dir: Path, name: str, task: TaskSpec, data_from: Path | None, demos: Demonstrations,
                metadata: dict[str, Any] | None, replace: bool) -> Path:
    if name not in FOLDERS:
        check_set_name(name)
    folder = set_dir(demos_dir, name)
    known = KNOWN_SHA256.get(sha256_of(data_from)) if data_from is not None else None
    dest = folder / (known.filename if known else
                     file_name(task.family, float(np.mean(demos.episode_returns)), demos.num_episodes))
    existing = sorted(folder.glob(file_glob(task.family)))
    if data_from is not None and dest in existing and sha256_of(dest) == sha256_of(data_from):
        return dest  # the very same file is already there
    if existing and not replace:
        raise DemoError(f"demo set {name!r} already has a file for {task.env_id} ({existing[0]}); "
                        "pass --replace to replace it")
    if known is not None:  # an upstream file, SHA-256 verified: its bytes as they are
        atomic_write_bytes(dest, Path(data_from).read_bytes())
    elif data_from is not None:  # only the arrays the harness reads (never, e.g., a pickled member)
        arrays = read_arrays(Path(data_from))
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **{k: arrays[k] for k in READ_KEYS if k in arrays})
        atomic_write_bytes(dest, buffer.getvalue())
    else:
        save_canonical(dest, demos, task, metadata)
    for old in existing:
        if old != dest:
            old.unlink()
    return dest


def import_demos(file: Path | str, task: TaskSpec, quality: str, name: str | None = None,
                 demos_dir: Path | str | None = None, replace: bool = False) -> tuple[Path, Demonstrations]:
    """Validate ``file`` (paper layout or canonical) for ``task`` and store it as set ``name``
    (default: the quality, so ``--demos expert`` / ``--demos imperfect`` find it)."""
    if quality not in PAPER_QUALITIES:
        raise DemoError(f"quality {quality!r} is not one of {', '.join(PAPER_QUALITIES)}")
    file = Path(file)
    demos = load_demo_file(file, task)  # every check of the loaders; raises naming the file
    demos_dir = resolve_demos_dir(demos_dir)
    if is_canonical(read_arrays(file)):
        _, metadata = read_header(file, read_arrays(file))
        metadata = {**metadata, "quality": quality, "origin": metadata.get("origin", "imported"),
                    "imported_from": file.name, "imported": _now()}
        path = store_file(demos_dir, name or quality, task, None, demos, metadata, replace)
    else:
        path = store_file(demos_dir, name or quality, task, file, demos, None, replace)
    return path, demos


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# ---------------------------------------------------------------------- inventory
@dataclass
class StoredSet:
    """One file of the demos directory and what it holds."""

    name: str
    task: TaskSpec | None
    path: Path
    quality: str = "-"
    origin: str = "-"
    format: str = "paper layout"
    metadata: dict[str, Any] = field(default_factory=dict)
    demos: Demonstrations | None = None
    error: str = ""
    sha256: str = ""


def describe_file(path: Path, name: str, task: TaskSpec | None) -> StoredSet:
    """Load and classify one stored file; a file that fails validation gets ``error`` set."""
    entry = StoredSet(name, task, path, quality=name if name in PAPER_QUALITIES else "-")
    try:
        arrays = read_arrays(path)  # first: it refuses a FIFO, which hashing would wait on forever
        entry.sha256 = sha256_of(path)
        if is_canonical(arrays):
            file_task, entry.metadata = read_header(path, arrays)
            entry.format = "canonical"
            entry.quality = str(entry.metadata.get("quality", entry.quality))
            entry.origin = str(entry.metadata.get("origin", "-"))
            entry.task = entry.task or TASKS.get(file_task)
        else:
            known = KNOWN_SHA256.get(entry.sha256)
            entry.origin = f"paper: {known.repo}" if known else "unknown (not a paper file)"
            if known and entry.quality == "-":
                entry.quality = known.quality
        if entry.task is None:
            raise DemoError(f"demo file {path}: not a file of a known task ({', '.join(TASKS)})")
        entry.demos = load_demo_file(path, entry.task)
    except (DemoError, OSError) as e:
        entry.error = str(e)
    return entry


def inventory(demos_dir: Path | str | None = None, task: TaskSpec | None = None,
              name: str | None = None) -> list[StoredSet]:
    """Every stored set file (optionally of one task and one set name), sorted by set and task."""
    demos_dir = resolve_demos_dir(demos_dir)
    if not demos_dir.is_dir():
        return []
    entries = []
    for folder in sorted(p for p in demos_dir.iterdir() if p.is_dir() and not p.name.startswith(".")):
        set_name = folder_set_name(folder.name)
        if name is not None and set_name != name:
            continue
        for path in sorted(folder.glob(ANY_FILE_GLOB)):
            match = FILE_PATTERN.fullmatch(path.name)
            file_task = FAMILIES.get(match["family"]) if match else None
            if task is not None and file_task is not task:
                continue
            entries.append(describe_file(path, set_name, file_task))
    order = list(TASKS)
    return sorted(entries, key=lambda e: (e.name, order.index(e.task.env_id) if e.task else len(order)))
