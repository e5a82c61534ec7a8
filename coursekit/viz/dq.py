"""Figures of complex and dual numbers, dual quaternions and the candy wrapper (chapters 08, 09)."""

__all__: list[str] = []
