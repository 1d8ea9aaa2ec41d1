"""The loader on the paper's own demonstration files, and on broken ones."""

import zipfile

import numpy as np
import pytest

from harness.core.tasks import TASKS
from harness.demos import DemoError, MissingDemos, load_demo_file, load_demos

# task → (quality, trajectories' returns to 0.5, lengths) as measured on the files.
EXPECTED = {
    ("Hopper-v5", "expert"): ([3586.6, 3589.3, 3590.2, 3593.4], [1000, 1000, 1000, 1000]),
    ("Hopper-v5", "imperfect"): ([1480.7, 1421.9, 1354.9, 1418.1], [425, 405, 380, 405]),
    ("Walker2d-v5", "expert"): ([3699.5, 3753.5, 3510.1, 4047.6], [1000, 1000, 978, 1000]),
    ("Walker2d-v5", "imperfect"): ([1675.0, 1783.6, 1625.4, 1757.0], [409, 439, 400, 410]),
    ("HalfCheetah-v5", "expert"): ([7830.9, 7325.6, 7507.3, 7583.4], [1000] * 4),
    ("HalfCheetah-v5", "imperfect"): ([6014.0, 6005.0, 5999.6, 6051.8], [1000] * 4),
    ("Ant-v5", "expert"): ([4670.3, 4941.8, 4676.1, 4646.2], [1000] * 4),
    ("Ant-v5", "imperfect"): ([1131.6, 1131.1, 1115.4, 1215.9], [1000] * 4),
}


@pytest.mark.parametrize(("task_id", "quality"), list(EXPECTED))
def test_loader_on_the_papers_files(demos_dir, task_id, quality):
    task = TASKS[task_id]
    d = load_demos(quality, task, demos_dir)
    returns, lengths = EXPECTED[task_id, quality]
    np.testing.assert_allclose(d.episode_returns, returns, atol=0.06)
    assert d.episode_lengths.tolist() == lengths
    assert d.obs.shape[1] == d.next_obs.shape[1] == task.obs_dim
    assert d.actions.shape == (len(d), task.act_dim)
    assert d.obs.dtype == np.float32 and np.isfinite(d.obs).all()
    # Terminal exactly on the last step of every episode shorter than the time limit.
    for k, length in enumerate(lengths):
        steps = d.terminals[d.episode_index == k]
        assert steps.sum() == (1 if length < 1000 else 0)
        if length < 1000:
            assert steps[-1] and len(steps) == length
        else:  # the truncated last step's successor was not recorded: dropped
            assert len(steps) == length - 1
    # Within an episode next_obs is the following observation.
    same_episode = d.episode_index[1:] == d.episode_index[:-1]
    np.testing.assert_array_equal(d.next_obs[:-1][same_episode], d.obs[1:][same_episode])
    # Rewards of the transitions kept sum to the return, minus the dropped last reward at most.
    sums = np.bincount(d.episode_index, weights=d.rewards)
    assert np.all(sums <= d.episode_returns + 1e-2) and np.all(sums > d.episode_returns - 20)


@pytest.mark.parametrize("task_id", ["Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"])
def test_mixed_set_matches_the_authors_mix_files(demos_dir, task_id):
    task = TASKS[task_id]
    mixed = load_demos("mixed", task, demos_dir)
    authors = load_demo_file(next((demos_dir / "authors_mix").glob(f"*_{task.family}_*.npz")), task)
    np.testing.assert_allclose(mixed.episode_returns, authors.episode_returns, atol=0.01)
    assert mixed.episode_returns.shape == (4,)
    n = min(len(mixed), len(authors))
    np.testing.assert_array_equal(mixed.actions[:n], authors.actions[:n])


def write_npz(path, **arrays):
    np.savez(path, **arrays)
    return path


def good_arrays(n=20):
    obs = np.zeros((n, 12), np.float32)
    obs[:, -1] = 1.0 - np.arange(n) / 1000
    return {
        "obs": obs, "actions": np.zeros((n, 3), np.float32),
        "rewards": np.ones((n, 1), np.float32), "episode_returns": np.array([float(n)]),
    }


def test_a_valid_small_file_loads(tmp_path):
    d = load_demo_file(write_npz(tmp_path / "ok.npz", **good_arrays()), TASKS["Hopper-v5"])
    assert len(d) == 20 and d.terminals[-1]


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda a: a.update(obs=np.zeros((20, 18), np.float32)), "obs has shape"),
        (lambda a: a.update(actions=np.zeros((20, 6), np.float32)), "actions has shape"),
        (lambda a: a["obs"].__setitem__((3, 2), np.nan), "NaN or inf"),
        (lambda a: a["rewards"].__setitem__((3, 0), np.inf), "NaN or inf"),
        (lambda a: a.pop("actions"), "missing arrays"),
        (lambda a: a.update(episode_returns=np.array([999.0])), "episode_returns says"),
        (lambda a: a.update(obs=np.array([["x"] * 12] * 20)), "dtype"),
        (lambda a: a.update(obs=np.array(1.0, np.float32)), "obs has shape"),
    ],
)
def test_bad_files_get_an_error_naming_the_file(tmp_path, mutate, message):
    arrays = good_arrays()
    mutate(arrays)
    path = write_npz(tmp_path / "bad.npz", **arrays)
    with pytest.raises(DemoError, match=message) as err:
        load_demo_file(path, TASKS["Hopper-v5"])
    assert str(path) in str(err.value)


def test_a_file_that_needs_pickle_is_refused(tmp_path):
    arrays = good_arrays()
    arrays["obs"] = np.array([object()] * 20, dtype=object)
    path = write_npz(tmp_path / "pickled.npz", **arrays)
    with pytest.raises(DemoError, match="pickle"):
        load_demo_file(path, TASKS["Hopper-v5"])


def test_truncated_and_non_npz_files(tmp_path):
    good = write_npz(tmp_path / "good.npz", **good_arrays(500))
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[:-200])
    with pytest.raises(DemoError, match="cut.npz"):
        load_demo_file(cut, TASKS["Hopper-v5"])
    text = tmp_path / "notes.npz"
    text.write_text("not an archive")
    with pytest.raises(DemoError, match="not an .npz"):
        load_demo_file(text, TASKS["Hopper-v5"])
    with pytest.raises(DemoError, match="does not exist"):
        load_demo_file(tmp_path / "absent.npz", TASKS["Hopper-v5"])
    assert zipfile.is_zipfile(good)


def test_wrong_task_for_a_paper_file(demos_dir):
    walker = next((demos_dir / "opolo_expert").glob("*Walker2d*.npz"))
    with pytest.raises(DemoError, match="Hopper-v5 needs"):
        load_demo_file(walker, TASKS["Hopper-v5"])


def test_missing_set_names_the_directory(tmp_path):
    with pytest.raises(MissingDemos, match=str(tmp_path)):
        load_demos("expert", TASKS["Hopper-v5"], tmp_path)
