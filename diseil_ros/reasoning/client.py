"""An OpenAI-compatible chat client for the VLM and the PM, with every call recorded.

Structured outputs go the way the configured server takes them (see ``ReasoningConfig``):
never the ``guided_*`` fields that vLLM 0.12 removed and now ignores silently. Thinking is
switched off for Qwen3 through ``chat_template_kwargs``. A reply counts only when the
server says it finished (``finish_reason == "stop"``) and it is non-empty; the caller then
validates its content with pydantic.
"""
from __future__ import annotations

import base64
import json
import os
import time
from dataclasses import dataclass, field
from typing import Any
from collections.abc import Sequence

from diseil_ros.config import ReasoningConfig
from diseil_ros.reasoning.replies import clean_text


class ModelError(RuntimeError):
    """The call produced no usable reply: HTTP error, timeout, truncation, empty content."""


@dataclass
class CallRecord:
    """One model call as sent and as answered (what the round's bag keeps)."""

    call: str  # perception, labelling or prescription
    model: str
    system_prompt: str
    user_prompt: str
    episode_ids: list[int] = field(default_factory=list)
    attempt: int = 0
    frames: list[str] = field(default_factory=list)  # e.g. "ep12:start"
    structured_output: str = "none"  # json_schema, regex, grammar or none
    constraint: str = ""
    reply: str = ""
    finish_reason: str = ""
    prompt_tokens: int = 0
    completion_tokens: int = 0
    latency_s: float = 0.0
    ok: bool = False
    error: str = ""
    parsed: str = ""


@dataclass(frozen=True)
class Structured:
    """What a call constrains its reply to: a JSON schema, or a regex with its GBNF twin."""

    json_schema: dict[str, Any] | None = None
    schema_name: str = "reply"
    regex: str | None = None
    grammar: str | None = None


def image_part(png: bytes) -> dict[str, Any]:
    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return {"type": "image_url", "image_url": {"url": url}}


class ModelClient:
    def __init__(self, cfg: ReasoningConfig, client: Any | None = None) -> None:
        self.cfg = cfg
        if client is None:
            import openai

            client = openai.OpenAI(base_url=cfg.base_url,
                                   api_key=os.environ.get(cfg.api_key_env) or "EMPTY",
                                   timeout=cfg.timeout_s, max_retries=cfg.max_retries)
        self.client = client

    def request_fields(self, structured: Structured | None) -> tuple[dict[str, Any], str, str]:
        """(request keyword arguments, structured-output kind, constraint text)."""
        kwargs: dict[str, Any] = {}
        extra: dict[str, Any] = {}
        kind, constraint = "none", ""
        vllm = self.cfg.server == "vllm"
        if vllm:
            extra["chat_template_kwargs"] = {"enable_thinking": self.cfg.thinking}
        if structured is not None and structured.json_schema is not None:
            kind, constraint = "json_schema", json.dumps(structured.json_schema, sort_keys=True)
            if vllm:
                kwargs["response_format"] = {"type": "json_schema", "json_schema": {
                    "name": structured.schema_name, "schema": structured.json_schema,
                    "strict": True}}
            else:
                kwargs["response_format"] = {"type": "json_object",
                                             "schema": structured.json_schema}
        elif structured is not None and structured.regex is not None:
            if vllm:
                kind, constraint = "regex", structured.regex
                extra["structured_outputs"] = {"regex": structured.regex}
            elif structured.grammar is not None:
                kind, constraint = "grammar", structured.grammar
                extra["grammar"] = structured.grammar
        if extra:
            kwargs["extra_body"] = extra
        return kwargs, kind, constraint

    def complete(self, record: CallRecord, max_tokens: int, images: Sequence[bytes] = (),
                 structured: Structured | None = None) -> str:
        """Send the call described by ``record``, fill in its reply fields, return the text.

        Raises ModelError (after recording why) when there is no usable reply.
        """
        import openai

        content: Any = record.user_prompt
        if images:
            content = [{"type": "text", "text": record.user_prompt}, *map(image_part, images)]
        messages = [{"role": "system", "content": record.system_prompt},
                    {"role": "user", "content": content}]
        kwargs, record.structured_output, record.constraint = self.request_fields(structured)
        start = time.perf_counter()
        try:
            response = self.client.chat.completions.create(
                model=record.model, messages=messages,  # type: ignore[arg-type]
                max_tokens=max_tokens,
                temperature=self.cfg.temperature, seed=self.cfg.request_seed, **kwargs)
        except openai.APITimeoutError:
            raise self._failure(record, start, f"no reply within {self.cfg.timeout_s:.0f} s") from None
        except openai.APIStatusError as err:
            raise self._failure(record, start, f"HTTP {err.status_code}: {str(err)[:300]}") from err
        except openai.APIError as err:
            raise self._failure(record, start, f"{type(err).__name__}: {str(err)[:300]}") from err
        record.latency_s = time.perf_counter() - start
        usage = getattr(response, "usage", None)
        if usage is not None:
            record.prompt_tokens = int(getattr(usage, "prompt_tokens", 0) or 0)
            record.completion_tokens = int(getattr(usage, "completion_tokens", 0) or 0)
        choices = getattr(response, "choices", None) or []
        if not choices:
            raise self._failure(record, None, "the server returned no choices")
        choice = choices[0]
        record.finish_reason = str(getattr(choice, "finish_reason", "") or "")
        record.reply = clean_text(str(getattr(choice.message, "content", "") or ""))
        if record.finish_reason != "stop":
            raise self._failure(record, None, f"finish_reason={record.finish_reason or 'missing'}: "
                              "the reply did not finish (truncated or refused)")
        if not record.reply.strip():
            raise self._failure(record, None, "the reply is empty")
        record.ok = True
        return record.reply

    @staticmethod
    def _failure(record: CallRecord, start: float | None, reason: str) -> ModelError:
        if start is not None:
            record.latency_s = time.perf_counter() - start
        record.ok, record.error = False, reason
        return ModelError(reason)
