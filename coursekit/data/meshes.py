"""Built-in procedural skinned assets: a jointed tube and a simple character (chapters 05, 06, 09)."""

__all__: list[str] = []
