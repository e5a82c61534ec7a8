"""Rigid and linear blend skinning (chapters 05 and 06)."""

__all__: list[str] = []
