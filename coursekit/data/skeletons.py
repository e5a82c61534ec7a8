"""Built-in procedural skeletons: an arm and a small humanoid (chapters 03, 04, 07)."""

__all__: list[str] = []
