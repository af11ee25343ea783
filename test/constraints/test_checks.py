import numpy as np
import pytest

from diseil_ros.constraints import ConstraintStore, SymbolicChecker
from diseil_ros.constraints.checks import bfs_distances, bfs_path, polygon_distance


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


def test_polygon_distance_by_hand():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert polygon_distance(np.array([1.0, 1.0]), square) == 0.0  # inside
    assert polygon_distance(np.array([5.0, 1.0]), square) == pytest.approx(3.0)  # off an edge
    assert polygon_distance(np.array([5.0, 6.0]), square) == pytest.approx(5.0)  # off a corner (3-4-5)


def test_clearance_keeps_a_point_off_a_posed_body(grid_store):
    data = grid_store.model_dump()
    data["metadata"].update(config_kind="box", config_fields=["bx", "by", "btheta", "px", "py"])
    data["nodes"] = [n for n in data["nodes"] if n["id"] != "ws_layout"] + [
        {"id": "ws", "type": "Workspace", "label": "range", "properties": {"bx": [-10, 10]}},
        {"id": "clear", "type": "Clearance", "label": "Pusher clear of the bar",
         "properties": {"body_fields": ["bx", "by", "btheta"], "point_fields": ["px", "py"],
                        "polygons": [[[0, -1], [4, -1], [4, 1], [0, 1]]], "min_distance": 2.0}}]
    data["relations"] = [r for r in data["relations"] if "ws_layout" not in (r["source"], r["target"])]
    checker = SymbolicChecker(ConstraintStore.model_validate(data))
    # the bar (0..4 along its x, 2 wide) at (1, 1), turned 90 degrees: it covers x in [0, 2], y in [1, 5]
    assert checker.check([1.0, 1.0, np.pi / 2, 1.0, 8.0]) is None  # 3 above its far end
    verdict = checker.check([1.0, 1.0, np.pi / 2, 3.5, 4.5])  # 1.5 right of its side
    assert verdict[0] == "clearance" and "is 1.5 from the body's outline" in verdict[1]
    # unturned, the bar covers x in [1, 5], y in [0, 2]: the same point is 2.5 above it
    assert checker.check([1.0, 1.0, 0.0, 3.5, 4.5]) is None


def test_bfs_distances_route_around_the_obstacles():
    d = bfs_distances(5, 5, {(0, 2), (3, 3), (4, 4)}, (0, 4))
    assert (d[(0, 0)], d[(1, 0)], d[(0, 1)], d[(1, 3)], d[(1, 4)], d[(2, 4)]) == (6, 5, 5, 2, 1, 2)
    assert (0, 2) not in d and (4, 4) not in d
