// afford viewer: a scene's points coloured by primitive, with the affordance tags of the paper's
// Fig. 4-6 over them. Plain JavaScript and a 2-D canvas: no network assets, no build step.
// Reads the /v1 API of the service that serves this page (relative URLs, so a path prefix works).
"use strict";

const MAX_POINTS = 200000;
const TAG_COLOURS = {
  Support: "#2e7d32", Lean: "#1565c0", Grasp: "#ef6c00", Hold: "#6a1b9a",
  Push: "#c62828", Lift: "#5d4037",
};

const $ = (id) => document.getElementById(id);
const state = {
  scene: null, xyz: null, prim: null, n: 0, centre: [0, 0, 0], radius: 1,
  basis: null, yaw: -0.6, pitch: 0.45, zoom: 1.25, hypotheses: [], byPrimitive: new Map(),
  screen: null, selected: null,
};

function headers() {
  const token = $("token").value.trim();
  return token ? { Authorization: `Bearer ${token}` } : {};
}

async function getJSON(path) {
  const response = await fetch(path, { headers: headers() });
  if (!response.ok) {
    let detail = `${response.status} ${response.statusText}`;
    try { const problem = await response.json(); detail = problem.detail || problem.title || detail; } catch (e) { /* not JSON */ }
    throw new Error(`${path}: ${detail}`);
  }
  return response.json();
}

async function getAll(path) {  // follow the `next` cursors of a paged listing
  const items = [];
  let url = path;
  for (let page = 0; url && page < 100; page++) {
    const body = await getJSON(url);
    const got = Array.isArray(body) ? body : (body.items || []);
    items.push(...got);
    if (Array.isArray(body) || !body.next) break;
    url = path + (path.includes("?") ? "&" : "?") + "cursor=" + encodeURIComponent(body.next);
  }
  return items;
}

function setStatus(text) { $("status").textContent = text; }

function colourOf(id) {  // a stable, well-spread colour per primitive id; grey for none
  if (id < 0) return [190, 190, 190];
  const h = (id * 0.618033988749895) % 1, s = 0.65, v = 0.9;
  const i = Math.floor(h * 6), f = h * 6 - i, p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
  const rgb = [[v, t, p], [q, v, p], [p, v, t], [p, q, v], [t, p, v], [v, p, q]][i % 6];
  return rgb.map((c) => Math.round(255 * c));
}

function tagColour(name) {
  if (TAG_COLOURS[name]) return TAG_COLOURS[name];
  let hash = 0;
  for (const ch of name) hash = (hash * 31 + ch.charCodeAt(0)) >>> 0;
  return `hsl(${hash % 360}, 55%, 40%)`;
}

// World basis with the scene's up as the view's vertical axis.
function basisFromUp(up) {
  const z = normalise(up);
  const helper = Math.abs(z[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
  const x = normalise(cross(helper, z));
  return [x, cross(z, x), z];
}
function normalise(v) { const n = Math.hypot(...v) || 1; return v.map((c) => c / n); }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }

function viewMatrix() {  // rows: screen right, screen up, towards the viewer
  const [bx, by, bz] = state.basis;
  const cy = Math.cos(state.yaw), sy = Math.sin(state.yaw), cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
  const right = bx.map((c, k) => cy * c + sy * by[k]);
  const forward = bx.map((c, k) => -sy * c + cy * by[k]);
  const upv = forward.map((c, k) => -sp * c + cp * bz[k]);
  const back = forward.map((c, k) => cp * c + sp * bz[k]).map((c) => -c);
  return [right, upv, back];
}

function project(p, m, scale, w, h) {
  const d = [p[0] - state.centre[0], p[1] - state.centre[1], p[2] - state.centre[2]];
  const sx = m[0][0] * d[0] + m[0][1] * d[1] + m[0][2] * d[2];
  const sy = m[1][0] * d[0] + m[1][1] * d[1] + m[1][2] * d[2];
  const sz = m[2][0] * d[0] + m[2][1] * d[1] + m[2][2] * d[2];
  return [w / 2 + sx * scale, h / 2 - sy * scale, sz];
}

function draw() {
  const canvas = $("points");
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  const ctx = canvas.getContext("2d");
  const image = ctx.createImageData(w, h);
  const pixels = image.data;
  pixels.fill(255);
  if (!state.n) { ctx.putImageData(image, 0, 0); return; }
  const depth = new Float32Array(w * h).fill(-Infinity);
  const m = viewMatrix();
  const scale = 0.45 * Math.min(w, h) / state.radius * state.zoom;
  const screen = new Int32Array(state.n).fill(-1);
  const splat = state.n * 4 < w * h ? 4 : 1;
  const { xyz, prim } = state;
  const cx = state.centre[0], cy = state.centre[1], cz = state.centre[2];
  for (let i = 0; i < state.n; i++) {
    const dx = xyz[3 * i] - cx, dy = xyz[3 * i + 1] - cy, dz = xyz[3 * i + 2] - cz;
    const u = Math.round(w / 2 + (m[0][0] * dx + m[0][1] * dy + m[0][2] * dz) * scale);
    const v = Math.round(h / 2 - (m[1][0] * dx + m[1][1] * dy + m[1][2] * dz) * scale);
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    const z = m[2][0] * dx + m[2][1] * dy + m[2][2] * dz;
    const k = v * w + u;
    if (z <= depth[k]) continue;
    depth[k] = z;
    screen[i] = k;
    const id = prim[i];
    const c = id === state.selected ? [20, 20, 20] : colourOf(id);
    for (let s = 0; s < splat; s++) {  // a small square per point, so sparse clouds read as surfaces
      const q = k + (s & 1) + (s >> 1) * w;
      if (q < pixels.length / 4 && depth[q] <= z) {
        pixels[4 * q] = c[0]; pixels[4 * q + 1] = c[1]; pixels[4 * q + 2] = c[2];
      }
    }
  }
  ctx.putImageData(image, 0, 0);
  state.screen = screen;
  drawTags(m, scale, w, h);
}

function passesFilters(hyp) {
  const wanted = $("affordance").value;
  const minimum = parseFloat($("confidence").value);
  return (!wanted || hyp.affordance === wanted || hyp.class === wanted) && (hyp.confidence ?? 0) >= minimum;
}

function drawTags(m, scale, w, h) {
  const layer = $("tags");
  layer.replaceChildren();
  const placed = [];  // boxes of the tags laid out so far: a tag that would cover one moves up
  const order = [...state.byPrimitive.keys()].sort((a, b) => (state.primitiveSizes.get(b) || 0) - (state.primitiveSizes.get(a) || 0));
  for (const primitive of order) {
    const hyps = state.byPrimitive.get(primitive);
    const shown = hyps.filter(passesFilters);
    const centre = state.primitiveCentres.get(primitive);
    if (!shown.length || !centre) continue;
    const [u, v] = project(centre, m, scale, w, h);
    if (u < 0 || v < 0 || u > w || v > h) continue;
    const tag = document.createElement("div");
    tag.className = "tag";
    tag.style.left = `${u}px`;
    tag.style.top = `${v}px`;
    tag.dataset.primitive = String(primitive);
    for (const hyp of shown) {
      const label = document.createElement("span");
      label.textContent = hyp.affordance;
      label.title = `${hyp.affordance} on primitive ${primitive}: confidence ${(hyp.confidence ?? 0).toFixed(2)} (${hyp.state || "hypothesis"})`;
      label.style.background = tagColour(hyp.affordance);
      if (hyp.state !== "validated") label.classList.add("unsure");
      tag.appendChild(label);
    }
    tag.addEventListener("click", () => select(primitive));
    layer.appendChild(tag);
    const width = tag.offsetWidth, height = tag.offsetHeight;
    let top = v - height;
    const overlaps = (b) => u - width / 2 < b.right && u + width / 2 > b.left && top < b.bottom && top + height > b.top;
    for (let tries = 0; tries < 40 && placed.some(overlaps); tries++) top -= height + 2;
    tag.style.top = `${top + height}px`;
    placed.push({ left: u - width / 2, right: u + width / 2, top, bottom: top + height });
  }
}

function primitiveCentres() {  // mean of each primitive's displayed points: where its tag goes
  const sums = new Map();
  for (let i = 0; i < state.n; i++) {
    const id = state.prim[i];
    if (id < 0) continue;
    let s = sums.get(id);
    if (!s) { s = [0, 0, 0, 0]; sums.set(id, s); }
    s[0] += state.xyz[3 * i]; s[1] += state.xyz[3 * i + 1]; s[2] += state.xyz[3 * i + 2]; s[3] += 1;
  }
  const centres = new Map();
  state.primitiveSizes = new Map();
  for (const [id, s] of sums) {
    centres.set(id, [s[0] / s[3], s[1] / s[3], s[2] / s[3]]);
    state.primitiveSizes.set(id, s[3]);
  }
  return centres;
}

async function select(primitive) {
  state.selected = primitive;
  draw();
  const body = $("detail-body");
  body.replaceChildren();
  const hyps = state.byPrimitive.get(primitive) || [];
  const head = document.createElement("p");
  head.textContent = `primitive ${primitive}: ${hyps.length} hypothes${hyps.length === 1 ? "is" : "es"}`;
  body.appendChild(head);
  for (const hyp of hyps) {
    let full = hyp;
    try { full = await getJSON(`v1/hypotheses/${encodeURIComponent(hyp.id)}`); } catch (e) { setStatus(e.message); }
    body.appendChild(describe(full));
  }
}

function describe(hyp) {
  const box = document.createElement("section");
  const title = document.createElement("h3");
  title.textContent = `${hyp.affordance} — confidence ${(hyp.confidence ?? 0).toFixed(2)} (${hyp.state || "hypothesis"})`;
  box.appendChild(title);
  const conditions = hyp.explanation || [];
  if (Array.isArray(conditions) && conditions.length) {
    const table = document.createElement("table");
    table.innerHTML = "<tr><th>condition</th><th>measured</th><th>threshold</th><th>margin</th></tr>";
    const unit = (c) => (c.unit ? ` ${c.unit}` : "");
    const number = (x) => (typeof x === "number" ? Number(x.toPrecision(4)).toString() : x ?? "");
    for (const c of conditions) {
      const row = table.insertRow();
      row.insertCell().textContent = c.condition || JSON.stringify(c);
      row.insertCell().textContent = c.measured === undefined ? "" : number(c.measured) + unit(c);
      row.insertCell().textContent = c.threshold === undefined ? "" : number(c.threshold) + unit(c);
      const margin = row.insertCell();
      margin.textContent = c.margin === undefined ? "" : number(c.margin);
      margin.className = c.passed === false ? "fail" : "ok";
    }
    box.appendChild(table);
  }
  const evidence = hyp.evidence || [];
  const list = document.createElement("p");
  list.textContent = evidence.length
    ? `evidence: ${evidence.map((e) => `${e.kind || ""} ${e.decision || ""}`.trim()).join(", ")}`
    : "no evidence yet";
  box.appendChild(list);
  return box;
}

// GET /v1/scenes/{id}/points answers an .npy file: an (M, 4) float32 array of x, y, z (m) and
// the primitive id (-1 for none). Format: magic, version, header length, a Python-dict header.
function parsePoints(buffer) {
  const bytes = new Uint8Array(buffer);
  if (bytes[0] !== 0x93 || String.fromCharCode(...bytes.slice(1, 6)) !== "NUMPY") throw new Error("points: not an .npy file");
  const major = bytes[6];
  const view = new DataView(buffer);
  const headerLength = major === 1 ? view.getUint16(8, true) : view.getUint32(8, true);
  const start = (major === 1 ? 10 : 12) + headerLength;
  const header = new TextDecoder().decode(bytes.slice(major === 1 ? 10 : 12, start));
  if (!header.includes("'<f4'") || header.includes("'fortran_order': True")) throw new Error(`points: unexpected array ${header.trim()}`);
  const n = (buffer.byteLength - start) / 16;
  const values = new Float32Array(buffer.slice(start));
  const xyz = new Float32Array(3 * n), prim = new Int32Array(n);
  for (let i = 0; i < n; i++) {
    xyz[3 * i] = values[4 * i]; xyz[3 * i + 1] = values[4 * i + 1]; xyz[3 * i + 2] = values[4 * i + 2];
    prim[i] = Math.round(values[4 * i + 3]);
  }
  return { xyz, prim, n };
}

async function loadScene(id) {
  setStatus(`loading scene ${id}…`);
  state.selected = null;
  $("detail-body").replaceChildren();
  const scene = await getJSON(`v1/scenes/${encodeURIComponent(id)}`);
  const response = await fetch(`v1/scenes/${encodeURIComponent(id)}/points?max_points=${MAX_POINTS}`, { headers: headers() });
  if (!response.ok) throw new Error(`points of scene ${id}: ${response.status}`);
  const { xyz, prim, n } = parsePoints(await response.arrayBuffer());
  state.xyz = xyz;
  state.prim = prim;
  state.n = n;
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < n; i++) for (let k = 0; k < 3; k++) {
    const c = state.xyz[3 * i + k];
    if (c < lo[k]) lo[k] = c;
    if (c > hi[k]) hi[k] = c;
  }
  state.centre = lo.map((c, k) => (c + hi[k]) / 2);
  state.radius = Math.max(0.1, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
  state.basis = basisFromUp(scene.up || [0, 0, 1]);
  state.primitiveCentres = primitiveCentres();
  state.hypotheses = await getAll(`v1/scenes/${encodeURIComponent(id)}/hypotheses?limit=500`);
  state.byPrimitive = new Map();
  for (const hyp of state.hypotheses) {
    if (!state.byPrimitive.has(hyp.primitive)) state.byPrimitive.set(hyp.primitive, []);
    state.byPrimitive.get(hyp.primitive).push(hyp);
  }
  const names = [...new Set(state.hypotheses.map((h) => h.affordance))].sort();
  const select = $("affordance");
  const current = select.value;
  select.replaceChildren(new Option("all", ""), ...names.map((a) => new Option(a, a)));
  if (names.includes(current)) select.value = current;
  draw();
  document.body.dataset.loaded = id;
  setStatus(`${n.toLocaleString()} points shown, ${state.hypotheses.length} hypotheses`);
}

function pick(event) {  // the primitive of the drawn point nearest to the click (within 6 px)
  if (!state.screen) return;
  const canvas = $("points");
  const rect = canvas.getBoundingClientRect();
  const u = Math.round(event.clientX - rect.left), v = Math.round(event.clientY - rect.top);
  let best = -1, bestD = 37;
  for (let i = 0; i < state.n; i++) {
    const k = state.screen[i];
    if (k < 0 || state.prim[i] < 0) continue;
    const du = (k % canvas.width) - u, dv = Math.floor(k / canvas.width) - v, d = du * du + dv * dv;
    if (d < bestD) { bestD = d; best = state.prim[i]; }
  }
  if (best >= 0) select(best);
}

function wire() {
  const canvas = $("points");
  let drag = null, moved = false;
  canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; moved = false; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag[0], dy = e.clientY - drag[1];
    if (Math.abs(dx) + Math.abs(dy) > 2) moved = true;
    state.yaw -= dx * 0.01;
    state.pitch = Math.max(-1.5, Math.min(1.5, state.pitch + dy * 0.01));
    drag = [e.clientX, e.clientY];
    draw();
  });
  canvas.addEventListener("pointerup", (e) => { if (!moved) pick(e); drag = null; });
  canvas.addEventListener("wheel", (e) => { e.preventDefault(); state.zoom *= Math.exp(-e.deltaY * 0.001); draw(); }, { passive: false });
  $("affordance").addEventListener("change", draw);
  $("confidence").addEventListener("input", () => { $("confidence-value").textContent = Number($("confidence").value).toFixed(2); draw(); });
  $("scene").addEventListener("change", () => loadScene($("scene").value).catch((e) => setStatus(e.message)));
  $("token").value = sessionStorage.getItem("afford-token") || "";
  $("token").addEventListener("change", () => { sessionStorage.setItem("afford-token", $("token").value); start(); });
  window.addEventListener("resize", draw);
}

async function start() {
  try {
    const scenes = await getAll("v1/scenes?limit=100");
    const ready = scenes.filter((s) => s.state === "ready");
    const picker = $("scene");
    picker.replaceChildren(...ready.map((s) => new Option(`${s.id}: ${s.name}`, s.id)));
    if (!ready.length) { setStatus("no processed scene yet: POST one to /v1/scenes"); return; }
    const wanted = new URLSearchParams(location.search).get("scene");
    picker.value = ready.some((s) => String(s.id) === wanted) ? wanted : ready[0].id;
    await loadScene(picker.value);
  } catch (e) {
    setStatus(e.message);
  }
}

wire();
start();
