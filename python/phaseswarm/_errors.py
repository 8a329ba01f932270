"""The exceptions of phaseswarm. Their messages are the CLI's (file, line, key, reason)."""

from __future__ import annotations

from typing import Optional


class PhaseswarmError(Exception):
    """Base class of phaseswarm's own errors."""


class ScenarioError(PhaseswarmError, ValueError):
    """A scenario (file, TOML text or change) that cannot be read, parsed or validated.

    ``str(err)`` is the CLI's message, ``origin:line: key: reason``; the parts are attributes:
    ``origin`` (the path, ``"<string>"`` or ``"<in-memory>"``), ``line`` (1-based, or None),
    ``key`` (e.g. ``"robots.positions[3]"``, ``"params.gamma"``, or None) and ``reason``.
    """

    origin: Optional[str] = None
    line: Optional[int] = None
    key: Optional[str] = None
    reason: Optional[str] = None


class RunError(PhaseswarmError):
    """A run, sweep or study that cannot be carried out (e.g. an output directory in use)."""
