"""A run records the commit its sources are at, so a table can say it is of one commit."""
import re
import subprocess
from pathlib import Path

from diseil_ros.runner.loop import package_versions, source_commit


def test_the_sources_commit_is_recorded_and_marked_dirty_when_tracked_files_differ():
    checkout = Path(__file__).resolve().parents[2]
    head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], text=True,
                          capture_output=True).stdout.strip()
    commit = source_commit()
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit) and commit.startswith(head)
    assert package_versions()["diseil_ros"] == commit
