"""Analyses built on an assembled model (resonances and mode shapes)."""

from .modes import Mode, ModeTable, find_modes

__all__ = ["Mode", "ModeTable", "find_modes"]
