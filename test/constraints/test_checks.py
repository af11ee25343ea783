import pytest

from diseil_ros.constraints import ConstraintStore, SymbolicChecker
from diseil_ros.constraints.checks import bfs_path


@pytest.fixture(scope="module")
def checker(grid_store):
    return SymbolicChecker(grid_store)


def test_valid_layout_passes(checker):
    assert checker.check([0, 0, 4, 4, 1, 1, 2, 2, 3, 3]) is None


@pytest.mark.parametrize("config,check,words", [
    ([0, 0, 4, 5, 1, 1, 2, 2, 3, 3], "workspace", "goal (4,5) is outside the 5x5 grid"),
    ([0, -1, 4, 4, 1, 1, 2, 2, 3, 3], "workspace", "start (0,-1) is outside"),
    ([0, 0, 4, 4, 1, 1, 2, 2], "workspace", "10 finite values"),
    ([0, 0.5, 4, 4, 1, 1, 2, 2, 3, 3], "workspace", "whole cells"),
    ([0, 0, 4, 4, 1, 1, 1, 1, 3, 3], "reachability", "distinct"),
    ([0, 0, 4, 4, 0, 0, 2, 2, 3, 3], "reachability", "distinct"),
    ([0, 0, 1, 1, 2, 2, 3, 3, 4, 4], "reachability", "minimum Manhattan separation is 3"),
    ([0, 0, 4, 4, 0, 1, 1, 0, 3, 3], "valid_path", "no obstacle-free path"),
])
def test_infeasible_layouts_are_rejected_with_a_reason(checker, config, check, words):
    verdict = checker.check(config)
    assert verdict is not None and verdict[0] == check and words in verdict[1]


def test_bfs_shortest_path_by_hand():
    path = bfs_path(3, 3, {(1, 1)}, (0, 0), (2, 2))
    assert path is not None and len(path) == 5 and path[0] == (0, 0) and path[-1] == (2, 2)
    assert (1, 1) not in path
    assert bfs_path(3, 3, {(0, 1), (1, 0)}, (0, 0), (2, 2)) is None
    assert bfs_path(3, 3, set(), (1, 1), (1, 1)) == [(1, 1)]


def test_box_workspace_checks_named_ranges(grid_store):
    data = grid_store.model_dump()
    data["metadata"].update(config_kind="box", config_fields=["x", "y", "yaw_rad"])
    data["nodes"] = [n for n in data["nodes"] if n["id"] != "ws_layout"] + [
        {"id": "ws_door", "type": "Workspace", "label": "Reliable door-frame range",
         "properties": {"x": [-0.135, -0.108], "y": [-0.366, -0.340], "z": 1.10,
                        "yaw_rad": [-1.82, -1.57]}}]
    data["relations"] = [r for r in data["relations"] if "ws_layout" not in (r["source"], r["target"])]
    checker = SymbolicChecker(ConstraintStore.model_validate(data))
    assert checker.check([-0.12, -0.35, -1.7]) is None
    verdict = checker.check([-0.10, -0.35, -1.7])
    assert verdict[0] == "workspace" and "x=-0.1 is outside [-0.135, -0.108]" in verdict[1]
