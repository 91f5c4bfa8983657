"""Exceptions of :mod:`rig_core.contact`."""

from __future__ import annotations


class ContactConfigError(ValueError):
    """Invalid contact configuration or facade input (the message names parameter and value)."""
