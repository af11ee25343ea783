import pytest

from diseil_ros.config import ConfigError, RunConfig, load_config


def test_defaults_are_the_papers_values():
    cfg = load_config()
    assert (cfg.budget, cfg.d0_size, cfg.prescribe.kappa, cfg.prescribe.j_max) == (20, 20, 3, 5)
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
