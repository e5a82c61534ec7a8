"""Figures of sprite sheets, UV rectangles and cut-out rigs (chapters 01, 02)."""

__all__: list[str] = []
