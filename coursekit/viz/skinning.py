"""Scenes of skinned meshes, skeletons and weights (chapters 05, 06)."""

__all__: list[str] = []
