"""Errors of the comparison: each names the input at fault (bag path, topic, trial)."""
from __future__ import annotations


class CompareError(Exception):
    """Input that cannot be compared: the message says which bag/topic and what is wrong."""

    def __init__(self, message, source=None):
        self.source = None if source is None else str(source)
        super().__init__(f"{self.source}: {message}" if self.source else message)
