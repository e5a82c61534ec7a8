"""Skin weight tools: validate, normalize, keep the k largest (chapter 06)."""

__all__: list[str] = []
