// SkinnedMeshView's page side (an anywidget ESM module, plain WebGL2, no build step, nothing fetched).
// The kernel sends the bind-pose mesh once and then only the skinning palette (S = K B rows, or unit
// dual quaternions) and the joint positions; the vertex shader (chapter 10's, wrapped in Python by
// coursekit.viz.widgets.meshview.vertex_shader) skins on the GPU. See meshview.py for the wire format.
// The root element carries class "ck-view" and data-ck-frame, a count of the frames shown.

// The skeleton overlay: bones and joints as screen-space quads (WebGL has no wide lines, and points
// may be capped at 1 pixel), in clip space, depth-tested against the mesh.
const OVERLAY_VERT = `#version 300 es
in vec4 clip;
in vec2 uv;
in vec3 color;
out vec2 v_uv;
out vec3 v_color;
void main() { v_uv = uv; v_color = color; gl_Position = clip; }`;
const OVERLAY_FRAG = `#version 300 es
precision highp float;
in vec2 v_uv;
in vec3 v_color;
out vec4 frag;
void main() {
  float r = dot(v_uv, v_uv);
  if (r > 1.0) discard;  // the joints' quads are drawn as discs
  frag = vec4(v_color * (1.0 - 0.35 * r), 1.0);
}`;
const BONE = [0x30 / 255, 0x30 / 255, 0x30 / 255];
const JOINT = [0xd6 / 255, 0x27 / 255, 0x28 / 255];
const MARKER = [0xdc / 255, 0x14 / 255, 0x3c / 255];  // crimson: a target (pyvista's sphere of the tube app)

// A Bytes trait arrives as a DataView (or ArrayBuffer) into the message's buffer, maybe at an offset
// that is not a multiple of 4: copy it out so that a Float32Array or Int32Array can view it.
function typed(value, Type) {
  if (!value) return new Type(0);
  const buf = value instanceof ArrayBuffer ? value : value.buffer;
  const start = value instanceof ArrayBuffer ? 0 : value.byteOffset;
  const length = value.byteLength;
  return new Type(buf.slice(start, start + length - (length % Type.BYTES_PER_ELEMENT)));
}

function compile(gl, vertex, fragment) {
  const program = gl.createProgram();
  for (const [kind, source] of [[gl.VERTEX_SHADER, vertex], [gl.FRAGMENT_SHADER, fragment]]) {
    const shader = gl.createShader(kind);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
      throw new Error(`shader: ${gl.getShaderInfoLog(shader)}`);
    }
    gl.attachShader(program, shader);
  }
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(`link: ${gl.getProgramInfoLog(program)}`);
  return program;
}

function multiply(a, b) {  // column-major 4x4: a * b
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  }
  return out;
}

function hexColor(hex) {
  const n = parseInt((hex || "#ffffff").slice(1), 16);
  return [((n >> 16) & 255) / 255, ((n >> 8) & 255) / 255, (n & 255) / 255];
}

function followPlay(model, host, then) {
  // the Play widget `play` names, as a model of this page (anywidget's host, 0.10 and later)
  const ref = model.get("play");
  if (ref && host && host.getModel) host.getModel(ref).then(then, (e) => console.warn(`coursekit: no Play: ${e}`));
}

function render({ model, el, host }) {
  el.classList.add("ck-view", "ck-mesh-view");  // ck-view: the benchmark's contract, shared with canvas.js
  el.setAttribute("data-ck-frame", "0");
  el.style.position = "relative";
  el.style.maxWidth = "100%";
  const canvas = document.createElement("canvas");
  const img = document.createElement("img");
  const label = document.createElement("div");
  const key = document.createElement("div");
  for (const e of [canvas, img]) {
    e.style.display = "none";
    e.style.maxWidth = "100%";
    e.style.height = "auto";
  }
  label.style.cssText = "position:absolute;left:6px;top:4px;font:13px sans-serif;color:#000;pointer-events:none";
  key.style.cssText = "position:absolute;pointer-events:none;font:11px sans-serif";
  el.append(canvas, img, label, key);

  let frames = 0;
  let webgl = false;  // a WebGL frame has been drawn: the canvas shows, not the still
  const shown = () => { frames += 1; el.setAttribute("data-ck-frame", String(frames)); };

  const sizeUp = () => {
    const [w, h] = model.get("size");
    const s = model.get("view_scale");
    canvas.width = Math.round(w * s);
    canvas.height = Math.round(h * s);
    for (const e of [canvas, img]) e.style.width = `${w}px`;
  };
  sizeUp();

  const showStill = () => {
    const png = typed(model.get("value"), Uint8Array);
    if (!png.length) return;
    const old = img.src;
    img.src = URL.createObjectURL(new Blob([png], { type: "image/png" }));
    if (old.startsWith("blob:")) URL.revokeObjectURL(old);
    if (!webgl || model.get("png_frames")) {
      img.style.display = "block";
      canvas.style.display = "none";
      img.decode().then(shown, shown);
    }
  };

  const drawKey = () => {
    const k = model.get("key") || {};
    key.innerHTML = "";
    if (k.kind === "bar") {
      key.style.cssText = "position:absolute;pointer-events:none;font:11px sans-serif;color:#000;right:6%;top:20%;height:60%;";
      const title = document.createElement("div");
      title.textContent = k.title;
      title.style.whiteSpace = "pre";
      const row = document.createElement("div");
      row.style.cssText = "display:flex;height:80%;margin-top:4px;gap:3px";
      const bar = document.createElement("div");
      bar.style.cssText = `width:14px;background:linear-gradient(to top, ${k.stops.join(",")})`;
      const ticks = document.createElement("div");  // pyvista's colour bar: three labels, 0.0 to 1.0
      ticks.style.cssText = "display:flex;flex-direction:column;justify-content:space-between;line-height:1";
      for (const t of ["1.0", "0.5", "0.0"]) ticks.append(Object.assign(document.createElement("span"), { textContent: t }));
      row.append(bar, ticks);
      key.append(title, row);
    } else if (k.kind === "legend") {
      key.style.cssText = "position:absolute;pointer-events:none;font:11px sans-serif;right:4px;top:4px;background:#fff;padding:3px;";
      const title = document.createElement("div");
      title.textContent = k.title;
      key.append(title);
      for (const [name, colour] of k.entries) {
        const row = document.createElement("div");
        row.innerHTML = `<span style="display:inline-block;width:10px;height:10px;margin-right:4px;background:${colour}"></span>`;
        row.append(document.createTextNode(name));
        key.append(row);
      }
    }
  };
  drawKey();
  label.textContent = model.get("label");

  const fallBack = (reason) => {
    webgl = false;
    img.style.display = "block";
    canvas.style.display = "none";
    model.send({ event: "fallback", reason: String(reason) });
  };

  const gl = canvas.getContext("webgl2", {
    // no preserveDrawingBuffer: it costs a copy a frame; el.ckSnapshot() reads a frame as it is drawn
    antialias: model.get("view_scale") < 2, alpha: false,
  });
  let programs = null;
  let overlay = null;
  const mesh = { vao: null, count: 0, buffers: [] };
  let texture = null;
  let pending = false;
  const cleanups = [];

  const attribute = (program, name, data, size, integer) => {
    const where = gl.getAttribLocation(program, name);
    const buffer = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    mesh.buffers.push(buffer);
    if (where < 0) return;  // the driver dropped an attribute the shader does not use
    gl.enableVertexAttribArray(where);
    if (integer) gl.vertexAttribIPointer(where, size, gl.INT, 0, 0);
    else gl.vertexAttribPointer(where, size, gl.FLOAT, false, 0, 0);
  };

  // Every corner of every triangle is its own vertex: faces can then have their own colour (the rigid
  // bind's joints) and barycentric corners for the edges. Attribute locations match across the two
  // programs (bound below), so one vertex array serves both.
  const buildMesh = () => {
    for (const b of mesh.buffers) gl.deleteBuffer(b);
    mesh.buffers = [];
    if (mesh.vao) gl.deleteVertexArray(mesh.vao);
    const P = typed(model.get("positions"), Float32Array);
    const N = typed(model.get("normals"), Float32Array);
    const F = typed(model.get("indices"), Uint32Array);
    const J = typed(model.get("joints"), Int32Array);
    const W = typed(model.get("weights"), Float32Array);
    const C = typed(model.get("colors"), Uint8Array);
    const perFace = model.get("color_per") === "face";
    const vertices = P.length / 3;
    // one vertex array for both programs (their attribute locations are bound alike, see setup)
    const upload = (p, nn, j, w, c, corner, index) => {
      mesh.vao = gl.createVertexArray();
      gl.bindVertexArray(mesh.vao);
      const program = programs.lbs;
      attribute(program, "bind_position", p, 3, false);
      attribute(program, "bind_normal", nn, 3, false);
      attribute(program, "joints", j, 4, true);
      attribute(program, "weights", w, 4, false);
      attribute(program, "color", c, 3, false);
      attribute(program, "corner", corner, 3, false);
      if (index) {
        const buffer = gl.createBuffer();
        gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buffer);
        gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, index, gl.STATIC_DRAW);
        mesh.buffers.push(buffer);
      }
      gl.bindVertexArray(null);
      mesh.count = index ? index.length : p.length / 3;
      mesh.indexed = Boolean(index);
    };
    for (const v of F) if (v >= vertices) throw new Error(`index ${v} outside the ${vertices} vertices`);
    if (!perFace && !model.get("edges")) {
      // shared vertices, drawn by index: each vertex is skinned once, not once a corner (software GL
      // such as SwiftShader spends most of a frame in the vertex shader)
      upload(P, N, J, W, Float32Array.from(C, (x) => x / 255), new Float32Array(3 * vertices), F);
      return;
    }
    const n = F.length;
    const p = new Float32Array(3 * n), nn = new Float32Array(3 * n), j = new Int32Array(4 * n);
    const w = new Float32Array(4 * n), c = new Float32Array(3 * n), corner = new Float32Array(3 * n);
    for (let k = 0; k < n; k++) {
      const v = F[k];
      const colourAt = perFace ? Math.floor(k / 3) : v;
      for (let a = 0; a < 3; a++) {
        p[3 * k + a] = P[3 * v + a];
        nn[3 * k + a] = N[3 * v + a];
        c[3 * k + a] = (C[3 * colourAt + a] ?? 200) / 255;
        corner[3 * k + a] = a === k % 3 ? 1 : 0;
      }
      for (let a = 0; a < 4; a++) {
        j[4 * k + a] = J[4 * v + a];
        w[4 * k + a] = W[4 * v + a];
      }
    }
    upload(p, nn, j, w, c, corner, null);
  };

  const LOCATIONS = ["bind_position", "bind_normal", "joints", "weights", "color", "corner"];
  const setup = () => {
    const shaders = model.get("vertex_shaders");
    programs = {};
    for (const method of ["lbs", "dqs"]) {
      // compiled and linked, then linked again with the attribute locations fixed: one vertex array
      // then serves both programs
      const made = compile(gl, shaders[method], model.get("fragment_shader"));
      LOCATIONS.forEach((name, k) => gl.bindAttribLocation(made, k, name));
      gl.linkProgram(made);
      if (!gl.getProgramParameter(made, gl.LINK_STATUS)) throw new Error(`link: ${gl.getProgramInfoLog(made)}`);
      made.uniforms = Object.fromEntries(["view", "projection", "reach", "opacity", "edges", "edge_color", "bones"]
        .map((name) => [name, gl.getUniformLocation(made, name)]));
      programs[method] = made;
    }
    overlay = { program: compile(gl, OVERLAY_VERT, OVERLAY_FRAG), vao: gl.createVertexArray(), buffer: gl.createBuffer() };
    gl.bindVertexArray(overlay.vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, overlay.buffer);
    const stride = 9 * 4;  // clip (4), uv (2), colour (3)
    for (const [name, size, offset] of [["clip", 4, 0], ["uv", 2, 16], ["color", 3, 24]]) {
      const where = gl.getAttribLocation(overlay.program, name);
      gl.enableVertexAttribArray(where);
      gl.vertexAttribPointer(where, size, gl.FLOAT, false, stride, offset);
    }
    gl.bindVertexArray(null);
    texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);  // float textures: no filtering
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    buildMesh();
  };

  // The skeleton's quads, in clip space: a bone is a band `width` pixels wide between its joints, a
  // joint a square `diameter` pixels across (a disc in the fragment shader).
  const overlayData = (viewProjection, X) => {
    const L = typed(model.get("bones"), Int32Array);
    const s = model.get("view_scale");
    const halfW = 2 / canvas.width, halfH = 2 / canvas.height;  // one pixel in NDC
    const m = X.length / 3;
    const project = (x, y, z) => [0, 1, 2, 3].map((r) => viewProjection[r] * x + viewProjection[4 + r] * y
      + viewProjection[8 + r] * z + viewProjection[12 + r]);  // clip space (column-major matrix)
    const clip = [];
    for (let i = 0; i < m; i++) clip.push(project(X[3 * i], X[3 * i + 1], X[3 * i + 2]));
    const out = [];
    const push = (q, dx, dy, u, v, colour) => out.push(q[0] + dx * q[3], q[1] + dy * q[3], q[2], q[3], u, v, ...colour);
    const quad = (corners, colour) => {
      for (const k of [0, 1, 2, 0, 2, 3]) push(...corners[k], colour);
    };
    for (let b = 0; b < L.length / 2; b++) {
      const qa = clip[L[2 * b]], qb = clip[L[2 * b + 1]];
      if (!qa || !qb || qa[3] <= 0 || qb[3] <= 0) continue;
      let dx = (qb[0] / qb[3] - qa[0] / qa[3]) / halfW, dy = (qb[1] / qb[3] - qa[1] / qa[3]) / halfH;
      const len = Math.hypot(dx, dy) || 1;
      const half = 1.5 * s;  // pyvista's bones: 3 px wide tubes at 1x
      const nx = (-dy / len) * half * halfW, ny = (dx / len) * half * halfH;
      quad([[qa, nx, ny, 0, 1], [qb, nx, ny, 0, 1], [qb, -nx, -ny, 0, -1], [qa, -nx, -ny, 0, -1]], BONE);
    }
    const disc = (q, r, colour) => {
      if (q[3] <= 0) return;
      const ax = r * halfW, ay = r * halfH;
      quad([[q, -ax, -ay, -1, -1], [q, ax, -ay, 1, -1], [q, ax, ay, 1, 1], [q, -ax, ay, -1, 1]], colour);
    };
    for (const q of clip) disc(q, 5 * s, JOINT);  // pyvista's joints: 10 px spheres at 1x
    const marker = model.get("marker") || [];
    if (marker.length === 3) disc(project(...marker), 8 * s, MARKER);
    return new Float32Array(out);
  };

  // The frame to draw: the kernel's (skin, skeleton), or while playing the one sent ahead for the
  // Play's tick now (the page follows the Play itself, see meshview.py); `shownTick` is the tick of
  // the frame on the canvas, so that a kernel frame for an older tick, arriving late, is not drawn.
  let shownTick = -1;
  let next = null;
  let play = null;  // the Play's model, once found (none: the kernel's frames alone)
  const playTick = () => (play ? play.get("value") : 0);
  const frameFor = (tick) => {
    const i = tick - model.get("frame_tick") - 1;
    const J = model.get("joint_count");
    const width = model.get("method") === "dqs" ? 2 : 3;
    const all = typed(model.get("ahead"), Float32Array);
    const per = J * width * 4;
    if (i < 0 || !per || (i + 1) * per > all.length) return null;
    const joints = typed(model.get("ahead_skeleton"), Float32Array);
    const m = joints.length / Math.max(1, all.length / per);
    return { texels: all.subarray(i * per, (i + 1) * per), skeleton: joints.subarray(i * m, (i + 1) * m) };
  };

  const draw = () => {
    const t0 = performance.now();
    const method = model.get("method") === "dqs" ? "dqs" : "lbs";
    const width = method === "dqs" ? 2 : 3;
    const J = model.get("joint_count");
    const frame = next || { texels: typed(model.get("skin"), Float32Array),
      skeleton: typed(model.get("skeleton"), Float32Array) };
    next = null;
    const texels = frame.texels;
    if (!mesh.count || texels.length !== J * width * 4) return;  // a frame that does not match its mesh yet
    gl.viewport(0, 0, canvas.width, canvas.height);
    const bg = hexColor(model.get("background"));
    gl.clearColor(bg[0], bg[1], bg[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    if (texture.shape !== `${width}x${J}`) {  // allocate once; later frames only overwrite the texels
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, width, J, 0, gl.RGBA, gl.FLOAT, texels);
      texture.shape = `${width}x${J}`;
    } else {
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, width, J, gl.RGBA, gl.FLOAT, texels);
    }
    const view = new Float32Array(model.get("view_matrix"));
    const projection = new Float32Array(model.get("projection"));
    const xray = model.get("xray");
    const drawMesh = () => {
      const program = programs[method];
      const u = program.uniforms;
      gl.useProgram(program);
      gl.uniformMatrix4fv(u.view, false, view);
      gl.uniformMatrix4fv(u.projection, false, projection);
      gl.uniform1f(u.reach, model.get("reach"));
      gl.uniform1f(u.opacity, xray ? 0.45 : 1.0);
      gl.uniform1f(u.edges, model.get("edges") ? 1 : 0);
      gl.uniform3f(u.edge_color, 0.5, 0.5, 0.5);
      gl.uniform1i(u.bones, 0);
      gl.activeTexture(gl.TEXTURE0);
      gl.bindTexture(gl.TEXTURE_2D, texture);
      gl.bindVertexArray(mesh.vao);
      if (xray) {  // see-through: blended over the skeleton, without hiding what is behind it
        gl.enable(gl.BLEND);
        gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
        gl.depthMask(false);
      }
      if (mesh.indexed) gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
      else gl.drawArrays(gl.TRIANGLES, 0, mesh.count);
      gl.disable(gl.BLEND);
      gl.depthMask(true);
    };
    const drawSkeleton = () => {
      if (!model.get("show_skeleton")) return;
      const data = overlayData(multiply(projection, view), frame.skeleton);
      if (!data.length) return;
      gl.useProgram(overlay.program);
      gl.bindVertexArray(overlay.vao);
      gl.bindBuffer(gl.ARRAY_BUFFER, overlay.buffer);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
      gl.drawArrays(gl.TRIANGLES, 0, data.length / 9);
    };
    if (xray) { drawSkeleton(); drawMesh(); } else { drawMesh(); drawSkeleton(); }
    gl.bindVertexArray(null);
    if (!webgl) {
      // getError waits for the GPU process: asked once, after the first frame, not every frame
      const error = gl.getError();
      if (error !== gl.NO_ERROR && error !== gl.CONTEXT_LOST_WEBGL) throw new Error(`WebGL error ${error}`);
      webgl = true;
      canvas.style.display = "block";
      img.style.display = "none";
    }
    shown();
    const ms = performance.now() - t0;
    if (el.ckStats) { el.ckStats.drawn += 1; el.ckStats.drawMs += ms; }
    const now = performance.now();
    if (!draw.reported || now - draw.reported > 500) {  // a few reports a second are plenty for a readout
      draw.reported = now;
      model.send({ event: "drawn", ms });
    }
  };

  // For tests: draw now and read the canvas in the same task (the drawing buffer is not preserved
  // past it); null while the page shows the still.
  el.ckSnapshot = () => {
    if (!webgl || model.get("png_frames")) return null;
    draw();
    return canvas.toDataURL("image/png");
  };

  const schedule = () => {
    if (pending || !programs || model.get("png_frames")) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      try { draw(); } catch (e) { console.warn(`coursekit: ${e}`); fallBack(e); }
    });
  };

  showStill();
  if (!gl) {
    fallBack("WebGL2 is not available in this browser");
  } else if (!model.get("png_frames")) {
    try {
      setup();
      schedule();
    } catch (e) {
      console.warn(`coursekit: ${e}`);
      fallBack(e);
    }
  }

  const on = (names, handler) => {
    for (const name of names.split(" ")) {
      model.on(`change:${name}`, handler);
      cleanups.push(() => model.off(`change:${name}`, handler));
    }
  };
  on("value png_frames", showStill);
  on("key", drawKey);
  on("label", () => { label.textContent = model.get("label"); });
  on("positions normals indices joints weights colors color_per edges", () => {
    if (!programs) return;
    try { buildMesh(); } catch (e) { console.warn(`coursekit: ${e}`); fallBack(e); return; }
    schedule();
  });
  // frames that arrived and frames drawn (page.evaluate reads them: a benchmark tells a slow kernel or
  // link, frames arriving late, from a slow page, frames arriving and waiting to be drawn)
  el.ckStats = { arrived: 0, drawn: 0, drawMs: 0 };
  on("skin", () => { el.ckStats.arrived += 1; });
  on("skin", () => {
    // already past it, drawn from the frames sent ahead (after a stop, the kernel's frames show again
    // whatever tick the last one shown had)
    if (model.get("frame_tick") < shownTick && playTick() >= shownTick) return;
    shownTick = model.get("frame_tick");
    next = null;
    schedule();
  });
  const onTick = () => {
    const tick = playTick();
    if (tick <= 0 || tick < shownTick) { shownTick = -1; return; }  // stopped, or played again from 0
    const frame = frameFor(tick);
    if (!frame) return;  // not sent ahead: the kernel's frame for it will come
    shownTick = tick;
    next = frame;
    schedule();
  };
  followPlay(model, host, (m) => {
    play = m;
    m.on("change:value", onTick);
    cleanups.push(() => m.off("change:value", onTick));
  });
  on("skeleton marker method xray edges show_skeleton view_matrix projection background reach", schedule);
  on("size view_scale", () => { sizeUp(); schedule(); });
  canvas.addEventListener("webglcontextlost", (e) => { e.preventDefault(); webgl = false; showStill(); });

  return () => {
    for (const off of cleanups) off();
    const lose = gl && gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();  // browsers cap live contexts at about 16: give this one back now
    if (img.src.startsWith("blob:")) URL.revokeObjectURL(img.src);
  };
}

export default { render };
