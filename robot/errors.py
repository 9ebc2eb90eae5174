"""Pneuma's exception hierarchy. Every error says what was wrong and, where it can, what is valid."""

from __future__ import annotations


class PneumaError(Exception):
    """Base of every error Pneuma raises on purpose."""


class ModelError(PneumaError):
    """A kinematic or static model was asked for something it cannot give."""


class UnreachableError(ModelError):
    """A requested pose is outside the workspace or the joint limits."""

    def __init__(self, message: str, residual_m: float | None = None) -> None:
        super().__init__(message)
        self.residual_m = residual_m


class SingularConfigurationError(ModelError):
    """A map is singular at the given configuration (a lever arm or a Jacobian term vanishes)."""


class ParameterError(PneumaError):
    """A user-supplied value is malformed or out of its valid range."""
