"""Widget latency in a real browser: slider step to new image (p50/p95) and Play frames per second.

For every chapter app, the benchmark writes a one-cell notebook that shows the app, opens it in its
own JupyterLab (the browser test's :class:`Lab`: a free loopback port, a token, its own folders) in
headless chromium (Debian's /usr/bin/chromium through playwright; no browser is downloaded), runs it,
and then, with a 1280 x 800 viewport:

- **step**: focuses the app's first slider and presses the right arrow ``--steps`` times, one step
  after the figure of the last one arrived; the latency of a step is from the key event (a capture
  listener in the page) to the moment the new frame is in the page (a ``MutationObserver``), both on
  the page's ``performance.now()`` clock, so the whole path counts: the widget message to the kernel,
  the draw, the frame (a PNG or the state) back, the swap or the page's draw;
- **play**: presses the app's Play button for ``--play-seconds`` and counts the new frames.

A frame is "new" when the figure's ``<img>`` changes its ``src`` (the kernel's PNG) or, for a view the
page draws itself (a canvas or WebGL, see :func:`coursekit.viz.widgets.base.page_rendering`), when
its ``data-ck-frame`` counter moves on. ``--renderers page,png`` (the default) measures every app
both ways, each in a lab of its own whose kernels get ``COURSEKIT_WIDGET_RENDERER``, and prints the
ratios of the second against the first, measured in the same run.

Targets (issue 15): p95 <= 150 ms, Play >= 15 frames a second on a 2-core machine. The machine's load
matters (other processes share the cores): the table's header prints ``os.getloadavg()``.

Usage: ``python benchmarks/widgets.py [--steps 20] [--play-seconds 5] [--only ch04,ch06]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import nbformat
import numpy as np

REPO = Path(__file__).resolve().parents[1]

#: The app each row measures: a name and the cell's expression.
APPS = {
    "ch01 sprite": "ck.viz.widgets.ch01.sprite_player()",
    "ch02 puppet": "ck.viz.widgets.ch02.puppet_app()",
    "ch02 gbot": "ck.viz.widgets.ch02.gbot_app()",
    "ch02b gimbal": "ck.viz.widgets.ch02b.gimbal_app()",
    "ch03 combine": "ck.viz.widgets.ch03.combine_app()",
    "ch04 bind pose": "ck.viz.widgets.ch04.bind_pose_app()",
    "ch05 rigid": "ck.viz.widgets.ch05.rigid_skinning_app()",
    "ch06 weighted": "ck.viz.widgets.ch06.weighted_skinning_app()",
    "ch07 ik": "ck.viz.widgets.ch07.ik_app()",
    "ch07 path": "ck.viz.widgets.ch07.path_app()",
    "ch07 tube": "ck.viz.widgets.ch07.tube_app()",
    "ch09 candy": "ck.viz.widgets.ch09.candy_wrapper_app()",
}

# What shows an app's figure: a page-rendered view (a canvas or WebGL: its ``data-ck-frame`` counts the
# frames it has drawn) or an ``<img>`` whose ``src`` changes with each PNG.
_FIGURE = ".jp-OutputArea-output .ck-view, .jp-OutputArea-output img"

# Records key presses and new frames on the page's clock; returns which kind of figure it watches.
_WATCH = """() => {
  const out = document.querySelector('.jp-OutputArea-output .ck-view')
           || document.querySelector('.jp-OutputArea-output img');
  if (out === null) return null;
  window.__ck = {keys: [], swaps: []};
  document.addEventListener('keydown', () => window.__ck.keys.push(performance.now()), true);
  const page = out.classList.contains('ck-view');
  new MutationObserver(() => window.__ck.swaps.push(performance.now()))
    .observe(out, {attributes: true, attributeFilter: [page ? 'data-ck-frame' : 'src']});
  return page ? 'page' : 'png';
}"""


def _notebook(root: Path, name: str, expression: str) -> str:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(f"import coursekit as ck\n{expression}")]
    path = root / f"{name.replace(' ', '_')}.ipynb"
    nbformat.write(nb, path)
    return path.name


def _measure(page, steps: int, play_seconds: float, traffic: dict | None = None) -> dict:
    """Steps and Play of the app on ``page``; with ``traffic`` (:func:`_watch_traffic`), Play's diagnosis too."""
    row: dict = {"steps": [], "fps": None, "mode": page.evaluate(_WATCH)}
    if row["mode"] is None:
        return row
    handle = page.locator(".widget-slider .noUi-handle").first
    if handle.count():
        handle.scroll_into_view_if_needed()
        handle.focus()
        for k in range(steps):
            swaps = page.evaluate("window.__ck.swaps.length")
            handle.press("ArrowLeft" if (k // 5) % 2 else "ArrowRight")  # back and forth within the range
            try:
                page.wait_for_function(f"window.__ck.swaps.length > {swaps}", polling="raf", timeout=20_000)
            except Exception:  # playwright's TimeoutError: the slider was at its end, or the draw failed
                continue
            key = page.evaluate("window.__ck.keys[window.__ck.keys.length - 1]")
            swap = page.evaluate(f"window.__ck.swaps[{swaps}]")
            row["steps"].append(swap - key)
    play = page.locator(".widget-play button").first
    if play.count():
        cdp = page.context.new_cdp_session(page) if traffic is not None else None
        if cdp is not None:
            cdp.send("Performance.enable")
            metrics0 = _metrics(cdp)
            traffic.update(sent=0, received=0, received_bytes=0)
        before = page.evaluate("window.__ck.swaps.length")
        t0 = page.evaluate("performance.now()")
        play.click()
        page.wait_for_timeout(int(1000 * play_seconds))
        n, t1 = page.evaluate("[window.__ck.swaps.length, performance.now()]")
        page.locator(".widget-play button").nth(1).click()  # pause (the buttons are play, pause, stop)
        seconds = (t1 - t0) / 1000
        row["fps"] = (n - before) / seconds
        if cdp is not None and traffic is not None:
            metrics1 = _metrics(cdp)
            busy = {k: (metrics1[k] - metrics0[k]) / seconds for k in _BUSY}
            row["diagnosis"] = {"messages sent/s": traffic["sent"] / seconds,
                                "messages received/s": traffic["received"] / seconds,
                                "KB received/s": traffic["received_bytes"] / 1024 / seconds,
                                **{f"{k} s/s": v for k, v in busy.items()}}
    return row


# The page's main thread, in seconds of each per second of Play (Chrome DevTools Performance.getMetrics)
_BUSY = ("TaskDuration", "ScriptDuration", "LayoutDuration", "RecalcStyleDuration")


def _metrics(cdp) -> dict:
    return {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}


def _watch_traffic(page) -> dict:
    """Counts of ``page``'s websocket frames (``--diagnose``), kept up to date in the dict returned."""
    traffic = {"sent": 0, "received": 0, "received_bytes": 0}

    def on_socket(ws):
        def sent(_payload):
            traffic["sent"] += 1

        def received(payload):
            traffic["received"] += 1
            traffic["received_bytes"] += len(payload)

        ws.on("framesent", sent)
        ws.on("framereceived", received)

    page.on("websocket", on_socket)
    return traffic


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--play-seconds", type=float, default=5.0)
    parser.add_argument("--only", default="", help="comma-separated name prefixes, e.g. ch04,ch06")
    parser.add_argument("--renderers", default="page,png",
                        help="COURSEKIT_WIDGET_RENDERER values to measure, in one run each (ratios against the first)")
    parser.add_argument("--diagnose", action="store_true",
                        help="also print, for Play, the websocket messages and the page's busy time per second")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO / "tests"))
    try:
        import test_browser as tb  # the browser test's JupyterLab and chromium settings
    except BaseException as exc:  # the test module skips itself where chromium or playwright is missing
        print(f"widgets benchmark skipped: {exc}")
        return 0

    wanted = [w.strip() for w in args.only.split(",") if w.strip()]
    apps = {k: v for k, v in APPS.items() if not wanted or any(k.startswith(w) for w in wanted)}
    renderers = [r.strip() for r in args.renderers.split(",") if r.strip()]
    table: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "root"
        root.mkdir()
        paths = {name: _notebook(root, name, expr) for name, expr in apps.items()}
        with tb.launched() as browser:
            for renderer in renderers:
                print(f"\nCOURSEKIT_WIDGET_RENDERER={renderer}")
                print(f"{'widget':<16} {'steps':>5} {'p50 ms':>8} {'p95 ms':>8} {'play fps':>9}  figure")
                lab = tb.Lab(root, Path(tmp) / f"home-{renderer}", extra_env={"COURSEKIT_WIDGET_RENDERER": renderer})
                try:
                    for name, path in paths.items():
                        table.setdefault(name, {})[renderer] = row = _run_app(tb, browser, lab, path, args)
                        _print_row(name, row)
                finally:
                    lab.stop()
            browser.close()
    if len(renderers) > 1:
        _print_ratios(table, renderers)
    print(f"\nload average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} on "
          f"{os.cpu_count()} cores; targets: step p95 <= 150 ms, Play >= 15 fps")
    return 0


def _run_app(tb, browser, lab, path: str, args) -> dict:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    page.set_default_timeout(120_000)
    traffic = _watch_traffic(page) if args.diagnose else None
    try:
        tb._open(page, lab, path)
        tb._run_all(page)
        page.locator(_FIGURE).first.wait_for(state="visible")
        page.wait_for_timeout(1000)
        return _measure(page, args.steps, args.play_seconds, traffic)
    except Exception as exc:  # one app that cannot run (no data) is a row, not the end
        return {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:80]}"}
    finally:
        context.close()
        lab.delete_sessions()


def _print_ratios(table: dict, renderers: list[str]) -> None:
    """Each renderer's step p95 and Play rate against the first one's, measured in the same run."""
    base = renderers[0]
    print(f"\n{'widget':<16} " + " ".join(f"{r + ' p95/' + base:>16} {r + ' fps/' + base:>16}" for r in renderers[1:]))
    for name, rows in table.items():
        cells = []
        for r in renderers[1:]:
            a, b = rows.get(base, {}), rows.get(r, {})
            p95 = [np.percentile(x["steps"], 95) if x.get("steps") else None for x in (a, b)]
            fps = [x.get("fps") for x in (a, b)]
            cells.append(f"{p95[1] / p95[0]:16.2f}" if None not in p95 else f"{'n/a':>16}")
            cells.append(f"{fps[1] / fps[0]:16.2f}" if None not in fps and fps[0] else f"{'n/a':>16}")
        print(f"{name:<16} " + " ".join(cells))


def _print_row(name: str, row: dict) -> None:
    if "error" in row:
        print(f"{name:<16} {row['error']}")
        return
    s = np.asarray(row["steps"], dtype=float)
    p50, p95 = (f"{np.percentile(s, q):8.0f}" for q in (50, 95)) if len(s) else ("     n/a",) * 2
    fps = f"{row['fps']:9.1f}" if row["fps"] is not None else "      n/a"
    print(f"{name:<16} {len(s):>5} {p50} {p95} {fps}  {row['mode']}", flush=True)
    if row.get("diagnosis"):
        print(" " * 17 + ", ".join(f"{k} {v:.2f}" for k, v in row["diagnosis"].items()), flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
