"""summary.json's schema version: written by every run, and a newer one is refused."""
import json

import pytest

from diseil_ros.core.records import SUMMARY_SCHEMA, read_summary


def test_a_run_writes_the_current_schema_version():
    from diseil_ros.config import load_config
    from diseil_ros.runner.in_process import run_in_process

    summary = run_in_process(load_config(overrides={"budget": 1}), progress=False)
    assert summary.schema_version == SUMMARY_SCHEMA
    assert read_summary(summary.model_dump_json())["schema_version"] == SUMMARY_SCHEMA


def test_a_summary_without_a_version_reads_as_the_first():
    assert read_summary(json.dumps({"method": "diseil"})).get("schema_version", 1) == 1


@pytest.mark.parametrize("version", [SUMMARY_SCHEMA + 1, 0, "2", None])
def test_a_summary_of_an_unknown_version_is_refused_with_where(version):
    with pytest.raises(ValueError, match=r"runs/x/summary.json has schema_version .*reads 1 to"):
        read_summary(json.dumps({"schema_version": version}), "runs/x/summary.json")
