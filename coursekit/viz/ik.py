"""Figures of IK chains, iterations and paths (chapter 07)."""

__all__: list[str] = []
