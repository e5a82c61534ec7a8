"""Write JupyterLab's settings overrides into a venv: no news pop-up, no update check, code lines wrapped.

Usage: python tools/lab_settings.py VENV

The news notification asks to fetch from the internet and covers the notebook toolbar, so both the
student's `make lab` and the browser test start without it. The lessons' code cells hold lines of up
to about 120 characters, which a notebook beside the file browser cuts off at about 100: wrapped,
nothing is hidden. Existing overrides are kept.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

OVERRIDES = {
    "@jupyterlab/apputils-extension:notification": {"fetchNews": "false", "checkForUpdates": False},
    "@jupyterlab/notebook-extension:tracker": {"codeCellConfig": {"lineNumbers": False, "lineWrap": True}},
}


def write_overrides(prefix: Path) -> Path:
    """Merge :data:`OVERRIDES` into ``PREFIX/share/jupyter/lab/settings/overrides.json``; return its path."""
    path = prefix / "share" / "jupyter" / "lab" / "settings" / "overrides.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {}
    if path.is_file():
        try:
            data = json.loads(path.read_text())
        except ValueError:
            data = {}
    for plugin, settings in OVERRIDES.items():
        data.setdefault(plugin, {}).update(settings)
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


if __name__ == "__main__":
    print(write_overrides(Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)))
