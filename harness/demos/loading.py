"""Loading demonstrations: a demo set by name, a file, or a Minari dataset.

Demo sets: ``expert`` (4 OPOLO trajectories), ``imperfect`` (4 SAIL trajectories) and ``mixed``
(the first 2 expert + the first 2 imperfect, as the authors' ``mix`` files are built). A set is
one file per task in its folder of the demos directory (``naming.py``), in the paper's layout
(``paper_format.py``) or the harness's canonical format (``canonical.py``), recognised by its
content. ``minari:<dataset_id>`` reads a local Minari dataset (``minari.py``). Nothing here ever
unpickles: demonstration files are untrusted.
"""

from __future__ import annotations

import math
import stat
import zipfile
from pathlib import Path

import numpy as np

from algorithms.base import Demonstrations
from harness.core.errors import did_you_mean, shown
from harness.core.tasks import TaskSpec
from harness.demos.canonical import is_canonical, load_canonical
from harness.demos.errors import DemoError, MissingDemos
from harness.demos.minari import load_minari_demos
from harness.demos.naming import DEMO_SETS, PAPER_QUALITIES, file_glob, is_set_name, resolve_demos_dir, set_dir
from harness.demos.paper_format import load_paper_file

MAX_FILE_BYTES = 2 * 1024**3
MAX_ARRAY_BYTES = 2 * 1024**3
"""the most memory a demo file's arrays may take once decompressed (a million Ant transitions in
float64 take 1.8 GB)"""
MINARI_PREFIX = "minari:"
ACTION_TOLERANCE = 1e-5
"""how far a demonstrated action may lie beyond the bounds (the paper's files: 1.0000001)"""
MAX_MAGNITUDE = 1e6
"""the largest magnitude of an observation or a reward: the paper's files stay below 34, and values
near float32's largest (3.4e38) overflow the critics' losses, so a run would only fail later, as
diverged"""


def find_demo_file(demos_dir: Path, task: TaskSpec, quality: str) -> Path:
    folder = set_dir(demos_dir, quality)
    pattern = file_glob(task.family)
    matches = sorted(folder.glob(pattern))
    if not matches:
        raise MissingDemos(
            f"no {quality} demonstrations for {task.env_id} in {folder} (expected {pattern})",
            quality, task, demos_dir,
        )
    if len(matches) > 1:
        raise DemoError(
            f"{len(matches)} {quality} demo files for {task.env_id} in {folder} "
            f"({', '.join(m.name for m in matches)}); keep one"
        )
    return matches[0]


def load_demos(spec: str, task: TaskSpec, demos_dir: Path | None = None) -> Demonstrations:
    """A demo set by name (``expert``, ``mixed``, ``imperfect``, or a set stored under another
    name), ``minari:<dataset_id>`` (a locally installed Minari dataset) or an ``.npz`` path."""
    demos_dir = resolve_demos_dir(demos_dir)
    if spec in PAPER_QUALITIES:
        return load_demo_file(find_demo_file(demos_dir, task, spec), task)
    if spec == "mixed":
        expert = load_demos("expert", task, demos_dir)
        imperfect = load_demos("imperfect", task, demos_dir)
        return Demonstrations.concatenate(
            [expert.select([0, 1]), imperfect.select([0, 1])], source=f"mixed:{task.env_id}"
        )
    if spec.startswith(MINARI_PREFIX):
        return check_transitions(load_minari_demos(spec[len(MINARI_PREFIX):], task), task, f"Minari dataset {spec}")
    path = Path(spec)
    if path.suffix != ".npz" and is_set_name(spec) and set_dir(demos_dir, spec).is_dir():
        return load_demo_file(find_demo_file(demos_dir, task, spec), task)
    if path.suffix == ".npz" or path.exists():
        return load_demo_file(path, task)
    stored = sorted(d.name for d in demos_dir.iterdir() if is_set_name(d.name)) if demos_dir.is_dir() else []
    raise DemoError(
        f"demos {spec!r} is neither a demo set ({', '.join(DEMO_SETS)}, or a set stored in "
        f"{demos_dir}: see `harness demos list`), minari:<dataset_id>, nor an existing file."
        f"{did_you_mean(spec, [*DEMO_SETS, 'none', *stored])}"
    )


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """The archive's plain arrays, refusing anything that would need pickle."""
    if not path.exists():
        raise DemoError(f"demo file {path} does not exist")
    if not path.is_file():  # a FIFO would block the read, /dev/zero would never end
        raise DemoError(f"demo file {path} is not a regular file ({_kind(path)}); give an .npz archive")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise DemoError(f"demo file {path} is larger than {MAX_FILE_BYTES} bytes")
    if not zipfile.is_zipfile(path):
        with open(path, "rb") as f:
            starts_like_zip = f.read(4) == b"PK\x03\x04"
        if starts_like_zip:  # the zip directory sits at the end: a cut-off download loses it
            raise DemoError(f"demo file {path} is truncated or corrupt (its zip directory is missing)")
        raise DemoError(f"demo file {path} is not an .npz archive (not a zip file)")
    check_sizes(path)
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as archive:
            for key in archive.files:
                if key == "episode_starts":
                    continue  # an object array in the paper's files: pickle only, never read
                try:
                    arrays[key] = archive[key]
                except ValueError as e:
                    raise DemoError(
                        f"demo file {path}: array {shown(key)} can only be loaded with pickle, "
                        "which is refused for untrusted files"
                    ) from e
                if not isinstance(arrays[key], np.ndarray):  # numpy hands back the raw bytes of a non-.npy member
                    raise DemoError(f"demo file {path}: member {shown(key)} is not a numpy array (.npy); "
                                    "a demo archive holds arrays only")
    except DemoError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise DemoError(f"demo file {path} is truncated or corrupt: {e}") from e
    return arrays


def _kind(path: Path) -> str:
    mode = path.stat().st_mode
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "a socket" if stat.S_ISSOCK(mode) else "not a file"


def check_sizes(path: Path) -> None:
    """Refuse, before anything is decompressed, an archive whose arrays would need more than
    ``MAX_ARRAY_BYTES`` of memory: by the sizes its zip directory declares, and by the shape and
    dtype each ``.npy`` header declares (numpy allocates that much before reading the data)."""
    total = 0
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                total += info.file_size
                if total > MAX_ARRAY_BYTES:
                    raise DemoError(f"demo file {path} decompresses to more than {MAX_ARRAY_BYTES} bytes; refused")
                if not info.filename.endswith(".npy"):
                    continue
                with archive.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                                   else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read_header(f)
                declared = math.prod(shape) * dtype.itemsize
                if declared > info.file_size:
                    raise DemoError(f"demo file {path}: array {info.filename[:-4]!r} claims shape {shape} of "
                                    f"{dtype} ({declared} bytes) but holds {info.file_size} bytes; refused")
    except DemoError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise DemoError(f"demo file {path} is truncated or corrupt: {e}") from e


def load_demo_file(path: Path | str, task: TaskSpec) -> Demonstrations:
    """One file, in the paper's layout or the canonical format, as ``task``'s transitions."""
    path = Path(path)
    arrays = read_arrays(path)
    if is_canonical(arrays):  # the harness's own format (docs/demos.md)
        return check_transitions(load_canonical(path, arrays, task), task, f"demo file {path}")
    return check_transitions(load_paper_file(path, arrays, task), task, f"demo file {path}")


def check_transitions(demos: Demonstrations, task: TaskSpec, where: str) -> Demonstrations:
    """Refuse actions the task's policy cannot take (a policy would be trained towards them), and
    observations or rewards no MuJoCo task produces (beyond ``MAX_MAGNITUDE``)."""
    largest = float(np.abs(demos.actions).max())
    excess = largest - task.act_limit
    if not excess <= ACTION_TOLERANCE:  # NaN too
        raise DemoError(f"{where}: actions reach {largest:.6g}, beyond {task.env_id}'s action bounds "
                        f"±{task.act_limit:g} by {excess:.3g}")
    for name in ("obs", "next_obs", "rewards"):
        magnitude = np.abs(getattr(demos, name))
        largest = float(magnitude.max())
        if not largest <= MAX_MAGNITUDE:  # inf and NaN too
            row = int(np.argmax(magnitude.max(axis=1) if magnitude.ndim == 2 else magnitude))
            raise DemoError(f"{where}: {name} reach {largest:.3g} (episode {int(demos.episode_index[row])}), "
                            f"beyond ±{MAX_MAGNITUDE:g}, which no MuJoCo task comes near; refused (the critics "
                            "would overflow)")
    return demos
