"""Every method searches the same number of fresh-reset pools before it stops for lack of
a failure or a query (``SCREENING_POOLS``), so none stops, and keeps its last refit, on less
evidence than another."""
import numpy as np
import pytest

from diseil_ros.acquisition.base import SCREENING_POOLS, RoundContext
from diseil_ros.acquisition.registry import make_method
from diseil_ros.config import load_config
from diseil_ros.runner.in_process import InProcess

SOLVED = np.array([[0, 0, 0, 4, 2, 0, 2, 1, 2, 2]], float)  # moving right reaches the goal
FAILED = np.array([[0, 0, 4, 4, 2, 0, 2, 1, 2, 2]], float)  # moving right ends at a wall


class MovesRight:
    def act(self, obs):
        return self.predict(obs), np.full(len(obs), 0.1)

    def predict(self, obs):
        return np.full(len(obs), 3)


def _ctx(cfg, pools: list[np.ndarray], drawn: list[int]) -> RoundContext:
    def resets(n: int) -> np.ndarray:
        drawn.append(n)
        return pools[len(drawn) - 1]

    stages = InProcess(cfg)
    stages.policy = MovesRight()
    return RoundContext(1, 0.05, 3, stages, resets, np.random.default_rng(0), 1)


@pytest.mark.parametrize("name", ["diseil", "a2-random", "a8-fallback"])
def test_no_failure_in_any_pool_stops_after_the_same_search_as_the_gates(gridworld, name):
    cfg = load_config(overrides={"method": name, "rollouts_per_round": 1})
    method = make_method(cfg)
    drawn: list[int] = []
    assert method.acquire(_ctx(cfg, [SOLVED] * SCREENING_POOLS, drawn)) is None
    assert drawn == [1] * SCREENING_POOLS
    assert method.stop_reason == f"no failure in {SCREENING_POOLS} pools of 1 rollouts"



@pytest.mark.parametrize("name", ["diseil", "a3-greedy"])
def test_a_failure_in_a_later_pool_is_the_one_corrected(gridworld, name):
    cfg = load_config(overrides={"method": name, "rollouts_per_round": 1})
    drawn: list[int] = []
    acquisition = make_method(cfg).acquire(_ctx(cfg, [SOLVED, SOLVED, FAILED], drawn))
    assert len(drawn) == 3
    assert acquisition is not None and len(acquisition.failures) == 1
    np.testing.assert_array_equal(acquisition.start.config, FAILED[0])
