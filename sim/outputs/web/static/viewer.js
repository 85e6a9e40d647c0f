/* viewer.js: draws a lyapunov-arm scene document (sim.outputs.web.replay.SceneDocument)
 * with raw WebGL 1 and plays it. The document is, in this order: window.SCENE_DOCUMENT
 * (set inline before this script), a replay; the JSON at ?data=URL, a replay; or with
 * ?live=1, "scene.json" and then its frames as Server-Sent Events from "events".
 * #t=SECONDS in the URL seeks a replay there once loaded. window.viewer is the API the
 * project's browser tests drive. */
'use strict';

(() => {
const GHOST_ALPHA = 0.35;
const TARGET_RADIUS = 0.05; // [m]
const TARGET_RGBA = [0.1, 0.7, 0.2, 1];
const TRAIL_RGBA = [1, 0.65, 0.16, 1];
const TRAIL_WIDTH = 3; // [CSS px]
const BACKGROUND = [0xf4 / 255, 0xf4 / 255, 0xf4 / 255];
const AMBIENT = 0.4; // the rest of the light is the directional one's
const DEFAULT_CAMERA = { lookat: [0, 0, 0], distance: 5, azimuth: 90, elevation: -90, fovy: 45 };
const DEG = Math.PI / 180;

const $ = (id) => document.getElementById(id);
const ui = {
  canvas: $('view'), readout: $('readout'), title: $('title'), subtitle: $('subtitle'), values: $('values'),
  status: $('status'), play: $('play'), restart: $('restart'), timeline: $('timeline'),
  slider: $('slider'), marks: $('marks'), state: $('state'), speed: $('speed'),
  clock: $('clock'), resetView: $('reset-view'), message: $('message'),
};

// The frame drawn now, whichever mode supplied it.
const current = { index: -1, t: null, pose: null, ee: null, values: null };

let gl, renderer; // the context; its programs, meshes and trail (initGL)
let scene; // what the document draws (buildScene)
let camera; // the orbit camera now: a copy of the document's, then moved
let replay = null, live = null; // the mode's state (startReplay, startLive)
let drawScheduled = false;

// ---- the test API

const api = {
  ready: false,
  mode: null,
  errors: [],
  frames: () => (replay ? replay.t.length : live ? live.received : 0),
  restarts: () => (live ? live.restarts : 0), // live runs begun again since the page opened
  time: () => current.t,
  frame: () => current.index,
  playing: () => (replay ? replay.playing : live ? live.state === 'running' : false),
  play: () => (replay ? playReplay() : live && sendControl('play', null)),
  pause: () => (replay ? pauseReplay() : live && sendControl('pause', null)),
  seek: (t) => { if (replay) seekReplay(Number(t)); },
  hand: () => (current.ee ? [...current.ee] : null),
  pose: (i) => {
    const pose = current.pose || (scene && scene.initialPose);
    return pose && i >= 0 && i < pose.length / 7 ? pose.slice(7 * i, 7 * i + 7) : null;
  },
};
window.viewer = api;

const messageOf = (error) => (error instanceof Error ? error.message : String(error));

/** Record an error for the tests, log it, and show it over the page. */
function reportError(error) {
  const text = messageOf(error);
  api.errors.push(text);
  console.error('viewer: ' + text);
  ui.message.textContent = ui.message.hidden ? text : ui.message.textContent + '\n' + text;
  ui.message.hidden = false;
}

// ---- matrices

// 4x4 matrices are column-major Float32Arrays, as uniformMatrix4fv takes them.

function multiply(a, b) {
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

function perspective(fovyDeg, aspect, near, far) {
  const f = 1 / Math.tan((fovyDeg * DEG) / 2);
  const out = new Float32Array(16);
  out[0] = f / aspect;
  out[5] = f;
  out[10] = (far + near) / (near - far);
  out[11] = -1;
  out[14] = (2 * far * near) / (near - far);
  return out;
}

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

/** Row-major 3x3 rotation of MuJoCo's quaternion (w, x, y, z), normalised first. */
function rotation(q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  if (!(n > 0)) return [1, 0, 0, 0, 1, 0, 0, 0, 1];
  const w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
  return [
    1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
    2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
    2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
  ];
}

/** Model and normal matrices of a part at world pose (pos, R), moved by its offsetZ along
 *  the pose's z and scaled along its axes. The normal matrix R S^-1 is the inverse
 *  transpose of R S: normals stay normal to a scaled surface. */
function partMatrices(pos, R, part) {
  const model = new Float32Array(16);
  const normal = new Float32Array(9);
  for (let c = 0; c < 3; c++) {
    for (let r = 0; r < 3; r++) {
      model[c * 4 + r] = R[r * 3 + c] * part.scale[c];
      normal[c * 3 + r] = R[r * 3 + c] / part.scale[c];
    }
  }
  for (let r = 0; r < 3; r++) model[12 + r] = pos[r] + R[r * 3 + 2] * part.offsetZ;
  model[15] = 1;
  return { model, normal };
}

/** The orbit camera's axes and eye, as MuJoCo's free camera has them: forward from
 *  azimuth and elevation, up in the plane of forward and z (so straight down works). */
function cameraFrame(cam) {
  const a = cam.azimuth * DEG, e = cam.elevation * DEG;
  const forward = [Math.cos(e) * Math.cos(a), Math.cos(e) * Math.sin(a), Math.sin(e)];
  const up = [-Math.sin(e) * Math.cos(a), -Math.sin(e) * Math.sin(a), Math.cos(e)];
  const right = cross(forward, up);
  const eye = cam.lookat.map((v, k) => v - cam.distance * forward[k]);
  return { forward, up, right, eye };
}

function viewMatrix({ forward, up, right, eye }) {
  const m = new Float32Array(16);
  for (let k = 0; k < 3; k++) {
    m[k * 4] = right[k];
    m[k * 4 + 1] = up[k];
    m[k * 4 + 2] = -forward[k];
  }
  m[12] = -dot(right, eye);
  m[13] = -dot(up, eye);
  m[14] = dot(forward, eye);
  m[15] = 1;
  return m;
}

// ---- WebGL

const MESH_VERTEX = `
attribute vec3 aPos, aNormal;
uniform mat4 uViewProj, uModel;
uniform mat3 uNormal;
varying vec3 vNormal;
void main() {
  vNormal = uNormal * aNormal;
  gl_Position = uViewProj * uModel * vec4(aPos, 1.0);
}`;
const MESH_FRAGMENT = `
precision mediump float;
uniform vec4 uColor;
uniform vec3 uLight;
uniform float uAmbient;
varying vec3 vNormal;
void main() {
  vec3 n = normalize(vNormal);
  if (!gl_FrontFacing) n = -n; // the plane is seen from both sides
  float diffuse = max(dot(n, uLight), 0.0);
  gl_FragColor = vec4(uColor.rgb * (uAmbient + (1.0 - uAmbient) * diffuse), uColor.a);
}`;
// The trail as a ribbon of constant width on screen: each point is drawn twice, pushed
// to either side (aSide) across the on-screen direction to its neighbour (aOther).
const TRAIL_VERTEX = `
attribute vec3 aPos, aOther;
attribute float aSide;
uniform mat4 uViewProj;
uniform vec2 uViewport;
uniform float uWidth;
void main() {
  vec4 a = uViewProj * vec4(aPos, 1.0);
  vec4 b = uViewProj * vec4(aOther, 1.0);
  vec2 d = (b.xy / b.w - a.xy / a.w) * uViewport;
  float len = length(d);
  vec2 across = len > 1e-6 ? vec2(-d.y, d.x) / len : vec2(0.0);
  a.xy += across * aSide * uWidth / uViewport * a.w;
  gl_Position = a;
}`;
const TRAIL_FRAGMENT = `
precision mediump float;
uniform vec4 uColor;
void main() { gl_FragColor = uColor; }`;

function compile(type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    throw new Error('shader: ' + gl.getShaderInfoLog(shader));
  }
  return shader;
}

/** A linked program, its attributes at locations 0, 1, ... in order, and its uniforms. */
function program(vertex, fragment, attributes, uniforms) {
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl.VERTEX_SHADER, vertex));
  gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fragment));
  attributes.forEach((name, k) => gl.bindAttribLocation(p, k, name));
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error('program: ' + gl.getProgramInfoLog(p));
  const u = {};
  for (const name of uniforms) u[name] = gl.getUniformLocation(p, name);
  return { program: p, u };
}

/** Feed attributes 0, 1, ... from consecutive float fields of `sizes` in `buffer`. */
function bindAttributes(buffer, sizes) {
  const stride = 4 * sizes.reduce((a, b) => a + b);
  gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
  let offset = 0;
  sizes.forEach((size, k) => {
    gl.enableVertexAttribArray(k);
    gl.vertexAttribPointer(k, size, gl.FLOAT, false, stride, offset);
    offset += 4 * size;
  });
}

/** A mesh from interleaved (position, normal) vertices and triangle indices. */
function mesh(vertices, indices) {
  const vbo = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, vbo);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(vertices), gl.STATIC_DRAW);
  const ibo = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, new Uint16Array(indices), gl.STATIC_DRAW);
  return { vbo, ibo, count: indices.length };
}

// The unit meshes. Triangles run counter-clockwise seen from outside, for culling.

/** The cube [-1, 1]^3: a box's size is its half-extents. */
function boxMesh() {
  const v = [], idx = [];
  // Each face's normal n and axes u, w with u x w = n: corners in (u, w) order are CCW.
  const faces = [
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[-1, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[0, 1, 0], [0, 0, 1], [1, 0, 0]], [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]], [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
  ];
  for (const [n, u, w] of faces) {
    const base = v.length / 6;
    for (const [a, b] of [[-1, -1], [1, -1], [1, 1], [-1, 1]]) {
      for (let k = 0; k < 3; k++) v.push(n[k] + a * u[k] + b * w[k]);
      v.push(...n);
    }
    idx.push(base, base + 1, base + 2, base, base + 2, base + 3);
  }
  return mesh(v, idx);
}

/** The unit sphere, by latitude (stacks, from +z down) and longitude (slices). */
function sphereMesh(slices = 16, stacks = 12) {
  const v = [], idx = [];
  for (let i = 0; i <= stacks; i++) {
    const theta = (i / stacks) * Math.PI;
    for (let j = 0; j <= slices; j++) {
      const phi = (j / slices) * 2 * Math.PI;
      const p = [Math.sin(theta) * Math.cos(phi), Math.sin(theta) * Math.sin(phi), Math.cos(theta)];
      v.push(...p, ...p);
    }
  }
  for (let i = 0; i < stacks; i++) {
    for (let j = 0; j < slices; j++) {
      const a = i * (slices + 1) + j, b = a + slices + 1;
      idx.push(a, b, b + 1, a, b + 1, a + 1);
    }
  }
  return mesh(v, idx);
}

/** The cylinder of radius 1 from z = -1 to 1, sides and caps. */
function cylinderMesh(slices = 24) {
  const v = [], idx = [];
  const ring = (j) => [Math.cos((j / slices) * 2 * Math.PI), Math.sin((j / slices) * 2 * Math.PI)];
  for (let j = 0; j <= slices; j++) {
    const [x, y] = ring(j);
    v.push(x, y, -1, x, y, 0, x, y, 1, x, y, 0);
  }
  for (let j = 0; j < slices; j++) {
    const a = 2 * j; // bottom, top of this edge; a + 2, a + 3 of the next
    idx.push(a, a + 2, a + 3, a, a + 3, a + 1);
  }
  for (const z of [1, -1]) {
    const centre = v.length / 6;
    v.push(0, 0, z, 0, 0, z);
    for (let j = 0; j <= slices; j++) v.push(...ring(j), z, 0, 0, z);
    for (let j = 0; j < slices; j++) {
      const a = centre + 1 + j;
      idx.push(...(z > 0 ? [centre, a, a + 1] : [centre, a + 1, a]));
    }
  }
  return mesh(v, idx);
}

/** The square [-1, 1]^2 at z = 0, facing +z: a plane. */
function quadMesh() {
  return mesh([-1, -1, 0, 0, 0, 1, 1, -1, 0, 0, 0, 1, 1, 1, 0, 0, 0, 1, -1, 1, 0, 0, 0, 1], [0, 1, 2, 0, 2, 3]);
}

/** The end-effector's trail, a ribbon through the first n points pushed: each point is
 *  two vertices of (position, neighbour, side). */
class Trail {
  constructor() {
    this.buffer = gl.createBuffer();
    this.data = new Float32Array(14 * 1024);
    this.allocated = 0; // floats the GL buffer holds
    this.clear();
  }

  clear() {
    this.points = 0;
    this.last = null;
    this.dirtyFrom = 0; // the first point whose vertices the GL buffer lacks
  }

  /** Add p unless it repeats the last point (a ribbon cannot widen across a zero-length
   *  step); the number of points. */
  push(p) {
    const last = this.last;
    if (last && Math.hypot(p[0] - last[0], p[1] - last[1], p[2] - last[2]) < 1e-9) return this.points;
    if (14 * (this.points + 1) > this.data.length) {
      const bigger = new Float32Array(this.data.length * 2);
      bigger.set(this.data);
      this.data = bigger;
    }
    const i = this.points;
    if (last) {
      // The last point's neighbour becomes p; p's is the last point, looked at backwards.
      this.write(i - 1, last, p, 1);
      this.write(i, p, last, -1);
      this.dirtyFrom = Math.min(this.dirtyFrom, i - 1);
    } else {
      this.write(0, p, p, 1);
      this.dirtyFrom = 0;
    }
    this.last = p.slice(0, 3);
    this.points = i + 1;
    return this.points;
  }

  write(i, p, other, sign) {
    for (let k = 0; k < 2; k++) {
      const o = 14 * i + 7 * k;
      this.data.set([p[0], p[1], p[2], other[0], other[1], other[2], sign * (2 * k - 1)], o);
    }
  }

  /** Send what changed to the GL buffer (all of it where the array grew). */
  upload() {
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffer);
    if (this.allocated < this.data.length) {
      gl.bufferData(gl.ARRAY_BUFFER, this.data, gl.DYNAMIC_DRAW);
      this.allocated = this.data.length;
    } else if (this.dirtyFrom < this.points) {
      gl.bufferSubData(gl.ARRAY_BUFFER, 14 * 4 * this.dirtyFrom, this.data.subarray(14 * this.dirtyFrom, 14 * this.points));
    }
    this.dirtyFrom = this.points;
  }
}

function initGL() {
  // The drawing stays readable after it is shown: tests may read the canvas' pixels.
  gl = ui.canvas.getContext('webgl', { preserveDrawingBuffer: true });
  if (!gl) throw new Error('this browser gives no WebGL context: the 3D view cannot be drawn');
  renderer = {
    mesh: program(MESH_VERTEX, MESH_FRAGMENT, ['aPos', 'aNormal'],
      ['uViewProj', 'uModel', 'uNormal', 'uColor', 'uLight', 'uAmbient']),
    trailProgram: program(TRAIL_VERTEX, TRAIL_FRAGMENT, ['aPos', 'aOther', 'aSide'],
      ['uViewProj', 'uViewport', 'uWidth', 'uColor']),
    box: boxMesh(), sphere: sphereMesh(), cylinder: cylinderMesh(), quad: quadMesh(),
    trail: new Trail(),
  };
  gl.enable(gl.DEPTH_TEST);
  gl.clearColor(...BACKGROUND, 1);
  gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
}

// ---- the document

const isNumbers = (a, n) => Array.isArray(a) && (n === undefined || a.length === n) && a.every((x) => typeof x === 'number');

/** Throw an Error naming the first thing wrong with `doc`; `withFrames` for a replay. */
function validate(doc, withFrames) {
  const fail = (what) => { throw new Error('bad scene document: ' + what); };
  if (!doc || typeof doc !== 'object') fail('not a JSON object');
  if (doc.version !== 1) fail(`version ${JSON.stringify(doc.version)}; this page reads version 1`);
  if (!Array.isArray(doc.geoms)) fail('no "geoms" list');
  doc.geoms.forEach((g, i) => {
    if (!g || typeof g.type !== 'string' || !isNumbers(g.size) || !isNumbers(g.rgba, 4) ||
        !isNumbers(g.pos, 3) || !isNumbers(g.quat, 4)) {
      fail(`geom ${i} needs a type and numbers for size, rgba (4), pos (3) and quat (4)`);
    }
  });
  for (const key of ['moving', 'ghost']) {
    const list = doc[key] || [];
    if (!Array.isArray(list) || !list.every((k) => Number.isInteger(k) && k >= 0 && k < doc.geoms.length)) {
      fail(`"${key}" must list indices into geoms`);
    }
  }
  if (doc.target != null && !isNumbers(doc.target, 3)) fail('"target" must be [x, y, z]');
  if (!Array.isArray(doc.labels || []) || !Array.isArray(doc.status || [])) fail('"labels" and "status" must be lists');
  const marks = doc.marks || [];
  if (!Array.isArray(marks) || !marks.every((m) => m && typeof m.t === 'number')) fail('"marks" must be a list of {t, kind, label}');
  if (withFrames) validateFrames(doc.frames, (doc.moving || []).length, fail);
}

function validateFrames(frames, movingCount, fail) {
  if (!frames || !isNumbers(frames.t) || frames.t.length === 0) fail('no frames to replay ("frames.t" is empty)');
  const n = frames.t.length;
  // Ascending, for the bisection in nearestFrame.
  for (let f = 1; f < n; f++) if (!(frames.t[f] >= frames.t[f - 1])) fail(`"frames.t" decreases at frame ${f}`);
  // Rows of `width` numbers each (any where null), one per frame; only poses are required.
  for (const [key, width] of [['poses', 7 * movingCount], ['ee', 3], ['values', null]]) {
    const rows = frames[key];
    if (rows == null && key !== 'poses') continue;
    if (!Array.isArray(rows) || rows.length !== n || !rows.every((r) => Array.isArray(r) && (width === null || r.length === width))) {
      fail(`"frames.${key}" must hold ${n} rows` + (width === null ? '' : ` of ${width} numbers`));
    }
  }
}

/** The meshes that draw a geom, each with its scale and offset along the geom's z. */
function partsOf(geom) {
  const s = geom.size.map((v) => Math.max(Math.abs(v), 1e-6)); // no zero scale to invert
  const r = s[0];
  const part = (m, scale, offsetZ = 0) => ({ mesh: renderer[m], scale, offsetZ });
  switch (geom.type) {
    case 'box': return [part('box', [s[0], s[1], s[2]])];
    case 'sphere': return [part('sphere', [r, r, r])];
    case 'ellipsoid': return [part('sphere', [s[0], s[1], s[2]])];
    case 'cylinder': return [part('cylinder', [r, r, s[1]])];
    case 'capsule': {
      const h = s[1];
      return [part('cylinder', [r, r, s[1]]), part('sphere', [r, r, r], h), part('sphere', [r, r, r], -h)];
    }
    case 'plane': {
      const half = (v) => (v > 1e-6 ? v : 10); // MuJoCo's infinite plane: 10 m here
      return [part('quad', [half(geom.size[0]), half(geom.size[1] ?? 0), 1])];
    }
    default: return []; // meshes and height fields: no scene of this project has one
  }
}

/** What to draw: one item per geom (its slot in a frame's poses, or -1) and the target. */
function buildScene(doc) {
  const slot = new Map((doc.moving || []).map((g, k) => [g, k]));
  const ghost = new Set(doc.ghost || []);
  const items = doc.geoms.map((g, i) => ({
    parts: partsOf(g),
    color: [g.rgba[0], g.rgba[1], g.rgba[2], ghost.has(i) ? GHOST_ALPHA : g.rgba[3]],
    slot: slot.has(i) ? slot.get(i) : -1,
    ghost: ghost.has(i),
    pos: g.pos,
    quat: g.quat,
  }));
  if (doc.target) {
    const scale = [TARGET_RADIUS, TARGET_RADIUS, TARGET_RADIUS];
    items.push({ parts: [{ mesh: renderer.sphere, scale, offsetZ: 0 }], color: TARGET_RGBA, slot: -1, pos: doc.target, quat: [1, 0, 0, 0] });
  }
  // The moving geoms' document poses, shown until a live view's first frame.
  const initialPose = (doc.moving || []).flatMap((g) => [...doc.geoms[g].pos, ...doc.geoms[g].quat]);
  return { doc, items, initialPose, marks: [] };
}

// ---- drawing

/** Match the canvas' pixels to its size on screen at the display's pixel ratio. */
function fitCanvas() {
  const ratio = window.devicePixelRatio || 1;
  const width = Math.max(1, Math.round(ui.canvas.clientWidth * ratio));
  const height = Math.max(1, Math.round(ui.canvas.clientHeight * ratio));
  if (ui.canvas.width !== width || ui.canvas.height !== height) {
    ui.canvas.width = width;
    ui.canvas.height = height;
  }
  return ratio;
}

function draw() {
  const ratio = fitCanvas();
  const { width, height } = ui.canvas;
  gl.viewport(0, 0, width, height);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);

  const frame = cameraFrame(camera);
  const near = Math.max(1e-3, camera.distance / 100);
  const viewProj = multiply(perspective(camera.fovy, width / height, near, camera.distance * 100 + 100), viewMatrix(frame));
  // Light from above, leaning towards the viewer and a little to the right, so that
  // faces turned different ways shade differently from any side.
  const light = [0, 1, 2].map((k) => (k === 2 ? 1 : 0) - 0.6 * frame.forward[k] + 0.3 * frame.right[k]);
  const norm = Math.hypot(...light);

  const { opaque, blended } = placedParts(frame.eye);
  const m = renderer.mesh;
  gl.useProgram(m.program);
  gl.uniformMatrix4fv(m.u.uViewProj, false, viewProj);
  gl.uniform3f(m.u.uLight, light[0] / norm, light[1] / norm, light[2] / norm);
  gl.uniform1f(m.u.uAmbient, AMBIENT);
  gl.disable(gl.BLEND);
  gl.depthMask(true);
  opaque.forEach(drawPart);

  drawTrail(viewProj, width, height, ratio);

  // See-through parts last, farthest first, without hiding what lies behind them.
  gl.useProgram(m.program);
  gl.enable(gl.BLEND);
  gl.depthMask(false);
  blended.sort((a, b) => b.depth - a.depth).forEach(drawPart);
  gl.depthMask(true);
}

/** Every part's matrices at the current frame's poses, split by opacity. */
function placedParts(eye) {
  const pose = current.pose || scene.initialPose;
  const opaque = [], blended = [];
  for (const item of scene.items) {
    if (item.ghost && !current.pose) continue; // its document pose is a placeholder
    const o = 7 * item.slot;
    const pos = item.slot >= 0 ? [pose[o], pose[o + 1], pose[o + 2]] : item.pos;
    const R = rotation(item.slot >= 0 ? [pose[o + 3], pose[o + 4], pose[o + 5], pose[o + 6]] : item.quat);
    for (const part of item.parts) {
      const placed = { ...partMatrices(pos, R, part), mesh: part.mesh, color: item.color };
      if (item.color[3] < 1) {
        placed.depth = Math.hypot(placed.model[12] - eye[0], placed.model[13] - eye[1], placed.model[14] - eye[2]);
        blended.push(placed);
      } else {
        opaque.push(placed);
      }
    }
  }
  return { opaque, blended };
}

function drawPart({ mesh: part, model, normal, color }) {
  const m = renderer.mesh;
  // Only the plane is open; every other mesh hides its back faces.
  if (part === renderer.quad) gl.disable(gl.CULL_FACE); else gl.enable(gl.CULL_FACE);
  gl.uniformMatrix4fv(m.u.uModel, false, model);
  gl.uniformMatrix3fv(m.u.uNormal, false, normal);
  gl.uniform4fv(m.u.uColor, color);
  bindAttributes(part.vbo, [3, 3]);
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, part.ibo);
  gl.drawElements(gl.TRIANGLES, part.count, gl.UNSIGNED_SHORT, 0);
}

function drawTrail(viewProj, width, height, ratio) {
  const trail = renderer.trail;
  const points = replay ? replay.trailPoints[current.index] || 0 : trail.points;
  if (points < 2) return;
  trail.upload();
  const t = renderer.trailProgram;
  gl.useProgram(t.program);
  gl.disable(gl.CULL_FACE);
  gl.uniformMatrix4fv(t.u.uViewProj, false, viewProj);
  gl.uniform2f(t.u.uViewport, width, height);
  gl.uniform1f(t.u.uWidth, TRAIL_WIDTH * ratio);
  gl.uniform4fv(t.u.uColor, TRAIL_RGBA);
  bindAttributes(trail.buffer, [3, 3, 1]);
  gl.drawArrays(gl.TRIANGLE_STRIP, 0, 2 * points);
  gl.disableVertexAttribArray(2); // the mesh program has no third attribute to feed it
}

/** Draw at the next animation frame (once however often asked), a playing replay's
 *  clock advanced first. */
function scheduleDraw() {
  if (drawScheduled) return;
  drawScheduled = true;
  requestAnimationFrame((now) => {
    drawScheduled = false;
    try {
      if (replay && replay.playing) advanceReplay(now);
      draw();
    } catch (error) {
      reportError(error);
      return;
    }
    if (replay && replay.playing) scheduleDraw();
  });
}

// ---- the orbit camera

function resetCamera() {
  const c = { ...DEFAULT_CAMERA, ...(scene.doc.camera || {}) };
  camera = { ...c, lookat: [...c.lookat] };
  scheduleDraw();
}

/** Left-drag orbits, right- or shift-drag pans, the wheel zooms, as MuJoCo's viewer:
 *  a drag across the window's height turns the view by 180 degrees. */
function bindCamera() {
  let drag = null;
  ui.canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  ui.canvas.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    ui.canvas.setPointerCapture(e.pointerId);
  });
  ui.canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    const h = ui.canvas.clientHeight || 1;
    if (drag.pan) {
      // World units per CSS pixel at the distance of the point looked at.
      const scale = (2 * camera.distance * Math.tan((camera.fovy * DEG) / 2)) / h;
      const { right, up } = cameraFrame(camera);
      camera.lookat = camera.lookat.map((v, k) => v + scale * (-dx * right[k] + dy * up[k]));
    } else {
      camera.azimuth -= (dx / h) * 180;
      camera.elevation = Math.min(90, Math.max(-90, camera.elevation - (dy / h) * 180));
    }
    scheduleDraw();
  });
  const end = () => { drag = null; };
  ui.canvas.addEventListener('pointerup', end);
  ui.canvas.addEventListener('pointercancel', end);
  ui.canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1; // to pixels
    camera.distance = Math.min(1e4, Math.max(1e-3, camera.distance * Math.exp(e.deltaY * lines * 0.001)));
    scheduleDraw();
  }, { passive: false });
  ui.resetView.addEventListener('click', resetCamera);
  window.addEventListener('resize', scheduleDraw);
}

// ---- the readout

/** Four significant digits, a count ("contacts") as a whole number; "-" for no number. */
const formatValue = (v, label = '') => {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '-';
  return label === 'contacts' && Number.isInteger(v) ? String(v) : v.toPrecision(4);
};

function buildReadout(doc) {
  ui.readout.hidden = false;
  ui.title.textContent = doc.title || '';
  ui.subtitle.textContent = doc.subtitle || '';
  if (doc.title) document.title = doc.title + ' - lyapunov-arm viewer';
  ui.values.replaceChildren();
  scene.valueCells = (doc.labels || []).map((label) => {
    const row = ui.values.insertRow();
    row.insertCell().textContent = label;
    const cell = row.insertCell();
    cell.textContent = '-';
    return cell;
  });
  renderStatus();
}

/** The document's status lines, and in a live view what its marks say so far. */
function renderStatus() {
  const lines = [...(scene.doc.status || [])];
  if (live && scene.marks.length) {
    const last = scene.marks[scene.marks.length - 1];
    lines.push(`marks: ${scene.marks.length}, the last ${last.kind} ${last.label} at ${formatValue(last.t)} s`);
  }
  ui.status.replaceChildren(...lines.map((text) => {
    const div = document.createElement('div');
    div.textContent = text;
    return div;
  }));
}

function renderValues() {
  const values = current.values || [];
  scene.valueCells.forEach((cell, k) => {
    cell.textContent = formatValue(values[k], scene.doc.labels[k]);
  });
}

// ---- replay

function startReplay(doc) {
  const frames = doc.frames;
  replay = {
    t: frames.t, poses: frames.poses, ee: frames.ee || null, values: frames.values || null,
    playing: false, clock: frames.t[0], anchor: null, speed: Number(ui.speed.value),
    trailPoints: new Int32Array(frames.t.length), // trail points up to each frame
  };
  const trail = renderer.trail;
  replay.t.forEach((_, f) => { replay.trailPoints[f] = replay.ee ? trail.push(replay.ee[f]) : 0; });

  const first = replay.t[0], last = replay.t[replay.t.length - 1];
  ui.slider.min = String(first);
  ui.slider.max = String(last > first ? last : first + 1);
  ui.slider.disabled = false;
  ui.play.disabled = false;
  ui.slider.addEventListener('input', () => seekReplay(Number(ui.slider.value)));
  ui.play.addEventListener('click', () => (replay.playing ? pauseReplay() : playReplay()));
  ui.speed.addEventListener('change', () => {
    replay.speed = Number(ui.speed.value);
    anchorClock();
  });
  buildMarks(doc.marks || [], first, last);

  const hash = /(?:^#|&)t=([-+0-9.eE]+)/.exec(location.hash);
  seekReplay(hash ? Number(hash[1]) : first);
}

/** The ticks under the slider, one per mark, each a button to its time. */
function buildMarks(marks, first, last) {
  const span = last > first ? last - first : 1;
  ui.marks.replaceChildren(...marks.map((mark) => {
    const tick = document.createElement('div');
    tick.className = 'mark ' + mark.kind;
    tick.title = mark.label;
    tick.dataset.t = String(mark.t);
    tick.dataset.kind = mark.kind;
    const fraction = Math.min(1, Math.max(0, (mark.t - first) / span));
    tick.style.left = (100 * fraction).toFixed(4) + '%';
    tick.addEventListener('click', () => seekReplay(mark.t));
    return tick;
  }));
}

/** The frame whose time is nearest t, by bisection. */
function nearestFrame(t) {
  const times = replay.t;
  let lo = 0, hi = times.length - 1;
  while (lo < hi) { // the first frame at or after t
    const mid = (lo + hi) >> 1;
    if (times[mid] < t) lo = mid + 1; else hi = mid;
  }
  return lo > 0 && t - times[lo - 1] < times[lo] - t ? lo - 1 : lo;
}

/** Make frame f the current one and show it everywhere but on the canvas. */
function showFrame(f) {
  current.index = f;
  current.t = replay.t[f];
  current.pose = replay.poses[f];
  current.ee = replay.ee ? replay.ee[f] : null;
  current.values = replay.values ? replay.values[f] : null;
  ui.slider.value = String(current.t);
  ui.clock.textContent = `${current.t.toFixed(2)} / ${replay.t[replay.t.length - 1].toFixed(2)} s`;
  renderValues();
}

function seekReplay(t) {
  if (!Number.isFinite(t)) return;
  const last = replay.t[replay.t.length - 1];
  replay.clock = Math.min(last, Math.max(replay.t[0], t));
  anchorClock();
  showFrame(nearestFrame(replay.clock));
  draw(); // at once: the tests read the pixels right after seek returns
}

function playReplay() {
  if (replay.playing) return;
  if (current.index === replay.t.length - 1) seekReplay(replay.t[0]); // again from the start
  replay.playing = true;
  anchorClock();
  ui.play.textContent = 'Pause';
  scheduleDraw();
}

function pauseReplay() {
  replay.playing = false;
  ui.play.textContent = 'Play';
}

/** Count the replay's clock from here and now (play, seek, a new speed) rather than add
 *  up frame steps: animation frames come irregularly, a few hundred ms apart at times
 *  in headless Chromium, seconds in a hidden tab. */
function anchorClock() {
  replay.anchor = { now: performance.now(), clock: replay.clock };
}

/** Set the replay's clock to the wall time since its anchor times the speed; at the
 *  end, show the last frame and stop. */
function advanceReplay(now) {
  const { anchor } = replay;
  const last = replay.t[replay.t.length - 1];
  // A frame's time may precede the anchor by a little: the clock never runs back.
  replay.clock = anchor.clock + Math.max(0, (now - anchor.now) / 1000) * replay.speed;
  if (replay.clock >= last) {
    replay.clock = last;
    pauseReplay();
  }
  const f = nearestFrame(replay.clock);
  if (f !== current.index) showFrame(f);
}

// ---- live

function startLive(doc) {
  live = { received: 0, restarts: 0, state: 'connecting', opened: false };
  scene.marks = [...(doc.marks || [])];
  ui.timeline.classList.add('live');
  ui.restart.hidden = false;
  ui.state.hidden = false;
  ui.play.disabled = false;
  ui.play.addEventListener('click', () => sendControl(live.state === 'running' ? 'pause' : 'play', null));
  ui.restart.addEventListener('click', () => sendControl('restart', null));
  ui.speed.addEventListener('change', () => sendControl('speed', Number(ui.speed.value)));
  showLiveState('connecting');
  renderStatus();
  draw(); // the scene at the document's poses while the first frame is on its way

  const source = new EventSource('events');
  source.onopen = () => { live.opened = true; };
  source.onmessage = (event) => {
    try {
      receiveFrame(JSON.parse(event.data));
    } catch (error) {
      reportError('live frame: ' + messageOf(error));
    }
  };
  // The browser would reconnect on its own; a run that is gone does not come back.
  source.onerror = () => {
    source.close();
    showLiveState('disconnected');
    if (!live.opened) reportError('could not connect to the live view\'s events');
  };
}

function receiveFrame(frame) {
  const count = (scene.doc.moving || []).length;
  if (!isNumbers(frame.pose, 7 * count)) throw new Error(`"pose" must hold ${7 * count} numbers`);
  if (frame.restarted) {
    renderer.trail.clear();
    scene.marks = [];
    live.received = 0;
    live.restarts += 1;
  }
  live.received += 1;
  current.index = live.received - 1;
  current.t = typeof frame.t === 'number' ? frame.t : null;
  current.pose = frame.pose;
  current.ee = isNumbers(frame.ee, 3) ? frame.ee : null;
  current.values = Array.isArray(frame.values) ? frame.values : null;
  if (current.ee) renderer.trail.push(current.ee);
  if (Array.isArray(frame.marks) && frame.marks.length) scene.marks.push(...frame.marks);
  if (frame.restarted || (frame.marks && frame.marks.length)) renderStatus();
  if (typeof frame.speed === 'number' && Number(ui.speed.value) !== frame.speed) {
    // A speed the menu lacks (`view --web --speed 8`) is added to it, so it shows.
    let option = [...ui.speed.options].find((o) => Number(o.value) === frame.speed);
    if (!option) {
      option = new Option(`${frame.speed}x`, String(frame.speed));
      ui.speed.add(option);
    }
    ui.speed.value = option.value;
  }
  if (frame.state) showLiveState(frame.state);
  ui.clock.textContent = current.t === null ? '' : `t = ${current.t.toFixed(2)} s`;
  renderValues();
  scheduleDraw();
  if (!api.ready) {
    draw();
    api.ready = true;
  }
}

function showLiveState(state) {
  live.state = state;
  ui.state.textContent = state;
  ui.state.className = state;
  ui.play.textContent = state === 'running' ? 'Pause' : state === 'paused' ? 'Resume' : 'Play';
  for (const control of [ui.play, ui.restart, ui.speed]) control.disabled = state === 'disconnected';
}

/** POST a control to the live server; its next frame tells what became of it. */
async function sendControl(action, value) {
  if (!live || live.state === 'disconnected') return;
  try {
    const response = await fetch('control', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ action, value }),
    });
    if (!response.ok) throw new Error(`${response.status} ${response.statusText}`);
  } catch (error) {
    reportError(`control "${action}" failed: ${messageOf(error)}`);
  }
}

// ---- start

async function fetchJSON(url) {
  const response = await fetch(url).catch((error) => { throw new Error(`could not load ${url}: ${error.message}`); });
  if (!response.ok) throw new Error(`could not load ${url}: ${response.status} ${response.statusText}`);
  return response.json().catch((error) => { throw new Error(`${url} is not JSON: ${error.message}`); });
}

/** The mode and how to get the document, from the page and its URL. */
function source() {
  const params = new URLSearchParams(location.search);
  if (window.SCENE_DOCUMENT !== undefined) return { mode: 'replay', load: async () => window.SCENE_DOCUMENT };
  if (params.has('data')) return { mode: 'replay', load: () => fetchJSON(params.get('data')) };
  if (params.get('live') === '1') return { mode: 'live', load: () => fetchJSON('scene.json') };
  return null;
}

async function start() {
  const how = source();
  if (!how) throw new Error('no scene to show: open this page with ?data=URL or ?live=1');
  api.mode = how.mode;
  initGL();
  const doc = await how.load();
  validate(doc, how.mode === 'replay');
  scene = buildScene(doc);
  resetCamera();
  bindCamera();
  buildReadout(doc);
  if (how.mode === 'replay') {
    startReplay(doc);
    api.ready = true;
  } else {
    startLive(doc);
  }
}

start().catch(reportError);
})();
