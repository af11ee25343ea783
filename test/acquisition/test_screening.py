"""Every method searches the same number of fresh-reset pools before it stops for lack of
a failure or a query (``SCREENING_POOLS``), so none stops, and keeps its last refit, on less
evidence than another."""
import numpy as np
import pytest

from diseil_ros.acquisition.base import SCREENING_POOLS, RoundContext
from diseil_ros.acquisition.registry import make_method
from diseil_ros.config import load_config

SOLVED = np.array([[0, 0, 0, 4, 2, 0, 2, 1, 2, 2]], float)  # moving right reaches the goal
FAILED = np.array([[0, 0, 4, 4, 2, 0, 2, 1, 2, 2]], float)  # moving right ends at a wall


class MovesRight:
    def act(self, obs):
        return self.predict(obs), np.full(len(obs), 0.1)

    def predict(self, obs):
        return np.full(len(obs), 3)


def _ctx(gridworld, pools: list[np.ndarray], drawn: list[int]) -> RoundContext:
    def resets(n: int) -> np.ndarray:
        drawn.append(n)
        return pools[len(drawn) - 1]

    return RoundContext(1, gridworld, MovesRight(), "state", 0.05, resets,
                        np.random.default_rng(0), fit_seed=3)


@pytest.mark.parametrize("name", ["diseil", "a2-random", "a8-fallback"])
def test_no_failure_in_any_pool_stops_after_the_same_search_as_the_gates(gridworld, name):
    method = make_method(load_config(overrides={"method": name, "rollouts_per_round": 1}))
    drawn: list[int] = []
    assert method.acquire(_ctx(gridworld, [SOLVED] * SCREENING_POOLS, drawn)) is None
    assert drawn == [1] * SCREENING_POOLS
    assert method.stop_reason == f"no failure in {SCREENING_POOLS} pools of 1 rollouts"


@pytest.mark.parametrize("name", ["diseil", "a3-greedy"])
def test_a_failure_in_a_later_pool_is_the_one_corrected(gridworld, name):
    method = make_method(load_config(overrides={"method": name, "rollouts_per_round": 1}))
    drawn: list[int] = []
    acquisition = method.acquire(_ctx(gridworld, [SOLVED, SOLVED, FAILED], drawn))
    assert len(drawn) == 3
    assert acquisition is not None and acquisition.record["n_failures"] == 1
    np.testing.assert_array_equal(acquisition.config, FAILED[0])
