"""Every environment variable that coursekit reads, in one place.

coursekit has no configuration file: a student changes nothing, and an instructor or a CI job sets a
few environment variables. Each one is declared here once, as a :class:`Setting` with its default and
what it does, and read through :func:`get`, :func:`flag` or :func:`path` (or one of the named helpers
below), so that ``python -m coursekit doctor`` can list them, the README's table can be checked
against this module by the tests, and no module invents a variable of its own.

Reading a name that is not declared here is an error (a ``KeyError`` naming the table): add it to
:data:`SETTINGS` first, with its meaning, and to the README's "Configuration" table.

Variables that belong to other programs (``CI``, ``XDG_CACHE_HOME``, ``VTK_DEFAULT_OPENGL_WINDOW``,
``JUPYTERHUB_SERVICE_PREFIX`` and so on) are listed in :data:`FOREIGN` with why coursekit looks at them.

See ``ARCHITECTURE.md`` in the repository for where this module sits (layer 1, beside ``errors``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Setting", "SETTINGS", "FOREIGN", "get", "raw", "flag", "path", "data_dir", "cache_dir", "in_ci"]


@dataclass(frozen=True)
class Setting:
    """One environment variable: its name, default (``None``: unset), meaning, and who sets it.

    ``audience`` is ``"user"`` (students, instructors, CI jobs may set it), ``"internal"`` (coursekit
    sets it for its own child processes) or ``"test"`` (read by the test suite only).
    """

    name: str
    default: str | None
    meaning: str
    audience: str = "user"


def _table(*settings: Setting) -> dict[str, Setting]:
    return {s.name: s for s in settings}


#: The declared variables, by name.
SETTINGS: dict[str, Setting] = _table(
    # data
    Setting("COURSEKIT_DATA_DIR", None,
            "folder of the optional real assets, laid out like the course's shared/data; default: shared/data "
            "beside the source checkout, if present"),
    Setting("COURSEKIT_CACHE_DIR", None,
            "folder for downloads and the render probe's result; default: the user cache folder "
            "(~/.cache/coursekit on Linux)"),
    Setting("COURSEKIT_DATA_URL", None,
            "base address of a mirror laid out like the data folder, used instead of the pinned upstream addresses"),
    # 3D rendering and Jupyter
    Setting("COURSEKIT_3D", None, "'matplotlib' turns VTK off: 3D views are drawn with matplotlib"),
    Setting("COURSEKIT_JUPYTER_BACKEND", None,
            "pyvista's Jupyter backend: static, trame, client or server; default: trame in a live JupyterLab, "
            "static in CI, nbval and make notebooks"),
    Setting("COURSEKIT_WIDGET_RENDERER", None,
            "how a live app's frames reach the page: 'page' (the browser draws them from the app's state: a canvas "
            "for 2D, WebGL for 3D) or 'png' (the kernel renders PNGs); default: page in a live JupyterLab, png elsewhere"),
    Setting("COURSEKIT_RENDER_WINDOWS", None,
            "comma-separated VTK window classes the off-screen probe tries, in order; default: EGL then OSMesa"),
    Setting("COURSEKIT_VTKLOCAL", None, "'1' lets trame-vtklocal download VTK's WASM (off by default: no internet)"),
    Setting("COURSEKIT_RENDER_PROBE_CRASH", None,
            "testing hook: when set, the render probe's child kills itself with SIGSEGV, as VTK does without OpenGL",
            "test"),
    # grading
    Setting("COURSEKIT_TASK_MODULES", None,
            "extra task modules (import names, separated by commas or ':') whose tasks the grader and check() know"),
    Setting("COURSEKIT_SANDBOX_UID_BASE", "61000",
            "first uid of the grading sandboxes (slot k runs as base + k, as root); give each of two graders on one "
            "machine its own range"),
    Setting("COURSEKIT_GRADING", None, "set by the grader in the processes that run student code", "internal"),
    # serving a class (make hub; read by hub/jupyterhub_config.py)
    Setting("COURSEKIT_HUB_IP", "127.0.0.1", "make hub: the address the proxy listens on (the students' side)"),
    Setting("COURSEKIT_HUB_PORT", "8000", "make hub: the students' port (the proxy's public side)"),
    Setting("COURSEKIT_HUB_API_PORT", "8001", "make hub: the proxy's REST API port (loopback only)"),
    Setting("COURSEKIT_HUB_INTERNAL_PORT", "8081", "make hub: the hub's own port behind the proxy (loopback only)"),
    Setting("COURSEKIT_HUB_STATE", ".cache/hub", "make hub: folder of the hub's database, cookie secret and pid file"),
    Setting("COURSEKIT_HUB_HOMES", None, "make hub: the students' home folders, HOMES/<username>; default: STATE/home"),
    Setting("COURSEKIT_HUB_REPO", None, "make hub: the course repository nbgitpuller clones for each student; default: STATE/course.git"),
    Setting("COURSEKIT_HUB_BRANCH", "main", "make hub: the branch of that repository"),
    Setting("COURSEKIT_HUB_PASSWORD", None, "make hub: the students' shared password (8 characters or more; required)"),
    Setting("COURSEKIT_HUB_ADMIN_PASSWORD", None, "make hub: the instructor's password (admin users: COURSEKIT_HUB_ADMINS)"),
    Setting("COURSEKIT_HUB_ADMINS", None, "make hub: the admin user names, separated by commas"),
    Setting("COURSEKIT_HUB_ADMIN_TOKEN", None, "make hub: a token for the course-admin service (the hub's REST API)"),
    Setting("COURSEKIT_HUB_IDLE_MINUTES", "60", "make hub: a student's server stops after this long without activity"),
    Setting("COURSEKIT_HUB_RUN", None, "the hub test: marks every process of one hub run, so that none is left behind", "test"),
    # tests
    Setting("COURSEKIT_BROWSER_TIMEOUT_MS", "120000", "browser test: how long to wait for JupyterLab", "test"),
    Setting("COURSEKIT_CHROMIUM", "/usr/bin/chromium", "browser test: the chromium executable", "test"),
    Setting("COURSEKIT_THREE_DIR", None, "glTF tests: a folder with node_modules/three, instead of npm install",
            "test"),
    Setting("COURSEKIT_FUZZ_EXAMPLES", None, "reader fuzz tests: examples per strategy (more for a long local run)",
            "test"),
)

#: Variables of other programs that coursekit reads, and why.
FOREIGN: dict[str, str] = {
    "CI": "a CI run: static 3D pictures, derandomized hypothesis",
    "PYTEST_CURRENT_TEST": "under pytest: static 3D pictures",
    "JPY_SESSION_NAME": "a live JupyterLab kernel: interactive 3D by default",
    "JUPYTERHUB_SERVICE_PREFIX": "on JupyterHub: trame through jupyter-server-proxy",
    "PYVISTA_JUPYTER_BACKEND": "pyvista's own backend choice; 'static' is honoured",
    "VTK_DEFAULT_OPENGL_WINDOW": "VTK's window class; set by coursekit to what the probe saw working",
    "VTK_WASM_DIR_OVERRIDE": "trame-vtklocal's WASM folder; pointed at an empty folder so that nothing downloads",
    "XDG_CACHE_HOME": "the user cache folder's base",
    "MPLCONFIGDIR": "matplotlib's cache, given a private copy while grading",
}


def _setting(name: str) -> Setting:
    try:
        return SETTINGS[name]
    except KeyError:
        raise KeyError(f"{name} is not declared in coursekit.config.SETTINGS: declare it there (and in the "
                       f"README's Configuration table) before reading it") from None


def get(name: str) -> str | None:
    """The value of a declared variable, stripped; its default when unset or empty."""
    s = _setting(name)
    raw = os.environ.get(name, "").strip()
    return raw if raw else s.default


def raw(name: str) -> str | None:
    """The value of a declared variable exactly as set (an empty string stays empty), or None when unset."""
    _setting(name)
    return os.environ.get(name)


def flag(name: str) -> bool:
    """Whether a declared variable is set to a true value (``1``, ``true``, ``yes``, ``on``)."""
    return (get(name) or "").lower() in ("1", "true", "yes", "on")


def path(name: str) -> Path | None:
    """A declared variable as a path (``~`` expanded), or None when unset."""
    value = get(name)
    return Path(value).expanduser() if value else None


def in_ci() -> bool:
    """True in a CI job (``CI`` set to anything but empty, ``0``, ``false`` or ``no``)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


#: Where a source checkout finds the course data when COURSEKIT_DATA_DIR is not set: shared/data beside it.
CHECKOUT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def data_dir() -> Path | None:
    """The local data folder: ``COURSEKIT_DATA_DIR``, else ``shared/data`` beside the checkout, else None."""
    explicit = path("COURSEKIT_DATA_DIR")
    if explicit is not None:
        return explicit
    return CHECKOUT_DATA if CHECKOUT_DATA.is_dir() else None


def cache_dir() -> Path:
    """coursekit's one cache folder: ``COURSEKIT_CACHE_DIR``, else the user cache folder.

    On Linux the user cache folder is ``$XDG_CACHE_HOME/coursekit`` (``~/.cache/coursekit``), the same
    folder that ``pooch.os_cache("coursekit")`` names there; elsewhere it is the platform's own
    (``~/Library/Caches/coursekit``, ``%LOCALAPPDATA%\\coursekit\\Cache``), as platformdirs decides.
    """
    explicit = path("COURSEKIT_CACHE_DIR")
    if explicit is not None:
        return explicit
    import pooch

    return Path(pooch.os_cache("coursekit"))
