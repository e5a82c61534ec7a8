// The page's half of coursekit.viz.widgets.canvas.CanvasView: draw each frame's ops over its background.
//
// Messages from the kernel, in order:
//   {kind: "asset", key} + [png]          a background or a picture, kept by key (decoded asynchronously)
//   {kind: "frames", tick, frames: [{id, size, background, styles, clips, pictures} or {ref: id}, ...]}
//       + [float32 xy, uint8 codes, int32 table] per whole frame
// A frame is sent whole once (a PNG fallback's has no id); after that the kernel names it by its id,
// and the page draws the one it kept (a page lacking one asks for whole frames again: "hello").
// A "frames" message holds the kernel's frame, for the Play's tick `tick`, and while playing the frames
// of the ticks after it, as the kernel's model will make them. The page follows the Play's value itself
// (the Play widget named by `play`, through anywidget's host.getModel) and shows each tick's frame as
// the tick comes, so that Play does not wait for the round trip to the kernel; a kernel frame for a
// tick the page has already played past is dropped.
// A frame is drawn once every asset it names is decoded, so it is never drawn over another frame's
// background. A frame naming an asset this page never got (a reloaded page, a second view) asks the
// kernel for it: {kind: "need", keys}.

const OP_PATH = 0, OP_MARKERS = 1, OP_IMAGE = 2, COLUMNS = 8;
const KEEP = { bg: 8, im: 512, frames: 160 };

function rgba(c) {
  return `rgba(${Math.round(c[0] * 255)},${Math.round(c[1] * 255)},${Math.round(c[2] * 255)},${c[3]})`;
}

function typed(Kind, view) {
  // a comm buffer may start at any byte: copy it when the typed array needs alignment
  const size = Kind.BYTES_PER_ELEMENT;
  if (view.byteOffset % size === 0) return new Kind(view.buffer, view.byteOffset, view.byteLength / size);
  return new Kind(view.buffer.slice(view.byteOffset, view.byteOffset + view.byteLength));
}

function pathOf(xy, codes, start, count, dx = 0, dy = 0) {
  const p = new Path2D();
  const end = start + count;
  for (let i = start; i < end; i++) {
    const x = xy[2 * i] + dx, y = xy[2 * i + 1] + dy;
    switch (codes[i]) {
      case 1: p.moveTo(x, y); break;
      case 2: p.lineTo(x, y); break;
      case 3: p.quadraticCurveTo(x, y, xy[2 * i + 2] + dx, xy[2 * i + 3] + dy); i += 1; break;
      case 4:
        p.bezierCurveTo(x, y, xy[2 * i + 2] + dx, xy[2 * i + 3] + dy, xy[2 * i + 4] + dx, xy[2 * i + 5] + dy);
        i += 2; break;
      case 5: p.closePath(); break;
    }
  }
  return p;
}

function paint(ctx, path, style) {
  const [fill, stroke, width, dashes, cap, join] = style;
  if (fill) { ctx.fillStyle = rgba(fill); ctx.fill(path); }
  if (stroke) {
    ctx.strokeStyle = rgba(stroke);
    ctx.lineWidth = width;
    ctx.lineCap = cap;
    ctx.lineJoin = join;
    ctx.setLineDash(dashes ? dashes[1] : []);
    ctx.lineDashOffset = dashes ? dashes[0] : 0;
    ctx.stroke(path);
  }
}

function drawOps(ctx, frame, assets) {
  const { head, xy, codes, table } = frame;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.globalAlpha = 1;
  ctx.clearRect(0, 0, ctx.canvas.width, ctx.canvas.height);
  ctx.drawImage(assets.get(head.background), 0, 0);
  for (let r = 0; r < table.length; r += COLUMNS) {
    const [kind, s, c, start, count, ostart, ocount, picture] = table.subarray(r, r + COLUMNS);
    const style = head.styles[s];
    ctx.save();
    if (c >= 0) {
      const [box, cstart, ccount] = head.clips[c];
      if (box) { ctx.beginPath(); ctx.rect(box[0], box[1], box[2], box[3]); ctx.clip(); }
      if (ccount) ctx.clip(pathOf(xy, codes, cstart, ccount));
    }
    if (kind === OP_PATH) {
      paint(ctx, pathOf(xy, codes, start, count), style);
    } else if (kind === OP_MARKERS) {
      const marker = pathOf(xy, codes, start, count);
      for (let k = ostart; k < ostart + ocount; k++) {
        ctx.setTransform(1, 0, 0, 1, xy[2 * k], xy[2 * k + 1]);
        paint(ctx, marker, style);
      }
    } else if (kind === OP_IMAGE) {
      const m = xy.subarray(2 * start, 2 * start + 6);
      ctx.globalAlpha = style[6];
      ctx.imageSmoothingEnabled = ostart === 1;
      ctx.imageSmoothingQuality = "low"; // bilinear, as matplotlib's (Pillow's) resampling
      ctx.setTransform(m[0], m[1], m[2], m[3], m[4], m[5]);
      ctx.drawImage(assets.get(head.pictures[picture]), 0, 0);
    }
    ctx.restore();
  }
}

function followPlay(model, host, then) {
  // the Play widget `play` names, as a model of this page (anywidget's host, 0.10 and later)
  const ref = model.get("play");
  if (ref && host && host.getModel) host.getModel(ref).then(then, (e) => console.warn(`coursekit: no Play: ${e}`));
}

function render({ model, el, host }) {
  const canvas = document.createElement("canvas");
  const ctx = canvas.getContext("2d");
  el.classList.add("ck-view");
  el.appendChild(canvas);
  let shown = 0;          // frames on the canvas
  let opsShown = false;   // once an ops frame is drawn, the still (value) is no longer drawn
  let latest = null;      // {tick, frame} to draw next, once the frame's assets are decoded
  let onCanvas = null;    // the frame drawn last (sent again, say with frames ahead at rest: not drawn again)
  let alive = true;
  let shownTick = -1;     // the tick of the frame on the canvas (-1: none, or stopped since)
  let play = null;        // the Play's model, once found (none: the kernel's frames alone)
  const playTick = () => (play ? play.get("value") : 0);
  const byTick = new Map();   // tick -> frame, the kernel's latest and the ones sent ahead of it
  const byId = new Map();     // frame id -> frame: the kernel sends a frame once, then names it ({ref: id})
  let askedAgain = 0;         // when this view last asked for whole frames (it lacked one the kernel named)
  const assets = new Map();   // key -> ImageBitmap (insertion order: oldest first)
  const pending = new Map();  // key -> Promise of the bitmap being decoded
  el.setAttribute("data-ck-frame", "0");
  // what came and what was drawn (a benchmark reads it: ticks the page had no frame for, against
  // kernel frames that came too late to be drawn, tell a slow kernel from a slow page)
  el.ckStats = { messages: 0, ticks: 0, missed: 0, late: 0, drawn: 0, drawMs: 0, held: 0 };

  function sizeTo(w, h) {
    if (canvas.width !== w) canvas.width = w;
    if (canvas.height !== h) canvas.height = h;
    const scale = model.get("scale") || 1;
    // the natural size or smaller, never stretched up (as App.show_png does for an <img>)
    Object.assign(canvas.style, { width: `${w / scale}px`, maxWidth: "100%", height: "auto", display: "block" });
  }

  function shownOne() {
    shown += 1;
    el.setAttribute("data-ck-frame", String(shown));
  }

  function needs(frame) {
    return [frame.head.background, ...frame.head.pictures];
  }

  function inUse(key) {
    if (latest && needs(latest.frame).includes(key)) return true;
    for (const f of byTick.values()) if (needs(f).includes(key)) return true;
    return false;
  }

  function keep(key, bitmap) {
    assets.delete(key);
    assets.set(key, bitmap);
    const kind = key.startsWith("im") ? "im" : "bg";
    const same = [...assets.keys()].filter((k) => (k.startsWith("im") ? "im" : "bg") === kind);
    for (const old of same.slice(0, Math.max(0, same.length - KEEP[kind]))) {
      if (!inUse(old)) { assets.get(old).close?.(); assets.delete(old); }
    }
  }

  function decode(key, buffer) {
    const blob = new Blob([buffer], { type: "image/png" });
    const job = createImageBitmap(blob).then((bitmap) => {
      pending.delete(key);
      if (!alive) return;
      keep(key, bitmap);
      tryDraw();
    }, () => pending.delete(key));
    pending.set(key, job);
  }

  function tryDraw() {
    if (!latest) return;
    const keys = needs(latest.frame);
    if (!keys.every((k) => assets.has(k))) {
      const missing = keys.filter((k) => !assets.has(k) && !pending.has(k));
      if (missing.length) model.send({ kind: "need", keys: [...new Set(missing)] });
      return;
    }
    const { tick, frame } = latest;
    latest = null;
    sizeTo(frame.head.size[0], frame.head.size[1]);
    const t0 = performance.now();
    drawOps(ctx, frame, assets);
    onCanvas = frame;
    el.ckStats.drawMs += performance.now() - t0;
    el.ckStats.drawn += 1;
    for (const k of keys) { const b = assets.get(k); assets.delete(k); assets.set(k, b); } // recently used
    opsShown = true;
    shownTick = tick;
    shownOne();
  }

  function show(tick, frame) {
    if (frame === onCanvas && !latest) { shownTick = tick; return; }
    latest = { tick, frame };
    tryDraw();
  }

  function framesOf(msg, buffers) {
    // each entry is a whole frame (its buffers next in line, kept by its id when it has one) or {ref: id}
    const out = [];
    let b = 0, lacking = false;
    for (const head of msg.frames) {
      if (head.ref !== undefined) {
        const f = byId.get(head.ref);
        if (f) { byId.delete(head.ref); byId.set(head.ref, f); } else lacking = true;
        out.push(f || null);
        continue;
      }
      const f = { head, xy: typed(Float32Array, buffers[b]), codes: typed(Uint8Array, buffers[b + 1]),
                  table: typed(Int32Array, buffers[b + 2]) };
      b += 3;
      if (head.id !== undefined) byId.set(head.id, f);
      out.push(f);
    }
    while (byId.size > KEEP.frames) byId.delete(byId.keys().next().value);
    if (lacking && performance.now() - askedAgain > 1000) {
      // a second view of the widget, or frames dropped here: the kernel sends whole frames from now on
      askedAgain = performance.now();
      model.send({ kind: "hello" });
    }
    return out;
  }

  function onMessage(msg, buffers) {
    if (msg.kind === "asset") {
      decode(msg.key, buffers[0]);
    } else if (msg.kind === "frames") {
      const T = msg.tick;
      const frames = framesOf(msg, buffers);
      // the kernel's message is the truth from its tick on: frames sent ahead before it (of a state
      // since changed by a slider, say) go
      for (const t of [...byTick.keys()]) if (t < T || t >= T + frames.length) byTick.delete(t);
      frames.forEach((f, i) => { if (f) byTick.set(T + i, f); });
      el.ckStats.held = byTick.size;
      const tick = playTick();
      el.ckStats.messages += 1;
      if (T < shownTick && tick >= shownTick) { el.ckStats.late += 1; return; }  // played past it on frames sent ahead
      if (tick > T && byTick.has(tick)) show(tick, byTick.get(tick));
      else if (frames[0]) show(T, frames[0]);
    }
  }

  function onTick() {
    const tick = playTick();
    if (tick <= 0) { byTick.clear(); shownTick = -1; return; }  // stopped: the kernel's next frame shows
    const frame = byTick.get(tick);
    el.ckStats.ticks += 1;
    if (!frame) el.ckStats.missed += 1;
    if (frame && tick > shownTick) show(tick, frame);  // else the kernel's frame for it is under way
  }

  async function showStill() {
    const value = model.get("value");
    if (opsShown || !value || !value.byteLength) return;
    const bitmap = await createImageBitmap(new Blob([value], { type: "image/png" }));
    if (!alive || opsShown) return;
    sizeTo(bitmap.width, bitmap.height);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.drawImage(bitmap, 0, 0);
    bitmap.close?.();
    shownOne();
  }

  model.on("msg:custom", onMessage);
  model.on("change:value", showStill);
  followPlay(model, host, (m) => { if (alive) { play = m; m.on("change:value", onTick); } });
  showStill();
  model.send({ kind: "hello" });  // a new view: the kernel sends its last frame again
  return () => {
    alive = false;
    model.off("msg:custom", onMessage);
    model.off("change:value", showStill);
    play?.off("change:value", onTick);
  };
}

export default { render };
