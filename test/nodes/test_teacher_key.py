"""The station's credential file: made once, the owner's alone, refused when others can read it."""
import os
import stat

import pytest

from diseil_ros.nodes.teacher_key import KEY_ENV, holds_key, key_path, teacher_key


def test_the_key_is_made_once_readable_by_its_owner_only(tmp_path):
    path = tmp_path / "cfg" / "diseil" / "teacher.key"
    key = teacher_key(path)
    assert len(key) == 64 and int(key, 16) >= 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert teacher_key(path) == key  # stable: the station and the relay read the same one


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604])
def test_a_key_others_can_read_is_refused_with_the_fix(tmp_path, mode):
    path = tmp_path / "teacher.key"
    teacher_key(path)
    os.chmod(path, mode)
    with pytest.raises(ValueError, match=f"chmod 600 {path}"):
        teacher_key(path)


def test_an_empty_key_file_is_refused(tmp_path):
    path = tmp_path / "teacher.key"
    path.write_text("")
    os.chmod(path, 0o600)
    with pytest.raises(ValueError, match="holds no key"):
        teacher_key(path)


def test_where_the_key_lives(monkeypatch, tmp_path):
    monkeypatch.setenv(KEY_ENV, str(tmp_path / "k"))
    assert key_path() == tmp_path / "k"
    monkeypatch.delenv(KEY_ENV)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert key_path() == tmp_path / "diseil" / "teacher.key"


def test_the_credential_must_match_exactly():
    key = "ab" * 32
    assert holds_key(key, key)
    assert not holds_key("", key) and not holds_key(key[:-1], key) and not holds_key(key + "\n", key)
    assert not holds_key("\udcff", key)  # a string that is no UTF-8 is no key, not a crash
