"""Errors of the identification procedure (subclasses of the package hierarchy)."""

from __future__ import annotations

from typing import Any

from dobhsmic.core.errors import ConfigError, DobhsmicError


class PlanningError(ConfigError):
    """A planned motion would leave the joint, speed, torque or workspace limits."""


class IdentificationError(DobhsmicError):
    """The recorded data cannot identify what was asked (too little excitation, no data)."""


class ProcedureAbortedError(DobhsmicError):
    """A run stopped on a safety check; the robot was brought to a hold.

    Attributes:
        recording: What was recorded up to and including the stop (never lost).
        reason: The check that failed, "expected X, got Y".
    """

    def __init__(self, reason: str, recording: Any) -> None:
        super().__init__(reason)
        self.reason = reason
        self.recording = recording
