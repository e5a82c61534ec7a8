"""Interactive app of chapter 03."""

__all__: list[str] = []
