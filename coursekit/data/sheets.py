"""Built-in procedural sprite sheets and cut-out characters (chapters 01, 02)."""

__all__: list[str] = []
