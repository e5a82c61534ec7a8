"""Dual quaternion skinning (chapter 09)."""

__all__: list[str] = []
