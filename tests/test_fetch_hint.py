"""`harness demos fetch` offline gives the fix hint `harness run` gives for the same failure."""

from __future__ import annotations

from tests.test_cli import one_line_error, run_cli


def test_fetch_offline_says_how_to_fix_it_as_run_does(capsys, tmp_path):
    # conftest points HARNESS_DEMOS_URL at a closed loopback port: every download fails
    code, _, fetch_err = run_cli(capsys, "demos", "fetch", "--demos-dir", str(tmp_path / "a"), "--task", "Hopper-v5")
    one_line_error(code, fetch_err, "cannot reach", "to fix: check the network",
                   "`harness demos import FILE --task Hopper-v5 --quality expert`",
                   "`harness demos generate --task Hopper-v5`")
    code, _, run_err = run_cli(capsys, "run", "--demos-dir", str(tmp_path / "b"), "--out", str(tmp_path / "r"))
    assert code == 2
    run_line = run_err.strip().splitlines()[-1]  # after the "demos: fetching ..." notice
    alternatives = fetch_err[fetch_err.index("bring a file in"):].strip()
    assert "to fix: check the network" in run_line and run_line.endswith(alternatives)
    code, _, err = run_cli(capsys, "demos", "fetch", "--demos-dir", str(tmp_path / "a"), "--task", "Ant-v5",
                           "--quality", "authors_mix")
    one_line_error(code, err, "to fix", "--quality expert --name authors_mix")
