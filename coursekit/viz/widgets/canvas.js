// The page's half of coursekit.viz.widgets.canvas.CanvasView: draw each frame's ops over its background.
//
// Messages from the kernel, in order:
//   {kind: "asset", key} + [png]          a background or a picture, kept by key (decoded asynchronously)
//   {kind: "frame", size, background, styles, clips, pictures} + [float32 xy, uint8 codes, int32 table]
// Only the latest frame is kept; it is drawn once every asset it names is decoded, so a frame is never
// drawn over another frame's background. A frame naming an asset this page never got (a reloaded
// page, a second view) asks the kernel for it: {kind: "need", keys}.

const OP_PATH = 0, OP_MARKERS = 1, OP_IMAGE = 2, COLUMNS = 8;
const KEEP = { bg: 8, im: 512 };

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

function render({ model, el }) {
  const canvas = document.createElement("canvas");
  const ctx = canvas.getContext("2d");
  el.classList.add("ck-view");
  el.appendChild(canvas);
  let shown = 0;          // frames on the canvas
  let opsShown = false;   // once an ops frame is drawn, the still (value) is no longer drawn
  let latest = null;      // the newest frame not drawn yet
  let alive = true;
  const assets = new Map();   // key -> ImageBitmap (insertion order: oldest first)
  const pending = new Map();  // key -> Promise of the bitmap being decoded
  el.setAttribute("data-ck-frame", "0");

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

  function keep(key, bitmap) {
    assets.delete(key);
    assets.set(key, bitmap);
    const kind = key.startsWith("im") ? "im" : "bg";
    const same = [...assets.keys()].filter((k) => (k.startsWith("im") ? "im" : "bg") === kind);
    for (const old of same.slice(0, Math.max(0, same.length - KEEP[kind]))) {
      if (!(latest && needs(latest).includes(old))) { assets.get(old).close?.(); assets.delete(old); }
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

  function needs(frame) {
    return [frame.head.background, ...frame.head.pictures];
  }

  function tryDraw() {
    if (!latest) return;
    const keys = needs(latest);
    if (!keys.every((k) => assets.has(k))) {
      const missing = keys.filter((k) => !assets.has(k) && !pending.has(k));
      if (missing.length) model.send({ kind: "need", keys: [...new Set(missing)] });
      return;
    }
    const frame = latest;
    latest = null;
    sizeTo(frame.head.size[0], frame.head.size[1]);
    drawOps(ctx, frame, assets);
    for (const k of keys) { const b = assets.get(k); assets.delete(k); assets.set(k, b); } // recently used
    opsShown = true;
    shownOne();
  }

  function onMessage(msg, buffers) {
    if (msg.kind === "asset") {
      decode(msg.key, buffers[0]);
    } else if (msg.kind === "frame") {
      latest = { head: msg, xy: typed(Float32Array, buffers[0]), codes: typed(Uint8Array, buffers[1]),
                 table: typed(Int32Array, buffers[2]) };
      tryDraw();
    }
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
  showStill();
  model.send({ kind: "hello" });  // a new view: the kernel sends its last frame again
  return () => {
    alive = false;
    model.off("msg:custom", onMessage);
    model.off("change:value", showStill);
  };
}

export default { render };
