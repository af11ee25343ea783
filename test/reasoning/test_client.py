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


def _unfilter(raw: bytes, height: int, width: int) -> np.ndarray:
    """PNG's five row filters undone by hand (RGB, 8 bits: 3 bytes a pixel), so the check
    does not read the PNG with the library that wrote it."""
    stride, bpp, out = width * 3, 3, []
    prior = [0] * (width * 3)
    for r in range(height):
        kind, line = raw[r * (stride + 1)], list(raw[r * (stride + 1) + 1:(r + 1) * (stride + 1)])
        for i in range(stride):
            left = line[i - bpp] if i >= bpp else 0
            up, corner = prior[i], prior[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + left) % 256
            elif kind == 2:
                line[i] = (line[i] + up) % 256
            elif kind == 3:
                line[i] = (line[i] + (left + up) // 2) % 256
            elif kind == 4:
                p = left + up - corner
                pa, pb, pc = abs(p - left), abs(p - up), abs(p - corner)
                line[i] = (line[i] + (left if pa <= pb and pa <= pc else up if pb <= pc
                                      else corner)) % 256
            else:
                assert kind == 0, kind
        out.append(line)
        prior = line
    return np.array(out, np.uint8).reshape(height, width, 3)


def test_png_encoder_round_trips():
    rgb = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    png = encode_png(rgb)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert png[12:16] == b"IHDR" and int.from_bytes(png[16:20], "big") == 7 \
        and int.from_bytes(png[20:24], "big") == 5 and png[24:26] == bytes([8, 2])  # 8-bit RGB
    data, at = b"", 8
    while at < len(png):  # every IDAT chunk, in order
        length, tag = int.from_bytes(png[at:at + 4], "big"), png[at + 4:at + 8]
        if tag == b"IDAT":
            data += png[at + 8:at + 8 + length]
        at += 12 + length
    assert np.array_equal(_unfilter(zlib.decompress(data), 5, 7), rgb)
