"""Figures of skeletons, poses and matrices (chapters 03, 04)."""

__all__: list[str] = []
