"""The same start gives the same expert demonstration in every process: the simulator is
made with a fixed seed and a reset clears the solver's warm start, so nothing from how a
process built its simulator (robosuite draws a random initial placement) leaks into an
episode. Before this, two processes collected different D0 demonstrations from the same
D0 configurations."""
import subprocess
import sys

SNIPPET = """
import hashlib, numpy as np
from diseil_ros.tasks import make_task
task = make_task("lift")
demo = task.expert_demonstration(task.reset(task.heldout_configs()[3]), "state")
print(hashlib.sha256(np.ascontiguousarray(demo.actions).tobytes()).hexdigest())
"""


def test_an_expert_demonstration_is_the_same_in_two_processes():
    digests = [subprocess.run([sys.executable, "-c", SNIPPET], capture_output=True, text=True,
                              timeout=120, check=True).stdout.split()[-1] for _ in range(2)]
    assert digests[0] == digests[1]
