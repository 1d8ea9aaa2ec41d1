"""``provenance.json``: with what code, on what machine and in what precision a run's steps ran.

A run appends one *segment* each time training starts or resumes, so a run resumed on another
machine, or after a code change, says which of its steps ran where:

    {"segments": [{"from_step": 0, "started": "2026-12-18T10:40:00+00:00",
                   "commit": "db9e6a7…", "dirty": false, "cpu": "AMD EPYC",
                   "cpu_id": "family 25 model 1", "cpu_flags": ["avx2"], "cores": 2, "threads": 1, "device": "cpu",
                   "precision": "fp32", "torch": "2.13.0+cpu", "numpy": "2.3.1",
                   "python": "3.11.7"}, ...]}

``commit`` is the git commit of the harness's source tree (None where it is not a git
checkout, e.g. an installed wheel: then ``version`` says which release) and ``dirty`` whether
tracked files differed from it. ``cpu_id`` is the CPU's family and model numbers, since a
virtual machine's model name often hides its generation (a KVM guest reports Zen 1 and Zen 3
EPYCs alike as "AMD EPYC"). ``cpu_flags`` keeps only the flags that change which matrix
kernels torch runs (and so the float32 rounding and the bf16 speed).
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy

from algorithms.precision import cpu_flags
from harness.core import validate
from harness.core.files import atomic_write_bytes
from harness.core.rundir import PROVENANCE_FILE

SOURCE_TREE = Path(__file__).resolve().parents[2]
KERNEL_FLAGS = ("avx2", "avx512f", "avx512_vnni", "avx512_bf16", "amx_tile", "amx_bf16", "amx_int8")
"""CPU flags that select torch's (oneDNN's, MKL's) matrix kernels"""


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(SOURCE_TREE), *args], capture_output=True, text=True,
                              timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@cache
def code_version() -> dict[str, Any]:
    """The harness's commit and whether its tracked files were changed (not untracked files:
    results and virtual environments live in the checkout)."""
    commit = _git("rev-parse", "HEAD") if (SOURCE_TREE / ".git").exists() else None
    changes = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    try:
        version = metadata.version("asilfd-harness")
    except metadata.PackageNotFoundError:
        version = None
    return {"commit": commit, "dirty": bool(changes) if commit else None, "version": version}


def _first_cpu(cpuinfo: Path) -> dict[str, str]:
    """The fields /proc/cpuinfo gives for its first processor ({} where it cannot be read)."""
    try:
        block = cpuinfo.read_text().split("\n\n")[0]
    except OSError:
        return {}
    return {key.strip(): value.strip() for key, _, value in (line.partition(":") for line in block.splitlines())}


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    return _first_cpu(cpuinfo).get("model name") or platform.processor() or platform.machine() or "unknown"


def cpu_id(cpuinfo: Path = Path("/proc/cpuinfo")) -> str | None:
    """The first CPU's family and model numbers, e.g. "family 25 model 1"; None where
    /proc/cpuinfo does not give them (not Linux, or not x86)."""
    fields = _first_cpu(cpuinfo)
    if not (fields.get("cpu family", "").isdigit() and fields.get("model", "").isdigit()):
        return None
    return f"family {fields['cpu family']} model {fields['model']}"


def describe_cpu(model: str, identity: str | None) -> str:
    """A CPU's name for tables: "AMD EPYC (family 25 model 1)", or the model name alone."""
    return f"{model} ({identity})" if identity else model


def cpu_name() -> str:
    """The local CPU, named as :func:`describe_cpu` does."""
    return describe_cpu(cpu_model(), cpu_id())


@cache
def machine() -> dict[str, Any]:
    """What this process computes on: CPU, the flags that pick its kernels, library versions."""
    import torch  # here, not at the top: reports read provenance without torch

    flags = cpu_flags()
    return {
        "cpu": cpu_model(),
        "cpu_id": cpu_id(),
        "cpu_flags": [f for f in KERNEL_FLAGS if f in flags],
        "cores": os.cpu_count(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "python": platform.python_version(),
        "platform": sys.platform,
    }


def segment(from_step: int, precision: str, threads: int, device: str) -> dict[str, Any]:
    """The provenance of the steps from ``from_step`` on, as this process runs them."""
    return {
        "from_step": from_step,
        "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        **code_version(),
        **machine(),
        "device": device,
        "precision": precision,
        "threads": threads,
    }


def read_provenance(run_dir: Path) -> list[dict[str, Any]]:
    """The run's segments, oldest first; [] for a run made before provenance was recorded."""
    path = Path(run_dir) / PROVENANCE_FILE
    if not path.exists():
        return []
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError) as e:
        raise validate.CorruptFile(f"{path} is not valid JSON ({e})") from e
    segments = validate.sequence(validate.mapping(data, str(path)).get("segments"), f"{path}: segments")
    return [validate.mapping(s, f"{path}: segment {k}") for k, s in enumerate(segments)]


def record_segment(run_dir: Path, from_step: int, precision: str, threads: int, device: str) -> None:
    """Append this process's segment. Segments from ``from_step`` on are dropped first: a resume
    from a checkpoint redoes the steps after it, so they no longer ran where those said."""
    earlier = [s for s in read_provenance(run_dir)
               if isinstance(s.get("from_step"), int) and s["from_step"] < from_step]
    text = json.dumps({"segments": [*earlier, segment(from_step, precision, threads, device)]}, indent=1)
    atomic_write_bytes(Path(run_dir) / PROVENANCE_FILE, (text + "\n").encode())


def summary(segments: list[dict[str, Any]], field: str) -> str:
    """One field over a run's segments, e.g. ``"db9e6a7"`` or ``"db9e6a7 + 4265821"``; "" if unrecorded.
    A CPU is named with its family and model where the segment records them."""
    values: list[str] = []
    for s in segments:
        value = s.get(field)
        if field == "commit" and isinstance(value, str):
            value = value[:7] + ("+dirty" if s.get("dirty") else "")
        elif field == "commit" and s.get("version"):
            value = f"version {s['version']}"  # an installed package: no checkout to name
        if field == "cpu" and isinstance(value, str):
            value = describe_cpu(value, s.get("cpu_id"))
        if isinstance(value, list):
            value = " ".join(map(str, value)) or "none"
        text = "" if value is None else str(value)
        if text and text not in values:
            values.append(text)
    return " + ".join(values)
