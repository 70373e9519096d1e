"""Test helpers for users of fixdrive_core: an LLM client that plays back canned replies.

``ScriptedLlm`` implements ``LlmClient`` without a network: each ``complete()`` returns the
next scripted reply and keeps the request, so a test can check what was sent::

    from fixdrive_core.testing import ScriptedLlm
    llm = ScriptedLlm([ScriptedLlm.tool_call("mudrive_program", {"rules": [...]})])
    proposer = LlmProposer(llm, model="scripted")
    proposals = proposer.propose(request, n=1)
    assert llm.requests[0].tool_choice["function"]["name"] == "mudrive_program"

A script item is an ``LlmReply``, a ``str`` (a plain text answer), a ``dict`` or ``list``
(the arguments of one call of the forced tool, serialised as JSON), or an exception
instance (raised by ``complete``, e.g. a ``PluginError`` standing for a dead server).
A callable item is called with the request and must return one of those.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from typing import Any, Union

from .errors import PluginError
from .protocols import LlmReply, LlmRequest, LlmUsage, ToolCall

__all__ = ["ScriptedLlm"]

ScriptItem = Union[LlmReply, str, dict, list, BaseException, Callable[[LlmRequest], Any]]


class ScriptedLlm:
    """An ``LlmClient`` that answers from a script, in order, and records every request."""

    name = "scripted"
    server = None

    def __init__(self, script: Iterable[ScriptItem], *, usage: LlmUsage | None = None, model: str = "scripted") -> None:
        self._script = list(script)
        self._usage = usage or LlmUsage(prompt_tokens=1000, completion_tokens=100)
        self._model = model
        self.requests: list[LlmRequest] = []

    @property
    def remaining(self) -> int:
        return len(self._script)

    @staticmethod
    def tool_call(name: str, arguments: Any, *, call_id: str = "call_0", content: str | None = None) -> LlmReply:
        """A reply that calls ``name``; ``arguments`` is JSON-encoded unless it is already text."""
        args = arguments if isinstance(arguments, str) else json.dumps(arguments)
        return LlmReply(content=content, tool_calls=(ToolCall(call_id, name, args),), finish_reason="tool_calls")

    def complete(self, request: LlmRequest) -> LlmReply:
        self.requests.append(request)
        if not self._script:
            raise PluginError(self.name, f"the script is exhausted after {len(self.requests) - 1} replies")
        item = self._script.pop(0)
        if callable(item) and not isinstance(item, (LlmReply, BaseException)):
            item = item(request)
        if isinstance(item, BaseException):
            raise item
        n = len(self.requests)
        if isinstance(item, LlmReply):
            reply = item
        elif isinstance(item, str):
            reply = LlmReply(content=item, finish_reason="stop")
        elif isinstance(item, (dict, list)):
            forced = request.tool_choice
            name = forced["function"]["name"] if isinstance(forced, dict) else "tool"
            if request.response_format is not None:
                reply = LlmReply(content=json.dumps(item), finish_reason="stop")
            else:
                reply = self.tool_call(name, item, call_id=f"call_{n}")
        else:
            raise TypeError(f"a script item must be an LlmReply, str, dict, list, exception or callable, not {type(item).__name__}")
        return LlmReply(
            content=reply.content,
            tool_calls=reply.tool_calls,
            usage=reply.usage if reply.usage != LlmUsage() else self._usage,
            model=reply.model or self._model,
            finish_reason=reply.finish_reason,
            id=reply.id or f"scripted-{n}",
            latency_s=reply.latency_s,
            http_attempts=reply.http_attempts,
        )
