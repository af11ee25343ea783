"""The station's credential: a secret every answer to a teacher request must carry.

The page is protected by its token; the ROS side by this key. It lives in a file only its
owner can read (``DISEIL_TEACHER_KEY``, else ``$XDG_CONFIG_HOME/diseil/teacher.key``, else
``~/.config/diseil/teacher.key``), created on first use. The expert relay takes an
``AnswerTeacher`` only if its ``credential`` equals the key (compared in constant time), so
a node on the domain that cannot read the user's files cannot answer for the teacher. The
station, a scripted teacher or a teleop rig started by the same user read the same file.

The page's token is derived from the key (an HMAC of it), so it stays the same when the
station restarts, and an open tab reconnects instead of knocking with a token no one
accepts; deleting the key file makes a new key and a new token.

Why a file and not SROS2: the PyPI ROS wheels ship no security plugins to check access
control against, and the teacher is one user on one machine, whose files are the natural
boundary; a station on another host gets the file the way it gets the run's settings.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
from pathlib import Path

KEY_ENV = "DISEIL_TEACHER_KEY"
KEY_BYTES = 32


def key_path() -> Path:
    if explicit := os.environ.get(KEY_ENV):
        return Path(explicit)
    config = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(config) / "diseil" / "teacher.key"


def teacher_key(path: Path | None = None) -> str:
    """The key at ``path`` (default ``key_path()``), created 0600 if there is none; a
    ValueError if the file can be read by anyone but its owner, or holds no key."""
    path = path or key_path()
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        pass
    else:
        with os.fdopen(fd, "w") as out:
            out.write(secrets.token_hex(KEY_BYTES) + "\n")
    info = path.stat()
    if not stat.S_ISREG(info.st_mode):
        raise ValueError(f"the teacher key {path} is not a regular file")
    if info.st_mode & 0o077 or info.st_uid != os.getuid():
        raise ValueError(f"the teacher key {path} can be read by others (mode "
                         f"{stat.filemode(info.st_mode)}); make it the owner's alone: "
                         f"chmod 600 {path}")
    key = path.read_text().strip()
    if len(key) < 2 * KEY_BYTES:
        raise ValueError(f"the teacher key {path} holds no key; delete it to make a new one")
    return key


def holds_key(credential: str, key: str) -> bool:
    return hmac.compare_digest(credential.encode("utf-8", "replace"), key.encode())


def page_token(key: str) -> str:
    """The station page's token: stable for a key, and telling nothing about it."""
    return hmac.new(key.encode(), b"diseil teacher station page", hashlib.sha256).hexdigest()[:32]
