r"""The foundation of every chapter app: one widget tree, one coalesced redraw, one way to show a figure.

An app is a subclass of :class:`App`. It builds its ``ipywidgets`` tree into ``self.widget``, says
in :meth:`App.draw` how to draw the current state, wires its controls with :meth:`App.on`, and
calls :meth:`App.start` once at the end of ``__init__``. A notebook shows it as a cell's value.

Why the pieces are as they are:

- **One redraw style: PNG bytes into an** ``ipywidgets.Image`` **at its natural size**
  (:meth:`App.show_png`). The image is replaced in one step, so nothing flickers; the frontend
  keeps no matplotlib state (pyplot into an ``Output`` re-creates the figure inside a capture
  context, flickers on ``clear_output``, leaves figures open in pyplot's list and needs per-widget
  state); it works the same in JupyterLab, under nbval and headless; a test can read the bytes. The
  image's CSS width is its pixel width divided by ``scale`` and at most the output's width, so it is
  shown pixel for pixel (or scaled down on a narrow page), never stretched up and blurred.
- **In a live JupyterLab, the page draws 2D figures** (:meth:`App.figure_widget`,
  :meth:`App.show_live`, :mod:`coursekit.viz.widgets.canvas`): a frame goes to a ``<canvas>`` as
  vector ops, not as a PNG, which is what Play's frame rate needs on a 2-core machine; the view's
  ``value`` is still the frame's PNG, made once the figure rests. Everywhere else (tests, nbval, the
  book) it is the ``ipywidgets.Image`` above, unchanged (:func:`page_rendering`).
- **A coalesced redraw** (:class:`CoalescedRedraw`). Slider events can arrive faster than a figure
  draws. In a live kernel an event handler only updates the state and asks for a redraw; one
  drawer thread draws the *latest* state. Requests that come while a draw is in flight collapse
  into one more draw afterwards, so ``N`` fast slider moves cost at most two draws, not ``N``, and
  the kernel stays free to take the next event. Without a kernel (tests, scripts) the draw runs in
  the caller, so a test sees the new image as soon as it sets a slider.
- **A player** (:class:`Player`): a Play whose ticks advance the model at a fixed rate, ``ticks *
  interval`` of animation time, however long a frame takes to draw. Ticks that come while a frame
  is being drawn advance the model and are drawn together: frames are skipped, never queued. Where
  the page draws, the Play is a :class:`~coursekit.viz.widgets.play.PagePlay` (its clock in the page,
  by wall time), and each frame message carries the frames of the next ticks
  (:meth:`Player.upcoming`), which the page shows as the ticks come: Play does not wait on the round
  trip to the kernel. Elsewhere it is an ``ipywidgets.Play``.

State that a handler changes and a draw reads is guarded by :attr:`App.lock` (handlers run under
it; a draw takes it while it reads the model, not while it renders).
"""

from __future__ import annotations

import contextlib
import functools
import threading
import time
import traceback

from ..figure import figure_png, png_size

__all__ = ["App", "Player", "CoalescedRedraw", "Settle", "live_kernel", "page_rendering"]


def live_kernel() -> bool:
    """True inside a running IPython kernel (JupyterLab, nbclient, nbval): widget events come from a frontend."""
    import sys

    shell = sys.modules.get("IPython")
    try:
        ip = shell.get_ipython() if shell is not None else None
    except Exception:  # an IPython half imported or shutting down
        return False
    return ip is not None and getattr(ip, "kernel", None) is not None


def page_rendering() -> bool:
    """True when a live app's frames are drawn in the page (a canvas, WebGL) from state the kernel sends.

    A browser draws a frame from a few kilobytes of state (paths, joint matrices) far faster than the
    kernel can rasterize, encode and ship a PNG of it, which is what Play's frame rate needs on a
    2-core machine. That needs a frontend: in kernels no browser is attached to (nbclient, nbval,
    ``make notebooks``, tests, scripts) apps render PNGs, so stored notebooks and the book keep plain
    images. ``COURSEKIT_WIDGET_RENDERER`` (``page`` or ``png``) overrides the choice.
    """
    from ... import config
    from ...errors import BackendError
    from ..render import _in_live_jupyterlab

    chosen = (config.get("COURSEKIT_WIDGET_RENDERER") or "").lower()
    if chosen in ("page", "png"):
        return chosen == "page"
    if chosen:
        raise BackendError(f"COURSEKIT_WIDGET_RENDERER={chosen!r}: use 'page' or 'png' (or unset it for the default)")
    return _in_live_jupyterlab()


class CoalescedRedraw:
    """Call ``draw()`` for the latest state: never two at once, and never once per request.

    :meth:`request` marks the state as changed. If no draw is running, a draw starts (in the caller,
    or on a new daemon thread when ``background``); if one is running, it will draw once more when it
    ends. However many requests arrive during a draw, they cost one more draw.

    Parameters
    ----------
    draw : callable
        Draws the current state; takes no arguments.
    background : bool
        Draw on a worker thread, so that :meth:`request` returns at once (a live kernel), or in the
        caller (tests, scripts: the new image is there when :meth:`request` returns).
    on_error : callable, optional
        Called with the exception when a background draw raises (an inline draw raises to its caller).

    Attributes
    ----------
    count : int
        Draws run (failed ones included).
    seconds : list of float
        Wall time of each draw.
    """

    def __init__(self, draw, background: bool = False, on_error=None):
        self._draw = draw
        self.background = bool(background)
        self._on_error = on_error
        self._cv = threading.Condition()
        self._pending = False
        self._busy = False
        self.count = 0
        self.seconds: list[float] = []

    def request(self) -> None:
        """Ask for a draw of the latest state."""
        with self._cv:
            self._pending = True
            if self._busy:
                return  # the running drawer sees _pending and draws once more
            self._busy = True
        if self.background:
            threading.Thread(target=self._drain, name="coursekit-redraw", daemon=True).start()
        else:
            self._drain()

    def now(self) -> None:
        """Draw at once in the caller, after any draw in flight; exceptions propagate."""
        with self._cv:
            while self._busy:
                self._cv.wait()
            self._busy = True
            self._pending = True
        self._drain(raise_errors=True)

    def _drain(self, raise_errors: bool | None = None) -> None:
        raise_errors = (not self.background) if raise_errors is None else raise_errors
        finished = False
        try:
            while True:
                with self._cv:
                    if not self._pending:
                        # in the same critical section as the check: a request that comes after it
                        # sees _busy False and starts its own draw, none is lost
                        self._busy = False
                        self._cv.notify_all()
                        finished = True
                        return
                    self._pending = False
                t0 = time.perf_counter()
                try:
                    self._draw()
                except Exception as exc:
                    if raise_errors:
                        raise
                    if self._on_error is not None:
                        self._on_error(exc)
                    else:
                        traceback.print_exc()
                finally:
                    self.seconds.append(time.perf_counter() - t0)
                    self.count += 1
        finally:
            if not finished:
                # a draw raised to an inline caller: nobody is drawing now; requests that came during
                # the failed draw are dropped with it (the next request draws the latest state)
                with self._cv:
                    self._busy = False
                    self._pending = False
                    self._cv.notify_all()

    def idle(self) -> bool:
        """True when no draw is running or asked for."""
        with self._cv:
            return not self._busy and not self._pending

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until no draw is running or pending (at most ``timeout`` seconds); True when idle."""
        end = time.monotonic() + timeout
        with self._cv:
            while self._busy or self._pending:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
        return True


class Settle:
    """Call ``then()`` once, ``delay`` seconds after the last :meth:`poke` (a thread only while waiting).

    Each poke moves the deadline on, so a slider dragged or a Play running never gets ``then()`` in
    between its frames; it comes when they stop (a still of the figure, made once the figure rests).
    """

    def __init__(self, then, delay: float):
        self._then = then
        self.delay = float(delay)
        self._cv = threading.Condition()
        self._due: float | None = None
        self._thread: threading.Thread | None = None

    def poke(self) -> None:
        with self._cv:
            self._due = time.monotonic() + self.delay
            if self._thread is None:
                self._thread = threading.Thread(target=self._wait, name="coursekit-settle", daemon=True)
                self._thread.start()
            self._cv.notify_all()

    def _wait(self) -> None:
        while True:
            with self._cv:
                while self._due is not None and (left := self._due - time.monotonic()) > 0:
                    self._cv.wait(left)
                self._due = None
            self._then()
            with self._cv:
                if self._due is None:  # no poke while then() ran: done (a later poke starts a new thread)
                    self._thread = None
                    return


class App:
    """Base of the chapter apps: the widget tree, a coalesced redraw of the current state, display.

    Subclasses set :attr:`widget`, implement :meth:`draw`, wire controls with :meth:`on` and call
    :meth:`start` at the end of ``__init__``.

    Parameters
    ----------
    background : bool, optional
        Draw on a worker thread (default: inside a live kernel, see :func:`live_kernel`).

    Attributes
    ----------
    widget : ipywidgets.Widget
        What a notebook shows.
    lock : threading.RLock
        Held by event handlers while they change the model, and by draws while they read it.
    redraws : CoalescedRedraw
        ``redraws.count`` draws so far, ``redraws.seconds`` how long each took.
    errors : list of Exception
        Exceptions raised by background draws (also shown in the app's ``readout``, if it has one).
    """

    #: Seconds a page-drawn figure (:meth:`show_live`) must rest before its Agg still is made. The still
    #: takes the drawer thread for as long as a PNG frame would (60-200 ms): a slider stepped every few
    #: tenths of a second must not get one in between its steps, which would then wait for it.
    still_delay: float = 1.0

    #: Whether :meth:`figure_widget` gives a page-drawn view where :func:`page_rendering`. An app whose
    #: frames are mostly text and images turns it off: recording those through matplotlib's renderer
    #: (text as outlines, images resampled and hashed) costs the kernel more than Agg with cached
    #: glyphs, and the measured step latency was worse (``benchmarks/widgets.py``).
    page_figures: bool = True

    #: Whether, once the figure rests (:attr:`still_delay`), the app's ``draw`` runs once more with its
    #: :class:`Player`'s :meth:`~Player.upcoming` as if playing: the page then has the first Play ticks'
    #: frames before Play is pressed (for apps whose ``draw`` sends frames ahead).
    prefetch_play: bool = False

    #: Image pixels per CSS pixel (the device-pixel ratio drawn for): 2 draws at twice the
    #: resolution and shows it at half, crisp on high-DPI screens and no larger on others.
    scale: float = 2.0

    def __init__(self, background: bool | None = None):
        self.lock = threading.RLock()
        self.errors: list[Exception] = []
        # per thread: a change made quietly on the drawer thread must not silence a student's change
        # of the same slider handled meanwhile on the kernel's thread
        self._quiet = threading.local()
        self._set_quietly: dict[int, object] = {}  # widget id -> the value last set inside quiet()
        self.redraws = CoalescedRedraw(self._locked_draw, live_kernel() if background is None else background,
                                       on_error=self._report_error)
        self.widget = None
        # page rendering (show_live): the last frame of each view, and whether a still or a new frame is due
        self._live_views: dict[int, tuple] = {}
        self._live_flags = threading.Lock()
        self._live_dirty = False
        self._live_stills_due = False
        self._live_settle = Settle(self._ask_live_stills, self.still_delay)
        self._prefetching = False

    # -- what a subclass provides ------------------------------------------------------------------

    def draw(self) -> None:
        """Draw the current state into the app's images and readouts (a subclass's job)."""
        raise NotImplementedError(f"{type(self).__name__}.draw: an App subclass must say how it draws")

    # -- redrawing ---------------------------------------------------------------------------------

    def start(self) -> None:
        """Draw the first frame now, in the caller (so a notebook cell's output has it)."""
        self.redraws.now()

    def redraw(self) -> None:
        """Ask for a redraw of the current state (coalesced with others; see :class:`CoalescedRedraw`)."""
        with self._live_flags:
            self._live_dirty = True
        self.redraws.request()

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until every asked-for redraw is drawn; True when it was within ``timeout`` seconds."""
        return self.redraws.wait(timeout)

    def _locked_draw(self) -> None:
        with self._live_flags:
            stills_only = self._live_stills_due and not self._live_dirty
            self._live_stills_due = self._live_dirty = False
        if stills_only:
            self._draw_live_stills()
        else:
            self.draw()

    def _report_error(self, exc: Exception) -> None:
        self.errors.append(exc)
        readout = getattr(self, "readout", None)
        if readout is not None:
            import html

            readout.value = f"<span style='color:#b00'>{type(exc).__name__}: {html.escape(str(exc))}</span>"

    # -- events ------------------------------------------------------------------------------------

    def on(self, widget, handler=None, names: str = "value") -> None:
        """Observe ``names`` of ``widget``: run ``handler(change)`` under :attr:`lock`, then redraw.

        A handler that returns ``False`` asks for no redraw (e.g. a rate that only matters on the next
        tick). Changes made inside :meth:`quiet` are not observed.
        """

        def callback(change):
            if self._quiet_counts().get(id(widget)) or self._echo(widget, change):
                return
            if handler is not None:
                with self.lock:
                    if handler(change) is False:
                        return
            self.redraw()

        widget.observe(callback, names=names)

    @contextlib.contextmanager
    def quiet(self, *widgets):
        """Change ``widgets`` (e.g. a slider that follows the playhead) without running their handlers.

        The page's slider sends such a value back as it shows it, snapped to its step (a playhead at
        0.35000000000000003 s comes back as 0.35): that echo is not a student's move either, and is not
        observed (:meth:`_echo`). While a :class:`Player` plays, its sliders send no echoes at all
        (:meth:`Player._on_playing`).
        """
        counts = self._quiet_counts()
        for w in widgets:
            counts[id(w)] = counts.get(id(w), 0) + 1
        try:
            yield
        finally:
            for w in widgets:
                counts[id(w)] -= 1
                self._set_quietly[id(w)] = getattr(w, "value", None)

    def _echo(self, widget, change) -> bool:
        """True for the page's slider sending back, snapped to its step, a value set inside :meth:`quiet`.

        A student's move lands at least half a step away from it (a step from the snapped value), so
        it is never taken for an echo; after one, the set value is forgotten.
        """
        import numbers

        set_value = self._set_quietly.get(id(widget))
        new, step = change.get("new"), getattr(widget, "step", None)
        if set_value is None or not all(isinstance(x, numbers.Real) and not isinstance(x, bool)
                                        for x in (set_value, new, step)):
            return False
        if abs(new - set_value) < step / 2:
            return True
        self._set_quietly.pop(id(widget), None)
        return False

    def _quiet_counts(self) -> dict[int, int]:
        """This thread's count of :meth:`quiet` blocks open per widget id."""
        return self._quiet.__dict__.setdefault("counts", {})

    # -- showing images ----------------------------------------------------------------------------

    def show_png(self, image, png: bytes, scale: float | None = None) -> None:
        """Put PNG bytes into an ``ipywidgets.Image`` shown at its natural size (or narrower, never wider).

        The CSS size is the pixel size divided by ``scale`` (default :attr:`scale`, the device-pixel
        ratio the image was drawn for): width in pixels, ``max-width: 100%`` so that a narrow page
        scales it down, and ``height: auto`` so that it keeps its aspect when it is scaled down (a
        fixed height would squash it). An empty ``png`` hides the image (no broken-image icon).
        """
        if not png:
            image.layout.display = "none"
            image.value = b""
            return
        w, _ = png_size(png)
        width = f"{w / (self.scale if scale is None else scale):g}px"
        if image.layout.width != width:
            image.layout.width = width
            image.layout.height = "auto"
            image.layout.max_width = "100%"
        if image.layout.display == "none":
            image.layout.display = None
        image.value = png

    def figure_widget(self):
        """The widget a :class:`~coursekit.viz.widgets.live.LiveFigure` is shown in, with :meth:`show_live`.

        A :class:`~coursekit.viz.widgets.canvas.CanvasView` (the page draws the frames) where
        :func:`page_rendering` and :attr:`page_figures`, else an ``ipywidgets.Image`` for PNGs
        (:meth:`image_widget`).
        """
        if self.page_figures and page_rendering():
            from .canvas import CanvasView

            return CanvasView(scale=self.scale)
        return self.image_widget()

    def show_live(self, widget, live, draw, key=None, tick: int = 0, ahead=()) -> None:
        """Show ``live``'s frame of ``draw`` (which adds the frame's artists) in ``widget`` (from :meth:`figure_widget`).

        An ``ipywidgets.Image`` gets the PNG, ``self.show_png(widget, live.frame(draw))``. A
        :class:`~coursekit.viz.widgets.canvas.CanvasView` gets the frame's ops (and its background when
        that changed); its ``value``, an Agg still of the frame, is made with the first frame, then
        only once nothing has been drawn for :attr:`still_delay` seconds (on the drawer thread), or for
        every frame when the app draws in the caller (tests, scripts: ``value`` is always the frame).

        While a :class:`Player` plays, ``tick`` is its :attr:`Player.value` and ``ahead`` the
        ``(key, draw)`` of the ticks after it (:meth:`Player.upcoming`): the page view shows those as the
        Play reaches them (:meth:`CanvasView.show`); ``key`` names the state ``draw`` draws, so that a
        frame drawn before is sent again, not recorded again. An ``Image`` shows the frame alone.
        """
        from .canvas import CanvasView

        if not isinstance(widget, CanvasView):
            self.show_png(widget, live.frame(draw))
            return
        first = id(widget) not in self._live_views
        self._live_views[id(widget)] = (widget, live, draw)
        if first:
            self.show_png(widget, live.frame(draw))  # what the view shows until its first ops frame
            if self.redraws.background and self.prefetch_play:
                self._live_settle.poke()  # and once it rests, the first Play ticks' frames
            return
        widget.show(live, draw, key=key, tick=tick, ahead=ahead, stop=(lambda: self._live_dirty) if self._prefetching else None)
        if self._prefetching:
            return  # the still is being made: this frame was drawn for the frames ahead it carries
        if self.redraws.background:
            self._live_settle.poke()
        else:
            self.show_png(widget, live.frame(draw))

    def _ask_live_stills(self) -> None:
        with self._live_flags:
            self._live_stills_due = True
        self.redraws.request()

    def _draw_live_stills(self) -> None:
        # the state is the one the last frame showed (no redraw was asked since): each view's still is that frame
        with self.lock:
            for widget, live, draw in list(self._live_views.values()):
                self.show_png(widget, live.frame(draw))
        player = getattr(self, "player", None)
        if self.prefetch_play and isinstance(player, Player) and not player.play.playing and not self._live_dirty:
            # at rest: the first ticks' frames go to the page now, so that Play starts without waiting
            # for them (given up as soon as a redraw is asked for: a student's move goes first)
            self._prefetching = True
            try:
                self.draw()
            finally:
                self._prefetching = False

    def css_size(self, image) -> tuple[float, float]:
        """``(width, height)`` in CSS pixels that ``image`` is shown at (its natural size), from its PNG."""
        w, h = png_size(image.value)
        css_w = float(str(image.layout.width).removesuffix("px"))
        return css_w, css_w * h / w

    def show_figure(self, image, fig, dpi: int = 80) -> bytes:
        """Render a matplotlib figure at ``dpi * scale`` and show it with :meth:`show_png`; returns the bytes."""
        png = figure_png(fig, dpi=int(round(dpi * self.scale)))
        self.show_png(image, png)
        return png

    @staticmethod
    def image_widget():
        """An empty ``ipywidgets.Image`` for PNGs (sized by :meth:`show_png`)."""
        import ipywidgets as W

        return W.Image(format="png")

    # -- display -----------------------------------------------------------------------------------

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def _play_widget():
    """The Play widget class of a :class:`Player`: a :class:`~coursekit.viz.widgets.play.PagePlay` where
    the page draws the frames (:func:`page_rendering`), else ``ipywidgets.Play`` (:func:`_quiet_play`)."""
    if page_rendering():
        from .play import PagePlay

        return PagePlay
    return _quiet_play()


@functools.cache
def _quiet_play():
    """``ipywidgets.Play`` whose ``value`` the kernel does not echo back to the page that set it.

    ipywidgets echoes every state update a page sends (for other views of the same widget); for a
    Play that is one more message for the page to take on every tick.
    """
    import ipywidgets as W
    import traitlets

    class Play(W.Play):
        value = traitlets.CInt(0, help="Int value").tag(sync=True, echo_update=False)

    return Play


class Player:
    """A Play that advances a model at a fixed rate, skipping frames rather than queueing them.

    Every Play tick is ``interval`` milliseconds of animation time. The Play's value only counts ticks:
    a jump of ``k`` (ticks that arrived together) advances the model by ``k`` ticks at once, then the
    app redraws once. The Play's stop button sends the value back to 0, which advances nothing.

    Two ways of playing cover the chapters' apps. A model with its own clock gives ``update``: it is
    called once per tick with the tick's ``dt``, as a game loop does (``k`` ticks of 0.1 s land on
    the same times as ``k`` single ticks; one update of ``k * 0.1`` s would round differently), and a
    slider can ``follow`` its playhead. Any other model gives ``advance``; one whose state *is* a
    slider's value (a point index, an angle) moves it on with :meth:`sweep`.

    Parameters
    ----------
    app : App
        Redraws after each advance.
    advance : callable, optional
        ``advance(seconds, ticks)`` moves the model on by ``ticks`` ticks, ``seconds`` in all; runs
        under ``app.lock``. Return ``False`` to skip the redraw.
    interval : int
        Milliseconds between ticks.
    description : str
        The Play's label.
    follow : ipywidgets.Widget, optional
        A slider that shows the playhead: the app's ``draw`` calls :meth:`show_playhead` with the value
        of the state it drew, so the slider moves with the figure, not ahead of it when the tick arrives.
    update : callable, optional
        ``update(dt)``, called once per tick instead of ``advance`` (give one of the two).

    Attributes
    ----------
    play : PagePlay or ipywidgets.Play
        A :class:`~coursekit.viz.widgets.play.PagePlay` where the page draws (:func:`page_rendering`).
    dt : float
        Seconds per tick.
    ticks : int
        Ticks handled so far (by the Play and by :meth:`step`).
    """

    #: Seconds between two updates of a readout (:meth:`due`) while playing: each is a message and a
    #: layout in the page, and the page's own Play timer slips when the page is busy.
    readout_every: float = 0.25

    #: Ticks whose frames :meth:`upcoming` makes while playing: 20 ticks of 50 ms is 1 s of Play that
    #: the page shows without the kernel, more than a busy 2-core machine's round trip and draw
    #: (up to 0.4 s measured); frames not recorded before are recorded a few a message
    #: (:attr:`CanvasView.record_ahead`).
    ahead: int = 20

    def __init__(self, app: App, advance=None, interval: int = 100, description: str = "play", follow=None,
                 update=None):
        from ...errors import AnimationError

        if (advance is None) == (update is None):
            raise AnimationError("Player: give either advance(seconds, ticks) or update(dt), not both or neither")
        self.app = app
        self.advance = advance
        self.update = update
        self.follow = follow
        self.interval = int(interval)
        self.dt = self.interval / 1000.0
        self.ticks = 0
        self._last = 0
        self.play = _play_widget()(value=0, min=0, max=10**9, interval=self.interval, description=description)
        app.on(self.play, self._on_value)
        self._swept: dict[int, object] = {}  # the sliders sweep() has moved
        self._continuous: dict[int, bool] = {}  # their continuous_update before the Play started
        self._due: dict[str, float] = {}  # when each readout was last updated (due())
        self.play.observe(self._on_playing, names="playing")

    def _advance(self, dt: float, ticks: int):
        self.ticks += ticks
        if self.update is not None:
            for _ in range(ticks):
                self.update(dt)
            out = None
        else:
            out = self.advance(ticks * dt, ticks)
        return out

    @property
    def value(self) -> int:
        """The Play's value the model has been advanced to (0 before the first tick and after stop)."""
        return self._last

    def upcoming(self, state, step) -> list:
        """While playing, the states of the next :attr:`ahead` ticks, for a page view to show as they come.

        Parameters
        ----------
        state : object
            A snapshot of the model as of :attr:`value` (read under ``app.lock``).
        step : callable
            ``step(state, dt)`` returns the state one tick of ``dt`` seconds later, as the Play's
            handler will make it, without changing ``state``; None ends the list (the end of a range
            that stops the Play).

        Returns
        -------
        list
            Empty unless the Play is playing (or the app is sending the first ticks' frames at rest,
            :attr:`App.prefetch_play`).
        """
        out: list = []
        if not (self.play.playing or self.app._prefetching):
            return out
        for _ in range(self.ahead):
            state = step(state, self.dt)
            if state is None:
                break
            out.append(state)
        return out

    def drive(self, *views) -> None:
        """Let each page view follow the Play's value in the page, not through the kernel.

        For views that show frames sent ahead (:meth:`CanvasView.show`,
        :meth:`~coursekit.viz.widgets.meshview.SkinnedMeshView.set_frame`): the view's ``play`` names
        this Play, and its page side listens to the Play's model (anywidget's ``host.getModel``). A
        ``jslink`` would do the same with a message to the kernel, and its echo back, per tick and view.
        PNG images are skipped.
        """
        for view in views:
            if view.has_trait("play"):
                view.play = self.play

    def show_playhead(self, value) -> None:
        """Set the :attr:`follow` slider to ``value`` (the playhead of the frame being shown) without seeking.

        Inside :meth:`App.quiet`: the slider shows the playhead and asks for no redraw of its own.
        """
        if self.follow is not None and self.follow.value != value:
            with self.app.quiet(self.follow):
                self.follow.value = value

    def due(self, name: str = "readout") -> bool:
        """Whether the readout ``name`` (an HTML readout, the playhead slider) should be updated now.

        Always when the Play is not playing; while it plays, once every :attr:`readout_every` seconds
        (the figure is still drawn every tick). When the Play stops, the app redraws once, so that
        every readout shows the last state.
        """
        now = time.monotonic()
        if self.play.playing and now - self._due.get(name, -1e9) < self.readout_every:
            return False
        self._due[name] = now
        return True

    def moves(self, *sliders) -> None:
        """Say that ``advance`` sets these sliders (inside :meth:`App.quiet`): they are quiet while playing
        (see :meth:`_on_playing`). :attr:`follow` and the sliders :meth:`sweep` moves need not be named."""
        for slider in sliders:
            if id(slider) not in self._swept:
                self._swept[id(slider)] = slider
                if self.play.playing:
                    self._on_playing({"new": True})

    def _on_playing(self, change) -> None:
        """While playing, the sliders the Play moves (:attr:`follow`, the ones :meth:`sweep` moves) do not
        send continuous updates.

        The page's slider sends back every value the kernel sets in it when ``continuous_update`` is on
        (noUiSlider's "update" event fires for a programmatic set too), snapped to its step, and such an
        echo can cross the kernel's next set on the way: taken for a student's seek, it would jump the
        model back a tick or two, and every frame sent ahead would be wrong. A student can still drag
        one while it plays (the figure follows on release); when Play stops they are live again.
        """
        sliders = [w for w in (self.follow, *self._swept.values()) if w is not None and w.has_trait("continuous_update")]
        for w in sliders:
            if change["new"]:
                self._continuous.setdefault(id(w), w.continuous_update)
                w.continuous_update = False
            elif id(w) in self._continuous:
                w.continuous_update = self._continuous.pop(id(w))
        if not change["new"]:
            self.app.redraw()  # the readouts held back while playing (due()) show the last state

    def _on_value(self, change):
        new = int(change["new"])
        k, self._last = new - self._last, new
        if k <= 0:  # stop (back to 0) or a rewind: nothing to play
            return False
        return self._advance(self.dt, k)

    def tick(self, n: int = 1) -> None:
        """Send ``n`` ticks at once, as a Play does when frames arrive together (tests, scripted demos)."""
        self.play.value = self.play.value + int(n)

    def step(self, dt: float | None = None, ticks: int = 1) -> None:
        """Advance ``ticks`` ticks of ``dt`` seconds each (default :attr:`dt`) without the Play, and redraw once.

        Raises
        ------
        AnimationError
            If ``ticks`` is not a positive whole number or ``dt`` is not finite.
        """
        import math
        import numbers

        from ...errors import AnimationError

        if isinstance(ticks, bool) or not isinstance(ticks, numbers.Integral) or ticks < 1:
            raise AnimationError(f"Player.step: ticks must be a whole number >= 1, got {ticks!r}")
        if dt is None:
            dt = self.dt
        elif isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not math.isfinite(dt):
            raise AnimationError(f"Player.step: dt must be a finite number of seconds, got {dt!r}")
        with self.app.lock:
            redraw = self._advance(float(dt), int(ticks))
        if redraw is not False:
            self.app.redraw()

    def sweep(self, slider, ticks: int, step) -> None:
        """Move ``slider`` on by ``ticks * step`` up to its ``max``, and stop playing when it gets there.

        A slider that was already at its end starts again from its ``min``: Play after the end plays
        the range again. For an ``advance`` whose model is the slider's value; it is changed inside
        :meth:`App.quiet` (the Player's own redraw draws it).
        """
        self.moves(slider)
        start = slider.min if slider.value >= slider.max else slider.value
        with self.app.quiet(slider):
            slider.value = min(start + ticks * step, slider.max)
        if slider.value >= slider.max:
            self.stop()

    @staticmethod
    def sweep_next(end, step):
        """``step(value, dt)`` for :meth:`upcoming` of a model that :meth:`sweep` moves: the value one tick
        on, ``min(value + step, end)``, and None once at ``end`` (where the Play stops)."""
        return lambda value, _dt: None if value >= end else min(value + step, end)

    def stop(self) -> None:
        """Stop playing."""
        self.play.playing = False
