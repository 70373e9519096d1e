"""μDrive repairs from an LLM: an OpenAI-compatible client and the validating proposer.

FixDrive step 3 (the paper, arXiv 2502.08260; docs/fixdrive.md §4): the prompt goes to the model with the
μDrive JSON Schema as a function (OpenAI "function calling", strict mode, the function
forced), so an answer is structured by construction. The model is still outside our
control, so every answer goes through the same gate:

1. a call of the forced function (or, with ``response_format``, the message text);
2. at most ``max_answer_chars`` characters;
3. strict JSON: no NaN/Infinity, no duplicate keys (PlanGuard's schema had one);
4. the strict μDrive JSON Schema (``mudrive.json_schema()``, checked with ``jsonschema``);
5. ``mudrive.from_json`` (ranges, enum words, the program's shape);
6. ``mudrive.check`` (the catalogue: names, arity, units, conflicts);
7. policy: names and strings printable, short, and the program survives
   ``mudrive.format`` → ``mudrive.parse`` unchanged (no text can break out of a string).

An answer that fails is sent back with its diagnostics (the assistant turn, a ``tool``
turn with the diagnostics as JSON, and a request to call the function again) for up to
``max_corrections`` corrections; nothing unchecked is ever accepted, and every rejection is
reported. Tokens, cost and latency are recorded per call.

Configuration (options win over the environment, read when the client is built, never at
import): ``OPENAI_BASE_URL`` (any OpenAI-compatible server: OpenAI, vLLM, Ollama,
llama.cpp, LM Studio), ``OPENAI_API_KEY``, ``FIXDRIVE_MODEL``. The key is sent only in the
``Authorization`` header: it is never logged, never written, and left out of ``repr``,
provenance and error messages.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import os
import random
import time
import unicodedata
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from functools import lru_cache
from typing import Any
from urllib.parse import urlsplit

import mudrive
from mudrive import strict_json

from .errors import FixdriveInputError, PluginError, ProposalError
from .prompt import build_prompt
from .protocols import (
    LlmCallRecord,
    LlmClient,
    LlmReply,
    LlmRequest,
    LlmUsage,
    Proposals,
    Provenance,
    RejectedAnswer,
    RepairCandidate,
    RepairRequest,
    ToolCall,
)

__all__ = [
    "ENV_BASE_URL",
    "ENV_API_KEY",
    "ENV_MODEL",
    "OpenAiClient",
    "LlmProposer",
    "AnswerRejected",
    "validate_answer",
    "server_label",
    "printable_line",
]

ENV_BASE_URL = "OPENAI_BASE_URL"
ENV_API_KEY = "OPENAI_API_KEY"
ENV_MODEL = "FIXDRIVE_MODEL"
_OPENAI_URL = "https://api.openai.com/v1"

_log = logging.getLogger(__name__)

# what one diagnostic may cost in a correction message
_MAX_DIAGNOSTICS = 12
_MAX_MESSAGE_CHARS = 300
_MAX_EXPECTED_CHARS = 2000
_ECHO_CHARS = 2000
_MAX_NAME_CHARS = 80
# Unicode categories no name or string of a program may hold: controls (Cc: U+0000-U+001F,
# U+007F-U+009F, among them U+0085, a line break for str.splitlines), formats (Cf: U+200B
# zero width space, U+202E right-to-left override, ...), surrogates, private use and
# unassigned code points, and the line and paragraph separators U+2028 / U+2029 (Zl, Zp).
# Any of them can make a program read differently from what a reviewer sees.
_BANNED_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"})


def _bad_character(text: str) -> str | None:
    """The first character of ``text`` a program string may not hold, or None."""
    for ch in text:
        if ch in '"\\' or unicodedata.category(ch) in _BANNED_CATEGORIES:
            return ch
    return None


def printable_line(text: Any, limit: int = 200) -> str:
    """``text`` as one line of printable characters: what a server sends for a header field
    (the model's name, an id) may be written beside a program, never into it.

    Every character of the categories the string policy refuses (controls, line breaks,
    formats, separators, ...) becomes a ``\\xNN`` / ``\\uNNNN`` escape; the result is cut to
    ``limit`` characters. The function is idempotent, so a field escaped when it arrived
    and again when it is written reads the same.
    """
    out = []
    for ch in str(text):
        if unicodedata.category(ch) in _BANNED_CATEGORIES or (ch.isspace() and ch != " "):
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
        else:
            out.append(ch)
    return _short("".join(out), limit)


def server_label(base_url: str | None) -> str | None:
    """``scheme://host[:port]`` of a URL: no user info, path or query (those can hold secrets)."""
    if not base_url:
        return None
    parts = urlsplit(base_url)
    if not parts.scheme or not parts.hostname:
        return None
    port = f":{parts.port}" if parts.port else ""
    return f"{parts.scheme}://{parts.hostname}{port}"


# ------------------------------------------------------------------ client


def _is_local(host: str | None) -> bool:
    if not host or host == "localhost":
        return True
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        return False
    return ip.is_loopback or ip.is_private


class OpenAiClient:
    """``LlmClient`` over the openai SDK, for any OpenAI-compatible server.

    Retries 408/409/429, 5xx, time-outs and connection errors up to ``max_retries`` times
    with exponential back-off and jitter (honouring ``Retry-After`` up to ``max_backoff_s``);
    other HTTP errors raise ``PluginError`` at once. The SDK's own retries are off so the
    policy is this one, and testable.
    """

    name = "openai"

    def __init__(
        self,
        *,
        base_url: str | None = None,
        api_key: str | None = None,
        timeout_s: float = 120.0,
        max_retries: int = 4,
        backoff_s: float = 1.0,
        max_backoff_s: float = 30.0,
        env: Mapping[str, str] | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        try:
            import openai
        except ImportError:  # pragma: no cover - depends on the environment
            raise PluginError(self.name, "the openai package is not installed", hint="pip install 'fixdrive[llm]'") from None
        env = os.environ if env is None else env
        self.base_url = (base_url or env.get(ENV_BASE_URL) or _OPENAI_URL).rstrip("/")
        key = api_key or env.get(ENV_API_KEY)
        if not key:
            if server_label(self.base_url) == server_label(_OPENAI_URL):
                raise PluginError(
                    self.name,
                    "no API key for api.openai.com",
                    hint=f"set {ENV_API_KEY}, or point {ENV_BASE_URL} / --base-url at a local server",
                )
            # local servers (vLLM, Ollama, llama.cpp) ignore the key, but the SDK wants one
            key = "not-needed"
        if timeout_s <= 0 or max_retries < 0 or backoff_s < 0:
            raise FixdriveInputError("timeout_s must be > 0, max_retries and backoff_s >= 0")
        parts = urlsplit(self.base_url)
        if parts.scheme == "http" and key != "not-needed" and not _is_local(parts.hostname):
            _log.warning("the API key will travel unencrypted over plain HTTP to %s", server_label(self.base_url))
        self._key = key
        self.timeout_s = float(timeout_s)
        self.max_retries = int(max_retries)
        self.backoff_s = float(backoff_s)
        self.max_backoff_s = float(max_backoff_s)
        self._sleep = sleep
        self._openai = openai
        self._client = openai.OpenAI(base_url=self.base_url, api_key=key, timeout=self.timeout_s, max_retries=0)

    def __repr__(self) -> str:
        return f"OpenAiClient(server={server_label(self.base_url)!r}, timeout_s={self.timeout_s})"

    @property
    def server(self) -> str | None:
        return server_label(self.base_url)

    def _redact(self, text: str) -> str:
        return text.replace(self._key, "***") if self._key and self._key != "not-needed" else text

    def _delay(self, attempt: int, exc: Exception) -> float:
        retry_after = None
        response = getattr(exc, "response", None)
        if response is not None:
            try:
                retry_after = float(response.headers.get("retry-after"))
            except (TypeError, ValueError):
                retry_after = None
        base = self.backoff_s * (2.0**attempt)
        delay = retry_after if retry_after is not None else base * (0.5 + random.random())
        return min(max(delay, 0.0), self.max_backoff_s)

    def _retryable(self, exc: Exception) -> bool:
        o = self._openai
        if isinstance(exc, (o.APITimeoutError, o.APIConnectionError)):
            return True
        if isinstance(exc, o.APIStatusError):
            return exc.status_code in (408, 409, 429) or exc.status_code >= 500
        return False

    def complete(self, request: LlmRequest) -> LlmReply:
        kwargs: dict[str, Any] = {"model": request.model, "messages": [dict(m) for m in request.messages]}
        if request.tools:
            kwargs["tools"] = [dict(t) for t in request.tools]
        if request.tool_choice is not None:
            kwargs["tool_choice"] = request.tool_choice
        if request.response_format is not None:
            kwargs["response_format"] = dict(request.response_format)
        for key in ("temperature", "max_tokens", "seed"):
            value = getattr(request, key)
            if value is not None:
                kwargs[key] = value
        o = self._openai
        start = time.perf_counter()
        attempt = 0
        while True:
            try:
                response = self._client.chat.completions.create(**kwargs)
                break
            except ValueError as exc:  # a 200 answer whose body is not JSON (json.JSONDecodeError)
                raise PluginError(
                    self.name, f"the LLM server at {self.server} answered with a body that is not JSON: {exc}"
                ) from None
            except o.OpenAIError as exc:
                if self._retryable(exc) and attempt < self.max_retries:
                    delay = self._delay(attempt, exc)
                    _log.info("LLM server busy or failing (%s); retry %d in %.2f s", type(exc).__name__, attempt + 1, delay)
                    self._sleep(delay)
                    attempt += 1
                    continue
                status = getattr(exc, "status_code", None)
                what = f"HTTP {status}" if status else type(exc).__name__
                detail = self._redact(str(getattr(exc, "message", None) or exc))[:_MAX_MESSAGE_CHARS]
                hint = "check the base URL, the model name and the server's log"
                if status in (400, 415, 422) and _has_images(kwargs["messages"]):
                    hint += "; a model without vision support needs the text-only prompt (--text-only)"
                raise PluginError(
                    self.name,
                    f"the LLM server at {self.server} failed ({what}) after {attempt + 1} attempt(s): {detail}",
                    hint=hint,
                ) from None
        latency = time.perf_counter() - start
        return self._redact_reply(_reply_from_response(response, latency, attempt + 1))

    def _redact_reply(self, reply: LlmReply) -> LlmReply:
        """The reply with the key cut out of every text the server sent: a server (or a model
        that was shown the request) can echo ``Authorization: Bearer <key>`` beside a valid
        call, and that text is kept in candidate files, ``proposals.json`` and the report."""
        if not self._key or self._key == "not-needed":
            return reply

        def clean(text: str | None) -> str | None:
            return None if text is None else self._redact(text)

        return replace(
            reply,
            content=clean(reply.content),
            tool_calls=tuple(ToolCall(id=self._redact(c.id), name=self._redact(c.name), arguments=self._redact(c.arguments)) for c in reply.tool_calls),
            model=clean(reply.model),
            finish_reason=clean(reply.finish_reason),
            id=clean(reply.id),
        )


def _has_images(messages: list[dict[str, Any]]) -> bool:
    return any(
        isinstance(m.get("content"), list) and any(isinstance(p, dict) and p.get("type") == "image_url" for p in m["content"])
        for m in messages
    )


def _reply_from_response(response: Any, latency_s: float, http_attempts: int) -> LlmReply:
    # the SDK builds its objects without validating them: a server can send any shape
    try:
        return _read_response(response, latency_s, http_attempts)
    except (AttributeError, TypeError, IndexError, KeyError, ValueError) as exc:
        raise PluginError("openai", f"the server's answer is not a chat completion ({type(exc).__name__}: {exc})") from None


def _read_response(response: Any, latency_s: float, http_attempts: int) -> LlmReply:
    choices = getattr(response, "choices", None)
    if not choices or not isinstance(choices, list):
        raise PluginError("openai", "the server's answer has no choices")
    choice = choices[0]
    message = choice.message
    calls = []
    for call in getattr(message, "tool_calls", None) or ():
        fn = getattr(call, "function", None)
        if fn is None:
            continue
        calls.append(ToolCall(id=str(call.id or ""), name=str(fn.name or ""), arguments=fn.arguments if isinstance(fn.arguments, str) else json.dumps(fn.arguments)))
    usage = getattr(response, "usage", None)
    return LlmReply(
        content=message.content if isinstance(message.content, str) else None,
        tool_calls=tuple(calls),
        usage=LlmUsage(
            prompt_tokens=int(getattr(usage, "prompt_tokens", 0) or 0),
            completion_tokens=int(getattr(usage, "completion_tokens", 0) or 0),
        ),
        model=getattr(response, "model", None),
        finish_reason=getattr(choice, "finish_reason", None),
        id=getattr(response, "id", None),
        latency_s=latency_s,
        http_attempts=http_attempts,
    )


# ------------------------------------------------------------------ validation


class AnswerRejected(Exception):
    """An LLM answer failed the gate: ``stage`` and JSON-ready ``diagnostics``."""

    def __init__(self, stage: str, diagnostics: list[dict[str, Any]]) -> None:
        super().__init__(f"{stage}: {diagnostics[0]['message'] if diagnostics else ''}")
        self.stage = stage
        self.diagnostics = diagnostics[:_MAX_DIAGNOSTICS]


def _diag(message: str, *, path: str = "$", code: str = "", expected: str | None = None) -> dict[str, Any]:
    d: dict[str, Any] = {"message": _short(message), "path": path, "code": code}
    if expected:
        # the allowed names must all reach the model: the catalogue's list is longer than a message
        d["expected"] = _short(expected, _MAX_EXPECTED_CHARS)
    return d


def _short(text: str, limit: int = _MAX_MESSAGE_CHARS) -> str:
    text = str(text)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _json_path(parts: Any) -> str:
    out = "$"
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _parse_json(text: str) -> Any:
    try:
        return strict_json.loads(text)
    except json.JSONDecodeError as exc:
        raise AnswerRejected(
            "json", [_diag(f"not valid JSON: {strict_json.where(exc)}", code="json")]
        ) from None
    except (ValueError, RecursionError) as exc:
        raise AnswerRejected("json", [_diag(f"not valid JSON: {exc}", code="json")]) from None


def _validator(schema: Mapping[str, Any]) -> Any:
    import jsonschema  # about 0.2 s to import: only a process that checks an answer pays it

    validator_cls = jsonschema.validators.validator_for(schema, default=jsonschema.Draft202012Validator)
    return validator_cls(schema)


@lru_cache(maxsize=1)
def _default_validator() -> Any:
    # the μDrive schema is generated once per process; building its validator is the slow part
    return _validator(mudrive.json_schema())


def _schema_errors(obj: Any, validator: Any) -> list[dict[str, Any]]:
    errors = sorted(validator.iter_errors(obj), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    out: list[dict[str, Any]] = []
    for err in errors:
        out += _explain(err)
        if len(out) >= _MAX_DIAGNOSTICS:
            break
    return out[:_MAX_DIAGNOSTICS]


def _explain(err: Any) -> list[dict[str, Any]]:
    """The diagnostics of one schema error, naming the fault the model made.

    A condition or action is an ``anyOf`` of one variant per catalogue name, each variant
    tagged by its ``name`` (``mudrive.schema``). jsonschema's ``best_match`` picks a variant
    by how deep its error lies, so a wrong type in ``max_plan_speed`` used to come back as
    "'distance_m' is a required property" of another variant. The variant the answer means
    is the one whose tag it matches: its own errors are the fault. When no variant's tag
    matches, the tag itself is unknown, and the diagnostic lists the allowed values.
    """
    if err.validator not in ("anyOf", "oneOf") or not err.context:
        return [_diag(err.message, path=_json_path(err.absolute_path), code=f"schema:{err.validator}")]
    branches: dict[int, list[Any]] = {}
    for sub in err.context:
        branches.setdefault(sub.relative_schema_path[0], []).append(sub)

    def tag_errors(subs: list[Any]) -> list[Any]:
        return [e for e in subs if e.validator in ("enum", "const") and len(e.relative_path) == 1]

    def wrong_shape(subs: list[Any]) -> bool:
        return any(e.validator == "type" and len(e.relative_path) == 0 for e in subs)

    meant = [subs for subs in branches.values() if not tag_errors(subs) and not wrong_shape(subs)]
    if meant:
        subs = min(meant, key=len)
        out: list[dict[str, Any]] = []
        for sub in sorted(subs, key=lambda e: list(map(str, e.absolute_path))):
            out += _explain(sub)
        return out
    tags = [e for subs in branches.values() for e in tag_errors(subs)]
    keys = {e.relative_path[0] for e in tags}
    if isinstance(err.instance, Mapping) and len(keys) == 1:
        key = keys.pop()
        allowed: list[Any] = []
        for e in tags:
            for value in e.validator_value if e.validator == "enum" else [e.validator_value]:
                if value not in allowed:
                    allowed.append(value)
        path = _json_path((*err.absolute_path, key))
        return [
            _diag(
                f"unknown {key} {_short(json.dumps(err.instance.get(key), ensure_ascii=True), 80)}",
                path=path,
                code="schema:unknown-name",
                expected=", ".join(map(str, allowed)),
            )
        ]
    # no variant fits the value's shape (an object where a word or null is expected, ...)
    expected = []
    for subs in branches.values():
        for e in subs:
            if len(e.relative_path) == 0 and e.validator in ("type", "enum", "const"):
                value = e.validator_value
                expected.append(", ".join(map(str, value)) if isinstance(value, list) else str(value))
    return [
        _diag(
            f"{_short(json.dumps(err.instance, ensure_ascii=True, default=str), 80)} fits none of the allowed forms",
            path=_json_path(err.absolute_path),
            code=f"schema:{err.validator}",
            expected="; ".join(dict.fromkeys(expected)) or None,
        )
    ]


def _string_policy(obj: Any, path: tuple[Any, ...] = ()) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    if isinstance(obj, str):
        bad = _bad_character(obj)
        if len(obj) > _MAX_NAME_CHARS or not obj or bad is not None:
            what = (
                f"U+{ord(bad):04X} ({unicodedata.name(bad, 'unnamed')}, category {unicodedata.category(bad)})"
                if bad is not None
                else f"{len(obj)} characters"
            )
            out.append(
                _diag(
                    f"a string with {what} is not allowed here: no quotes, backslashes, control, format or separator characters",
                    path=_json_path(path),
                    code="policy:string",
                    expected=f"1 to {_MAX_NAME_CHARS} printable characters without quotes or backslashes",
                )
            )
    elif isinstance(obj, Mapping):
        for key, value in obj.items():
            out += _string_policy(value, (*path, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            out += _string_policy(value, (*path, i))
    return out


def _mudrive_diagnostics(exc: Exception) -> list[dict[str, Any]]:
    to_dict = getattr(exc, "to_dict", None)
    data = to_dict() if callable(to_dict) else {"message": str(exc)}
    diags = data.get("diagnostics") if isinstance(data, dict) else None
    if not diags:
        return [_diag(str(data.get("message", exc)) if isinstance(data, dict) else str(exc), code=type(exc).__name__)]
    out = []
    for d in diags:
        if d.get("severity", "error") != "error":
            continue
        span = d.get("span")
        loc = d.get("json_path") or (f"line {span.get('line')}, column {span.get('column')}" if isinstance(span, dict) else "$")
        item = _diag(d.get("message", ""), path=str(loc), code=str(d.get("code", "")))
        if d.get("expected"):
            exp = d["expected"]
            item["expected"] = _short(", ".join(map(str, exp)) if isinstance(exp, list) else str(exp))
        if d.get("hint"):
            item["hint"] = _short(d["hint"])
        out.append(item)
    return out or [_diag(str(exc), code=type(exc).__name__)]


@dataclass(frozen=True)
class _Accepted:
    program: Any
    text: str
    obj: Mapping[str, Any]
    warnings: tuple[str, ...]


def validate_answer(
    reply: LlmReply,
    *,
    tool_name: str,
    mode: str = "tools",
    max_answer_chars: int = 32_000,
    schema: Mapping[str, Any] | None = None,
) -> _Accepted:
    """Run one answer through the gate; raise ``AnswerRejected`` at the first failing stage."""
    if mode == "tools":
        calls = [c for c in reply.tool_calls if c.name == tool_name]
        if not calls:
            said = (reply.content or "").strip()
            others = sorted({c.name for c in reply.tool_calls})
            msg = f"the answer has no call of the function {tool_name}"
            if others:
                msg += f" (it called {', '.join(_short(o, 40) for o in others)})"
            if said:
                msg += f"; it said: {_short(said, 160)!r}"
            raise AnswerRejected("no_tool_call", [_diag(msg, code="no-tool-call", expected=f"one call of {tool_name}")])
        if len(calls) > 1:
            raise AnswerRejected(
                "tool_calls",
                [_diag(f"the answer calls {tool_name} {len(calls)} times", code="tool-calls", expected="exactly one call holding every rule")],
            )
        raw = calls[0].arguments
    else:
        raw = reply.content or ""
    if len(raw) > max_answer_chars:
        raise AnswerRejected(
            "size", [_diag(f"the answer is {len(raw)} characters long", code="size", expected=f"at most {max_answer_chars}")]
        )
    try:
        obj = _parse_json(raw)
    except AnswerRejected as rej:
        if reply.finish_reason == "length":  # the server stopped at max_tokens mid-answer
            rej.diagnostics.append(_diag("the answer was cut off at the token limit", code="length", expected="a shorter program"))
        raise
    problems = _schema_errors(obj, _default_validator() if schema is None else _validator(schema))
    if problems:
        raise AnswerRejected("schema", problems)
    problems = _string_policy(obj)
    if problems:
        raise AnswerRejected("policy", problems)
    try:
        program = mudrive.from_json(obj)
    except mudrive.MudriveError as exc:
        raise AnswerRejected("program", _mudrive_diagnostics(exc)) from None
    try:
        found = mudrive.check(program)  # returns the warnings when there is no error
    except mudrive.MudriveError as exc:
        raise AnswerRejected("check", _mudrive_diagnostics(exc)) from None
    warnings = tuple(getattr(d, "message", str(d)) for d in (found or ()))
    try:
        text = mudrive.format(program)
        again = mudrive.parse(text)
    except mudrive.MudriveError as exc:
        raise AnswerRejected("policy", [_diag(f"the program does not format and parse back: {exc}", code="policy:round-trip")]) from None
    if mudrive.to_json(again) != mudrive.to_json(program):
        raise AnswerRejected("policy", [_diag("the program changes when formatted and parsed back", code="policy:round-trip")])
    return _Accepted(program=program, text=text, obj=obj, warnings=warnings)


# ------------------------------------------------------------------ proposer


class LlmProposer:
    """``RepairProposer`` that asks an LLM for μDrive programs and keeps only checked ones.

    ``client`` is any ``LlmClient`` (``OpenAiClient`` by default, configured from the
    options and the environment; ``fixdrive_core.testing.ScriptedLlm`` in tests). Each of
    the ``n`` candidates is its own conversation: one answer plus up to ``max_corrections``
    corrections. ``mode="tools"`` forces the μDrive function (``tool_choice``);
    ``mode="response_format"`` asks for a JSON message under the same schema, for servers
    without tool calling. ``price_in_per_mtok`` / ``price_out_per_mtok`` (USD per million
    tokens) turn token counts into a cost.
    """

    name = "llm"

    def __init__(
        self,
        client: LlmClient | None = None,
        *,
        model: str | None = None,
        base_url: str | None = None,
        api_key: str | None = None,
        mode: str = "tools",
        max_corrections: int = 3,
        temperature: float | None = 1.0,
        max_tokens: int | None = 2048,
        seed: int | None = None,
        text_only: bool = False,
        image_detail: str = "high",
        max_answer_chars: int = 32_000,
        price_in_per_mtok: float | None = None,
        price_out_per_mtok: float | None = None,
        timeout_s: float = 120.0,
        max_retries: int = 4,
        env: Mapping[str, str] | None = None,
    ) -> None:
        env = os.environ if env is None else env
        if mode not in ("tools", "response_format"):
            raise FixdriveInputError(f"mode must be 'tools' or 'response_format', got {mode!r}")
        if max_corrections < 0:
            raise FixdriveInputError("max_corrections must be >= 0")
        self.model = model or env.get(ENV_MODEL)
        if not self.model:
            raise FixdriveInputError(f"no model name: pass model=... (--model) or set {ENV_MODEL}")
        if client is None:
            client = OpenAiClient(base_url=base_url, api_key=api_key, timeout_s=timeout_s, max_retries=max_retries, env=env)
        self.client = client
        self.mode = mode
        self.max_corrections = int(max_corrections)
        self.temperature = temperature
        self.max_tokens = max_tokens
        self.seed = seed
        self.text_only = text_only
        self.image_detail = image_detail
        self.max_answer_chars = int(max_answer_chars)
        self.price_in_per_mtok = price_in_per_mtok
        self.price_out_per_mtok = price_out_per_mtok

    def __repr__(self) -> str:
        return f"LlmProposer(model={self.model!r}, server={self.server!r}, mode={self.mode!r})"

    @property
    def server(self) -> str | None:
        return getattr(self.client, "server", None)

    # -- the request pieces
    def _tool(self) -> dict[str, Any]:
        return mudrive.tool_definition()

    def _tool_name(self) -> str:
        return self._tool()["function"]["name"]

    def _cost(self, usage: LlmUsage) -> float | None:
        if self.price_in_per_mtok is None or self.price_out_per_mtok is None:
            return None
        return (usage.prompt_tokens * self.price_in_per_mtok + usage.completion_tokens * self.price_out_per_mtok) / 1e6

    def _request(self, messages: list[dict[str, Any]], candidate: int) -> LlmRequest:
        seed = None if self.seed is None else self.seed + candidate
        if self.mode == "tools":
            tool = self._tool()
            return LlmRequest(
                model=self.model,  # type: ignore[arg-type]
                messages=tuple(messages),
                tools=(tool,),
                tool_choice={"type": "function", "function": {"name": tool["function"]["name"]}},
                temperature=self.temperature,
                max_tokens=self.max_tokens,
                seed=seed,
            )
        return LlmRequest(
            model=self.model,  # type: ignore[arg-type]
            messages=tuple(messages),
            response_format=mudrive.response_format(),
            temperature=self.temperature,
            max_tokens=self.max_tokens,
            seed=seed,
        )

    def build_prompt(self, request: RepairRequest):
        tools = [self._tool()] if self.mode == "tools" else None
        return build_prompt(
            request.record,
            request.moments,
            defaults=request.defaults,
            text_only=self.text_only,
            tools=tools,
            tool_name=self._tool_name(),
            image_detail=self.image_detail,
        )

    def _correction(self, reply: LlmReply, rejected: AnswerRejected, tool_name: str) -> list[dict[str, Any]]:
        report = {"accepted": False, "stage": rejected.stage, "diagnostics": rejected.diagnostics}
        lines = [f"- {d['path']}: {d['message']}" + (f" (expected {d['expected']})" if d.get("expected") else "") for d in rejected.diagnostics]
        ask = (
            f"The program was rejected at the {rejected.stage} stage:\n" + "\n".join(lines) + "\n"
            + (f"Call {tool_name} again with a corrected, complete program." if self.mode == "tools" else "Answer again with a corrected, complete program as JSON.")
        )
        out: list[dict[str, Any]] = []
        if self.mode == "tools" and reply.tool_calls:
            out.append(
                {
                    "role": "assistant",
                    "content": _short(reply.content, _ECHO_CHARS) if reply.content else None,
                    "tool_calls": [
                        {"id": c.id or f"call_{i}", "type": "function", "function": {"name": _short(c.name, 80), "arguments": _short(c.arguments, _ECHO_CHARS)}}
                        for i, c in enumerate(reply.tool_calls)
                    ],
                }
            )
            for i, c in enumerate(reply.tool_calls):
                out.append({"role": "tool", "tool_call_id": c.id or f"call_{i}", "content": json.dumps(report)})
        else:
            out.append({"role": "assistant", "content": _short(reply.content or "", _ECHO_CHARS)})
        out.append({"role": "user", "content": ask})
        return out

    # -- the protocol
    def propose(self, request: RepairRequest, n: int) -> Proposals:
        if n < 1:
            raise FixdriveInputError(f"n must be at least 1, got {n}")
        prompt = request.prompt if request.prompt is not None else self.build_prompt(request)
        tool_name = self._tool_name()
        base = prompt.messages()
        if request.feedback:
            base[-1]["content"].append(
                {"type": "text", "text": "Results of earlier repairs in the simulator:\n" + "\n".join(f"- {f}" for f in request.feedback)}
            )
        candidates: list[RepairCandidate] = []
        rejected: list[RejectedAnswer] = []
        calls: list[LlmCallRecord] = []
        server_error: PluginError | None = None
        for cand in range(n):
            messages = [dict(m) for m in base]
            call_ids: list[str] = []
            for attempt in range(1, self.max_corrections + 2):
                try:
                    reply = self.client.complete(self._request(messages, cand))
                except PluginError as exc:
                    server_error = exc
                    rejected.append(RejectedAnswer(cand, attempt, "server", (exc.to_dict(),), ""))
                    break
                # the server's header fields are data of its own choosing: one printable line each
                call_id = printable_line(reply.id, 80) if reply.id else f"call-{uuid.uuid4().hex[:12]}"
                call_ids.append(call_id)
                try:
                    ok = validate_answer(reply, tool_name=tool_name, mode=self.mode, max_answer_chars=self.max_answer_chars)
                except AnswerRejected as rej:
                    raw = reply.tool_calls[0].arguments if reply.tool_calls else (reply.content or "")
                    rejected.append(RejectedAnswer(cand, attempt, rej.stage, tuple(rej.diagnostics), _short(raw, 200)))
                    calls.append(self._record(call_id, cand, attempt, reply, rej.stage))
                    _log.info("candidate %d attempt %d rejected at %s", cand, attempt, rej.stage)
                    messages += self._correction(reply, rej, tool_name)
                    continue
                calls.append(self._record(call_id, cand, attempt, reply, "accepted"))
                candidates.append(
                    RepairCandidate(
                        program=ok.program,
                        text=ok.text,
                        program_json=ok.obj,
                        warnings=ok.warnings,
                        # whatever the model wrote beside the call, kept as data for the report
                        rationale=_short(reply.content.strip(), _ECHO_CHARS) if reply.content and reply.content.strip() else None,
                        provenance=Provenance(
                            proposer=self.name,
                            model=self._model_of(reply),
                            server=self.server,
                            candidate=cand,
                            attempts=attempt,
                            call_ids=tuple(call_ids),
                            prompt_sha256=prompt.sha256,
                            text_only=prompt.text_only,
                            created_utc=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                        ),
                    )
                )
                break
            if server_error is not None:
                break  # the server is down: do not spend every candidate's retry budget on it
        if server_error is not None and not candidates:
            raise ProposalError(self.name, f"no candidate: {server_error.message}", hint=server_error.hint) from server_error
        return Proposals(candidates=tuple(candidates), rejected=tuple(rejected), calls=tuple(calls), requested=n)

    def _model_of(self, reply: LlmReply) -> str | None:
        return printable_line(reply.model) if reply.model else self.model

    def _record(self, call_id: str, cand: int, attempt: int, reply: LlmReply, outcome: str) -> LlmCallRecord:
        return LlmCallRecord(
            call_id=call_id,
            candidate=cand,
            attempt=attempt,
            model=self._model_of(reply),
            prompt_tokens=reply.usage.prompt_tokens,
            completion_tokens=reply.usage.completion_tokens,
            cost_usd=self._cost(reply.usage),
            latency_s=reply.latency_s,
            http_attempts=reply.http_attempts,
            outcome=outcome,
        )
