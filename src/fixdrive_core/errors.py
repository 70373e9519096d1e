"""The error hierarchy of fixdrive_core.

Every error the package raises on bad input or a failing plug-in is a ``FixdriveError``.
Errors of the lower packages (``stlrobust.StlError``, ``mudrive.MudriveError``) are caught
at the boundary and chained with ``raise ... from`` so their fields stay reachable. Leaves
also inherit the builtin that fits (``ValueError`` for bad input), so callers who do not
know this package can still catch them. ``to_dict()`` gives the same data as JSON.
"""

from __future__ import annotations

from typing import Any

from stlrobust.errors import HintedError

__all__ = [
    "FixdriveError",
    "FixdriveInputError",
    "PluginError",
    "PipelineError",
    "ProposalError",
]


class FixdriveError(HintedError):
    """Root of every error fixdrive_core raises."""

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        cause = self.__cause__
        if cause is not None:
            to_dict = getattr(cause, "to_dict", None)
            out["cause"] = to_dict() if callable(to_dict) else {"error": type(cause).__name__, "message": str(cause)}
        return out


class FixdriveInputError(FixdriveError, ValueError):
    """Bad input from the user: an unknown law name, a moment outside the record, a bad option."""


class PluginError(FixdriveError):
    """A plug-in (an LLM client, a simulator, a proposer) failed; names the plug-in.

    Raised with ``raise PluginError(...) from exc`` so the plug-in's own exception is kept.
    """

    def __init__(self, plugin: str, message: str, *, hint: str | None = None) -> None:
        super().__init__(message, hint=hint)
        self.plugin = plugin

    def __str__(self) -> str:
        return f"[{self.plugin}] {super().__str__()}"

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "plugin": self.plugin}


class ProposalError(PluginError):
    """A repair proposer could not produce what was asked (e.g. the LLM server refused)."""


class PipelineError(FixdriveError):
    """A stage of the FixDrive pipeline could not go on (what stage, and why)."""

    def __init__(self, message: str, *, stage: str | None = None, hint: str | None = None) -> None:
        super().__init__(message, hint=hint)
        self.stage = stage

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "stage": self.stage}
