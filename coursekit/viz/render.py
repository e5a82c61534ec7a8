"""3D rendering back end: probe VTK off screen once, in a subprocess; fall back to matplotlib."""

__all__: list[str] = []
