// polyfem edit: the page. It draws the surface with WebGL 2, paints the selection, and sends
// selections and handle translations to the server, which owns all geometry (the positions
// drawn are the ones the server computed). window.polyfem exposes the state and a few calls
// for scripted use (tests, benchmarks).
"use strict";

const FOV = 30 * Math.PI / 180;
const ROI = 1, ANCHOR = 2, HANDLE = 4;
const $ = (id) => document.getElementById(id);

const state = {
  info: null, tris: null, pos: null, rest: null, normals: null, labels: null,
  mode: "view", ready: false, move: [0, 0, 0], moves: 0, lastMove: null, lastFinal: false,
  inflight: false, pending: null, waiters: [], frames: 0,
  cam: { center: [0, 0, 0], dist: 1, view: [0, 0, 1], up: [0, 1, 0] },
};

// -- small vector helpers ---------------------------------------------------------------
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; };

function cameraBasis() {
  const c = state.cam;
  const eye = add(c.center, mul(c.view, c.dist));
  const right = norm(cross(c.up, c.view));
  const up = cross(c.view, right);  // the picture's up, orthogonal to the view
  return { eye, right, up, back: c.view };
}

function matrices(aspect) {
  const { eye, right, up, back } = cameraBasis();
  // view matrix (column-major): rows right, up, back
  const V = [right[0], up[0], back[0], 0, right[1], up[1], back[1], 0, right[2], up[2], back[2], 0,
    -dot(right, eye), -dot(up, eye), -dot(back, eye), 1];
  const r = state.info.radius, near = Math.max(state.cam.dist - 3 * r, 1e-3 * r), far = state.cam.dist + 3 * r;
  const f = 1 / Math.tan(FOV / 2);
  const P = [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, 2 * far * near / (near - far), 0];
  return { V, P };
}

function mat4mul(A, B) {
  const C = new Array(16).fill(0);
  for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) for (let k = 0; k < 4; k++) C[j * 4 + i] += A[k * 4 + i] * B[j * 4 + k];
  return C;
}

// -- WebGL ------------------------------------------------------------------------------
const canvas = $("canvas");
// no multisampling unless ?aa=1: a software renderer (no GPU, headless Chromium) draws a
// frame of the bunny in half the time without it
const params = new URLSearchParams(location.search);
const gl = canvas.getContext("webgl2", { preserveDrawingBuffer: true, antialias: params.get("aa") === "1" });
let prog, vao, bufPos, bufNrm, bufCol, nIndex = 0;

function shader(type, src) {
  const s = gl.createShader(type);
  gl.shaderSource(s, src);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
  return s;
}

function initGL() {
  prog = gl.createProgram();
  gl.attachShader(prog, shader(gl.VERTEX_SHADER, `#version 300 es
    in vec3 p; in vec3 n; in vec3 c; uniform mat4 V; uniform mat4 P; out vec3 vn; out vec3 vc;
    void main() { vn = mat3(V) * n; vc = c; gl_Position = P * V * vec4(p, 1.0); }`));
  gl.attachShader(prog, shader(gl.FRAGMENT_SHADER, `#version 300 es
    precision highp float; in vec3 vn; in vec3 vc; out vec4 o;
    void main() { float l = abs(normalize(vn).z); o = vec4(vc * (0.3 + 0.7 * l), 1.0); }`));
  gl.linkProgram(prog);
  vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  const attr = (name, buf) => {
    const loc = gl.getAttribLocation(prog, name);
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
  };
  bufPos = gl.createBuffer(); bufNrm = gl.createBuffer(); bufCol = gl.createBuffer();
  attr("p", bufPos); attr("n", bufNrm); attr("c", bufCol);
  const ib = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, state.tris, gl.STATIC_DRAW);
  nIndex = state.tris.length;
  gl.enable(gl.DEPTH_TEST);
}

function computeNormals() {
  const P = state.pos, T = state.tris, N = state.normals;
  N.fill(0);
  for (let t = 0; t < T.length; t += 3) {
    const a = 3 * T[t], b = 3 * T[t + 1], c = 3 * T[t + 2];
    const ux = P[b] - P[a], uy = P[b + 1] - P[a + 1], uz = P[b + 2] - P[a + 2];
    const vx = P[c] - P[a], vy = P[c + 1] - P[a + 1], vz = P[c + 2] - P[a + 2];
    const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    N[a] += nx; N[a + 1] += ny; N[a + 2] += nz; N[b] += nx; N[b + 1] += ny; N[b + 2] += nz;
    N[c] += nx; N[c + 1] += ny; N[c + 2] += nz;
  }
}

let allocated = 0;
function uploadPositions() {
  computeNormals();
  // the buffers are allocated once; a frame only overwrites them
  if (allocated !== state.pos.length) {
    gl.bindBuffer(gl.ARRAY_BUFFER, bufPos); gl.bufferData(gl.ARRAY_BUFFER, state.pos, gl.DYNAMIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, bufNrm); gl.bufferData(gl.ARRAY_BUFFER, state.normals, gl.DYNAMIC_DRAW);
    allocated = state.pos.length;
    return;
  }
  gl.bindBuffer(gl.ARRAY_BUFFER, bufPos); gl.bufferSubData(gl.ARRAY_BUFFER, 0, state.pos);
  gl.bindBuffer(gl.ARRAY_BUFFER, bufNrm); gl.bufferSubData(gl.ARRAY_BUFFER, 0, state.normals);
}

function uploadColours() {
  const L = state.labels, C = new Float32Array(3 * L.length);
  for (let i = 0; i < L.length; i++) {
    let c = [0.78, 0.78, 0.78];
    if (L[i] & ROI) c = [0.95, 0.85, 0.5];
    if (L[i] & ANCHOR) c = [0.2, 0.35, 0.85];
    if (L[i] & HANDLE) c = [0.95, 0.1, 0.05];
    C[3 * i] = c[0]; C[3 * i + 1] = c[1]; C[3 * i + 2] = c[2];
  }
  gl.bindBuffer(gl.ARRAY_BUFFER, bufCol); gl.bufferData(gl.ARRAY_BUFFER, C, gl.STATIC_DRAW);
  const count = (bit) => L.reduce((s, v) => s + ((v & bit) ? 1 : 0), 0);
  $("counts").textContent = `${state.info.vertices} vertices · ROI ${count(ROI)} · anchors ${count(ANCHOR)} · handles ${count(HANDLE)}`;
}

function draw() {
  const w = Math.max(1, Math.round(canvas.clientWidth * devicePixelRatio));
  const h = Math.max(1, Math.round(canvas.clientHeight * devicePixelRatio));
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  gl.viewport(0, 0, w, h);
  gl.clearColor(1, 1, 1, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.useProgram(prog);
  const { V, P } = matrices(w / h);
  gl.uniformMatrix4fv(gl.getUniformLocation(prog, "V"), false, V);
  gl.uniformMatrix4fv(gl.getUniformLocation(prog, "P"), false, P);
  gl.bindVertexArray(vao);
  gl.drawElements(gl.TRIANGLES, nIndex, gl.UNSIGNED_INT, 0);
  state.frames++;
}

// -- projection and picking --------------------------------------------------------------
function project(p) {
  // page (client) coordinates of a 3D point as drawn
  const rect = canvas.getBoundingClientRect();
  const { V, P } = matrices(rect.width / rect.height);
  const M = mat4mul(P, V);
  const x = M[0] * p[0] + M[4] * p[1] + M[8] * p[2] + M[12];
  const y = M[1] * p[0] + M[5] * p[1] + M[9] * p[2] + M[13];
  const w = M[3] * p[0] + M[7] * p[1] + M[11] * p[2] + M[15];
  return [rect.left + (x / w + 1) / 2 * rect.width, rect.top + (1 - y / w) / 2 * rect.height];
}

function ray(clientX, clientY) {
  const rect = canvas.getBoundingClientRect();
  const nx = 2 * (clientX - rect.left) / rect.width - 1, ny = 1 - 2 * (clientY - rect.top) / rect.height;
  const { eye, right, up, back } = cameraBasis();
  const t = Math.tan(FOV / 2);
  const dir = norm(add(mul(back, -1), add(mul(right, nx * t * rect.width / rect.height), mul(up, ny * t))));
  return { o: eye, d: dir };
}

function pick(clientX, clientY) {
  // the nearest surface point under the pixel (Möller–Trumbore over every triangle)
  const { o, d } = ray(clientX, clientY), P = state.pos, T = state.tris;
  let best = Infinity, hit = null;
  for (let t = 0; t < T.length; t += 3) {
    const a = 3 * T[t], b = 3 * T[t + 1], c = 3 * T[t + 2];
    const e1 = [P[b] - P[a], P[b + 1] - P[a + 1], P[b + 2] - P[a + 2]];
    const e2 = [P[c] - P[a], P[c + 1] - P[a + 1], P[c + 2] - P[a + 2]];
    const pv = cross(d, e2), det = dot(e1, pv);
    if (Math.abs(det) < 1e-20) continue;
    const tv = [o[0] - P[a], o[1] - P[a + 1], o[2] - P[a + 2]];
    const u = dot(tv, pv) / det; if (u < 0 || u > 1) continue;
    const qv = cross(tv, e1), v = dot(d, qv) / det; if (v < 0 || u + v > 1) continue;
    const s = dot(e2, qv) / det;
    if (s > 0 && s < best) { best = s; hit = { point: add(o, mul(d, s)), tri: [T[t], T[t + 1], T[t + 2]], uv: [u, v] }; }
  }
  return hit;
}

function paint(clientX, clientY, erase) {
  const hit = pick(clientX, clientY);
  if (!hit) return;
  const bit = { roi: ROI, anchor: ANCHOR, handle: HANDLE }[state.mode];
  const r = Number($("brush").value) * state.info.radius, P = state.pos, L = state.labels;
  const touched = [];
  if (r <= 0) {
    const [u, v] = hit.uv, w = [1 - u - v, u, v];
    touched.push(hit.tri[w.indexOf(Math.max(...w))]);
  } else {
    for (let i = 0; i < L.length; i++) {
      const dx = P[3 * i] - hit.point[0], dy = P[3 * i + 1] - hit.point[1], dz = P[3 * i + 2] - hit.point[2];
      if (dx * dx + dy * dy + dz * dz <= r * r) touched.push(i);
    }
  }
  for (const i of touched) {
    if (erase) L[i] &= ~bit;
    else { L[i] |= bit; if (bit === ANCHOR) L[i] &= ~HANDLE; if (bit === HANDLE) L[i] &= ~ANCHOR; }
  }
  uploadColours();
  draw();
}

// -- server calls --------------------------------------------------------------------------
function setStatus(text, kind) {
  const s = $("status");
  s.textContent = text;
  s.className = kind || "";
}

async function getJSON(path) { const r = await fetch(path); return r.json(); }

async function post(path, body) {
  const r = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  if (!r.ok) { const e = await r.json(); throw new Error(e.error); }
  return r;
}

function selection() {
  const L = state.labels, pick = (bit) => { const out = []; for (let i = 0; i < L.length; i++) if (L[i] & bit) out.push(i); return out; };
  const roi = pick(ROI), w = $("weights").value;
  return { anchors: pick(ANCHOR), handles: pick(HANDLE), roi: roi.length ? roi : null, element: $("element").value,
    weights: w === "hard" ? null : (w === "geodesic" ? "geodesic" : Number(w)), rotations: $("rotations").value, move: [0, 0, 0] };
}

async function waitReady() {
  const t0 = performance.now();
  for (;;) {
    const s = await getJSON("/status");
    if (s.state === "building") {
      setStatus(`${s.stage || "building"}… ${((performance.now() - t0) / 1000).toFixed(1)} s`, "busy");
      await new Promise((r) => setTimeout(r, 100));
      continue;
    }
    if (s.state === "error") { state.ready = false; setStatus(s.message, "error"); return false; }
    state.ready = s.state === "ready";
    setStatus(state.ready ? `ready: ${s.message}, built in ${s.elapsed.toFixed(2)} s — drag mode moves the handles`
      : "paint handles (and anchors or an ROI), then Apply", "");
    return state.ready;
  }
}

async function apply() {
  try {
    state.ready = false;
    state.field = null;
    await post("/select", selection());
    state.move = [0, 0, 0];
    const ok = await waitReady();
    if (ok) await fetchPositions();
    return ok;
  } catch (e) { setStatus(e.message, "error"); return false; }
}

async function fetchPositions() {
  const r = await fetch("/positions");
  state.pos = new Float32Array(await r.arrayBuffer());
  const f = await fetch("/field");
  state.field = f.ok ? new Float32Array(await f.arrayBuffer()) : null;
  uploadPositions();
  draw();
}

function localMove(d) {
  // linear editing: rest + field d, the server's formula, drawn without waiting for it
  const P = state.pos, R = state.rest, F = state.field;
  for (let i = 0; i < F.length; i++) {
    const f = F[i];
    P[3 * i] = R[3 * i] + f * d[0]; P[3 * i + 1] = R[3 * i + 1] + f * d[1]; P[3 * i + 2] = R[3 * i + 2] + f * d[2];
  }
  uploadPositions();
  draw();
  state.moves++; state.lastMove = d; state.move = d;
}

async function sendMove(d, final) {
  if (state.field) {
    localMove(d);
    if (!final) { tellServer(d); return; }
    state.lastFinal = false;
    await tellServer(d, true);
    state.lastFinal = true;
    return;
  }
  return serverMove(d, final);
}

async function tellServer(d, final) {
  // the server keeps the move (Save writes it): one request in flight, the newest waits;
  // a final move is always sent and awaited
  if (state.telling && !final) { state.tellNext = d; return; }
  if (final) state.tellNext = null;  // a stale drag frame must not overwrite the final move
  while (state.telling) await state.telling;
  state.telling = (async () => {
    try { await post("/move", { d, final: !!final }); } catch (e) { setStatus(e.message, "error"); }
  })();
  await state.telling;
  state.telling = null;
  if (state.tellNext && !final) { const n = state.tellNext; state.tellNext = null; return tellServer(n); }
}

async function serverMove(d, final) {
  // one request in flight; a move asked for meanwhile waits, a newer one replaces it
  if (state.inflight) {
    if (state.pending && state.pending.final && !final) return new Promise((res) => state.waiters.push(res));
    state.pending = { d, final };
    return new Promise((res) => state.waiters.push(res));
  }
  state.inflight = true;
  try {
    const r = await post("/move", { d, final });
    state.pos = new Float32Array(await r.arrayBuffer());
    uploadPositions();
    draw();
    state.moves++; state.lastMove = d; state.lastFinal = final; state.move = d;
  } catch (e) { setStatus(e.message, "error"); }
  state.inflight = false;
  if (state.pending) { const p = state.pending; state.pending = null; return serverMove(p.d, p.final); }
  const w = state.waiters; state.waiters = []; w.forEach((res) => res());
}

// -- mouse -------------------------------------------------------------------------------------
let drag = null;
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("mousedown", (e) => {
  const turn = e.button === 2 || state.mode === "view";
  if (turn) { drag = { kind: "turn", x: e.clientX, y: e.clientY }; return; }
  if (state.mode === "drag") {
    if (!state.ready) { setStatus("Apply a selection with handles first", "error"); return; }
    const h = handleCentroid();
    const { eye, back } = cameraBasis();
    const depth = dot(sub(eye, h), back);
    const rect = canvas.getBoundingClientRect();
    drag = { kind: "move", x: e.clientX, y: e.clientY, d0: state.move.slice(), scale: 2 * depth * Math.tan(FOV / 2) / rect.height,
      basis: cameraBasis() };
    return;
  }
  drag = { kind: "paint" };
  paint(e.clientX, e.clientY, e.shiftKey);
});
window.addEventListener("mousemove", (e) => {
  if (!drag) return;
  if (drag.kind === "turn") {
    const c = state.cam, dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    const rot = (v, k, a) => add(add(mul(v, Math.cos(a)), mul(cross(k, v), Math.sin(a))), mul(k, dot(k, v) * (1 - Math.cos(a))));
    let v = rot(c.view, c.up, -dx * 0.01);
    const right = norm(cross(c.up, v));
    const v2 = rot(v, right, dy * 0.01);
    if (Math.abs(dot(v2, c.up)) < 0.98) v = v2;
    c.view = norm(v);
    draw();
  } else if (drag.kind === "move") {
    const { right, up } = drag.basis, dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    const d = add(drag.d0, mul(sub(mul(right, dx), mul(up, dy)), drag.scale));
    drag.last = d;
    sendMove(d, false);
  } else if (drag.kind === "paint") {
    paint(e.clientX, e.clientY, e.shiftKey);
  }
});
window.addEventListener("mouseup", () => {
  if (drag && drag.kind === "move" && drag.last) sendMove(drag.last, true);
  drag = null;
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  state.cam.dist *= Math.exp(0.001 * e.deltaY);
  draw();
}, { passive: false });

function handleCentroid() {
  const L = state.labels, P = state.pos;
  let c = [0, 0, 0], n = 0;
  for (let i = 0; i < L.length; i++) if (L[i] & HANDLE) { c = add(c, [P[3 * i], P[3 * i + 1], P[3 * i + 2]]); n++; }
  return n ? mul(c, 1 / n) : state.info.center;
}

function setMode(m) {
  state.mode = m;
  for (const b of document.querySelectorAll("#modes button")) b.classList.toggle("on", b.dataset.mode === m);
}

// -- start -------------------------------------------------------------------------------------
async function start() {
  if (!gl) { setStatus("this browser has no WebGL 2", "error"); return; }
  const info = await getJSON("/info");
  state.info = info;
  state.tris = new Uint32Array(await (await fetch("/triangles")).arrayBuffer());
  state.rest = new Float32Array(await (await fetch("/positions")).arrayBuffer());
  state.pos = state.rest.slice();
  state.normals = new Float32Array(state.pos.length);
  state.labels = new Uint8Array(info.vertices);
  const sel = info.selection;
  for (const i of sel.roi || []) state.labels[i] |= ROI;
  for (const i of sel.anchors) state.labels[i] |= ANCHOR;
  for (const i of sel.handles) state.labels[i] |= HANDLE;
  for (const e of info.elements) { const o = document.createElement("option"); o.value = o.textContent = e; $("element").appendChild(o); }
  $("element").value = sel.element;
  $("weights").value = sel.weights === null ? "hard" : String(sel.weights);
  $("rotations").value = sel.rotations;
  state.cam = { center: info.center, dist: info.radius / Math.sin(FOV / 2) * 1.05, view: info.view, up: info.up };
  initGL();
  uploadColours();
  setMode(sel.handles.length ? "drag" : "handle");
  if (await waitReady()) { state.move = sel.move; await fetchPositions(); }
  else draw();
  for (const b of document.querySelectorAll("#modes button")) b.onclick = () => setMode(b.dataset.mode);
  $("apply").onclick = apply;
  $("reset").onclick = () => sendMove([0, 0, 0], true);
  $("clear").onclick = () => { state.labels.fill(0); uploadColours(); draw(); };
  $("save").onclick = async () => {
    try { const r = await (await post("/save", {})).json(); setStatus(`saved ${r.files.join(", ")}`); state.saved = r.files; }
    catch (e) { setStatus(e.message, "error"); }
  };
  window.addEventListener("resize", draw);
  state.started = true;
}

async function benchmark(n, step) {
  // n handle moves one after the other, each drawn before the next is sent: updates per second
  const { right } = cameraBasis(), t0 = performance.now();
  for (let i = 1; i <= n; i++) {
    await sendMove(mul(right, step * i), false);
    await new Promise((r) => requestAnimationFrame(r));
  }
  const s = (performance.now() - t0) / 1000;
  await sendMove(mul(right, step * n), true);
  return n / s;
}

window.polyfem = { state, ready: start(), project, handleCentroid, cameraBasis, apply, sendMove, benchmark, setMode, draw };
