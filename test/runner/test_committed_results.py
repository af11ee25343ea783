"""The round loop reproduces what the committed code decided (46b87cb, before the loop was
written once): DISEIL, GridWorld, seed 0, B = 3, state and image. A change that moves these
numbers changes the method's results and must say so."""
import pytest

from diseil_ros.config import load_config
from diseil_ros.runner.loop import run_in_process

COMMITTED = {  # success curve, expert steps, cited episode per round
    "state": ([0.6, 0.635, 0.645, 0.67], [3, 4, 4], [[0], [35], [57]]),
    "image": ([0.55, 0.555, 0.635, 0.62], [4, 5, 4], [[33], [43], [20]]),
}


@pytest.mark.parametrize("obs", sorted(COMMITTED))
def test_the_committed_decisions_reproduce(obs):
    summary = run_in_process(load_config(overrides={"obs": obs, "seed": 0, "budget": 3}),
                             progress=False)
    curve, steps, cited = COMMITTED[obs]
    assert summary["success_curve"] == curve
    assert summary["expert_steps"] == steps
    assert [r["cited_episode_ids"] for r in summary["rounds"]] == cited
