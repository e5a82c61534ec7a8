"""Interactive app of chapter 05."""

__all__: list[str] = []
