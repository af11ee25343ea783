"""A scripted stand-in for the HTTP layer only (openai's client object), so the unit tests
can hand the real ModelClient, parser and prescription loop every failure a server can
produce. The real server is exercised in test_model_server.py and the graph test."""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import httpx2
import openai

_REQUEST = httpx2.Request("POST", "http://127.0.0.1:9/v1/chat/completions")


def reply(text: str, finish_reason: str = "stop", prompt_tokens: int = 100,
          completion_tokens: int = 20) -> SimpleNamespace:
    message = SimpleNamespace(content=text)
    return SimpleNamespace(choices=[SimpleNamespace(finish_reason=finish_reason, message=message)],
                           usage=SimpleNamespace(prompt_tokens=prompt_tokens,
                                                 completion_tokens=completion_tokens))


def timeout() -> Exception:
    return openai.APITimeoutError(request=_REQUEST)


def http_error(status: int = 500) -> Exception:
    response = httpx2.Response(status, request=_REQUEST)
    return openai.APIStatusError(f"server said {status}", response=response, body=None)


class ScriptedOpenAI:
    """``chat.completions.create`` answers from ``script`` in order (a reply object, an
    exception to raise, or a callable of the request); every request is kept."""

    def __init__(self, script: list[Any], default: Any = None) -> None:
        self.script = list(script)
        self.default = default
        self.requests: list[dict[str, Any]] = []
        self.chat = SimpleNamespace(completions=SimpleNamespace(create=self._create))

    def _create(self, **request: Any) -> Any:
        self.requests.append(request)
        item = self.script.pop(0) if self.script else self.default
        if callable(item) and not isinstance(item, Exception):
            item = item(request)
        if isinstance(item, Exception):
            raise item
        if item is None:
            raise AssertionError("the script ran out of replies")
        return item
