"""One naming convention for the demos directory: where it is, each set's folder, the file
names inside, and which words can name a set.

    <demos dir>/opolo_expert/expert_data_no_img_<Family>_scores_<S>_episodes_<K>.npz  --demos expert
    <demos dir>/sail_imperfect/...                                                     --demos imperfect
    <demos dir>/authors_mix/...                                   the paper authors' own mixed files
    <demos dir>/<name>/...                                        --demos <name> (import, generate)

one file per task and set. Every stored set keeps the upstream file-name pattern.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import platformdirs

from harness.demos.errors import DemoError

DEMOS_DIR_ENV = "HARNESS_DEMOS_DIR"
DEMO_SETS = ("expert", "mixed", "imperfect")
"""the paper's demo sets (``mixed`` is built from the other two)"""
PAPER_QUALITIES = ("expert", "imperfect")
"""the sets the paper's upstream files provide, one folder each"""
FOLDERS = {"expert": "opolo_expert", "imperfect": "sail_imperfect", "authors_mix": "authors_mix"}
"""set (or quality) → its folder, for the sets with upstream files; any other set's folder is its name"""
FILE_PREFIX = "expert_data_no_img_"
ANY_FILE_GLOB = f"{FILE_PREFIX}*.npz"
FILE_PATTERN = re.compile(
    rf"{FILE_PREFIX}(?P<family>\w+?)_scores_(?P<score>-?[\d.]+)_episodes_(?P<k>\d+)\.npz")
SET_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}")
RESERVED_NAMES = ("mixed", "none", *(f for name, f in FOLDERS.items() if f != name))
"""words that cannot name a stored set: they mean something else on --demos"""


def file_name(family: str, score: float, episodes: int) -> str:
    """The upstream naming convention, which every stored set keeps."""
    return f"{FILE_PREFIX}{family}_scores_{round(score)}_episodes_{episodes}.npz"


def file_glob(family: str) -> str:
    """The files of one task family in a set's folder."""
    return f"{FILE_PREFIX}{family}_scores_*_episodes_*.npz"


def default_demos_dir() -> Path:
    """``$HARNESS_DEMOS_DIR``, else the user cache directory."""
    env = os.environ.get(DEMOS_DIR_ENV)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_cache_dir("asilfd-harness")) / "demos"


def resolve_demos_dir(demos_dir: Path | str | None) -> Path:
    """``demos_dir``, else the default; refused when something other than a directory is there
    (a fetch would fail on it, and a listing would call it empty)."""
    path = Path(demos_dir) if demos_dir is not None else default_demos_dir()
    if path.exists() and not path.is_dir():
        where = "--demos-dir" if demos_dir is not None else f"${DEMOS_DIR_ENV}" if os.environ.get(DEMOS_DIR_ENV) \
            else "the default demos directory"
        raise DemoError(f"{where} {path} is not a directory; give the folder that holds the demo sets "
                        "(or a new path, which a fetch creates)")
    return path


def set_dir(demos_dir: Path, name: str) -> Path:
    """The folder of a demo set: the paper's folder names for ``expert`` and ``imperfect``, the
    set's own name for any other (``harness demos import --name``, ``authors_mix``)."""
    return Path(demos_dir) / FOLDERS.get(name, name)


def folder_set_name(folder: str) -> str:
    """The set a folder of the demos directory holds (the inverse of ``set_dir``)."""
    return next((name for name, f in FOLDERS.items() if f == folder), folder)


def is_set_name(name: str) -> bool:
    """Whether ``name`` can name a stored demo set (a plain word, not a path)."""
    return bool(SET_NAME.fullmatch(name)) and name not in RESERVED_NAMES and not name.endswith(".npz")
