"""The client's request fields per server, its refusal of unfinished replies, the frames."""
import base64
import json
import zlib

import numpy as np
import pytest

from diseil_ros.config import ReasoningConfig
from diseil_ros.reasoning.client import CallRecord, ModelClient, ModelError, Structured
from diseil_ros.reasoning.frames import encode_png

from .fakes import ScriptedOpenAI, http_error, reply, timeout

SCHEMA = {"type": "object", "properties": {"a": {"enum": ["x"]}}, "required": ["a"]}


def record() -> CallRecord:
    return CallRecord("labelling", "Qwen/Qwen3-32B", "sys", "user", [3])


def test_vllm_fields_are_current_structured_outputs_and_thinking_off():
    fake = ScriptedOpenAI([reply('{"a": "x"}'), reply("SELECT ep1\nCONFIDENCE: 1 - x")])
    client = ModelClient(ReasoningConfig(server="vllm"), fake)
    client.complete(record(), 64, (), Structured(json_schema=SCHEMA, schema_name="label"))
    client.complete(record(), 64, (), Structured(regex="SELECT ep1", grammar="root ::= x"))
    first, second = fake.requests
    assert first["response_format"] == {"type": "json_schema", "json_schema": {
        "name": "label", "schema": SCHEMA, "strict": True}}
    assert first["extra_body"]["chat_template_kwargs"] == {"enable_thinking": False}
    assert second["extra_body"]["structured_outputs"] == {"regex": "SELECT ep1"}
    for request in fake.requests:
        flat = json.dumps(request, default=str)
        assert "guided_" not in flat and "grammar" not in request.get("extra_body", {})


def test_llama_cpp_fields():
    fake = ScriptedOpenAI([reply('{"a": "x"}'), reply("SELECT ep1\nCONFIDENCE: 1 - x")])
    client = ModelClient(ReasoningConfig(server="llama_cpp"), fake)
    client.complete(record(), 64, (), Structured(json_schema=SCHEMA))
    rec = record()
    client.complete(rec, 64, (), Structured(regex="SELECT ep1", grammar="root ::= x"))
    assert fake.requests[0]["response_format"] == {"type": "json_object", "schema": SCHEMA}
    assert fake.requests[1]["extra_body"] == {"grammar": "root ::= x"}
    assert rec.structured_output == "grammar" and rec.constraint == "root ::= x"


@pytest.mark.parametrize("answer, reason", [
    (reply("SELECT ep1", finish_reason="length"), "finish_reason=length"),
    (reply("   "), "empty"),
    (timeout(), "no reply within"),
    (http_error(503), "HTTP 503"),
])
def test_unusable_replies_raise_and_are_recorded(answer, reason):
    rec = record()
    with pytest.raises(ModelError, match=reason):
        ModelClient(ReasoningConfig(), ScriptedOpenAI([answer])).complete(rec, 64)
    assert not rec.ok and reason.split()[0] in rec.error


def test_images_go_as_base64_png_parts_after_the_text():
    fake = ScriptedOpenAI([reply("a description")])
    png = encode_png(np.zeros((4, 4, 3), np.uint8))
    rec = CallRecord("perception", "vlm", "sys", "look", [1], frames=["ep1:start"])
    ModelClient(ReasoningConfig(), fake).complete(rec, 64, [png, png])
    content = fake.requests[0]["messages"][1]["content"]
    assert content[0] == {"type": "text", "text": "look"}
    url = content[1]["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    assert base64.b64decode(url.split(",", 1)[1]) == png
    assert rec.ok and rec.prompt_tokens == 100 and rec.completion_tokens == 20


def test_png_encoder_round_trips():
    rgb = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    png = encode_png(rgb)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    idat = png.index(b"IDAT")
    length = int.from_bytes(png[idat - 4:idat], "big")
    raw = zlib.decompress(png[idat + 4: idat + 4 + length])
    rows = np.frombuffer(raw, np.uint8).reshape(5, 1 + 7 * 3)
    assert (rows[:, 0] == 0).all()
    assert np.array_equal(rows[:, 1:].reshape(5, 7, 3), rgb)
