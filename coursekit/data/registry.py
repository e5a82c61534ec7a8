"""Optional real third-party assets: read from COURSEKIT_DATA_DIR, else downloaded, pinned and verified."""

__all__: list[str] = []
