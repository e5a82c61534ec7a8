"""``python -m coursekit doctor``: can the course run here, and if not, why.

Reports the versions of coursekit, Python and the packages the notebooks use (checked against the
lower bounds coursekit declares), whether JupyterLab has the widgets extension, whether the Jupyter
kernel can import coursekit, whether VTK renders off screen (probed afresh, in a subprocess, so a
missing OpenGL library cannot crash the doctor), and where the real course data is read from, asset
by asset (present and verified, cached, or missing and why).

Exit status 0 when the course can run (3D falling back to matplotlib is a warning, not a failure),
1 with the reasons when it cannot. The real data never decides it: every lesson runs without it,
on coursekit's own stand-ins.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, requires, version
from pathlib import Path

from . import config

__all__ = ["Check", "collect", "main", "summary"]

# Distributions the lessons need, in the order they are reported. Optional ones only cost a feature.
REQUIRED = ("numpy", "scipy", "matplotlib", "pillow", "ipywidgets", "ipykernel", "jupyterlab",
            "jupyterlab_widgets", "nbformat", "nbclient", "pygltflib", "pooch")
OPTIONAL = {
    "pyvista": "3D views fall back to matplotlib",
    "vtk": "3D views fall back to matplotlib",
    "trame": "3D views are static pictures, not interactive",
    "nbval": "needed only for `make test`",
    "pytest": "needed only for `make test`",
    "playwright": "needed only for the browser test",
}
WIDGETS_LABEXTENSION = "@jupyter-widgets/jupyterlab-manager"


@dataclass
class Check:
    """One line of the report.

    Attributes
    ----------
    name : str
        What was checked, e.g. ``"numpy"`` or ``"3D rendering"``.
    status : str
        ``"ok"``, ``"warn"`` (the course runs, with less) or ``"fail"`` (it cannot run).
    detail : str
        The version found, the path used, or the reason and the fix.
    """

    name: str
    status: str
    detail: str


def _version(dist: str) -> str | None:
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def _lower_bounds() -> dict[str, str]:
    """coursekit's own declared requirements (no extras), as {normalized name: specifier}."""
    bounds: dict[str, str] = {}
    try:
        from packaging.requirements import Requirement
    except ImportError:  # packaging comes with pip and jupyter; without it, versions are only listed
        return bounds
    for line in requires("coursekit") or []:
        req = Requirement(line)
        if req.marker is not None and "extra" in str(req.marker):
            continue
        bounds[_norm(req.name)] = str(req.specifier)
    return bounds


def _norm(name: str) -> str:
    return name.lower().replace("-", "_").replace(".", "_")


def _package_checks() -> list[Check]:
    checks = []
    bounds = _lower_bounds()
    try:
        from packaging.specifiers import SpecifierSet
    except ImportError:
        SpecifierSet = None
    for dist in REQUIRED:
        found = _version(dist)
        spec = bounds.get(_norm(dist), "")
        if found is None:
            checks.append(Check(dist, "fail", f"not installed (pip install '{dist}{spec}', or run `make setup`)"))
        elif spec and SpecifierSet is not None and found not in SpecifierSet(spec, prereleases=True):
            checks.append(Check(dist, "fail", f"{found} is too old: coursekit needs {spec} (run `make setup`)"))
        else:
            checks.append(Check(dist, "ok", found))
    for dist, without in OPTIONAL.items():
        found = _version(dist)
        checks.append(Check(dist, "ok", found) if found else Check(dist, "warn", f"not installed: {without}"))
    return checks


def _widgets_extension() -> Check:
    """The JupyterLab side of ipywidgets: without it sliders show as text, not as widgets."""
    if _version("jupyterlab_widgets") is None:
        return Check("widgets extension", "fail",
                     "jupyterlab_widgets is not installed: widgets will not display (pip install jupyterlab_widgets)")
    try:
        from jupyter_core.paths import jupyter_path

        folders = jupyter_path("labextensions")
    except ImportError:
        folders = [os.path.join(sys.prefix, "share", "jupyter", "labextensions")]
    for folder in folders:
        pkg = Path(folder) / WIDGETS_LABEXTENSION / "package.json"
        if pkg.is_file():
            try:
                ext_version = json.loads(pkg.read_text()).get("version", "?")
            except ValueError:
                ext_version = "?"
            return Check("widgets extension", "ok", f"{WIDGETS_LABEXTENSION} {ext_version} in {folder}")
    return Check("widgets extension", "fail",
                 f"{WIDGETS_LABEXTENSION} not found in {', '.join(folders)} (reinstall jupyterlab_widgets)")


def _kernel_check() -> Check:
    """The notebooks run in the 'python3' kernel: it must be a Python that can import coursekit."""
    try:
        from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel
    except ImportError:
        return Check("kernel", "fail", "jupyter_client is not installed (pip install ipykernel)")
    try:
        spec = KernelSpecManager().get_kernel_spec("python3")
    except NoSuchKernel:
        return Check("kernel", "fail", "no 'python3' kernel (python -m ipykernel install --sys-prefix)")
    exe = spec.argv[0] if spec.argv else ""
    if exe in ("python", "python3", "{python}"):  # ipykernel's built-in spec: the current interpreter
        exe = sys.executable
    try:
        run = subprocess.run([exe, "-c", "import coursekit, sys; print(coursekit.__version__, sys.executable)"],
                             capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return Check("kernel", "fail", f"the python3 kernel's interpreter {exe!r} does not start: {exc}")
    if run.returncode != 0:
        return Check("kernel", "fail", f"the python3 kernel ({exe}) cannot import coursekit: "
                                       f"pip install -e . with that interpreter, or run `make setup`")
    return Check("kernel", "ok", f"python3 kernel runs {run.stdout.split()[-1]}")


def _render_check() -> Check:
    from .viz import render

    if (config.get("COURSEKIT_3D") or "").lower() == "matplotlib":
        return Check("3D rendering", "warn", "COURSEKIT_3D=matplotlib: 3D views are drawn with matplotlib")
    result = render.probe_offscreen(force=True)
    if result.ok:
        return Check("3D rendering", "ok", f"VTK {result.vtk_version} renders off screen with {result.window} "
                                           f"({result.renderer}; probe {result.seconds:.1f} s)")
    fix = ("on Debian: apt-get install --no-install-recommends libegl1 libegl-mesa0 libgl1-mesa-dri "
           "libosmesa6")
    return Check("3D rendering", "warn", f"VTK cannot render off screen ({result.reason}); 3D views are drawn "
                                         f"with matplotlib. To fix, {fix}")


# Run in a child process: making an OpenGL context can crash a broken driver, and importing numba
# costs seconds that the doctor's own process need not keep.
_GPU_PROBE = """
import json
from coursekit import gpu
reason = gpu.unavailable_reason()
print(json.dumps({"ok": reason is None, "detail": reason or gpu.context_info().summary()}))
"""
_NUMBA_PROBE = """
import json
from coursekit.skinning import compiled
reason = compiled.unavailable_reason()
print(json.dumps({"ok": reason is None, "detail": reason or "available; kernels cached in " + compiled.kernel_cache_dir()}))
"""


def _probe(name: str, code: str, fix: str) -> Check:
    """A check run by ``code`` in a fresh interpreter, which prints ``{"ok": bool, "detail": str}``."""
    missing = "this fast path is unavailable here (coursekit uses numpy instead)"
    try:
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return Check(name, "warn", f"the probe did not finish ({exc}); {missing}. {fix}")
    try:
        result = json.loads(run.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        said = " ".join(run.stderr.split()[-30:]) or f"exit code {run.returncode}"
        return Check(name, "warn", f"the probe failed ({said}); {missing}. {fix}")
    if result["ok"]:
        return Check(name, "ok", str(result["detail"]))
    return Check(name, "warn", f"{result['detail']}; {missing}. {fix}")


def _gpu_check() -> Check:
    return _probe("GPU (moderngl)", _GPU_PROBE, "On Debian: apt-get install --no-install-recommends libegl1 libgl1 "
                                                "libegl-mesa0 libgl1-mesa-dri")


def _numba_check() -> Check:
    return _probe("compiled (numba)", _NUMBA_PROBE, "pip install numba, or run `make setup`")


def _data_check() -> Check:
    """Where the real course data is read from (the folder, the cache); per asset: :func:`_asset_checks`."""
    folder = config.path("COURSEKIT_DATA_DIR")
    cache = config.cache_dir()
    if folder is not None and not folder.is_dir():
        return Check("data", "warn", f"COURSEKIT_DATA_DIR={folder} does not exist (fix the path or unset it); "
                                     f"real assets are read from the cache {cache} where downloaded")
    local = config.data_dir()
    if local is None:
        return Check("data", "ok", f"no data folder (COURSEKIT_DATA_DIR is not set and {config.CHECKOUT_DATA} does not "
                                   f"exist): real assets are read from the cache {cache} where downloaded; every "
                                   "lesson runs without them (coursekit's own stand-ins)")
    if folder is not None:
        where = f"the data folder COURSEKIT_DATA_DIR={local}"
    else:
        where = f"the data folder {local} (shared/data beside the checkout)"
    return Check("data", "ok", f"real assets are read from {where}, else from the cache {cache}; "
                               "every lesson runs without them (coursekit's own stand-ins)")


_ASSET_STATES = {
    "verified": ("ok", "present and verified"),
    "cached": ("ok", "cached and verified"),
    "mismatch": ("warn", "present but not verified"),
    "missing": ("warn", "missing"),
}


def _asset_checks() -> list[Check]:
    """One line per real asset: present and verified, cached, or missing and why (the lessons use a stand-in)."""
    from .data.cli import asset_status

    checks = []
    for a in asset_status():
        status, label = _ASSET_STATES[a.state]
        tail = "" if status == "ok" else "; the lessons use coursekit's own stand-in (python -m coursekit data fetch)"
        checks.append(Check(f"data: {a.asset}", status, f"{label}: {a.detail}{tail}"))
    return checks


def _browser_check() -> Check:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe:
        return Check("chromium", "ok", f"{exe} (for the browser test)")
    return Check("chromium", "warn", "not found: the browser test is skipped (apt-get install chromium)")


def collect() -> list[Check]:
    """Run every check and return them in report order."""
    from . import __version__

    checks = [
        Check("coursekit", "ok", f"{__version__} at {Path(__file__).resolve().parent}"),
        Check("python", "ok" if sys.version_info >= (3, 10) else "fail",
              f"{platform.python_version()} ({sys.executable})"
              + ("" if sys.version_info >= (3, 10) else ": coursekit needs Python 3.10 or newer")),
    ]
    checks += _package_checks()
    checks.append(_widgets_extension())
    checks.append(_kernel_check())
    checks.append(_render_check())
    checks.append(_gpu_check())
    checks.append(_numba_check())
    checks.append(_data_check())
    checks += _asset_checks()
    checks.append(_browser_check())
    return checks


# how long the render probe took: it differs on every run, and the start page stores its table
_PROBE_TIME = re.compile(r"; probe \d+(?:\.\d+)? s")


def summary(checks: list[Check] | None = None) -> list[Check]:
    """The checks folded into a short table, as the start page shows them.

    The installed packages make one row and the real assets one row ("13 of 13 assets here", naming
    the missing ones); every package that is not ``ok`` keeps a row of its own, and so does an asset
    that is there but not verified, and every other check. Timings
    are left out, so that the same machine gives the same rows.

    Parameters
    ----------
    checks : list of Check, optional
        The result of :func:`collect` (run afresh when not given).

    Returns
    -------
    list of Check
        In report order: coursekit, python, the packages, the other checks, the assets.
    """
    checks = collect() if checks is None else checks
    packages = [c for c in checks if c.name in REQUIRED or c.name in OPTIONAL]
    assets = [c for c in checks if c.name.startswith("data: ")]
    rest = [c for c in checks if c not in packages and c not in assets]
    present = [c for c in packages if c.status == "ok"]
    folded = [Check("packages", "ok", f"{len(present)} of {len(packages)} installed: "
                    + ", ".join(f"{c.name} {c.detail}" for c in present))] if present else []
    folded += [c for c in packages if c.status != "ok"]
    here = sum(c.status == "ok" for c in assets)
    # a missing asset is one name in the data row (it has one fix for all: data fetch); an asset
    # that is there but fails its checksum keeps a row of its own
    missing = [c.name.removeprefix("data: ") for c in assets if c.status != "ok" and c.detail.startswith("missing")]
    data = [c for c in assets if c.status != "ok" and not c.detail.startswith("missing")]
    if assets:
        data.append(Check("real course data", "ok" if here == len(assets) else "warn",
                          f"{here} of {len(assets)} assets here" + ("" if here == len(assets) else
                          (f"; missing: {', '.join(missing)}" if missing else "")
                          + "; the lessons use coursekit's own stand-ins for the rest (python -m coursekit data fetch)")))
    rows = rest[:2] + folded + rest[2:] + data
    return [Check(c.name, c.status, _PROBE_TIME.sub("", c.detail)) for c in rows]


def main(argv: list[str] | None = None) -> int:
    """Print the report; return 0 when the course can run, 1 when it cannot."""
    parser = argparse.ArgumentParser(prog="python -m coursekit doctor",
                                     description="Check that the course can run here, and say why not.")
    parser.add_argument("--json", action="store_true", help="print the checks as JSON")
    args = parser.parse_args(argv)
    checks = collect()
    failures = [c for c in checks if c.status == "fail"]
    if args.json:
        print(json.dumps({"ok": not failures, "checks": [asdict(c) for c in checks]}, indent=2))
    else:
        width = max(len(c.name) for c in checks)
        for c in checks:
            print(f"{c.status.upper():<5} {c.name:<{width}}  {c.detail}")
        if failures:
            print("The course cannot run here: " + "; ".join(f"{c.name}: {c.detail}" for c in failures))
        else:
            warned = [c.name for c in checks if c.status == "warn" and not c.name.startswith("data: ")]
            assets = [c for c in checks if c.name.startswith("data: ")]
            here = sum(c.status == "ok" for c in assets)
            print(f"Real course data: {here} of {len(assets)} assets here"
                  + ("." if here == len(assets) else "; the lessons use coursekit's own stand-ins for the rest "
                                                     "(get them once: python -m coursekit data fetch)."))
            print("The course can run here." + (f" (warnings: {', '.join(warned)})" if warned else ""))
    return 1 if failures else 0
