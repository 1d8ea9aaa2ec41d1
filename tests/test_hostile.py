"""Hostile inputs and faults through the CLI: each ends with exit 2, one line on stderr
naming the input, and every directory involved byte for byte as it was."""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from harness.cli import main
from harness.core.errors import HarnessError
from harness.core.tasks import get_task
from harness.demos.canonical import save_canonical
from harness.demos.loading import load_demos

HOPPER = get_task("Hopper-v5")
TINY = ["--set", "hidden=[16,16]", "--set", "num_critics=2", "--set", "batch_size=16",
        "--set", "start_steps=50"]


def tree_hash(root: Path) -> str:
    """Every file's path and bytes under ``root`` (and every directory's path)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        if path.is_file():
            digest.update(path.read_bytes())
    return digest.hexdigest()


def refused(capsys, argv: list[str], dirs: list[Path], *needles: str) -> str:
    """Run the CLI; assert exit 2, one error line holding ``needles``, ``dirs`` unchanged."""
    before = [tree_hash(d) if d.exists() else None for d in dirs]
    code = main(argv)
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (code, out, err)
    assert len(lines) == 1 and lines[0].startswith("harness: error:"), lines
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert [tree_hash(d) if d.exists() else None for d in dirs] == before, "a directory changed"
    return lines[0]


def run_args(demos_dir: Path, out: Path, *extra: str) -> list[str]:
    return ["run", "--demos-dir", str(demos_dir), "--steps", "120", "--eval-every", "60",
            "--eval-episodes", "1", "--checkpoint-every", "60", "--threads", "1", "--out", str(out),
            "--no-progress", *TINY, *extra]


@pytest.fixture
def finished_run(tmp_path, demos_dir, capsys) -> Path:
    out = tmp_path / "run"
    assert main(run_args(demos_dir, out)) == 0
    capsys.readouterr()
    return out


@pytest.fixture
def holder():
    """A separate process holding a directory's lock: ``holder(path)`` → its pid."""
    procs = []

    def hold(path: Path) -> int:
        code = ("import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDONLY); "
                "fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); time.sleep(120)")
        proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True)
        procs.append(proc)
        assert proc.stdout.readline().strip() == "held"
        return proc.pid

    yield hold
    for proc in procs:
        proc.kill()
        proc.wait()


# ---------------------------------------------------------------------- lost or corrupted data
def test_second_writer_of_a_run_directory_is_refused_naming_the_holder(capsys, finished_run, holder):
    pid = holder(finished_run)
    refused(capsys, ["run", "--resume", str(finished_run), "--steps", "240", "--no-progress"], [finished_run],
            str(finished_run), f"in use by process {pid}")


def test_lock_is_released_when_its_holder_dies(capsys, finished_run, holder):
    pid = holder(finished_run)
    os.kill(pid, 9)
    for _ in range(100):  # the OS drops the flock once the process is gone
        if subprocess.run(["kill", "-0", str(pid)], capture_output=True).returncode:
            break
        time.sleep(0.05)
    time.sleep(0.2)
    assert main(["run", "--resume", str(finished_run), "--steps", "180", "--no-progress"]) == 0


def test_lock_falls_back_to_a_lock_file_where_a_directory_cannot_be_locked(monkeypatch, tmp_path):
    import errno
    import fcntl
    import stat

    from harness.core.locks import DirectoryLock, LockedError

    real = fcntl.flock

    def nfs_like(fd, operation):  # NFS: flock is a write lock, which a read-only directory fd cannot take
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            raise OSError(errno.EBADF, "Bad file descriptor")
        return real(fd, operation)

    monkeypatch.setattr(fcntl, "flock", nfs_like)
    first = DirectoryLock(tmp_path, "run directory").acquire()
    assert (tmp_path / ".lock").is_file()
    with pytest.raises(LockedError, match=f"in use by process {os.getpid()}"):
        DirectoryLock(tmp_path, "run directory").acquire()
    first.release()
    DirectoryLock(tmp_path, "run directory").acquire().release()


def test_second_writer_of_a_demos_store_is_refused(capsys, tmp_path, demos_dir, holder):
    store = tmp_path / "store"
    store.mkdir()
    pid = holder(store)
    file = next((demos_dir / "opolo_expert").glob("*Hopper*.npz"))
    refused(capsys, ["demos", "import", str(file), "--task", "Hopper-v5", "--quality", "expert",
                     "--demos-dir", str(store)], [store], str(store), f"in use by process {pid}")


def test_second_driver_of_a_sweep_directory_is_refused(capsys, tmp_path, demos_dir, holder):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": [1], "budget": "smoke"}))
    (tmp_path / "results" / "s").mkdir(parents=True)
    pid = holder(tmp_path / "results" / "s")
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--no-tracking"],
            [tmp_path / "results"], "sweep directory", f"in use by process {pid}")


def _edit_checkpoint(run_dir: Path, edit) -> None:
    path = run_dir / "checkpoint.pt"
    state = torch.load(path, weights_only=True)
    edit(state)
    torch.save(state, path)


@pytest.mark.parametrize("edit, needle", [
    (lambda s: s["loop"].update(metric_rows=-1), "metric_rows must be in [0,"),
    (lambda s: s["loop"].update(metric_rows=10**6), "metric_rows must be in [0,"),
    (lambda s: s["loop"].update(step="12"), "step must be an integer"),
    (lambda s: s["loop"].update(wall_time=float("nan")), "wall_time is NaN"),
    (lambda s: s["loop"].update(train_returns=[1.0, float("inf")]), "train_returns must be finite"),
    (lambda s: s.update(env_rng={"bit_generator": "nonsense"}), "does not fit this run's config"),
    (lambda s: s["loop"].pop("episodes"), "does not fit this run's config"),
])
def test_malformed_checkpoint_changes_nothing(capsys, finished_run, edit, needle):
    _edit_checkpoint(finished_run, edit)
    refused(capsys, ["run", "--resume", str(finished_run), "--steps", "240", "--no-progress"], [finished_run],
            str(finished_run / "checkpoint.pt"), needle, "nothing was changed")


def test_checkpoint_with_a_pickled_object_never_suggests_weights_only_false(capsys, finished_run):
    torch.save({"loop": object()}, finished_run / "checkpoint.pt")
    line = refused(capsys, ["run", "--resume", str(finished_run), "--no-progress"], [finished_run],
                   "cannot be read")
    assert "weights_only" not in line


def test_sweep_resume_checks_sweep_json(capsys, tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": [1], "budget": "smoke"}))
    state = tmp_path / "results" / "s" / "sweep.json"
    state.parent.mkdir(parents=True)
    state.write_text(json.dumps({"budget": "smoke", "trials": [], "steps_override": -5}))
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--resume", "--no-tracking"],
            [tmp_path / "results"], "sweep.json", "steps_override must be at least 1")


@pytest.mark.parametrize("status, needle", [
    ({"status": "finished", "step": -3}, "step must be at least 0, got -3"),
    ({"status": "done", "step": 10}, "status must be one of running, finished, failed"),
    ("not json", "is not valid JSON"),
])
def test_sweep_resume_checks_every_status_json(capsys, tmp_path, status, needle):
    from harness.sweep.grid import expand, load_sweep

    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": [1], "budget": "smoke"}))
    (trial,) = expand(load_sweep(sweep), "smoke")
    sweep_dir = tmp_path / "results" / "s"
    (sweep_dir / "trials" / trial.trial_id).mkdir(parents=True)
    (sweep_dir / "sweep.json").write_text(json.dumps({"budget": "smoke", "trials": []}))
    text = status if isinstance(status, str) else json.dumps(status)
    (sweep_dir / "trials" / trial.trial_id / "status.json").write_text(text)
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--resume", "--no-tracking"],
            [tmp_path], "status.json", needle)


# ---------------------------------------------------------------------- accepted and wrong
def _far_actions_file(tmp_path: Path, demos_dir: Path, scale: float) -> Path:
    demos = load_demos("expert", HOPPER, demos_dir)
    far = dataclasses.replace(demos, actions=demos.actions * scale)
    return save_canonical(tmp_path / "far.npz", far, HOPPER, {"quality": "expert"})


def test_demo_actions_beyond_the_bounds_are_refused_by_run_and_import(capsys, tmp_path, demos_dir):
    file = _far_actions_file(tmp_path, demos_dir, 3.0)
    store = tmp_path / "store"
    store.mkdir()
    refused(capsys, ["demos", "import", str(file), "--task", "Hopper-v5", "--quality", "expert",
                     "--demos-dir", str(store)], [store, tmp_path], str(file), "beyond Hopper-v5's action bounds ±1 by")
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(file)), [tmp_path], str(file), "by ")


def test_the_paper_files_stay_within_the_tolerance(demos_dir):
    for task in ("Hopper-v5", "Walker2d-v5", "HalfCheetah-v5", "Ant-v5"):
        for quality in ("expert", "imperfect"):
            load_demos(quality, get_task(task), demos_dir)  # raises if they did not


def test_memory_a_config_cannot_have_is_one_line(capsys, tmp_path, demos_dir):
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--set", "buffer_capacity=10000000000"), [tmp_path],
            "do not fit in memory", "410. GiB")


@pytest.mark.parametrize("extra, needle", [
    (["--set", "lambda0=.nan"], "'lambda0': nan is not a finite number"),
    (["--set", "actor_lr=.inf"], "'actor_lr': inf is not a finite number"),
    (["--set", "exploration_noise=-.inf"], "'exploration_noise': -inf is not a finite number"),
    (["--set", "lambda0=-0.5"], "lambda0 must be 0 or more"),
    (["--set", "critic_lr=0"], "critic_lr must be positive"),
    (["--set", "gamma=1.5"], "gamma must be in [0, 1]"),
    (["--set", "tau=0"], "tau must be in (0, 1]"),
    (["--set", "hidden=[0]"], "hidden must list layer sizes of at least 1"),
    (["--set", "buffer_capacity=1e300"], "'buffer_capacity'"),
    (["--seed", "-1"], "seed must be in [0, 4294967295]"),
    (["--seed", str(2**40)], "seed must be in [0, 4294967295]"),
    (["--threads", "100000"], "threads must be at most 1024"),
])
def test_bad_parameter_values_are_refused_before_anything_is_written(capsys, tmp_path, demos_dir, extra, needle):
    refused(capsys, run_args(demos_dir, tmp_path / "r", *extra), [tmp_path], needle)
    assert not (tmp_path / "r").exists()


def test_a_diverging_run_stops_keeps_its_checkpoint_and_says_failed(capsys, tmp_path, demos_dir, monkeypatch):
    import harness.trial.trainer

    real = harness.trial.trainer.run_episodes
    calls = {"n": 0}

    def diverging(envs, policy, seeds, between_steps=None):  # from the second evaluation on
        calls["n"] += 1
        returns = real(envs, policy, seeds, between_steps)
        return [float("nan")] * len(returns) if calls["n"] >= 2 else returns

    monkeypatch.setattr(harness.trial.trainer, "run_episodes", diverging)
    out = tmp_path / "r"
    code = main(run_args(demos_dir, out))
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("harness:")]
    assert code == 2 and len(err) == 1, err
    assert "eval/return_mean is nan at step" in err[0] and str(out) in err[0]
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "failed" and "eval/return_mean" in status["error"]
    rows = (out / "metrics.csv").read_text().splitlines()
    assert len(rows) == 2 and "nan" not in rows[1]  # the header and the one good evaluation
    assert (out / "checkpoint.pt").is_file()


@pytest.mark.parametrize("extra, needle", [
    (["--steps", "0"], "--steps must be at least 1, got 0"),
    (["--only", ",,,"], "--only ',,,' names no key=value"),
    (["--only", "seed="], "not of the form key=value"),
    (["--max-concurrent", "0"], "--max-concurrent cannot be 0"),
])
def test_sweep_options_that_would_start_the_whole_grid(capsys, tmp_path, extra, needle):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": [1], "budget": "smoke"}))
    (tmp_path / "results").mkdir()
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--no-tracking", *extra],
            [tmp_path], needle)


def test_a_huge_grid_is_refused_before_it_is_expanded(capsys, tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": list(range(100_000)), "budget": "smoke"}))
    start = time.perf_counter()
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--no-tracking"],
            [tmp_path], "the grid has 100000 trials, more than max_trials 2000")
    assert time.perf_counter() - start < 30


@pytest.mark.parametrize("name", ["..", ".", ".hidden"])
def test_sweep_names_stay_inside_the_storage(capsys, tmp_path, name):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": name, "algorithms": ["td3"], "tasks": ["Hopper-v5"],
                                     "demos": ["none"], "seeds": [1], "budget": "smoke"}))
    (tmp_path / "results").mkdir()
    refused(capsys, ["sweep", str(sweep), "--storage", str(tmp_path / "results"), "--no-tracking"],
            [tmp_path], f"{name!r} must be a plain word")


def test_sweep_with_missing_demos_leaves_nothing_so_the_fixed_rerun_starts(capsys, tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"name": "s", "algorithms": ["asilfd"], "tasks": ["Hopper-v5"],
                                     "demos": ["expert"], "seeds": [1], "budget": "smoke"}))
    empty = tmp_path / "no_demos"
    empty.mkdir()
    storage = tmp_path / "results"  # not there yet: the refused sweep must not leave it behind
    refused(capsys, ["sweep", str(sweep), "--storage", str(storage), "--no-tracking", "--no-fetch",
                     "--demos-dir", str(empty)], [tmp_path], "no expert demonstrations for Hopper-v5")
    assert not storage.exists()


@pytest.mark.parametrize("extra, needle", [
    (["--expert-name", "../up"], "'../up'"),
    (["--episodes", "0"], "--episodes must be in [1, 1000], got 0"),
])
def test_demos_generate_checks_its_options_before_training(capsys, tmp_path, extra, needle):
    store = tmp_path / "store"
    store.mkdir()
    refused(capsys, ["demos", "generate", "--task", "Hopper-v5", "--steps", "100000", *extra,
                     "--demos-dir", str(store), "--out", str(tmp_path / "work")], [tmp_path], needle)


# ---------------------------------------------------------------------- crashes
def _header_bomb(path: Path) -> Path:
    """A small canonical-looking archive whose ``obs`` header claims 10¹² rows."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f4", "fortran_order": False,
                                                  "shape": (10**12, 11)})
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("format.npy", _npy(np.array("asilfd-harness-demos/1")))
        z.writestr("obs.npy", b"\x93NUMPY\x01\x00" + header.getvalue()[8:] + b"\0" * 64)
    return path


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def test_a_demo_file_claiming_a_huge_array_is_refused_before_reading(capsys, tmp_path, demos_dir):
    bomb = _header_bomb(tmp_path / "bomb.npz")
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(bomb)), [tmp_path], str(bomb),
            "claims shape (1000000000000, 11)")


def test_demos_list_shows_a_bad_set_as_unusable(capsys, tmp_path):
    store = tmp_path / "store"
    (store / "bombs").mkdir(parents=True)
    _header_bomb(store / "bombs" / "expert_data_no_img_Hopper_scores_1_episodes_1.npz")
    before = tree_hash(store)
    assert main(["demos", "list", "--demos-dir", str(store)]) == 0
    out = capsys.readouterr().out
    assert "UNUSABLE" in out and "claims shape" in out
    assert tree_hash(store) == before


def test_a_path_that_is_a_file_is_one_line_naming_it(capsys, tmp_path, demos_dir):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    refused(capsys, run_args(demos_dir, blocker / "run"), [tmp_path], str(blocker), "Not a directory")


def test_report_leaves_out_a_bad_trial_and_lists_it(capsys, tmp_path, finished_run):
    sweep = tmp_path / "sweep"
    for tid in ("good", "nan", "text"):
        dest = sweep / "trials" / tid
        dest.mkdir(parents=True)
        for f in ("config.yaml", "metrics.csv", "status.json"):
            (dest / f).write_bytes((finished_run / f).read_bytes())
    lines = (sweep / "trials" / "nan" / "metrics.csv").read_text().splitlines()
    cells = lines[1].split(",")
    header = lines[0].split(",")
    cells[header.index("eval/return_mean")] = "nan"
    (sweep / "trials" / "nan" / "metrics.csv").write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    (sweep / "trials" / "good2").mkdir()
    for f in ("config.yaml", "metrics.csv"):
        (sweep / "trials" / "good2" / f).write_bytes((finished_run / f).read_bytes())
    (sweep / "trials" / "good2" / "status.json").write_text('{"status": "finished", "step": "x"}')
    malformed = "abc," + lines[1].split(",", 1)[1]  # a non-numeric step
    (sweep / "trials" / "text" / "metrics.csv").write_text("\n".join([lines[0], malformed, *lines[2:]]) + "\n")
    out = tmp_path / "report.pdf"
    assert main(["report", str(sweep), "--out", str(out)]) == 0, capsys.readouterr().err
    assert out.is_file()
    from reports.load import load_sweep

    trials = load_sweep(sweep).trials.set_index("trial_id")
    assert trials.loc["good", "status"] == "finished"
    assert trials.loc["nan", "status"] == "bad" and "eval/return_mean is nan" in trials.loc["nan", "error"]
    assert trials.loc["text", "status"] == "bad" and "no valid step" in trials.loc["text", "error"]
    assert trials.loc["good2", "status"] == "unreadable" and "step must be an integer" in trials.loc["good2", "error"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]


@pytest.mark.parametrize("reps", ["0", "-5", "1000000000"])
def test_report_reps_out_of_range(capsys, tmp_path, reps):
    (tmp_path / "sweep").mkdir()
    refused(capsys, ["report", str(tmp_path / "sweep"), "--reps", reps], [tmp_path],
            f"--reps must be in [1, 100000], got {reps}")


def test_a_corrupt_tuned_lambda_file_is_one_line(capsys, tmp_path, demos_dir):
    tuned = tmp_path / "lambda.yaml"
    tuned.write_text(yaml.safe_dump({"task": "Hopper-v5", "steps": 1000,
                                     "params": {"lambda_schedule": "step", "lambda_interval": "soon"}}))
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--set", f"lambda={tuned}"), [tmp_path],
            str(tuned), "lambda_interval must be an integer")


def test_a_corrupt_optuna_database_is_one_line(capsys, tmp_path, demos_dir):
    study = tmp_path / "results" / "tune_lambda_Hopper-v5"
    study.mkdir(parents=True)
    (study / "optuna.db").write_bytes(b"this is not sqlite" * 100)
    refused(capsys, ["tune", "lambda", "--task", "Hopper-v5", "--storage", str(tmp_path / "results"),
                     "--resume", "--demos-dir", str(demos_dir)], [tmp_path], "optuna.db", "not a readable Optuna study")


# ---------------------------------------------------------------------- other
@pytest.mark.parametrize("name, content, needle", [
    ("metrics.csv", b"\xff\xfe\x00bad", "is not a metrics file the harness wrote"),
    ("config.yaml", b"\xff\xfe\x00bad", "is not UTF-8 text"),
    ("config.yaml", b"run: [1\n", "is not valid YAML"),
])
def test_a_damaged_run_file_is_one_line_on_resume(capsys, finished_run, name, content, needle):
    (finished_run / name).write_bytes(content)
    refused(capsys, ["run", "--resume", str(finished_run), "--no-progress"], [finished_run],
            str(finished_run / name), needle)


def test_a_killed_writers_temporary_file_is_removed_on_the_next_start(capsys, finished_run):
    stale = finished_run / ".checkpoint.pt.abc123.tmp"
    stale.write_bytes(b"half a checkpoint")
    assert main(["run", "--resume", str(finished_run), "--steps", "180", "--no-progress"]) == 0
    assert not stale.exists()


def test_import_stores_only_the_arrays_the_harness_reads(capsys, tmp_path, demos_dir):
    source = next((demos_dir / "sail_imperfect").glob("*Hopper*.npz"))
    with np.load(source, allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files if k != "episode_starts"}
    extra = tmp_path / "extra.npz"
    np.savez(extra, **arrays, episode_starts=np.array([object()], dtype=object), notes=np.arange(3))
    store = tmp_path / "store"
    assert main(["demos", "import", str(extra), "--task", "Hopper-v5", "--quality", "imperfect",
                 "--name", "mine", "--demos-dir", str(store)]) == 0
    stored = next((store / "mine").glob("*.npz"))
    with zipfile.ZipFile(stored) as z:
        assert sorted(n[:-4] for n in z.namelist()) == sorted(k for k in arrays if k != "notes")
    assert load_demos("mine", HOPPER, store).num_episodes == 4


def test_a_trickling_download_meets_its_deadline_and_leaves_nothing(capsys, tmp_path, monkeypatch):
    import http.server
    import threading

    import harness.demos.fetch

    class Trickle(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 - http.server's name
            self.send_response(200)
            self.end_headers()  # no Content-Length: the body ends when the connection does
            try:
                for _ in range(100):
                    self.wfile.write(b"x")
                    self.wfile.flush()
                    time.sleep(0.05)
            except OSError:  # the client gave up
                pass

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Trickle)
    server.daemon_threads, server.block_on_close = True, False  # do not wait for the trickle
    threading.Thread(target=server.serve_forever, daemon=True).start()
    monkeypatch.setattr(harness.demos.fetch, "DEADLINE_S", 0.5)
    store = tmp_path / "store"
    store.mkdir()
    try:
        refused(capsys, ["demos", "fetch", "--task", "Hopper-v5", "--quality", "expert", "--demos-dir", str(store),
                         "--base-url", f"http://127.0.0.1:{server.server_address[1]}"], [store], "within 0.5 s")
    finally:
        server.shutdown()
        server.server_close()
    assert not list(store.iterdir())  # no hidden partial file, no empty set folder


# ---------------------------------------------------------------------- memory bombs
def alias_bomb(levels: int, width: int = 10) -> str:
    """A flow-style YAML value of a few hundred bytes whose aliases nest ``width ** levels`` items."""
    parts = ["&a0 [" + ",".join(["x"] * width) + "]"]
    parts += [f"&a{i} [" + ",".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "[" + ", ".join(parts) + "]"


BOMB = alias_bomb(7)  # 10⁷ items: their full repr is 50 MB


def refused_within(capsys, argv: list[str], dirs: list[Path], *needles: str, mib: float = 20) -> str:
    """``refused``, allocating less than ``mib`` MiB on the way (a formatted bomb takes 50+)."""
    import tracemalloc

    tracemalloc.start()
    try:
        line = refused(capsys, argv, dirs, *needles)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < mib * 2**20, f"{peak / 2**20:.0f} MiB"
    assert len(line) < 400, len(line)
    return line


def _sweep_file(tmp_path: Path, text: str) -> list[str]:
    (tmp_path / "s.yaml").write_text("name: s\nalgorithms: [asilfd]\ntasks: [Hopper-v5]\nseeds: [1]\n"
                                     "budget: smoke\n" + text)
    return ["sweep", str(tmp_path / "s.yaml"), "--storage", str(tmp_path / "results"), "--no-tracking"]


@pytest.mark.parametrize("where, needle", [
    ("seed: {bomb}\n", "config key 'seed': [['x', 'x', 'x', 'x', ...]"),
    ("params: {{ratio: {bomb}}}\n", "asilfd params: config key 'ratio': [['x'"),
])
def test_an_alias_bomb_in_a_config_file_is_one_short_line(capsys, tmp_path, demos_dir, where, needle):
    config = tmp_path / "c.yaml"
    config.write_text(where.format(bomb=BOMB))
    refused_within(capsys, run_args(demos_dir, tmp_path / "r", "--config", str(config)), [tmp_path], needle)


@pytest.mark.parametrize("key, needle", [
    ("hidden", "config key 'hidden': ['x', 'x', 'x', 'x', ...] is not a valid int"),
    ("ratio", "config key 'ratio': [['x'"),
    ("lambda", "lambda: [['x'"),
    ("tuned", "tuned: [['x'"),  # was a TypeError (a list is no key of the spaces)
])
def test_an_alias_bomb_in_a_set_value_is_one_short_line(capsys, tmp_path, demos_dir, key, needle):
    refused_within(capsys, run_args(demos_dir, tmp_path / "r", "--set", f"{key}={BOMB}"), [tmp_path], needle)


@pytest.mark.parametrize("text, needle", [
    (f"variants: {{ratio: [0.5, {BOMB}]}}\n", "variants.ratio: a list cannot name a variant"),
    (f"variants: [{{name: a, params: {{ratio: {BOMB}}}}}]\n", "variant a: asilfd params: config key 'ratio': [['x'"),
    (f"params: {{all: {{hidden: {BOMB}}}}}\n", "config key 'hidden': ['x'"),
])
def test_an_alias_bomb_in_a_sweep_file_is_one_short_line(capsys, tmp_path, text, needle):
    import harness.sweep.driver  # noqa: F401 - imported before the allocations are counted

    refused_within(capsys, _sweep_file(tmp_path, text), [tmp_path], needle)


def test_a_shorthand_variant_value_must_be_plain(capsys, tmp_path):
    refused(capsys, _sweep_file(tmp_path, "variants: {hidden: [[256], [64]]}\n"), [tmp_path],
            "variants.hidden: a list cannot name a variant", "named variant")


@pytest.mark.parametrize("value, needle", [
    ("1" + "0" * 5000, "value is not valid YAML (Exceeds the limit (4300 digits)"),  # was a ValueError
    ("[" * 50_000, "value is not valid YAML (nested too deeply)"),  # was a RecursionError
    ("2020-13-45", "value is not valid YAML (month must be in 1..12)"),  # was a ValueError
])
def test_a_set_value_yaml_cannot_build_is_one_line(capsys, tmp_path, demos_dir, value, needle):
    line = refused(capsys, run_args(demos_dir, tmp_path / "r", "--set", f"buffer_capacity={value}"), [tmp_path],
                   needle)
    assert "set_int_max_str_digits" not in line and len(line) < 400


def test_a_huge_integer_in_a_sweep_file_is_one_line(capsys, tmp_path):  # was a ValueError
    line = refused(capsys, _sweep_file(tmp_path, "max_trials: 1" + "0" * 5000 + "\n"), [tmp_path],
                   "s.yaml is not valid YAML: Exceeds the limit (4300 digits)")
    assert len(line) < 400


def test_shown_is_short_and_cheap_for_any_value():
    from harness.core.errors import SHOWN_CHARS, shown

    bomb = yaml.safe_load(alias_bomb(30))  # 10³⁰ items
    for value in (bomb, "y" * 10**6, 10**5000, -(10**5000), {str(i): i for i in range(10**5)}):
        assert len(shown(value)) <= SHOWN_CHARS
    assert shown("ratio") == "'ratio'" and shown(0.5) == "0.5"


def test_an_error_line_is_bounded_and_printable():
    from harness.core.errors import MESSAGE_CHARS, bounded

    assert bounded("cannot be read: \x1b[1mdo this\x1b[0m\nand that") == "cannot be read: ?[1mdo this?[0m and that"
    long = bounded("start " + "x" * 10**6 + " end")
    assert len(long) <= MESSAGE_CHARS and long.startswith("start") and long.endswith("end")


# ---------------------------------------------------------------------- demo files
def _paper_file(demos_dir: Path) -> Path:
    return next((demos_dir / "opolo_expert").glob("*Hopper*.npz"))


def test_a_demo_archive_member_that_is_no_array_is_one_line(capsys, tmp_path, demos_dir):
    file = tmp_path / "notes.npz"
    file.write_bytes(_paper_file(demos_dir).read_bytes())
    with zipfile.ZipFile(file, "a") as z:
        z.writestr("notes.txt", b"taken on a Tuesday")
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(file)), [tmp_path], str(file),
            "member 'notes.txt' is not a numpy array")  # was an AttributeError


def test_demo_metadata_nested_too_deeply_is_one_line(capsys, tmp_path, demos_dir):
    file = save_canonical(tmp_path / "deep.npz", load_demos("expert", HOPPER, demos_dir), HOPPER)
    with np.load(file) as archive:
        arrays = {k: archive[k] for k in archive.files}
    np.savez(file, **{**arrays, "metadata": np.array("[" * 200_000 + "]" * 200_000)})
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(file)), [tmp_path], str(file),
            "metadata is nested too deeply")  # was a RecursionError
    assert main(["demos", "list", "--demos-dir", str(tmp_path / "none")]) == 0


@pytest.mark.parametrize("make, kind", [
    (lambda p: p.mkdir(), "a directory"),
    (lambda p: os.mkfifo(p), "a FIFO"),  # reading it would wait forever
    (None, "a device"),
])
def test_demos_that_are_not_a_regular_file_say_so(capsys, tmp_path, demos_dir, make, kind):
    path = tmp_path / "demos.npz"
    if make is None:
        path = Path("/dev/zero")
    else:
        make(path)
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(path)), [tmp_path], str(path),
            f"is not a regular file ({kind})")


def test_a_demos_dir_that_is_a_file_says_so(capsys, tmp_path, demos_dir):
    file = tmp_path / "demos"
    file.write_text("not a folder")
    run = run_args(demos_dir, tmp_path / "r")
    run[run.index("--demos-dir") + 1] = str(file)
    refused(capsys, run, [tmp_path], f"--demos-dir {file} is not a directory")  # was: advice to fetch
    refused(capsys, ["demos", "list", "--demos-dir", str(file)], [tmp_path], "is not a directory")


def test_complex_demo_observations_are_refused(capsys, tmp_path, demos_dir):
    with np.load(_paper_file(demos_dir), allow_pickle=False) as archive:
        arrays = {k: archive[k] for k in archive.files if k != "episode_starts"}
    file = tmp_path / "complex.npz"
    np.savez(file, **{**arrays, "obs": arrays["obs"] + 1j})  # the imaginary part was dropped
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(file)), [tmp_path], str(file),
            "array 'obs' has dtype complex64, expected real numbers")


@pytest.mark.parametrize("name", ["obs", "rewards"])
def test_demo_values_no_task_produces_are_refused_at_load(capsys, tmp_path, demos_dir, name):
    demos = load_demos("expert", HOPPER, demos_dir)
    # 1e38 is finite in float32: the critics overflowed, and the run failed later as diverged
    if name == "rewards":
        rewards = demos.rewards.copy()
        rewards[1500] = 1e38
        changed = {"rewards": rewards}
    else:
        obs, next_obs = demos.obs.copy(), demos.next_obs.copy()
        obs[1500] = next_obs[1499] = 1e38  # next_obs[i] is obs[i + 1] inside an episode
        changed = {"obs": obs, "next_obs": next_obs}
    file = save_canonical(tmp_path / "far.npz", dataclasses.replace(demos, **changed), HOPPER)
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", str(file)), [tmp_path], str(file),
            f"{name} reach 1e+38 (episode 1), beyond ±1e+06")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("space", ["observation_space", "action_space"])
def test_a_minari_dataset_with_a_null_space_says_why(capsys, tmp_path, demos_dir, monkeypatch, space):
    pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    assert main(["demos", "export-minari", "expert", "--task", "Hopper-v5", "--dataset-id", "tests/hop-v0",
                 "--demos-dir", str(demos_dir)]) == 0
    metadata = tmp_path / "minari" / "tests" / "hop-v0" / "data" / "metadata.json"
    metadata.write_text(json.dumps({**json.loads(metadata.read_text()), space: None}))
    refused(capsys, run_args(demos_dir, tmp_path / "r", "--demos", "minari:tests/hop-v0"), [tmp_path],
            f"metadata.json's {space} is null, not a serialised space")  # was: "cannot be read:"


# ---------------------------------------------------------------------- harness eval
@pytest.fixture(scope="module")
def trained(tmp_path_factory, demos_dir) -> Path:
    """A finished run, shared: copy it (``run_copy``) before changing anything in it."""
    out = tmp_path_factory.mktemp("trained") / "run"
    assert main(run_args(demos_dir, out)) == 0
    return out


@pytest.fixture
def run_copy(trained, tmp_path) -> Path:
    copy = tmp_path / "run"
    copy.mkdir()
    for f in trained.iterdir():
        if f.is_file():
            (copy / f.name).write_bytes(f.read_bytes())
    return copy


@pytest.mark.parametrize("extra, needle", [
    (["--threads", "0"], "--threads must be in [1, 1024], got 0"),  # was torch's RuntimeError
    (["--threads", "-4"], "--threads must be in [1, 1024], got -4"),
    (["--seed", "-5"], "--seed must be in [0, 4294967295] with 1 episode(s), got -5"),  # was gymnasium's error
    (["--video-fps", "-5"], "--video-fps must be 0 (every simulation step) or a positive"),  # recorded every step
    (["--video-fps", "nan"], "a positive number of frames per second, got nan"),
])
def test_eval_options_out_of_range(capsys, trained, tmp_path, extra, needle):
    refused(capsys, ["eval", str(trained), "--episodes", "1", *extra, "--video", str(tmp_path / "v.gif")],
            [trained, tmp_path], needle)


@pytest.mark.parametrize("where, needle", [
    (lambda tmp: Path("/proc/x.gif"), "cannot write in /proc"),
    (lambda tmp: tmp / "file" / "x.mp4", "is not a directory"),
    (lambda tmp: tmp / "dir.gif", "is a directory"),
])
def test_an_unwritable_video_path_is_refused_before_rendering(capsys, trained, tmp_path, monkeypatch, where, needle):
    import harness.commands.eval

    (tmp_path / "file").write_text("a file")
    (tmp_path / "dir.gif").mkdir()
    monkeypatch.setattr(harness.commands.eval, "load_policy", lambda *a, **k: pytest.fail("loaded before the check"))
    refused(capsys, ["eval", str(trained), "--video", str(where(tmp_path))], [trained, tmp_path], "--video", needle)


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_a_video_that_cannot_be_written_is_one_error_and_no_file(capsys, tmp_path, suffix):
    """A file-size limit (as a full disk): imageio printed its writer's ``__del__`` traceback
    after the error (GIF), or ffmpeg left a cut MP4 in place with no error at all."""
    import gc
    import resource

    from harness.commands.eval import write_video

    pytest.importorskip("imageio_ffmpeg")
    frames = [np.random.default_rng(k).integers(0, 255, (480, 480, 3), np.uint8) for k in range(8)]
    limits = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (50_000, limits[1]))
    try:
        with pytest.raises((OSError, HarnessError)):
            write_video(tmp_path / f"v{suffix}", frames, fps=30)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limits)
    gc.collect()
    assert "Exception ignored" not in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_eval_of_a_pickled_checkpoint_never_suggests_weights_only_false(capsys, run_copy):
    torch.save({"loop": object()}, run_copy / "checkpoint.pt")
    line = refused(capsys, ["eval", str(run_copy), "--checkpoint", "--episodes", "1"], [run_copy],
                   "checkpoint.pt cannot be read", "nothing in it is unpickled")
    assert "weights_only" not in line and "trust the source" not in line and "\x1b" not in line


@pytest.mark.parametrize("extra, source", [([], "actor.pt"), (["--checkpoint"], "checkpoint.pt")])
def test_eval_of_a_run_whose_config_names_another_task(capsys, run_copy, extra, source):
    config = run_copy / "config.yaml"
    config.write_text(config.read_text().replace("task: Hopper-v5", "task: Walker2d-v5"))
    line = refused(capsys, ["eval", str(run_copy), "--episodes", "1", *extra], [run_copy],
                   f"{source} holds a policy for Hopper-v5", "says task Walker2d-v5", "put back task: Hopper-v5")
    assert "Error(s) in loading state_dict" not in line


def test_a_full_disk_at_a_checkpoint_says_so_and_keeps_the_last_one(capsys, run_copy, monkeypatch):
    import harness.core.files

    kept = (run_copy / "checkpoint.pt").read_bytes()
    real = harness.core.files.tempfile.mkstemp

    def full_disk(prefix: str = "", **kwargs):  # torch said only "unexpected pos N vs M"
        fd, name = real(prefix=prefix, **kwargs)
        if prefix.startswith(".checkpoint.pt"):
            os.close(fd)
            fd = os.open("/dev/full", os.O_WRONLY)
        return fd, name

    monkeypatch.setattr(harness.core.files.tempfile, "mkstemp", full_disk)
    code = main(["run", "--resume", str(run_copy), "--steps", "180", "--no-progress"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("harness:")]
    assert code == 2 and err == [f"harness: error: {run_copy / 'checkpoint.pt'}: No space left on device"], err
    assert (run_copy / "checkpoint.pt").read_bytes() == kept
    assert not list(run_copy.glob(".*.tmp"))
    monkeypatch.undo()
    assert main(["run", "--resume", str(run_copy), "--steps", "180", "--no-progress"]) == 0


def test_a_file_size_limit_is_named_as_such():
    import errno

    from harness.cli import os_error

    assert os_error(OSError(errno.EFBIG, "File too large", "/r/checkpoint.pt")) == \
        "/r/checkpoint.pt: File too large (beyond the file-size limit, `ulimit -f`)"


# ---------------------------------------------------------------------- harness report
def _run_named(trained: Path, dest: Path) -> Path:
    dest.mkdir(parents=True)
    for name in ("config.yaml", "metrics.csv", "status.json"):
        (dest / name).write_bytes((trained / name).read_bytes())
    return dest


def _edit_metrics(run: Path, line: int, column: str, value: str) -> None:
    lines = (run / "metrics.csv").read_text().splitlines()
    cells = lines[line - 1].split(",")
    cells[lines[0].split(",").index(column)] = value
    lines[line - 1] = ",".join(cells)
    (run / "metrics.csv").write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("edit, needle", [
    (lambda r: _edit_metrics(r, 2, "eval/return_mean", "nan"), "line 2: eval/return_mean is nan at step"),
    (lambda r: _edit_metrics(r, 3, "eval/return_mean", "-inf"), "line 3: eval/return_mean is -inf at step"),
    (lambda r: _edit_metrics(r, 3, "step", "-5"), "line 3 has no valid step (-5)"),
    (lambda r: _edit_metrics(r, 2, "eval/return_mean", "1e308"), "is 1e308 at step 69, beyond ±1e+09"),  # overflowed
    (lambda r: (r / "metrics.csv").write_bytes((r / "metrics.csv").read_bytes() + b"7\xff\xfe,1\n"),
     "line 4 is not UTF-8 text"),
    (lambda r: (r / "metrics.csv").write_bytes((r / "metrics.csv").read_bytes() + b"\0\0\0\n"),
     "line 4 holds binary data"),
])
def test_report_of_a_run_with_bad_metrics_names_the_line(capsys, trained, tmp_path, edit, needle):
    run = _run_named(trained, tmp_path / "run")
    edit(run)
    refused(capsys, ["report", str(run), "--reps", "10"], [tmp_path], f"{run}: metrics.csv: ", needle)  # was: no rows


def test_report_leaves_out_a_run_of_huge_returns_and_reports_the_rest(capsys, trained, tmp_path):
    bad = _run_named(trained, tmp_path / "huge")
    _edit_metrics(bad, 2, "eval/return_mean", "1e308")
    good = _run_named(trained, tmp_path / "good")
    assert main(["report", str(bad), str(good), "--reps", "10", "--out", str(tmp_path / "r.pdf")]) == 0
    assert (tmp_path / "r.pdf").is_file() and "1 of 2 trials not finished" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["r$\\frac$", "a$^$b", "$x^2$"])
def test_report_of_a_run_whose_name_looks_like_mathtext(capsys, trained, tmp_path, name):
    run = _run_named(trained, tmp_path / name)
    assert main(["report", str(run), "--reps", "10"]) == 0, capsys.readouterr().err  # was a ParseSyntaxException
    assert (run / "report.pdf").is_file()


def test_report_of_an_empty_folder_says_it_is_empty(capsys, tmp_path, monkeypatch):
    (tmp_path / "empty").mkdir()
    monkeypatch.chdir(tmp_path)
    refused(capsys, ["report", "empty"], [tmp_path], "empty is neither a sweep directory nor a run directory",
            "it is empty")  # was: no such directory


def test_report_refuses_a_run_whose_config_names_another_task(capsys, trained, tmp_path):
    run = _run_named(trained, tmp_path / "asilfd_Hopper-v5_expert_s10_20261218-100000")
    config = run / "config.yaml"
    config.write_text(config.read_text().replace("task: Hopper-v5", "task: Walker2d-v5"))
    refused(capsys, ["report", str(run), "--reps", "10"], [tmp_path],  # was: Hopper curves labelled Walker2d
            "config.yaml says task 'Walker2d-v5', but the run started as 'Hopper-v5' (its directory name says so)")


def test_a_sweep_trial_whose_config_names_another_task_is_left_out_under_its_own_task(trained, tmp_path):
    from reports.load import load_sweep

    sweep = tmp_path / "sweep"
    for tid, task in (("edited", "Hopper-v5"), ("good", "Hopper-v5")):
        trial = _run_named(trained, sweep / "trials" / tid)
        (trial / "trial.json").write_text(json.dumps({"trial_id": tid, "algo": "asilfd", "task": task,
                                                      "demos": "expert", "seed": 10}))
    config = sweep / "trials" / "edited" / "config.yaml"
    config.write_text(config.read_text().replace("task: Hopper-v5", "task: Walker2d-v5"))
    trials = load_sweep(sweep).trials.set_index("trial_id")
    assert trials.loc["edited", "status"] == "bad" and trials.loc["edited", "task"] == "Hopper-v5"
    assert "(trial.json says so): was config.yaml edited?" in trials.loc["edited", "error"]
    assert trials.loc["good", "status"] == "finished"


@pytest.mark.parametrize("command, length", [("run", 260), ("report", 250)])  # 250: too long for its temporary
def test_an_over_long_out_leaves_nothing_behind(capsys, trained, tmp_path, demos_dir, command, length):
    out = tmp_path / "new" / "deeper" / ("x" * length)
    argv = run_args(demos_dir, out) if command == "run" else ["report", str(trained), "--out", f"{out}.pdf"]
    refused(capsys, argv, [tmp_path, trained], "more than the", "this file system allows there")
    assert not (tmp_path / "new").exists()  # the parents were made, then the name refused
