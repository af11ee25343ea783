import os

import numpy as np
import pytest

from diseil_ros.constraints import load_store
from diseil_ros.paths import config_dir


# The tests that took 40 s or more each in a CI run's --durations (results/ci_time.md):
# marked ``slow``, so that `pytest -m "not slow" test` is the quick loop while one works.
# CI runs them all.
SLOW = (
    "test/nodes/test_graph_methods.py", "test/nodes/test_graph_reasoning.py",
    "test/analysis/test_bench_ray.py", "test/nodes/test_station_robot.py",
    "test/nodes/test_station_pusht.py", "test/nodes/test_graph_robot.py",
    "test/nodes/test_namespaces.py", "test/nodes/test_recovery.py", "test/nodes/test_hosts.py",
    "test/reasoning/test_model_server.py::test_labelling_and_prescription_through_a_real_server",
    "test/reasoning/test_serve_model.py::test_a_reasoning_round_runs_against_the_served_model",
    "test/acquisition/test_model_methods.py::test_model_knockouts_run_against_the_server",
    "test/acquisition/test_robot_methods.py::test_one_round_of_lift_with_the_diffusion_policy",
    "test/acquisition/test_robot_methods.py::test_one_round_of_pusht_with_the_diffusion_policy",
    "test/nodes/test_isolation.py::test_two_default_runs_take_free_domains_and_listen_only",
    "test/nodes/test_teacher.py::test_a_scripted_teacher_through_the_interface_decides_as",
)


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: 40 s or more on this machine (test/conftest.py)")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith(SLOW):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", autouse=True)
def teacher_key_file(tmp_path_factory):
    """The station's credential in this session's own file (never the user's), which every
    process the tests start inherits."""
    from diseil_ros.nodes.teacher_key import KEY_ENV

    path = tmp_path_factory.mktemp("teacher_key") / "teacher.key"
    before = os.environ.get(KEY_ENV)
    os.environ[KEY_ENV] = str(path)
    yield path
    if before is None:
        os.environ.pop(KEY_ENV, None)
    else:
        os.environ[KEY_ENV] = before


@pytest.fixture(scope="session")
def grid_store():
    return load_store(config_dir() / "constraints" / "gridworld.json")


@pytest.fixture(scope="session")
def gridworld():
    from diseil_ros.tasks import make_task

    return make_task("gridworld")


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def model_server(tmp_path_factory):
    """A real OpenAI-compatible server on 127.0.0.1 (llama-cpp-python, SmolLM2-135M)."""
    from diseil_ros.reasoning.local_server import LocalModelServer

    log = tmp_path_factory.mktemp("model_server") / "server.log"
    server = LocalModelServer(log=log)
    try:
        yield server.start()
    finally:
        server.stop()


@pytest.fixture(scope="session")
def small_model_config(model_server):
    """Reasoning settings that point the stack at the test server (text-only model)."""
    from diseil_ros.reasoning.local_server import MODEL_ALIAS

    return {"base_url": model_server, "server": "llama_cpp", "pm_model": MODEL_ALIAS,
            "vlm_model": MODEL_ALIAS, "use_vlm": False}
