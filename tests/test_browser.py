"""A student's session, in a real browser: JupyterLab in headless chromium runs a notebook, a slider
moves, the figure changes.

The test starts its own JupyterLab on a free loopback port, with a token and its own config, runtime
and settings folders, on a copy of the notebooks (so that nothing it runs is saved into the repo), and
drives Debian's /usr/bin/chromium through the ``playwright`` package. It never downloads a browser
(no ``playwright install``). Skipped, with the reason, where chromium or playwright is missing.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

import nbformat
import pytest
from chromium import IS_ROOT, launched, skip_reason

pytestmark = pytest.mark.browser

REPO = Path(__file__).resolve().parents[1]
CHAPTER_04 = REPO / "notebooks" / "04_bind_pose.ipynb"

# Lab settings for the test: no news pop-up over the toolbar, and no autosave of what the test runs.
OVERRIDES = {
    "@jupyterlab/apputils-extension:notification": {"fetchNews": "false", "checkForUpdates": False},
    "@jupyterlab/docmanager-extension:plugin": {"autosave": False},
    # Render every cell (no virtual scrolling), so that off-screen cells can be clicked and checked.
    "@jupyterlab/notebook-extension:tracker": {"windowingMode": "none"},
}
IDLE = ".jp-Notebook-ExecutionIndicator[data-status='idle']"
SLIDER = ".widget-slider .noUi-handle"


if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lab:
    """A JupyterLab server of our own, reachable at ``self.url`` with ``self.token``; ``extra_env`` for its kernels."""

    def __init__(self, root: Path, home: Path, extra_env: dict[str, str] | None = None):
        self.root = root
        self.token = secrets.token_hex(16)
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        settings = home / "lab-settings"
        settings.mkdir(parents=True)
        (settings / "overrides.json").write_text(json.dumps(OVERRIDES))
        env = dict(os.environ)
        # Behave like `make lab`, not like CI: the kernels pick their own pyvista backend.
        for name in ("COURSEKIT_JUPYTER_BACKEND", "PYVISTA_JUPYTER_BACKEND", "CI", "PYTEST_CURRENT_TEST"):
            env.pop(name, None)
        env.update(JUPYTER_CONFIG_DIR=str(home / "config"), JUPYTER_RUNTIME_DIR=str(home / "runtime"),
                   JUPYTER_PLATFORM_DIRS="1")
        env.update(extra_env or {})
        cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1",
               f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0",
               f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={root}",
               f"--LabApp.app_settings_dir={settings}", "--LabApp.news_url=", "--ServerApp.open_browser=False"]
        if IS_ROOT:
            cmd.append("--allow-root")
        self.log = open(home / "lab.log", "w")
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     cwd=root, start_new_session=True)
        self.home = home
        self._wait_up()

    def api(self, path: str, method: str = "GET"):
        req = urllib.request.Request(f"{self.url}{path}", method=method,
                                     headers={"Authorization": f"token {self.token}"})
        with urllib.request.urlopen(req, timeout=30) as resp:
            body = resp.read()
        return json.loads(body) if body else None

    def _wait_up(self):
        for _ in range(600):  # up to a minute on a busy 2-core machine
            if self.proc.poll() is not None:
                raise RuntimeError(f"JupyterLab exited ({self.proc.returncode}): {self.read_log()}")
            try:
                self.api("/api/status")
                return
            except (urllib.error.URLError, ConnectionError, OSError):
                time.sleep(0.1)
        raise RuntimeError(f"JupyterLab did not answer on {self.url}: {self.read_log()}")

    def read_log(self) -> str:
        self.log.flush()
        return (self.home / "lab.log").read_text()[-3000:]

    def delete_sessions(self):
        # Kernels outlive a closed page: end them so that the next test starts clean.
        for session in self.api("/api/sessions") or []:
            self.api(f"/api/sessions/{session['id']}", method="DELETE")

    def stop(self):
        try:
            self.delete_sessions()
        except (urllib.error.URLError, OSError):
            pass
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    """A copy of the course's notebooks, plus a small notebook of the test's own."""
    root = tmp_path_factory.mktemp("lab-root")
    for folder in ("notebooks", "exercises"):
        if (REPO / folder).is_dir():
            shutil.copytree(REPO / folder, root / folder,
                            ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [
        nbformat.v4.new_markdown_cell("A slider redraws a matplotlib figure."),
        nbformat.v4.new_code_cell(
            "import ipywidgets as widgets\n"
            "import matplotlib.pyplot as plt\n"
            "import numpy as np\n"
            "import coursekit as ck"),
        nbformat.v4.new_code_cell(
            "x = np.linspace(0, 2 * np.pi, 200)\n"
            "def draw(freq):\n"
            "    fig, ax = plt.subplots(figsize=(3, 2))\n"
            "    ax.plot(x, np.sin(freq * x))\n"
            "    ax.set_title(f'freq = {freq:.1f}')\n"
            "    plt.show()\n"
            "slider = widgets.FloatSlider(value=1.0, min=0.5, max=5.0, step=0.5, description='freq')\n"
            "out = widgets.interactive_output(draw, {'freq': slider})\n"
            "widgets.VBox([slider, out])"),
    ]
    (root / "scratch").mkdir()
    nbformat.write(nb, root / "scratch" / "slider.ipynb")
    view = nbformat.v4.new_notebook()
    view.metadata["kernelspec"] = nb.metadata["kernelspec"]
    view.cells = [
        nbformat.v4.new_code_cell("from coursekit.viz import render\npv = render.pyvista()\nprint(render.jupyter_backend())"),
        nbformat.v4.new_code_cell("plotter = pv.Plotter(window_size=(300, 300))\n"
                                  "plotter.add_mesh(pv.Sphere(), color='orange')\nplotter.show()"),
    ]
    nbformat.write(view, root / "scratch" / "trame_view.ipynb")
    app = nbformat.v4.new_notebook()
    app.metadata["kernelspec"] = nb.metadata["kernelspec"]
    app.cells = [nbformat.v4.new_code_cell("import coursekit as ck\nck.viz.widgets.ch04.bind_pose_app()")]
    nbformat.write(app, root / "scratch" / "app_layout.ipynb")
    return root


@pytest.fixture(scope="module")
def lab(workspace, tmp_path_factory):
    server = Lab(workspace, tmp_path_factory.mktemp("lab-home"))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser():
    with launched() as b:
        yield b


@pytest.fixture
def page(browser, lab):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.set_default_timeout(float(os.environ.get("COURSEKIT_BROWSER_TIMEOUT_MS", 120_000)))
    yield page
    context.close()
    lab.delete_sessions()


@contextlib.contextmanager
def _screenshot_on_failure(page, lab, tmp_path):
    """Keep a screenshot and the server log of a failure: a browser test is hard to debug without."""
    try:
        yield
    except BaseException:
        shot = Path(tempfile.gettempdir()) / "coursekit-browser" / f"{tmp_path.name}.png"
        shot.parent.mkdir(exist_ok=True)
        try:
            page.screenshot(path=str(shot))
        except Exception:
            pass
        print(f"screenshot at the failure: {shot}\ndialogs: {_dialog_texts(page)}\n"
              f"JupyterLab log (end):\n{lab.read_log()}")
        raise


PROMPTS = ".jp-Notebook .jp-CodeCell .jp-InputPrompt"
ALL_RUN = f"""() => [...document.querySelectorAll('{PROMPTS}')].every(p => /\\[\\d+\\]/.test(p.textContent))"""
NONE_RUN = f"""() => [...document.querySelectorAll('{PROMPTS}')].every(p => !/\\[(\\d+|\\*)\\]/.test(p.textContent))"""
ANY_STARTED = f"""() => [...document.querySelectorAll('{PROMPTS}')].some(p => /\\[(\\d+|\\*)\\]/.test(p.textContent))"""


DIALOG = ".jp-Dialog"
# Dialogs that say the kernel is gone: dismissing them would hide the very failure the test is for.
FATAL_DIALOGS = ("died", "Kernel Restarting", "Dead Kernel")


def _dialog_texts(page) -> list[str]:
    try:
        dialogs = page.locator(DIALOG)
        return [" ".join(dialogs.nth(i).inner_text(timeout=2_000).split()) for i in range(dialogs.count())]
    except Exception:  # the page itself is gone: there is nothing more to say
        return []


def _dismiss_dialogs(page) -> None:
    """Close a modal dialog that JupyterLab put over the notebook, saying which one in the test's output.

    On a loaded machine JupyterLab can open one by itself (a server connection it thought lost, a
    kernel choice it could not make yet); it blocks every click until closed, as it would for a student.
    A dialog about a dead kernel is a failure, not a nuisance.
    """
    for _ in range(3):
        texts = _dialog_texts(page)
        if not texts:
            return
        print(f"JupyterLab opened a dialog: {texts}")
        fatal = [t for t in texts if any(word in t for word in FATAL_DIALOGS)]
        assert not fatal, f"the kernel died: {fatal}"
        accept = page.locator(f"{DIALOG} .jp-Dialog-button.jp-mod-accept")
        if accept.count():
            accept.first.click()
        else:
            page.keyboard.press("Escape")
        page.wait_for_timeout(500)
    raise AssertionError(f"a dialog stays open over the notebook: {_dialog_texts(page)}")


def _menu(page, menu: str, item: str) -> None:
    _dismiss_dialogs(page)
    page.locator(".lm-MenuBar-itemLabel", has_text=menu).first.click()
    page.locator(".lm-Menu-item:not(.lm-mod-disabled) .lm-Menu-itemLabel", has_text=item).first.click()


def _run_all(page) -> None:
    """Clear the stored outputs, run every cell, wait until the kernel is idle with every cell run."""
    page.wait_for_selector(".jp-Notebook .jp-Cell", state="visible")
    page.wait_for_selector(IDLE, state="attached")
    for _attempt in range(5):
        # The first menu command after opening can do nothing until a cell has had focus: give the
        # first cell focus, clear the stored outputs (their prompts would look like a finished
        # run), run all, and try again if no cell started.
        first = page.locator(".jp-Notebook .jp-Cell").first
        _dismiss_dialogs(page)
        try:
            first.scroll_into_view_if_needed(timeout=20_000)
            first.click(timeout=20_000)
        except Exception:  # a dialog came up in between, or the notebook re-rendered the cell: try again
            continue
        _menu(page, "Edit", "Clear Outputs of All Cells")
        try:
            page.wait_for_function(NONE_RUN, polling=250, timeout=10_000)
        except Exception:  # playwright's TimeoutError: the outputs are still there, try again
            continue
        _menu(page, "Run", "Run All Cells")
        try:
            page.wait_for_function(ANY_STARTED, polling=250, timeout=10_000)
        except Exception:
            continue
        page.wait_for_function(ALL_RUN, polling=250)
        page.wait_for_selector(IDLE, state="attached")
        return
    raise AssertionError("Clear Outputs / Run All Cells did not take effect in 5 attempts")


def _errors_in_outputs(page) -> list[str]:
    errors = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr'], "
                          ".jp-RenderedText[data-mime-type='application/vnd.jupyter.error']")
    texts = [errors.nth(i).inner_text() for i in range(errors.count())]
    return [t for t in texts if "Traceback" in t or "Error" in t]


def _figure_bytes(cell) -> bytes:
    """The figure next to the slider: the PNG of its <img>, else a screenshot of its canvas or iframe.

    Never a screenshot of the whole output area: the slider itself is in it and moves.
    """
    drawn = cell.locator(".jp-OutputArea-output .ck-view canvas")  # a figure the page draws (App.show_live)
    if drawn.count():
        return drawn.last.evaluate("c => c.toDataURL('image/png')").encode()
    images = cell.locator(".jp-OutputArea-output img")
    if images.count():
        src = images.last.get_attribute("src") or ""
        return src.encode() if src.startswith("data:") else images.last.screenshot()
    views = cell.locator(".jp-OutputArea-output canvas, .jp-OutputArea-output iframe")
    if views.count():
        return views.last.screenshot()
    raise AssertionError("no figure (img, canvas or iframe) in the cell of the slider")


def _move_slider_and_check_figure(page, path: str) -> None:
    handle = page.locator(SLIDER).first
    handle.wait_for(state="visible")
    cell = page.locator(".jp-Notebook .jp-Cell", has=handle)
    cell.scroll_into_view_if_needed()
    page.wait_for_timeout(500)  # let the first draw land before taking the "before" picture
    before = _figure_bytes(cell)
    _dismiss_dialogs(page)
    handle.click()
    for _ in range(3):
        handle.press("ArrowRight")
    for _ in range(120):  # the kernel redraws: poll for the new figure, up to a minute
        page.wait_for_timeout(500)
        page.wait_for_selector(IDLE, state="attached")
        after = _figure_bytes(cell)
        if after != before:
            break
    assert after != before, f"{path}: moving the slider did not change the figure"
    assert not _errors_in_outputs(page), f"{path}: errors after moving the slider: {_errors_in_outputs(page)}"


def _open(page, lab, path: str) -> None:
    # ?reset: start from an empty workspace, not with the tabs that an earlier test left open
    page.goto(f"{lab.url}/lab/tree/{path}?reset&token={lab.token}")
    page.wait_for_selector(".jp-Notebook", state="visible")


def test_lab_page_is_served_with_the_token(lab):
    req = urllib.request.Request(f"{lab.url}/lab?token={lab.token}")
    with urllib.request.urlopen(req, timeout=30) as resp:
        html = resp.read().decode()
    assert resp.status == 200 and "JupyterLab" in html
    # the overrides are applied as the schema's defaults: no news, no update check
    schema = lab.api("/lab/api/settings/@jupyterlab/apputils-extension:notification")["schema"]
    assert schema["properties"]["fetchNews"]["default"] == "false"
    assert schema["properties"]["checkForUpdates"]["default"] is False


def test_slider_redraws_a_matplotlib_figure(page, lab, tmp_path):
    with _screenshot_on_failure(page, lab, tmp_path):
        _open(page, lab, "scratch/slider.ipynb")
        _run_all(page)
        assert not _errors_in_outputs(page), _errors_in_outputs(page)
        _move_slider_and_check_figure(page, "scratch/slider.ipynb")
        assert lab.api("/api/sessions"), "the notebook's kernel should be running"


@pytest.mark.skipif(not CHAPTER_04.is_file(), reason="notebooks/04_bind_pose.ipynb does not exist yet")
def test_chapter_04_runs_and_its_slider_moves_the_figure(page, lab, tmp_path):
    path = "notebooks/04_bind_pose.ipynb"
    with _screenshot_on_failure(page, lab, tmp_path):
        _open(page, lab, path)
        _run_all(page)
        assert not _errors_in_outputs(page), f"{path}: {_errors_in_outputs(page)}"
        _move_slider_and_check_figure(page, path)


def test_live_lab_gets_an_interactive_trame_view_without_noise(page, lab, tmp_path):
    from coursekit.viz import render

    if not render.available():
        pytest.skip(f"VTK cannot render off screen here: {render.probe_offscreen().reason}")
    path = "scratch/trame_view.ipynb"
    # Only the lab's own port is open, as through an SSH tunnel or a hub: a request to any other port
    # (trame's own server) is refused, so the view must come through the lab (jupyter-server-proxy).
    blocked: list[str] = []

    def only_the_labs_port(route):
        from urllib.parse import urlsplit

        url = urlsplit(route.request.url)
        if url.scheme in ("http", "https", "ws", "wss") and url.port != lab.port:
            blocked.append(route.request.url)
            route.abort()
        else:
            route.continue_()

    page.context.route("**/*", only_the_labs_port)
    with _screenshot_on_failure(page, lab, tmp_path):
        _open(page, lab, path)
        _run_all(page)
        cells = page.locator(".jp-Notebook .jp-CodeCell")
        assert cells.nth(0).locator(".jp-OutputArea-output").inner_text().strip() == "trame"
        view = cells.nth(1)
        assert view.locator(".jp-OutputArea-output").inner_text().strip() == "", \
            "the 3D cell should show the view only (no 'Using wasm_dir', no traceback)"
        src = view.locator("iframe").first.get_attribute("src") or ""
        assert src.startswith("/proxy/"), f"the view should load through the lab's port, not {src!r}"
        frame = view.frame_locator("iframe").first
        frame.locator("canvas").first.wait_for(state="visible")
        assert not _errors_in_outputs(page)
        assert not blocked, f"the page asked for ports other than the lab's: {blocked[:3]}"


# The figure's box, its natural CSS size (PNG pixels over the device-pixel ratio it was drawn for,
# which the app writes as the width) and the slider's box, in viewport coordinates.
_BOXES = """() => {
  const img = [...document.querySelectorAll('.jp-OutputArea-output .ck-view canvas, .jp-OutputArea-output img')].pop();
  const slider = document.querySelector('.widget-slider');
  const box = e => { const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; };
  const natural = img.tagName === 'CANVAS' ? [img.width, img.height] : [img.naturalWidth, img.naturalHeight];
  return {img: box(img), slider: box(slider), natural,
          css: img.style.width, window: [window.innerWidth, window.innerHeight]};
}"""


def test_an_app_fits_a_1280_by_800_window_at_natural_size_or_smaller(browser, lab, tmp_path):
    context = browser.new_context(viewport={"width": 1280, "height": 800}, device_scale_factor=2)
    page = context.new_page()
    page.set_default_timeout(float(os.environ.get("COURSEKIT_BROWSER_TIMEOUT_MS", 120_000)))
    try:
        with _screenshot_on_failure(page, lab, tmp_path):
            _open(page, lab, "scratch/app_layout.ipynb")
            _run_all(page)
            assert not _errors_in_outputs(page), _errors_in_outputs(page)
            page.locator(".jp-OutputArea-output .ck-view canvas, .jp-OutputArea-output img").last.wait_for(state="visible")
            page.locator(".jp-Notebook .jp-CodeCell").first.scroll_into_view_if_needed()
            page.wait_for_timeout(500)
            b = page.evaluate(_BOXES)
            width, height = b["window"]
            drawn = b["img"][2] - b["img"][0]
            natural = float(b["css"].removesuffix("px"))
            # drawn at 2x, shown at half: never stretched beyond the PNG's natural CSS size
            assert b["natural"][0] == 2 * natural, b
            assert 0 < drawn <= natural + 0.5, f"the figure is shown {drawn} px wide, its natural width is {natural}"
            for name in ("slider", "img"):
                left, top, right, bottom = b[name]
                assert left >= 0 and top >= 0 and right <= width and bottom <= height, \
                    f"the {name} is not inside the {width}x{height} window: {b}"
    finally:
        context.close()
        lab.delete_sessions()


# ------------------------------------------------------------------- every lesson, no data, no network


def _refuse_other_ports(context, port: int) -> list[str]:
    """Refuse every request of ``context`` to a port other than ``port``; returns the refused URLs (filled later)."""
    from urllib.parse import urlsplit

    refused: list[str] = []

    def route(r):
        url = urlsplit(r.request.url)
        if url.scheme in ("http", "https", "ws", "wss") and url.port != port:
            refused.append(r.request.url)
            r.abort()
        else:
            r.continue_()

    context.route("**/*", route)
    return refused


# Every output area with an error, a traceback or anything written to stderr (warnings and
# download progress included), with its cell's position.
_ANY_ERROR_OUTPUT = """() => [...document.querySelectorAll('.jp-Notebook .jp-CodeCell')].flatMap((cell, i) =>
  [...cell.querySelectorAll(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr'], "
                          + ".jp-RenderedText[data-mime-type='application/vnd.jupyter.error']")]
    .map(o => `cell ${i}: ${o.innerText.slice(0, 300)}`))"""

_BROKEN_IMAGES = """() => [...document.querySelectorAll('.jp-OutputArea-output img')]
  .filter(img => img.complete && img.naturalWidth === 0 && img.style.display !== 'none').length"""


@pytest.mark.slow
@pytest.mark.skipif(not CHAPTER_04.is_file(), reason="the lessons do not exist yet")
def test_every_lesson_runs_in_the_lab_with_no_data_and_no_network(browser, tmp_path_factory, tmp_path):
    """Each lesson, run in JupyterLab with an empty data folder, an empty cache, a data mirror that
    refuses connections, and a page that may reach only the lab's port: no error, no traceback, nothing
    on stderr (no warning, no download line), no broken image."""
    root = tmp_path_factory.mktemp("offline-root")
    shutil.copytree(REPO / "notebooks", root / "notebooks", ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    home = tmp_path_factory.mktemp("offline-home")
    (home / "no-data").mkdir()
    env = {"COURSEKIT_DATA_DIR": str(home / "no-data"), "COURSEKIT_CACHE_DIR": str(home / "cache"),
           "COURSEKIT_DATA_URL": "http://127.0.0.1:9/"}  # the discard port: refused at once
    lab = Lab(root, home, extra_env=env)
    problems: dict[str, list[str]] = {}
    try:
        for path in sorted((root / "notebooks").glob("*.ipynb")):
            name = f"notebooks/{path.name}"
            context = browser.new_context(viewport={"width": 1400, "height": 1000})
            refused = _refuse_other_ports(context, lab.port)
            page = context.new_page()
            page.set_default_timeout(float(os.environ.get("COURSEKIT_BROWSER_TIMEOUT_MS", 300_000)))
            try:
                with _screenshot_on_failure(page, lab, tmp_path):
                    _open(page, lab, name)
                    _run_all(page)
                    found = page.evaluate(_ANY_ERROR_OUTPUT)
                    if page.evaluate(_BROKEN_IMAGES):
                        found.append(f"{page.evaluate(_BROKEN_IMAGES)} broken image(s)")
                    found += [f"asked for another port: {u}" for u in refused[:3]]
                    if found:
                        problems[name] = found
            finally:
                context.close()
                lab.delete_sessions()
    finally:
        lab.stop()
    assert not problems, "\n".join(f"{k}:\n  " + "\n  ".join(v) for k, v in problems.items())
