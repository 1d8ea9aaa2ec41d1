"""`harness demos`: fetch (from a local server only), import, list/show, generate, Minari, and
the fetch-on-demand of `harness run`. No test contacts anything but 127.0.0.1."""

from __future__ import annotations

import functools
import http.server
import json
import os
import shutil
import socket
import threading
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.core.locks import DirectoryLock, LockedError
from harness.core.tasks import TASKS
from harness.demos import DemoError, ensure_demos, load_demo_file, load_demos
from harness.demos.canonical import FORMAT, canonical_arrays, save_canonical
from harness.demos.fetch import fetch_source
from harness.demos.generate import Snapshot, choose_snapshots
from harness.demos.sources import SOURCES, select_sources
from tests.conftest import DEMOS_DIR

SHARED = DEMOS_DIR  # the demos directory of the demos_dir fixture (conftest.py)
pytestmark = pytest.mark.usefixtures("demos_dir")  # the whole module reads the paper's files
HOPPER = TASKS["Hopper-v5"]
HOPPER_EXPERT = next(s for s in SOURCES if s.quality == "expert" and s.family == "Hopper")
TINY = ["--set", "hidden=[16,16]", "--set", "num_critics=2", "--set", "batch_size=16", "--set", "start_steps=50"]


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, *needles: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("harness: error:"), lines
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def statuses(out: str) -> list[str]:
    """The status word of each per-file line of `harness demos fetch`."""
    return [line.split()[0] for line in out.splitlines() if line.endswith(".npz")]


def all_files(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.exists() else []


@pytest.fixture(autouse=True)
def isolated(tmp_path, monkeypatch):
    """Default demos and Minari dirs in tmp; the default base URL a dead loopback port, so
    that nothing here can ever reach the real upstream."""
    monkeypatch.setenv("HARNESS_DEMOS_DIR", str(tmp_path / "default-demos"))
    monkeypatch.setenv("HARNESS_DEMOS_URL", f"http://127.0.0.1:{closed_port()}")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def upstream(tmp_path_factory) -> Path:
    """A directory laid out like the upstream repositories' raw-file paths."""
    root = tmp_path_factory.mktemp("upstream")
    for source in SOURCES:
        target = root / source.upstream_path
        target.parent.mkdir(parents=True, exist_ok=True)
        os.symlink(SHARED / source.folder / source.filename, target)
    return root


class Handler(http.server.SimpleHTTPRequestHandler):
    truncate = False
    requests: list[str]

    def log_message(self, *args) -> None:
        self.requests.append(self.path)

    def copyfile(self, source, outputfile) -> None:
        if not self.truncate:
            return super().copyfile(source, outputfile)
        data = source.read()
        outputfile.write(data[: len(data) // 2])  # Content-Length promised all of it
        self.close_connection = True


@pytest.fixture
def serve():
    """serve(root, truncate=False) -> (base URL, list of requested paths)."""
    servers = []

    def start(root: Path, truncate: bool = False) -> tuple[str, list[str]]:
        requests: list[str] = []
        handler = type("H", (Handler,), {"truncate": truncate, "requests": requests})
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(handler, directory=str(root)))
        threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
        servers.append(server)
        return f"http://127.0.0.1:{server.server_address[1]}", requests

    yield start
    for server in servers:
        server.shutdown()
        server.server_close()


# ---------------------------------------------------------------------- fetch
def test_fetch_downloads_verifies_and_then_is_a_no_op(capsys, tmp_path, upstream, serve):
    url, requests = serve(upstream)
    demos = tmp_path / "demos"
    code, out, err = run_cli(capsys, "demos", "fetch", "--task", "Hopper-v5", "--base-url", url, "--demos-dir", demos)
    assert code == 0, err
    assert statuses(out) == ["downloaded"] * 2 and len(requests) == 2
    for source in select_sources(["Hopper"]):
        assert (demos / source.folder / source.filename).read_bytes() == \
            (SHARED / source.folder / source.filename).read_bytes()
    assert not [p for p in all_files(demos) if p.name.startswith(".")]
    code, out, _ = run_cli(capsys, "demos", "fetch", "--task", "Hopper-v5", "--base-url", url, "--demos-dir", demos)
    assert code == 0 and statuses(out) == ["present"] * 2 and len(requests) == 2  # nothing downloaded again
    assert load_demos("mixed", HOPPER, demos).num_episodes == 4


def test_fetch_all_eight_via_the_environment_and_authors_mix_on_request(capsys, tmp_path, upstream, serve,
                                                                        monkeypatch):
    url, _ = serve(upstream)
    monkeypatch.setenv("HARNESS_DEMOS_URL", url)
    demos = tmp_path / "demos"
    code, out, err = run_cli(capsys, "demos", "fetch", "--demos-dir", demos)
    assert code == 0 and statuses(out) == ["downloaded"] * 8, err
    assert not (demos / "authors_mix").exists()
    code, out, _ = run_cli(capsys, "demos", "fetch", "--quality", "authors_mix", "--task", "Walker2d-v5",
                           "--demos-dir", demos)
    assert code == 0 and statuses(out) == ["downloaded"]
    assert load_demos("authors_mix", TASKS["Walker2d-v5"], demos).num_episodes == 4


def test_fetch_from_a_file_url_mirror(capsys, tmp_path, upstream):
    code, out, err = run_cli(capsys, "demos", "fetch", "--task", "Ant-v5", "--quality", "imperfect",
                             "--base-url", upstream.as_uri(), "--demos-dir", tmp_path / "demos")
    assert code == 0 and statuses(out) == ["downloaded"], err
    assert load_demos("imperfect", TASKS["Ant-v5"], tmp_path / "demos").num_episodes == 4


def test_a_fetch_waits_for_another_processs_fetch_into_the_store_and_finds_its_file(tmp_path):
    # Two runs started together on a fresh machine both fetch the same file: the second waits
    # for the first and then finds it present, rather than failing or downloading it again
    # (the base URL is a closed port, so a second download would raise).
    store = tmp_path / "store"
    store.mkdir()
    other = DirectoryLock(store, "demos store").acquire()

    def other_finishes() -> None:
        dest = store / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename
        dest.parent.mkdir()
        shutil.copy(SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename, dest)
        other.release()

    finish = threading.Timer(0.5, other_finishes)
    finish.start()
    told: list[str] = []
    result = fetch_source(HOPPER_EXPERT, store, f"http://127.0.0.1:{closed_port()}", log=told.append)
    finish.join()
    assert result.status == "present"
    assert told == [f"demos store {store} is in use by process {os.getpid()}; waiting up to 660 s for it"]


def test_a_fetch_gives_up_waiting_for_the_store_naming_its_holder(tmp_path, monkeypatch):
    monkeypatch.setattr("harness.demos.fetch.STORE_WAIT_S", 0.3)
    store = tmp_path / "store"
    store.mkdir()
    held = DirectoryLock(store, "demos store").acquire()
    with pytest.raises(LockedError, match=rf"in use by process {os.getpid()} \(waited 0.3 s\)"):
        fetch_source(HOPPER_EXPERT, store, f"http://127.0.0.1:{closed_port()}")
    held.release()
    assert all_files(store) == []


def test_fetch_replaces_a_corrupt_file_of_the_same_name(capsys, tmp_path, upstream, serve):
    url, _ = serve(upstream)
    dest = tmp_path / "demos" / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename
    dest.parent.mkdir(parents=True)
    dest.write_bytes(b"not the file")
    code, out, _ = run_cli(capsys, "demos", "fetch", "--task", "Hopper-v5", "--quality", "expert",
                           "--base-url", url, "--demos-dir", tmp_path / "demos")
    assert code == 0 and statuses(out) == ["replaced"]
    assert dest.read_bytes() == (SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename).read_bytes()


def fetch_fails(capsys, tmp_path, url: str, *needles: str) -> None:
    demos = tmp_path / "demos"
    code, _, err = run_cli(capsys, "demos", "fetch", "--task", "Hopper-v5", "--quality", "expert",
                           "--base-url", url, "--demos-dir", demos)
    one_line_error(code, err, *needles)
    assert all_files(demos) == [], "nothing half-written is left behind"


def test_fetch_wrong_checksum(capsys, tmp_path, serve):
    root = tmp_path / "bad-mirror"
    target = root / HOPPER_EXPERT.upstream_path
    target.parent.mkdir(parents=True)
    data = bytearray((SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename).read_bytes())
    data[1000] ^= 0xFF  # same size, another checksum
    target.write_bytes(bytes(data))
    url, _ = serve(root)
    fetch_fails(capsys, tmp_path, url, "SHA-256", HOPPER_EXPERT.sha256, "not kept")


def test_fetch_404(capsys, tmp_path, serve):
    (tmp_path / "empty").mkdir()
    url, _ = serve(tmp_path / "empty")
    fetch_fails(capsys, tmp_path, url, "HTTP 404", HOPPER_EXPERT.filename)


def test_fetch_truncated_response(capsys, tmp_path, upstream, serve):
    url, _ = serve(upstream, truncate=True)
    fetch_fails(capsys, tmp_path, url, "cut off", f"of {HOPPER_EXPERT.size} bytes")


def test_fetch_unreachable_server(capsys, tmp_path):
    fetch_fails(capsys, tmp_path, f"http://127.0.0.1:{closed_port()}", "cannot reach", "127.0.0.1")


def test_fetch_refuses_a_base_url_that_is_not_http(capsys, tmp_path):
    fetch_fails(capsys, tmp_path, "ftp://127.0.0.1/x", "not an http(s):// or file:// URL")


# ---------------------------------------------------------------------- fetch on demand
def test_run_fetches_a_missing_paper_set(capsys, tmp_path, upstream, serve, monkeypatch):
    url, requests = serve(upstream)
    monkeypatch.setenv("HARNESS_DEMOS_URL", url)
    demos = tmp_path / "demos"
    code, out, err = run_cli(capsys, "run", "--demos", "expert", "--demos-dir", demos, "--steps", "60",
                             "--eval-every", "60", "--eval-episodes", "1", "--threads", "1", "--no-progress",
                             "--out", tmp_path / "run", *TINY)
    assert code == 0, err
    fetch_lines = [line for line in err.splitlines() if "fetching" in line]
    assert len(fetch_lines) == 1 and "expert" in fetch_lines[0] and "Hopper-v5" in fetch_lines[0]
    assert len(requests) == 1 and (demos / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename).is_file()


def test_mixed_fetches_both_sets_once(tmp_path, upstream, serve):
    url, requests = serve(upstream)
    messages: list[str] = []
    demos = ensure_demos("mixed", HOPPER, tmp_path / "demos", base_url=url, log=messages.append)
    assert demos.num_episodes == 4 and len(messages) == 2 and len(requests) == 2
    ensure_demos("mixed", HOPPER, tmp_path / "demos", base_url=url, log=messages.append)
    assert len(messages) == 2 and len(requests) == 2


def test_no_fetch_is_a_clear_error_and_writes_nothing(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "--no-fetch", "--demos", "imperfect", "--demos-dir", tmp_path / "demos",
                           "--out", tmp_path / "run")
    one_line_error(code, err, "no imperfect demonstrations", "--no-fetch", "harness demos fetch",
                   "harness demos import", "harness demos generate")
    assert not (tmp_path / "run").exists() and not (tmp_path / "demos").exists()


def test_a_failed_fetch_says_how_to_fix_it(capsys, tmp_path):
    code, _, err = run_cli(capsys, "run", "--demos", "expert", "--demos-dir", tmp_path / "demos",
                           "--out", tmp_path / "run")  # $HARNESS_DEMOS_URL: a closed port
    message, error = [line for line in err.splitlines() if line.strip()]
    assert message.startswith("demos: fetching the paper's expert demonstrations for Hopper-v5")
    one_line_error(code, error, "cannot reach", "network", "--base-url", "HARNESS_DEMOS_URL",
                   "harness demos import", "harness demos generate")
    assert not (tmp_path / "run").exists() and all_files(tmp_path / "demos") == []


# ---------------------------------------------------------------------- canonical format, import
@pytest.fixture(scope="module")
def paper_expert():
    return load_demo_file(SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename, HOPPER)


def test_canonical_round_trip_is_exact(tmp_path, paper_expert):
    path = save_canonical(tmp_path / "set.npz", paper_expert, HOPPER, {"quality": "expert"})
    back = load_demo_file(path, HOPPER)
    for name in ("obs", "actions", "rewards", "next_obs", "terminals", "episode_index", "episode_returns",
                 "episode_lengths"):
        np.testing.assert_array_equal(getattr(back, name), getattr(paper_expert, name), err_msg=name)
    with np.load(path, allow_pickle=False) as archive:
        assert str(archive["format"]) == FORMAT and archive["terminals"].dtype == bool


def test_import_paper_file_then_fetch_finds_it(capsys, tmp_path, upstream, serve):
    demos = tmp_path / "demos"
    code, out, err = run_cli(capsys, "demos", "import", SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename,
                             "--task", "Hopper-v5", "--quality", "expert", "--demos-dir", demos)
    assert code == 0 and "--demos expert" in out, err
    assert load_demos("expert", HOPPER, demos).num_episodes == 4
    url, requests = serve(upstream)
    code, out, _ = run_cli(capsys, "demos", "fetch", "--task", "Hopper-v5", "--quality", "expert",
                           "--base-url", url, "--demos-dir", demos)
    assert code == 0 and statuses(out) == ["present"] and requests == []


def test_import_canonical_under_a_name_and_replace(capsys, tmp_path, paper_expert):
    demos = tmp_path / "demos"
    src = save_canonical(tmp_path / "mine.npz", paper_expert.select([0, 1]), HOPPER, {"origin": "mine"})
    argv = ["demos", "import", src, "--task", "Hopper-v5", "--quality", "imperfect", "--name", "mine",
            "--demos-dir", demos]
    assert run_cli(capsys, *argv)[0] == 0
    loaded = load_demos("mine", HOPPER, demos)
    assert loaded.num_episodes == 2
    one_line_error(*run_cli(capsys, *argv)[::2], "already has a file", "--replace")
    src3 = save_canonical(tmp_path / "three.npz", paper_expert.select([0, 1, 2]), HOPPER)
    assert run_cli(capsys, "demos", "import", src3, *argv[3:], "--replace")[0] == 0
    assert len(all_files(demos)) == 1 and load_demos("mine", HOPPER, demos).num_episodes == 3
    code, out, _ = run_cli(capsys, "demos", "show", "mine", "--demos-dir", demos)
    assert code == 0 and "quality: imperfect" in out and "origin: imported" in out and "imported_from: three.npz" in out


def _bad_canonical(paper_expert, problem: str) -> dict[str, np.ndarray]:
    arrays = canonical_arrays(paper_expert.select([0, 1]), HOPPER, {})
    if problem == "canonical_nan":
        arrays["rewards"][3] = np.nan
    elif problem == "canonical_int_flags":
        arrays["terminals"] = arrays["terminals"].astype(np.int8)
    elif problem == "canonical_gap":
        arrays["next_obs"][10] += 1.0
    elif problem == "canonical_open_end":
        arrays["truncations"][-1] = False
    elif problem == "canonical_wrong_task":
        arrays["task"] = np.array("Walker2d-v5")
    elif problem == "canonical_shape":
        arrays["actions"] = arrays["actions"][:, :2]
    return arrays


BAD_IMPORTS = {
    "nan": "NaN", "pickle": "pickle", "shape": "obs has shape", "truncated": "truncated or corrupt",
    "canonical_nan": "NaN", "canonical_int_flags": "expected bool", "canonical_gap": "next_obs[10] is not obs[11]",
    "canonical_open_end": "ends no episode", "canonical_wrong_task": "not Hopper-v5",
    "canonical_shape": "actions has shape",
}


@pytest.mark.parametrize("problem", sorted(BAD_IMPORTS))
def test_import_refuses_bad_files(capsys, tmp_path, paper_expert, problem):
    path = tmp_path / "bad.npz"
    if problem.startswith("canonical"):
        np.savez(path, **_bad_canonical(paper_expert, problem))
    else:
        with np.load(SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename) as f:
            arrays = {k: f[k] for k in ("obs", "actions", "rewards", "episode_returns")}
        if problem == "nan":
            arrays["obs"][7, 2] = np.inf
        elif problem == "pickle":
            arrays["next_obs"] = np.array([{"x": 1}], dtype=object)
        elif problem == "shape":
            arrays["obs"] = arrays["obs"][:, 1:]
        np.savez(path, **arrays)
        if problem == "truncated":
            path.write_bytes(path.read_bytes()[:5000])
    code, _, err = run_cli(capsys, "demos", "import", path, "--task", "Hopper-v5", "--quality", "expert",
                           "--demos-dir", tmp_path / "demos")
    one_line_error(code, err, str(path), BAD_IMPORTS[problem])
    assert all_files(tmp_path / "demos") == []


def test_import_refuses_reserved_names(capsys, tmp_path):
    code, _, err = run_cli(capsys, "demos", "import", SHARED / HOPPER_EXPERT.folder / HOPPER_EXPERT.filename,
                           "--task", "Hopper-v5", "--quality", "expert", "--name", "mixed",
                           "--demos-dir", tmp_path / "demos")
    one_line_error(code, err, "'mixed'", "plain word")


# ---------------------------------------------------------------------- list, show
@pytest.fixture
def hopper_demos(tmp_path) -> Path:
    demos = tmp_path / "demos"
    for source in select_sources(["Hopper"]):
        (demos / source.folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(SHARED / source.folder / source.filename, demos / source.folder / source.filename)
    return demos


def test_list_is_a_table_of_sets(capsys, hopper_demos):
    bad = hopper_demos / "broken" / "expert_data_no_img_Hopper_scores_1_episodes_4.npz"
    bad.parent.mkdir()
    bad.write_text("junk")
    code, out, _ = run_cli(capsys, "demos", "list", "--demos-dir", hopper_demos)
    assert code == 0
    lines = out.splitlines()
    assert str(hopper_demos) in lines[0] and "return min / mean / max" in lines[1] and "terminal" in lines[1]
    expert = next(line for line in lines if line.startswith("expert "))
    assert "Hopper-v5" in expert and "3586.6 / 3589.9 / 3593.4" in expert and "1000-1000" in expert
    assert "illidanlab/opolo-code" in expert
    imperfect = next(line for line in lines if line.startswith("imperfect "))
    assert "380-425" in imperfect and "1354.9 / 1418.9 / 1480.7" in imperfect and " 4 " in imperfect
    assert "UNUSABLE" in next(line for line in lines if line.startswith("broken "))


def test_show_lists_trajectories(capsys, hopper_demos):
    code, out, _ = run_cli(capsys, "demos", "show", "imperfect", "--demos-dir", hopper_demos)
    assert code == 0 and HOPPER_EXPERT.folder not in out and "sail_imperfect" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit() and "trajectories" not in line]
    assert len(rows) == 4 and all(r[3] == "terminal" for r in rows)
    code, out, _ = run_cli(capsys, "demos", "show", "mixed", "--demos-dir", hopper_demos)
    assert code == 0 and "mixed / Hopper-v5" in out and "2 terminal" in out
    code, _, err = run_cli(capsys, "demos", "show", "nosuch", "--demos-dir", hopper_demos)
    one_line_error(code, err, "'nosuch'", "harness demos list")


# ---------------------------------------------------------------------- generate
def test_choose_snapshots():
    snaps = [Snapshot(s, r, Path(f"{s}")) for s, r in [(1, 100.0), (2, 430.0), (3, 480.0), (4, 1000.0), (5, 900.0)]]
    expert, imperfect, warning = choose_snapshots(snaps)
    assert expert.step == 4 and imperfect.step == 2 and warning == ""  # 43% is nearer 45% than 48%
    expert, imperfect, warning = choose_snapshots([snaps[0], snaps[3]])
    assert imperfect.step == 1 and "10%" in warning
    expert, imperfect, _ = choose_snapshots([Snapshot(1, 50.0, Path()), Snapshot(2, 50.0, Path())])
    assert expert.step == 1 and imperfect.step == 2  # the earliest of equal bests; a later one if none is earlier
    with pytest.raises(DemoError, match="at least two evaluations"):
        choose_snapshots(snaps[:1])


def test_generate_tiny(capsys, tmp_path):
    from harness.trial.registry import ALGORITHMS

    algo = "td3" if "td3" in ALGORITHMS else "asilfd"
    demos, work = tmp_path / "demos", tmp_path / "gen"
    code, out, err = run_cli(capsys, "demos", "generate", "--task", "Hopper-v5", "--algo", algo, "--steps", "300",
                             "--eval-every", "100", "--eval-episodes", "1", "--episodes", "2", "--threads", "1",
                             "--no-progress", "--out", work, "--demos-dir", demos,
                             "--set", "hidden=[8]", "--set", "batch_size=16", "--set", "start_steps=50")
    assert code == 0, err
    summary = json.loads((work / "generate.json").read_text())
    assert len(summary["snapshots"]) == len(list((work / "snapshots").glob("actor_step*.pt"))) >= 3
    assert summary["imperfect_step"] != summary["expert_step"]
    for name in ("expert", "imperfect"):
        d = load_demos(name, HOPPER, demos)
        assert d.num_episodes == 2 and np.isfinite(d.obs).all()
        np.testing.assert_allclose(d.episode_returns, summary["returns"][name], rtol=1e-5)
    code, out, _ = run_cli(capsys, "demos", "list", "--demos-dir", demos)
    assert "generated" in out and "canonical" in out
    code, _, err = run_cli(capsys, "demos", "generate", "--task", "Hopper-v5", "--demos-dir", demos)
    one_line_error(code, err, "already has a file", "--replace")  # refused before any training


# ---------------------------------------------------------------------- Minari
def test_minari_missing_gives_an_install_hint(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "minari", None)
    with pytest.raises(DemoError, match=r"asilfd-harness\[minari\]"):
        load_demos("minari:asilfd/hopper-expert-v0", HOPPER, tmp_path)


def test_minari_round_trip(capsys, hopper_demos, paper_expert):
    pytest.importorskip("minari")
    dataset = "asilfd/hopper-expert-v0"
    code, out, err = run_cli(capsys, "demos", "export-minari", "expert", "--task", "Hopper-v5",
                             "--dataset-id", dataset, "--demos-dir", hopper_demos)
    assert code == 0 and f"minari:{dataset}" in out, err
    back = ensure_demos(f"minari:{dataset}", HOPPER, hopper_demos, fetch=False)
    for name in ("obs", "actions", "rewards", "next_obs", "terminals", "episode_index"):
        np.testing.assert_allclose(getattr(back, name), getattr(paper_expert, name), rtol=1e-6, err_msg=name)
    assert back.episode_lengths.tolist() == [999] * 4  # the unrecorded 1000th successor is not exported
    code, out, _ = run_cli(capsys, "demos", "show", f"minari:{dataset}", "--task", "Hopper-v5")
    assert code == 0 and "truncated" in out
    code, _, err = run_cli(capsys, "demos", "export-minari", "imperfect", "--task", "Hopper-v5",
                           "--dataset-id", dataset, "--demos-dir", hopper_demos)
    one_line_error(code, err, "already exists", "--replace")
    with pytest.raises(DemoError, match="observation space"):
        load_demos(f"minari:{dataset}", TASKS["Walker2d-v5"])
    with pytest.raises(DemoError, match="not installed locally"):
        load_demos("minari:asilfd/absent-v0", HOPPER)
    with pytest.raises(DemoError, match="malformed"):
        load_demos("minari:../up", HOPPER)
