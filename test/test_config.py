import pytest

from diseil_ros.config import ConfigError, RunConfig, load_config


def test_defaults_are_the_papers_values():
    cfg = load_config()
    # |D0| is the paper's rule (validation success nearest 50 %), not its 20: our learner
    # reaches 50 % from 3 demonstrations (results/README.md, GridWorld learner)
    assert (cfg.budget, cfg.d0_size, cfg.prescribe.kappa, cfg.prescribe.j_max) == (20, 3, 3, 5)
    assert (cfg.policy.augment_symmetries, cfg.policy.steps_for(40), cfg.policy.steps_for(400)) \
        == (True, 400, 2000)
    assert (cfg.partition.min_to_cluster, cfg.partition.k_cap) == (4, 6)
    assert cfg == RunConfig(**cfg.model_dump())


def test_unknown_key_is_an_error(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("task: gridworld\nbudgett: 20\n")
    with pytest.raises(ConfigError, match="budgett"):
        load_config(path)


def test_unknown_nested_key_is_an_error():
    with pytest.raises(ConfigError, match="memory.lamda"):
        load_config(overrides={"memory": {"lamda": 0.3}})


@pytest.mark.parametrize("override,field", [
    ({"budget": -1}, "budget"),
    ({"flag": {"eta_quantile": 1.5}}, "flag.eta_quantile"),
    ({"memory": {"weight": 2.0}}, "memory.weight"),
    ({"prescribe": {"kappa": 0}}, "prescribe.kappa"),
    ({"obs": "lidar"}, "obs"),
])
def test_out_of_range_values_name_the_field(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(overrides=override)


def test_unreadable_config(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")


def test_a_yaml_syntax_error_is_one_line_with_its_place(tmp_path):
    from diseil_ros.config import ConfigError

    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    message = str(err.value)
    assert "\n" not in message and "line 2, column 2" in message
