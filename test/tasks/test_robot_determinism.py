"""The same start gives the same expert demonstration in every process: the simulator is
made with a fixed seed and a reset clears the solver's warm start, so nothing from how a
process built its simulator (robosuite draws a random initial placement) leaks into an
episode. Before this, two processes collected different D0 demonstrations from the same
D0 configurations."""
import subprocess
import sys

import numpy as np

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


def test_a_demonstration_does_not_depend_on_what_the_process_ran_before():
    """robosuite's controllers cache the robot's kinematics between steps; the first step
    after ``suite.make`` planned from the cached home state, so the first demonstration of a
    process differed (by about 1e-5 in its actions, then chaotically) from the same
    demonstration collected later. A written-in state now flags the caches stale."""
    from diseil_ros.tasks import make_task

    task = make_task("lift")
    start = task.heldout_configs()[3]
    first = task.expert_demonstration(task.reset(start), "state").actions
    task.expert_demonstration(task.reset(task.heldout_configs()[4]), "state")
    again = task.expert_demonstration(task.reset(start), "state").actions
    np.testing.assert_array_equal(first, again)
