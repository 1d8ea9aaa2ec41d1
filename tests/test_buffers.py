import numpy as np
import pytest
import torch

from algorithms.base import Transition
from algorithms.buffers import ExperienceBuffer, ExperienceBufferConfig, ReplayBuffer, TrajectoryBuffer
from algorithms.schedules import LambdaConfig, LambdaSchedule


def trajectory(episode_return: float, length: int = 5, obs_dim: int = 2, act_dim: int = 1):
    """Arrays of one trajectory whose rewards sum to episode_return; obs tag the return."""
    return {
        "obs": np.full((length, obs_dim), episode_return, np.float32),
        "actions": np.zeros((length, act_dim), np.float32),
        "rewards": np.full(length, episode_return / length, np.float32),
        "next_obs": np.full((length, obs_dim), episode_return, np.float32),
        "terminals": np.zeros(length, np.float32),
        "is_demo": np.zeros(length, bool),
    }


def test_best_k_evicts_the_worst_trajectory_and_counts():
    be = ExperienceBuffer(2, 1, ExperienceBufferConfig(be_policy="best_k", be_capacity=3))
    assert be.r_min == -np.inf
    for r in (10.0, 30.0, 20.0):
        assert be.offer(r, trajectory(r))
    assert (be.insertions, be.evictions, len(be)) == (3, 0, 15)
    assert be.r_min == 10.0
    assert not be.offer(5.0, trajectory(5.0)), "below r_min must be rejected"
    assert be.offer(25.0, trajectory(25.0))  # evicts 10
    assert (be.insertions, be.evictions, len(be)) == (4, 1, 15)
    assert be.r_min == 20.0
    assert sorted(np.unique(be.storage.obs[: len(be)])) == [20.0, 25.0, 30.0]
    assert be.offer(40.0, trajectory(40.0))  # evicts 20
    assert be.r_min == 25.0 and be.evictions == 2
    assert be.mean_return == pytest.approx((25 + 30 + 40) / 3)


def test_authors_policy_never_removes_and_tracks_best_scores():
    be = ExperienceBuffer(2, 1, ExperienceBufferConfig(be_policy="authors", be_capacity=2, be_return_threshold=100.0))
    assert be.offer(10.0, trajectory(10.0)) and be.offer(20.0, trajectory(20.0))
    assert be.r_min == 10.0
    assert not be.offer(5.0, trajectory(5.0))
    assert be.offer(15.0, trajectory(15.0))  # beats 10: the score list becomes [20, 15]
    assert be.r_min == 15.0 and be.admission.scores == [20.0, 15.0]
    assert len(be) == 15 and be.evictions == 0, "transitions are never removed"
    # The fixed threshold admits a trajectory the score list would not... when it is above it.
    be2 = ExperienceBuffer(2, 1, ExperienceBufferConfig(be_policy="authors", be_capacity=2, be_return_threshold=50.0))
    for r in (200.0, 300.0):
        be2.offer(r, trajectory(r))
    assert not be2.offer(40.0, trajectory(40.0))
    assert be2.offer(60.0, trajectory(60.0)), "above the threshold, admitted"
    assert be2.insertions == 3


def test_demo_share_and_demonstrations_are_not_insertions():
    from algorithms.base import Demonstrations

    n = 4
    demos = Demonstrations(
        obs=np.zeros((n, 2), np.float32), actions=np.zeros((n, 1), np.float32),
        rewards=np.ones(n, np.float32), next_obs=np.zeros((n, 2), np.float32),
        terminals=np.zeros(n, bool), episode_index=np.array([0, 0, 1, 1]),
        episode_returns=np.array([2.0, 2.0]), episode_lengths=np.array([2, 2]),
    )
    be = ExperienceBuffer(2, 1, ExperienceBufferConfig(be_policy="best_k", be_capacity=10))
    be.add_demonstrations(demos)
    assert be.insertions == 0 and len(be) == 4 and be.demo_share == 1.0
    be.offer(3.0, trajectory(3.0, length=4))
    assert be.demo_share == 0.5


def test_replay_buffer_wraps_and_round_trips_state():
    rb = ReplayBuffer(1, 1, capacity=3)
    for i in range(5):
        rb.add(Transition(np.array([i]), np.array([0.0]), float(i), np.array([i + 1]), i == 4))
    assert len(rb) == 3 and sorted(rb.rewards.tolist()) == [2.0, 3.0, 4.0]
    other = ReplayBuffer(1, 1, capacity=3)
    other.load_state_dict(rb.state_dict())
    np.testing.assert_array_equal(other.rewards, rb.rewards)
    assert (other.ptr, other.size) == (rb.ptr, rb.size)


def small_buffer(policy: str, returns: tuple[float, ...] = ()) -> ExperienceBuffer:
    """B_e of capacity 2 without the fixed threshold, offered a trajectory of each return."""
    be = ExperienceBuffer(2, 1, ExperienceBufferConfig(be_policy=policy, be_capacity=2, be_return_threshold=None))
    for r in returns:
        be.offer(r, trajectory(r))
    return be


@pytest.mark.parametrize("policy", ["authors", "best_k"])
def test_experience_buffer_state_round_trip(policy):
    be = small_buffer(policy, returns=(1.0, 3.0, 2.0))
    state = be.state_dict()
    restored = small_buffer(policy)
    restored.load_state_dict(state)
    assert (restored.r_min, restored.insertions, restored.evictions, len(restored)) == (
        be.r_min, be.insertions, be.evictions, len(be))
    np.testing.assert_array_equal(restored.storage.obs[: len(be)], be.storage.obs[: len(be)])


# The keys checkpoints written before the admission policies became classes hold, per policy.
OLD_STATE_KEYS = {
    "authors": {"scores", "insertions", "evictions", "return_sum", "trajectory_count", "storage"},
    "best_k": {"scores", "insertions", "evictions", "return_sum", "trajectory_count", "trajectories"},
}


@pytest.mark.parametrize("policy", ["authors", "best_k"])
def test_checkpoints_of_the_earlier_layout_still_load(policy):
    be = small_buffer(policy, returns=(1.0, 3.0, 2.0))
    state = be.state_dict()
    # best_k's checkpoints used to carry an empty score list too; it is ignored on load.
    old = {"scores": [], **state} if policy == "best_k" else state
    assert set(old) == OLD_STATE_KEYS[policy]
    restored = small_buffer(policy)
    restored.load_state_dict(old)
    assert (restored.r_min, restored.admission_bar, restored.mean_return, restored.insertions,
            restored.evictions) == (be.r_min, be.admission_bar, be.mean_return, be.insertions, be.evictions)
    assert restored.r_min == 2.0  # the best two of 1, 3, 2


def test_trajectory_buffer_return_and_state():
    tb = TrajectoryBuffer()
    for r in (1.0, 2.5):
        tb.add(Transition(np.zeros(2), np.zeros(1), r, np.zeros(2), False))
    assert tb.episode_return == 3.5 and len(tb) == 2
    restored = TrajectoryBuffer()
    restored.load_state_dict({k: v for k, v in tb.state_dict().items()})
    assert restored.episode_return == 3.5 and len(restored) == 2
    assert isinstance(tb.state_dict()["obs"], torch.Tensor)


def test_lambda_schedules():
    step = LambdaSchedule(LambdaConfig("step", lambda0=1.0, lambda_min=0.2, lambda_decrement=0.02,
                                       lambda_interval=1000))
    assert step(0) == 1.0 and step(999) == 1.0 and step(1000) == pytest.approx(0.98)
    assert step(10**6) == 0.2
    linear = LambdaSchedule(LambdaConfig("linear", lambda0=1.0, lambda_min=0.0, lambda_horizon=100))
    assert linear(50) == pytest.approx(0.5) and linear(1000) == 0.0
    cosine = LambdaSchedule(LambdaConfig("cosine", lambda0=1.0, lambda_min=0.0, lambda_horizon=100))
    assert cosine(50) == pytest.approx(0.5) and cosine(100) == pytest.approx(0.0)
    expo = LambdaSchedule(LambdaConfig("exponential", lambda0=1.0, lambda_min=0.1, lambda_horizon=100))
    assert 0.1 < expo(50) < 1.0 and expo(0) == 1.0
    assert LambdaSchedule(LambdaConfig("constant", lambda0=0.3))(10**6) == 0.3
    with pytest.raises(ValueError, match="not one of"):
        LambdaSchedule(LambdaConfig("sawtooth"))
