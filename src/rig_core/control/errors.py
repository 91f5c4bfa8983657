"""Exceptions of the control package."""

from __future__ import annotations


class ControlError(Exception):
    """Base class of the control package's errors."""


class ControlConfigError(ControlError, ValueError):
    """A controller parameter is invalid; the message names the parameter, value and range."""
