"""3D rendering back end: probe VTK off screen once, in a subprocess; fall back to matplotlib.

VTK's wheels load OpenGL at run time. On a headless machine with no usable GL library, or with
``VTK_DEFAULT_OPENGL_WINDOW`` naming a window class whose library is missing, the first render
*segfaults the whole process* -- in a notebook that is the kernel. So coursekit never renders in the
caller first: :func:`probe_offscreen` renders one tiny frame in a child Python process, trying EGL
(``vtkEGLRenderWindow``) and then OSMesa (``vtkOSOpenGLRenderWindow``), and the caller only imports
pyvista when a window class has been seen to work. A crash costs the child, never the kernel.

The result is cached for the process and on disk (keyed by the VTK version, the interpreter, the
candidate window classes and the dynamic linker's cache, so installing or removing GL libraries
triggers a new probe).

Environment variables
---------------------
``COURSEKIT_3D=matplotlib``
    Never use VTK: :func:`pyvista` returns None and 3D figures are drawn with matplotlib.
``COURSEKIT_JUPYTER_BACKEND``
    Overrides :func:`jupyter_backend` (``static``, ``trame``, ``client``, ``server``, ``html``).
``COURSEKIT_RENDER_WINDOWS``
    Comma-separated VTK window classes to try, in order (default: EGL, then OSMesa).
``COURSEKIT_CACHE_DIR``
    Where the probe result is cached (default ``$XDG_CACHE_HOME/coursekit`` or ``~/.cache/coursekit``).
``VTK_DEFAULT_OPENGL_WINDOW``
    If you set it, that class is tried first; coursekit sets it to the class that worked.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import config

__all__ = [
    "ProbeResult",
    "probe_offscreen",
    "available",
    "pyvista",
    "jupyter_backend",
    "notice",
    "show_plotter",
    "RENDER_LOCK",
    "offscreen_image",
    "gl_call",
]

DEFAULT_WINDOWS = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
PROBE_TIMEOUT = 120.0  # seconds; a first render takes about 1 s here, a wedged driver must not hang us

# Testing hook: when set in the environment, the probe child kills itself with SIGSEGV before it
# renders, exactly as VTK does without OpenGL. Lets the tests prove that the caller survives.
_CRASH_HOOK = "COURSEKIT_RENDER_PROBE_CRASH"

# Runs in the child. Renders a white sphere on black into a 32x32 off-screen window and checks that
# the sphere is there, so that a context that "works" but draws nothing counts as a failure too.
_PROBE_SOURCE = r"""
import json, os, signal, sys, time
t0 = time.perf_counter()
if os.environ.get("COURSEKIT_RENDER_PROBE_CRASH"):
    os.kill(os.getpid(), signal.SIGSEGV)
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL factories)
from vtkmodules.vtkFiltersSources import vtkSphereSource
from vtkmodules.vtkRenderingCore import (vtkActor, vtkPolyDataMapper, vtkRenderer, vtkRenderWindow,
                                         vtkWindowToImageFilter)
from vtkmodules.util.numpy_support import vtk_to_numpy
wanted = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "")
sphere = vtkSphereSource()
mapper = vtkPolyDataMapper()
mapper.SetInputConnection(sphere.GetOutputPort())
actor = vtkActor()
actor.SetMapper(mapper)
actor.GetProperty().SetColor(1.0, 1.0, 1.0)
renderer = vtkRenderer()
renderer.AddActor(actor)
renderer.SetBackground(0.0, 0.0, 0.0)
window = vtkRenderWindow()
window.SetOffScreenRendering(1)
window.SetSize(32, 32)
window.AddRenderer(renderer)
got = window.GetClassName()
if wanted and got != wanted:
    print(json.dumps({"ok": False, "window": wanted,
                      "reason": f"VTK could not create {wanted} (it fell back to {got})"}))
    sys.exit(0)
window.Render()
grab = vtkWindowToImageFilter()
grab.SetInput(window)
grab.Update()
pixels = vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars())
lit = float((pixels[:, :3].max(axis=1) > 0).mean())
caps = window.ReportCapabilities() or ""
gl = [line.split(":", 1)[1].strip() for line in caps.splitlines()
      if line.startswith(("OpenGL renderer string", "OpenGL version string"))]
ok = 0.05 < lit < 0.95
print(json.dumps({"ok": ok, "window": got, "renderer": " / ".join(gl),
                  "seconds": time.perf_counter() - t0,
                  "reason": "" if ok else f"the test frame came out blank ({lit:.0%} of pixels lit)"}))
"""


@dataclass
class ProbeResult:
    """Outcome of the off-screen rendering probe.

    Attributes
    ----------
    ok : bool
        True when some window class rendered a correct frame.
    window : str
        The VTK window class that worked (``""`` when none did).
    renderer : str
        OpenGL renderer and version strings reported by the driver, e.g. ``llvmpipe ... / 4.5 Mesa``.
    reason : str
        Why rendering is unavailable, one line per window class tried (empty when ``ok``).
    seconds : float
        Wall time of the probe in the child(ren), in seconds.
    vtk_version : str
        Version of the installed ``vtk`` distribution (``""`` when it is not installed).
    cached : bool
        True when the result was read from the on-disk cache rather than probed now.
    tried : list of str
        The window classes tried, in order.
    """

    ok: bool
    window: str = ""
    renderer: str = ""
    reason: str = ""
    seconds: float = 0.0
    vtk_version: str = ""
    cached: bool = False
    tried: list = field(default_factory=list)


_RESULT: ProbeResult | None = None
_NOTICED = False


def _vtk_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vtk")
    except PackageNotFoundError:
        return ""


def _candidates() -> list[str]:
    listed = config.raw("COURSEKIT_RENDER_WINDOWS")  # set but empty: try no window class at all
    names = [n.strip() for n in listed.split(",")] if listed is not None else list(DEFAULT_WINDOWS)
    user = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "").strip()
    if user and listed is None:
        names.insert(0, user)
    seen: list[str] = []
    for name in names:
        if name and name not in seen:
            seen.append(name)
    return seen


def _cache_file(candidates: list[str], vtk_version: str) -> Path:
    # The linker cache changes whenever a shared library is installed or removed (apt runs ldconfig),
    # which is exactly when an earlier verdict may have become wrong.
    try:
        linker = str(os.stat("/etc/ld.so.cache").st_mtime_ns)
    except OSError:
        linker = ""
    key = json.dumps([vtk_version, sys.executable, candidates, linker,
                      os.environ.get(_CRASH_HOOK, "")])
    digest = hashlib.sha1(key.encode()).hexdigest()[:16]
    return config.cache_dir() / f"render-probe-vtk{vtk_version}-{digest}.json"


def _probe_one(window: str) -> dict:
    env = dict(os.environ)
    env["VTK_DEFAULT_OPENGL_WINDOW"] = window
    env.pop("DISPLAY", None)  # an X server half there (ssh -X) must not change the verdict
    try:
        run = subprocess.run([sys.executable, "-c", _PROBE_SOURCE], env=env, capture_output=True,
                             text=True, timeout=PROBE_TIMEOUT)
    except subprocess.TimeoutExpired:
        return {"ok": False, "window": window, "reason": f"{window}: no frame within {PROBE_TIMEOUT:.0f} s"}
    if run.returncode < 0:
        import signal

        try:
            sig = signal.Signals(-run.returncode).name
        except ValueError:
            sig = f"signal {-run.returncode}"
        return {"ok": False, "window": window,
                "reason": f"{window}: the test render crashed with {sig} (is an OpenGL library missing?)"}
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    if run.returncode != 0 or not lines:
        err = [line for line in run.stderr.strip().splitlines() if line.strip()]
        last = err[-1].strip() if err else f"exit status {run.returncode}"
        return {"ok": False, "window": window, "reason": f"{window}: {last}"}
    out = json.loads(lines[-1])
    if not out.get("ok"):
        out["reason"] = f"{window}: {out.get('reason', 'failed')}"
    return out


def probe_offscreen(force: bool = False) -> ProbeResult:
    """Find a VTK window class that renders off screen here, without risking this process.

    Each candidate (``VTK_DEFAULT_OPENGL_WINDOW`` if set, then ``vtkEGLRenderWindow``, then
    ``vtkOSOpenGLRenderWindow``) renders a 32x32 frame in a child Python process; the first whose
    frame shows the test sphere wins. A child that segfaults, hangs or draws nothing is reported, not
    propagated.

    Parameters
    ----------
    force : bool
        Probe again even if this process or the disk cache already has a verdict.

    Returns
    -------
    ProbeResult
        ``ok`` and ``window`` say what works; ``reason`` says why nothing did.
    """
    global _RESULT
    if _RESULT is not None and not force:
        return _RESULT
    if (config.get("COURSEKIT_3D") or "").lower() == "matplotlib":
        # Not cached: the variable is read on every call, so a notebook can switch it off again.
        return ProbeResult(ok=False, reason="COURSEKIT_3D=matplotlib is set")
    vtk_version = _vtk_version()
    if not vtk_version or importlib.util.find_spec("vtkmodules") is None:
        _RESULT = ProbeResult(ok=False, reason="vtk is not installed (pip install vtk pyvista)")
        return _RESULT
    candidates = _candidates()
    if not candidates:
        _RESULT = ProbeResult(ok=False, vtk_version=vtk_version, reason="COURSEKIT_RENDER_WINDOWS is empty")
        return _RESULT
    path = _cache_file(candidates, vtk_version)
    if not force and path.is_file():
        try:
            data = json.loads(path.read_text())
            data["cached"] = True
            _RESULT = ProbeResult(**data)
            return _RESULT
        except (OSError, ValueError, TypeError):
            pass  # a damaged cache file is simply probed again
    t0 = time.perf_counter()
    reasons = []
    found: dict | None = None
    for window in candidates:
        out = _probe_one(window)
        if out.get("ok"):
            found = out
            break
        reasons.append(out.get("reason", f"{window}: failed"))
    seconds = time.perf_counter() - t0
    if found is not None:
        result = ProbeResult(ok=True, window=found["window"], renderer=found.get("renderer", ""),
                             seconds=seconds, vtk_version=vtk_version, tried=candidates)
    else:
        result = ProbeResult(ok=False, reason="; ".join(reasons), seconds=seconds,
                             vtk_version=vtk_version, tried=candidates)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(asdict(result)))
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home only costs a probe per process
    _RESULT = result
    return result


def available() -> bool:
    """True when 3D figures can be rendered with pyvista/VTK here (probes once; never imports VTK)."""
    return probe_offscreen().ok


def _in_live_jupyterlab() -> bool:
    # jupyter_server sets JPY_SESSION_NAME for kernels it starts for a notebook session; kernels started
    # by nbclient, nbconvert or nbval (no browser attached) do not get it.
    if not os.environ.get("JPY_SESSION_NAME"):
        return False
    shell = sys.modules.get("IPython")
    try:
        ip = shell.get_ipython() if shell is not None else None
    except Exception:
        return False
    return ip is not None and getattr(ip, "kernel", None) is not None


def jupyter_backend() -> str:
    """The pyvista Jupyter backend to use: interactive ``"trame"`` in a live JupyterLab, else ``"static"``.

    ``"static"`` (a PNG) is used in CI (``CI`` set), under pytest and nbval, and in kernels that no
    browser is attached to (nbclient, nbconvert), so that stored notebooks are small and repeatable.
    ``COURSEKIT_JUPYTER_BACKEND`` overrides the choice.

    Returns
    -------
    str
        A name accepted by ``pyvista.set_jupyter_backend``.
    """
    chosen = config.get("COURSEKIT_JUPYTER_BACKEND")
    if chosen:
        return chosen
    if config.in_ci():
        return "static"
    if os.environ.get("PYTEST_CURRENT_TEST"):
        return "static"
    if importlib.util.find_spec("trame") is None:
        return "static"
    return "trame" if _in_live_jupyterlab() else "static"


def _quiet_trame_vtklocal() -> None:
    # trame-vtklocal downloads VTK's WASM bundle from the internet when it starts, and prints a
    # traceback into the cell when it cannot. An existing empty override folder stops the download.
    if importlib.util.find_spec("trame_vtklocal") is None:
        return
    if not config.flag("COURSEKIT_VTKLOCAL"):
        # trame-pyvista loads trame-vtklocal "if available" for every Jupyter view, and even with the
        # override it prints "Using wasm_dir: ..." twice into the student's cell. The course never
        # uses the WASM view, so it is made unavailable to that optional import (COURSEKIT_VTKLOCAL=1
        # keeps it).
        sys.modules.setdefault("trame.widgets.vtklocal", None)
    if os.environ.get("VTK_WASM_DIR_OVERRIDE"):
        return
    folder = config.cache_dir() / "vtk-wasm-empty"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return
    os.environ["VTK_WASM_DIR_OVERRIDE"] = str(folder)


def pyvista():
    """The pyvista module, configured to render off screen -- or None where VTK cannot render here.

    Probes once per process (see :func:`probe_offscreen`), sets ``VTK_DEFAULT_OPENGL_WINDOW`` to the
    window class that worked *before* VTK is imported, turns on ``pyvista.OFF_SCREEN`` and selects the
    Jupyter backend from :func:`jupyter_backend`. Where it returns None, draw with matplotlib and call
    :func:`notice`.

    Returns
    -------
    module or None
    """
    result = probe_offscreen()
    if not result.ok:
        return None
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = result.window
    _quiet_trame_vtklocal()
    import pyvista as pv

    pv.OFF_SCREEN = True
    if importlib.util.find_spec("jupyter_server_proxy") and not os.environ.get("PYVISTA_TRAME_JUPYTER_MODE"):
        # trame serves each interactive view on a port of its own, which the browser cannot reach
        # through an SSH tunnel, a hub or Binder: only the lab's port is forwarded. Route the views
        # through jupyter-server-proxy on the lab's own port instead (/proxy/<port>/; on a hub pyvista
        # puts JUPYTERHUB_SERVICE_PREFIX before it, and PYVISTA_TRAME_SERVER_PROXY_PREFIX sets another).
        pv.global_theme.trame.server_proxy_enabled = True
    backend = jupyter_backend()
    try:
        pv.set_jupyter_backend(backend)
    except Exception:  # e.g. trame missing in a minimal install: a PNG still shows the scene
        pv.set_jupyter_backend("static")
    return pv


def notice(msg: str | None = None) -> None:
    """Print the one-line "drawn with matplotlib" notice, once per process.

    Parameters
    ----------
    msg : str, optional
        The line to print; by default it says why VTK is unavailable and how to find out more.
    """
    global _NOTICED
    if _NOTICED:
        return
    _NOTICED = True
    if msg is None:
        reason = probe_offscreen().reason or "VTK cannot render off screen here"
        msg = (f"Note: 3D views are drawn with matplotlib because VTK cannot render off screen here "
               f"({reason.split('; ')[0]}); `python -m coursekit doctor` tells more.")
    print(" ".join(str(msg).split()), flush=True)


# Widget callbacks can run on another thread than the cell that built a scene. An OpenGL context
# belongs to the thread it is current on: rendering one plotter from two threads (two quick slider
# moves) corrupts it (black frames, "Error setting 'colorTCoord' in shader VAO"). So every render of
# a long-lived off-screen plotter runs on one thread that owns all their contexts (`gl_call`), and
# every change to such a scene holds RENDER_LOCK, so no render sees half-updated points.
RENDER_LOCK = threading.RLock()
_GL_THREAD: dict = {}


def gl_call(fn, *args, **kwargs):
    """Call ``fn(*args, **kwargs)`` on coursekit's OpenGL thread and return its result."""
    from concurrent.futures import ThreadPoolExecutor

    pool = _GL_THREAD.get("pool")
    if pool is None:
        pool = _GL_THREAD.setdefault("pool", ThreadPoolExecutor(max_workers=1, thread_name_prefix="coursekit-gl"))
    if threading.current_thread().name.startswith("coursekit-gl"):
        return fn(*args, **kwargs)
    return pool.submit(fn, *args, **kwargs).result()


def _render_and_grab(plotter):
    plotter.render()
    return plotter.screenshot(return_img=True)


def offscreen_image(plotter):
    """Render a pyvista plotter off screen on the OpenGL thread; the frame as ``(h, w, 3) uint8``."""
    return gl_call(_render_and_grab, plotter)


def show_plotter(plotter, **kwargs):
    """Show a pyvista plotter in a notebook: a PNG where the backend is static, else the interactive view.

    The static picture is coursekit's own PNG of the off-screen frame (small and repeatable, no widget
    state in the stored notebook). trame's toolbar starts folded into one button: open, it covers the
    top of the scene (a character's head, a panel's title). A backend that cannot start here gives
    the still picture and one line saying so.

    Parameters
    ----------
    plotter : pyvista.Plotter
    **kwargs
        Passed to ``plotter.show``.
    """
    from IPython.display import Image

    from .figure import image_png

    # nbconvert sets JPY_SESSION_NAME like a live JupyterLab does; honour pyvista's own variable too
    backend = "static" if os.environ.get("PYVISTA_JUPYTER_BACKEND") == "static" else jupyter_backend()
    if backend == "static":
        return Image(data=image_png(offscreen_image(plotter), compress_level=6), format="png")
    if backend == "trame":
        kwargs["jupyter_kwargs"] = {"collapse_menu": True, **kwargs.get("jupyter_kwargs", {})}
    try:
        return plotter.show(jupyter_backend=backend, **kwargs)
    except Exception as e:  # an interactive backend that cannot start here: a still image instead
        notice(f"Note: the interactive 3D view could not start ({type(e).__name__}); showing a still image.")
        return Image(data=image_png(offscreen_image(plotter), compress_level=6), format="png")
