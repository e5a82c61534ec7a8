// The page's half of coursekit.viz.widgets.play.PagePlay: play, pause and stop, with the clock in the page.
//
// While playing, `value` follows wall time: tick v0 + floor((now - t0) / interval), so a busy page
// skips ticks instead of slowing the animation down, as ipywidgets' Play does (its next tick is set
// `interval` after the last one ran). Each tick is set on this page's model at once (the page views
// that show frames sent ahead listen to it here), and sent to the kernel at most every `report`
// milliseconds: each message to the kernel costs the page its busy and idle status updates.

function button(icon, title) {
  const b = document.createElement("button");
  b.className = "jupyter-button widget-button";
  b.title = title;
  b.setAttribute("aria-label", title);
  const i = document.createElement("i");
  i.className = `fa fa-${icon}`;
  b.appendChild(i);
  return b;
}

function render({ model, el }) {
  el.classList.add("widget-inline-hbox", "widget-play", "ck-play");
  const label = document.createElement("label");
  label.className = "widget-label";
  const play = button("play", "play"), pause = button("pause", "pause"), stop = button("stop", "stop");
  el.append(label, play, pause, stop);
  let timer = null, t0 = 0, v0 = 0, sent = 0;

  function show() {
    label.textContent = model.get("description");
    label.style.display = model.get("description") ? "" : "none";
    play.classList.toggle("mod-active", !!timer);
    for (const b of [play, pause, stop]) b.disabled = model.get("disabled");
  }

  function tick() {
    const now = performance.now();
    const v = Math.min(model.get("max"), v0 + Math.floor((now - t0) / Math.max(1, model.get("interval"))));
    if (v !== model.get("value")) {
      model.set("value", v);
      if (now - sent >= model.get("report")) { sent = now; model.save_changes(); }
    }
    if (v >= model.get("max")) halt(true);
  }

  function start() {
    if (timer) return;
    t0 = performance.now();
    v0 = model.get("value") >= model.get("max") ? model.get("min") : model.get("value");
    sent = t0;
    model.set({ playing: true, value: v0 });
    model.save_changes();
    // polled four times a tick: a tick lands within a quarter interval of its time
    timer = setInterval(tick, Math.max(8, model.get("interval") / 4));
    show();
  }

  function halt(save) {
    if (timer) clearInterval(timer);
    timer = null;
    if (save) { model.set("playing", false); model.save_changes(); }
    show();
  }

  play.addEventListener("click", start);
  pause.addEventListener("click", () => halt(true));
  stop.addEventListener("click", () => { halt(false); model.set({ playing: false, value: model.get("min") }); model.save_changes(); });
  // the kernel stopped it (a range played to its end); a second view of it shows, and never runs a clock too
  const onPlaying = () => { if (!model.get("playing") && timer) halt(false); };
  model.on("change:playing", onPlaying);
  model.on("change:description change:disabled", show);
  show();
  return () => {
    if (timer) clearInterval(timer);
    model.off("change:playing", onPlaying);
    model.off("change:description change:disabled", show);
  };
}

export default { render };
