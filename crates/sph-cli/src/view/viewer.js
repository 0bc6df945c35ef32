// sph view: draws the particle frames `sph view` streams over its WebSocket.
// Hand-written WebGL2, no build step, nothing fetched but this server's own files.
// The frame layout is documented in crates/sph-cli/src/view/frame.rs.
"use strict";

// What a test (or a curious user, in the console) can read: frames received, the latest
// simulated time, errors seen by the page.
const state = (window.sphView = {
  connected: false, mode: null, frames: 0, drawn: 0, time: null, step: null, frame: null,
  particles: 0, flags: 0, status: "", errors: [],
});
window.addEventListener("error", (e) => state.errors.push(String(e.message || e)));
window.addEventListener("unhandledrejection", (e) => state.errors.push(String(e.reason)));

const HEADER_BYTES = 80;
const MAGIC = 0x46485053; // "SPHF" read as a little-endian u32
const FLAG_PAUSED = 1, FLAG_FINISHED = 2, FLAG_BLEW_UP = 4;
const UNITS = { speed: "m/s", pressure: "Pa", density: "kg/m³" };
const FIELDS = ["speed", "pressure", "density"];

const $ = (id) => document.getElementById(id);
let dirty = true; // redraw at the next display frame (see draw())
// Where WebGL runs on the CPU (SwiftShader, llvmpipe: no GPU), drawing takes cores from the
// solver (half its speed on a 2-core machine at the display rate, a draw of 8000 spheres at
// 1000 × 700 costing ~45 ms of CPU): there the page draws at half resolution and asks for frames
// at most 10 times a second.
let minFrameMs = 0, lastReady = 0, resolutionScale = 0;
function detectSoftwareRendering() {
  const names = [String(gl.getParameter(gl.RENDERER))];
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  if (info) names.push(String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)));
  state.renderer = names.join(" / ");
  state.software = names.some((n) => /swiftshader|llvmpipe|softpipe|software/i.test(n));
  if (state.software) {
    minFrameMs = 100;
    resolutionScale = 0.5;
    $("help").textContent = "software WebGL (no GPU): 10 frames/s, ½ resolution · drag, wheel, shift-drag";
  }
}
// Asks for the next live state once this one is on screen, and no sooner than minFrameMs after
// the last request: a slow page skips states instead of queueing them.
function requestNextFrame() {
  const wait = Math.max(0, minFrameMs - (performance.now() - lastReady));
  setTimeout(() => requestAnimationFrame(() => {
    lastReady = performance.now();
    send({ cmd: "ready" });
  }), wait);
}
const canvas = $("gl");
const gl = canvas.getContext("webgl2", { antialias: false });

function setStatus(text) {
  state.status = text;
  $("status").textContent = text;
}

// ---- Colour map: viridis, the polynomial fit by Matt Zucker (CC0), in GLSL and JS alike.
const VIRIDIS = [
  [0.2777273272234177, 0.005407344544966578, 0.3340998053353061],
  [0.1050930431085774, 1.404613529898575, 1.384590162594685],
  [-0.3308618287255563, 0.214847559468213, 0.09509516302823659],
  [-4.634230498983486, -5.799100973351585, -19.33244095627987],
  [6.228269936347081, 14.17993336680509, 56.69055260068105],
  [4.776384997670288, -13.74514537774601, -65.35303263337234],
  [-5.435455855934631, 4.645852612178535, 26.3124352495832],
];
const vec3 = (c) => `vec3(${c.join(", ")})`;
function viridis(t) {
  return [0, 1, 2].map((k) => {
    let v = VIRIDIS[6][k];
    for (let i = 5; i >= 0; i--) v = VIRIDIS[i][k] + t * v;
    return Math.max(0, Math.min(1, v));
  });
}

// ---- Shaders: shaded spheres as point sprites, and the domain's outline.
const POINT_VS = `#version 300 es
layout(location = 0) in vec3 a_position; // u16 normalised to [0, 1] within the frame's box
layout(location = 1) in float a_value;   // u16 normalised to [0, 1] within the field's range
uniform mat4 u_viewProjection;
uniform vec3 u_boxMin, u_boxExtent;
uniform float u_radius, u_pixelsPerUnit;
out float v_value;
void main() {
  vec4 clip = u_viewProjection * vec4(u_boxMin + a_position * u_boxExtent, 1.0);
  gl_Position = clip;
  gl_PointSize = clamp(2.0 * u_radius * u_pixelsPerUnit / clip.w, 1.5, 256.0);
  v_value = a_value;
}`;
const POINT_FS = `#version 300 es
precision highp float;
in float v_value;
out vec4 colour;
vec3 viridis(float t) {
  return ${vec3(VIRIDIS[0])} + t * (${vec3(VIRIDIS[1])} + t * (${vec3(VIRIDIS[2])} + t * (${vec3(VIRIDIS[3])}
    + t * (${vec3(VIRIDIS[4])} + t * (${vec3(VIRIDIS[5])} + t * ${vec3(VIRIDIS[6])})))));
}
void main() {
  vec2 d = gl_PointCoord * 2.0 - 1.0;
  float r2 = dot(d, d);
  if (r2 > 1.0) discard;
  vec3 normal = vec3(d.x, -d.y, sqrt(1.0 - r2));
  vec3 light = normalize(vec3(0.4, 0.7, 0.6));
  float diffuse = max(dot(normal, light), 0.0);
  float specular = pow(max(dot(reflect(-light, normal), vec3(0.0, 0.0, 1.0)), 0.0), 24.0);
  vec3 base = clamp(viridis(clamp(v_value, 0.0, 1.0)), 0.0, 1.0);
  colour = vec4(base * (0.35 + 0.65 * diffuse) + 0.25 * specular, 1.0);
}`;
const LINE_VS = `#version 300 es
layout(location = 0) in vec3 a_position;
uniform mat4 u_viewProjection;
void main() { gl_Position = u_viewProjection * vec4(a_position, 1.0); }`;
const LINE_FS = `#version 300 es
precision mediump float;
out vec4 colour;
void main() { colour = vec4(0.55, 0.6, 0.68, 1.0); }`;

function program(vs, fs) {
  const compile = (type, source) => {
    const shader = gl.createShader(type);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
    return shader;
  };
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl.VERTEX_SHADER, vs));
  gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
  const uniforms = {};
  for (let i = 0; i < gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS); i++) {
    const name = gl.getActiveUniform(p, i).name;
    uniforms[name] = gl.getUniformLocation(p, name);
  }
  return { p, uniforms };
}

// ---- Camera: orbit around the domain's centre.
const camera = { yaw: -0.6, pitch: 0.45, distance: 3, target: [0, 0, 0], fov: (45 * Math.PI) / 180 };
function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function normalise(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function eye() {
  const c = Math.cos(camera.pitch);
  return [
    camera.target[0] + camera.distance * c * Math.sin(camera.yaw),
    camera.target[1] + camera.distance * Math.sin(camera.pitch),
    camera.target[2] + camera.distance * c * Math.cos(camera.yaw),
  ];
}
// Column-major 4×4, as WebGL takes it.
function viewProjection(aspect) {
  const e = eye();
  const f = normalise(sub(camera.target, e));
  const s = normalise(cross(f, [0, 1, 0]));
  const u = cross(s, f);
  const view = [s[0], u[0], -f[0], 0, s[1], u[1], -f[1], 0, s[2], u[2], -f[2], 0,
    -dot(s, e), -dot(u, e), dot(f, e), 1];
  const near = camera.distance * 0.01, far = camera.distance * 10;
  const t = 1 / Math.tan(camera.fov / 2);
  const proj = [t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1,
    0, 0, (2 * far * near) / (near - far), 0];
  const m = new Float32Array(16);
  for (let c = 0; c < 4; c++)
    for (let r = 0; r < 4; r++) {
      let v = 0;
      for (let k = 0; k < 4; k++) v += proj[k * 4 + r] * view[c * 4 + k];
      m[c * 4 + r] = v;
    }
  return m;
}

let drag = null;
canvas.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey }; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener("pointerup", () => { drag = null; });
canvas.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) {
    const f = normalise(sub(camera.target, eye()));
    const s = normalise(cross(f, [0, 1, 0]));
    const u = cross(s, f);
    const k = camera.distance * 0.0015;
    for (let i = 0; i < 3; i++) camera.target[i] += (-dx * s[i] + dy * u[i]) * k;
  } else {
    camera.yaw -= dx * 0.008;
    camera.pitch = Math.max(-1.5, Math.min(1.5, camera.pitch + dy * 0.008));
  }
  dirty = true;
});
canvas.addEventListener("wheel", (e) => { e.preventDefault(); camera.distance *= Math.exp(e.deltaY * 0.001); dirty = true; }, { passive: false });

// ---- Scene state.
let hello = null;
let particles = null; // { count, boxMin, boxExtent }
let points, lines, pointArray, positionBuffer, valueBuffer, lineArray, lineBuffer;
let lineVertices = 0;

function setupGl() {
  points = program(POINT_VS, POINT_FS);
  lines = program(LINE_VS, LINE_FS);
  pointArray = gl.createVertexArray();
  gl.bindVertexArray(pointArray);
  positionBuffer = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, positionBuffer);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribPointer(0, 3, gl.UNSIGNED_SHORT, true, 0, 0);
  valueBuffer = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, valueBuffer);
  gl.enableVertexAttribArray(1);
  gl.vertexAttribPointer(1, 1, gl.UNSIGNED_SHORT, true, 0, 0);
  lineArray = gl.createVertexArray();
  gl.bindVertexArray(lineArray);
  lineBuffer = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, lineBuffer);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
  gl.bindVertexArray(null);
  gl.enable(gl.DEPTH_TEST);
}

function outline(lo, hi) {
  const corner = (i) => [i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]];
  const edges = [];
  for (let i = 0; i < 8; i++)
    for (const bit of [1, 2, 4]) if (!(i & bit)) edges.push(...corner(i), ...corner(i | bit));
  gl.bindBuffer(gl.ARRAY_BUFFER, lineBuffer);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(edges), gl.STATIC_DRAW);
  lineVertices = edges.length / 3;
}

function drawColourBar() {
  const bar = $("bar"), c = bar.getContext("2d");
  for (let y = 0; y < bar.height; y++) {
    const [r, g, b] = viridis(1 - y / (bar.height - 1));
    c.fillStyle = `rgb(${r * 255},${g * 255},${b * 255})`;
    c.fillRect(0, y, bar.width, 1);
  }
}

function format(v) {
  const a = Math.abs(v);
  return a !== 0 && (a >= 1e5 || a < 1e-2) ? v.toExponential(2) : v.toPrecision(4);
}

function onHello(m) {
  hello = m;
  state.mode = m.mode;
  state.particles = m.particles;
  $("scene").textContent = `${m.scene}` + (m.method ? ` · ${m.method}` : "") + (m.mode === "playback" ? " · playback" : "");
  $("count").textContent = m.particles.toLocaleString("en");
  const lo = m.domain_min, hi = m.domain_max;
  camera.target = [0, 1, 2].map((k) => 0.5 * (lo[k] + hi[k]));
  camera.distance = 1.3 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) + 1e-6;
  outline(lo, hi);
  dirty = true;
  const playback = m.mode === "playback";
  $("step").hidden = playback;
  $("restart").hidden = playback;
  $("slider").hidden = !playback;
  $("stepLabel").textContent = playback ? "frame" : "step";
  $("rate").parentElement.hidden = false;
  if (playback) {
    $("slider").max = String(Math.max(0, m.frames - 1));
    $("pause").textContent = "Pause";
    playing = true;
    seek(0);
  }
  send({ cmd: "field", name: $("field").value });
}

function onFrame(buffer) {
  const view = new DataView(buffer);
  if (buffer.byteLength < HEADER_BYTES || view.getUint32(0, true) !== MAGIC) {
    state.errors.push("a message that is not a frame");
    return;
  }
  const n = view.getUint32(4, true);
  const f32 = (k) => view.getFloat32(k, true);
  const time = view.getFloat64(8, true), step = view.getFloat64(16, true);
  const rate = f32(24), vmin = f32(28), vmax = f32(32);
  const field = FIELDS[view.getUint32(36, true)] || "speed";
  const frame = view.getUint32(40, true), frames = view.getUint32(44, true);
  const boxMin = [f32(48), f32(52), f32(56)], boxMax = [f32(60), f32(64), f32(68)];
  const flags = view.getUint32(72, true);
  gl.bindBuffer(gl.ARRAY_BUFFER, positionBuffer);
  gl.bufferData(gl.ARRAY_BUFFER, new Uint16Array(buffer, HEADER_BYTES, 3 * n), gl.DYNAMIC_DRAW);
  gl.bindBuffer(gl.ARRAY_BUFFER, valueBuffer);
  gl.bufferData(gl.ARRAY_BUFFER, new Uint16Array(buffer, HEADER_BYTES + 6 * n, n), gl.DYNAMIC_DRAW);
  particles = { count: n, boxMin, boxExtent: sub(boxMax, boxMin) };
  dirty = true;
  state.frames++;
  state.time = time;
  state.step = step;
  state.flags = flags;
  state.particles = n;
  $("time").textContent = time.toFixed(4);
  $("count").textContent = n.toLocaleString("en");
  $("legendName").textContent = `${field} (${UNITS[field]})`;
  $("legendMax").textContent = format(vmax);
  $("legendMin").textContent = format(vmin);
  if (hello && hello.mode === "playback") {
    state.frame = frame;
    $("step").textContent = `${frame + 1} / ${frames}`;
    $("slider").value = String(frame);
    $("rate").textContent = "–";
    scheduleNext(frame, frames);
  } else {
    $("step").textContent = String(step);
    $("rate").textContent = rate.toFixed(1);
    $("pause").textContent = flags & FLAG_PAUSED ? "Resume" : "Pause";
    if (flags & FLAG_BLEW_UP) $("pause").disabled = true;
    else $("pause").disabled = false;
    requestNextFrame();
  }
}

// ---- Playback: the page asks for frames one after another at about 20 a second.
let playing = false, nextTimer = null, lastShown = 0;
function seek(frame) {
  clearTimeout(nextTimer);
  send({ cmd: "ready" });
  send({ cmd: "seek", frame });
}
function scheduleNext(frame, frames) {
  clearTimeout(nextTimer);
  const now = performance.now();
  const wait = Math.max(0, Math.max(50, minFrameMs) - (now - lastShown));
  lastShown = now;
  if (!playing || frames < 2) { send({ cmd: "ready" }); return; }
  nextTimer = setTimeout(() => seek((frame + 1) % frames), wait);
}

// ---- The connection.
let socket = null;
function send(message) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(message));
}
function connect() {
  socket = new WebSocket(`ws://${location.host}/ws`);
  socket.binaryType = "arraybuffer";
  socket.onopen = () => { state.connected = true; };
  socket.onclose = () => { state.connected = false; setStatus("disconnected from sph view (reload when it runs again)"); };
  socket.onmessage = (event) => {
    if (typeof event.data === "string") {
      const m = JSON.parse(event.data);
      if (m.type === "hello") onHello(m);
      else if (m.type === "status") setStatus(m.text);
    } else onFrame(event.data);
  };
}

$("pause").addEventListener("click", () => {
  if (hello && hello.mode === "playback") {
    playing = !playing;
    $("pause").textContent = playing ? "Pause" : "Play";
    if (playing && state.frame !== null) seek((state.frame + 1) % Math.max(1, hello.frames));
  } else send({ cmd: state.flags & FLAG_PAUSED ? "resume" : "pause" });
});
$("step").addEventListener("click", () => send({ cmd: "step" }));
$("restart").addEventListener("click", () => send({ cmd: "restart" }));
$("field").addEventListener("change", () => send({ cmd: "field", name: $("field").value }));
$("slider").addEventListener("input", () => {
  playing = false;
  $("pause").textContent = "Play";
  seek(Number($("slider").value));
});
window.addEventListener("keydown", (e) => {
  if (e.target.tagName === "SELECT") return;
  if (e.key === " ") { e.preventDefault(); $("pause").click(); }
  else if (e.key === "s") $("step").click();
  else if (e.key === "r") $("restart").click();
});

// ---- Drawing, at the display rate but only when something changed (a frame arrived, the
// camera moved, the window was resized): an idle page costs nothing, and where WebGL runs on
// the CPU (no GPU) it takes no more of it from the solver than needed.
function draw() {
  requestAnimationFrame(draw);
  const dpr = resolutionScale || window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; dirty = true; }
  if (!dirty) return;
  dirty = false;
  gl.viewport(0, 0, w, h);
  gl.clearColor(0.082, 0.094, 0.114, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  const vp = viewProjection(w / Math.max(1, h));
  if (lineVertices) {
    gl.useProgram(lines.p);
    gl.uniformMatrix4fv(lines.uniforms.u_viewProjection, false, vp);
    gl.bindVertexArray(lineArray);
    gl.drawArrays(gl.LINES, 0, lineVertices);
  }
  if (particles && hello) {
    gl.useProgram(points.p);
    const u = points.uniforms;
    gl.uniformMatrix4fv(u.u_viewProjection, false, vp);
    gl.uniform3fv(u.u_boxMin, particles.boxMin);
    gl.uniform3fv(u.u_boxExtent, particles.boxExtent);
    gl.uniform1f(u.u_radius, hello.radius);
    gl.uniform1f(u.u_pixelsPerUnit, h / 2 / Math.tan(camera.fov / 2));
    gl.bindVertexArray(pointArray);
    gl.drawArrays(gl.POINTS, 0, particles.count);
    state.drawn++;
  }
  gl.bindVertexArray(null);
}

if (!gl) {
  setStatus("this browser has no WebGL2: sph view cannot draw here");
  state.errors.push("no WebGL2");
} else {
  setupGl();
  detectSoftwareRendering();
  drawColourBar();
  connect();
  requestAnimationFrame(draw);
}
