import json

import pytest

from diseil_ros.constraints import ConstraintStore, load_store, render_store


def _data(grid_store):
    return json.loads(grid_store.model_dump_json())


def test_gridworld_store_loads_with_the_papers_schema(grid_store):
    assert grid_store.metadata.task == "gridworld"
    assert {n.type for n in grid_store.nodes} >= {"Workspace", "Controller", "SuccessCondition"}
    assert "workspace_constraint" in grid_store.implications
    assert "non_empty" in grid_store.implications
    assert set(grid_store.metadata.root_causes) <= set(grid_store.implications)


def test_render_carries_vocabularies_constraints_and_arms(grid_store):
    text = render_store(grid_store)
    assert "ROOT CAUSES: wrong_turn, obstacle_collision" in text
    assert "PHASES: departure, navigation, goal_approach" in text
    assert "PRESCRIPTION ARMS: SELECT, BRIDGE" in text
    assert "min_start_goal_manhattan=3" in text
    assert "agent --moves_in--> grid" in text


def test_bridging_inapplicable_offers_select_only(grid_store):
    data = _data(grid_store)
    data["metadata"]["bridging_applicable"] = False
    store = ConstraintStore.model_validate(data)
    assert store.prescription_arms == ["SELECT"]
    assert "PRESCRIPTION ARMS: SELECT\n" in render_store(store) + "\n"


def test_unknown_keys_are_errors(grid_store):
    data = _data(grid_store)
    data["nodes"][0]["colour"] = "red"
    with pytest.raises(ValueError, match="colour"):
        ConstraintStore.model_validate(data)


def test_every_root_cause_needs_an_implication(grid_store):
    data = _data(grid_store)
    del data["implications"]["oscillation"]
    with pytest.raises(ValueError, match="oscillation"):
        ConstraintStore.model_validate(data)


def test_relations_must_name_known_nodes(grid_store):
    data = _data(grid_store)
    data["relations"].append({"source": "agent", "relation": "sees", "target": "nowhere"})
    with pytest.raises(ValueError, match="nowhere"):
        ConstraintStore.model_validate(data)


def test_unknown_node_type_is_an_error(grid_store):
    data = _data(grid_store)
    data["nodes"][0]["type"] = "Teleporter"
    with pytest.raises(ValueError):
        ConstraintStore.model_validate(data)


def test_load_store_names_the_file(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="broken.json"):
        load_store(bad)
