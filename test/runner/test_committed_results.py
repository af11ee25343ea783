"""The round loop reproduces what the committed code decides: DISEIL, GridWorld, seed 0,
B = 3, state and image. A change that moves these numbers changes the method's results and
must say so. Last moved by issue 21: |D0| = 3, the symmetric copies and the step schedule
(chosen on the validation set), and the coverage rule's SELECT or BRIDGE."""
import pytest

from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process

COMMITTED = {  # success curve, expert steps, cited episode per round
    "state": ([0.645, 0.735, 0.705, 0.79], [2, 4, 6], [[9], [55, 2], [52, 18]]),
    "image": ([0.57, 0.655, 0.62, 0.565], [3, 3, 6], [[33, 4], [45], [29]]),
}


@pytest.mark.parametrize("obs,device", [("state", "cpu"), ("image", "auto")])
def test_the_committed_decisions_reproduce(obs, device):
    """On this CPU machine, policy.device cpu and auto (which finds no CUDA) decide alike."""
    summary = run_in_process(load_config(overrides={"obs": obs, "seed": 0, "budget": 3,
                                                    "policy": {"device": device}}),
                             progress=False)
    curve, steps, cited = COMMITTED[obs]
    assert summary.success_curve == curve
    assert summary.expert_steps == steps
    assert [r.cited_episode_ids for r in summary.rounds] == cited
