// The page of hapticd-view: the scene and the hand live (three.js), proxies beside the tracked
// fingertips, contacts, force arrows scaled by the device limits, the stale/calibrated state, the
// loop figures, a fading trail of the fingertips, and a status sentence for screen readers.
// With ?selftest the page checks itself: once the scene, the hand and the contacts have arrived it
// freezes the picture, reports what it drew (and where the fingertips are on the screen) to
// hapticd-view, and closes its WebSocket.
import * as THREE from 'three';

const FINGERS = ['thumb', 'index finger', 'middle finger', 'ring finger', 'little finger'];
const TRAIL = 90;  // points per fingertip trail (1.5 s at 60 frames/s)
const SKIN = new THREE.Color(0xd9a77e), STALE = new THREE.Color(0x7a7a7a);
const TIP = 0xff7a00, BACKGROUND = new THREE.Color(0x15181c);
const params = new URLSearchParams(location.search);
const selftest = params.has('selftest');
// ?selftest&minframes=N: the report waits for N timed frames of the scene (the benchmark's).
const minFrames = Number(params.get('minframes') || 0);

const view = document.getElementById('view');
const statusEl = document.getElementById('status');
const figuresEl = document.getElementById('figures');
const badgesEl = document.getElementById('badges');

// WebGL rasterised on the CPU (SwiftShader in a GPU-less headless Chromium, llvmpipe) pays for
// every pixel of every sample: there the page draws without multisampling, at one pixel per CSS
// pixel, and lights the scene with a cheaper material (Lambert instead of the physically based
// one): docs/BENCHMARKS.md, "The page's frame times". ?quality=full or ?quality=fast forces one.
function glRendererName() {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return '';
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  const lose = gl.getExtension('WEBGL_lose_context');
  if (lose) lose.loseContext();
  return name;
}
const glName = glRendererName();
const quality = params.get('quality') ||
  (/swiftshader|llvmpipe|softpipe|software/i.test(glName) ? 'fast' : 'full');
const fast = quality === 'fast';
// ?scene=0: the scene's meshes are not drawn (the benchmark's baseline: the page's own cost).
const drawScene = params.get('scene') !== '0';

const renderer = new THREE.WebGLRenderer({ antialias: !fast, preserveDrawingBuffer: selftest });
renderer.setPixelRatio(fast ? 1 : (window.devicePixelRatio || 1));
renderer.setSize(window.innerWidth, window.innerHeight);
view.appendChild(renderer.domElement);
const scene3 = new THREE.Scene();
scene3.background = BACKGROUND;
const camera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.01, 20);
camera.up.set(0, 0, 1);  // the daemon's world frame is z-up
camera.position.set(0, -0.9, 0.7);
camera.lookAt(0, 0.3, 0);
scene3.add(new THREE.HemisphereLight(0xffffff, 0x303040, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(0.5, -1, 1.5);
scene3.add(sun);
const grid = new THREE.GridHelper(1.2, 12, 0x3a4048, 0x262b31);
grid.rotation.x = Math.PI / 2;
scene3.add(grid);

// ---- scene objects ------------------------------------------------------------------------
const sceneGroup = new THREE.Group();
scene3.add(sceneGroup);
let sceneInfo = null;   // the last scene message (without its meshes)
let sceneBox = null;    // world bounds

function showScene(msg) {
  for (const c of [...sceneGroup.children]) {
    sceneGroup.remove(c);
    c.geometry.dispose();
    c.material.dispose();
  }
  sceneBox = new THREE.Box3();
  let triangles = 0;
  for (const o of msg.objects) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(o.vertices, 3));
    g.setIndex(o.triangles);
    g.computeVertexNormals();
    const [r, gr, b, a] = o.colour;
    const look = { color: new THREE.Color(r, gr, b), side: THREE.DoubleSide, transparent: a < 1,
      opacity: a };
    const m = fast ? new THREE.MeshLambertMaterial(look)
      : new THREE.MeshStandardMaterial({ ...look, roughness: 0.75, metalness: 0.05 });
    const mesh = new THREE.Mesh(g, m);
    mesh.visible = drawScene;
    // Static: its matrix is computed once here, not every frame.
    mesh.matrixAutoUpdate = false;
    mesh.position.set(...o.position);
    mesh.quaternion.set(...o.orientation);
    mesh.name = o.name;
    mesh.updateMatrix();
    sceneGroup.add(mesh);
    sceneBox.expandByPoint(new THREE.Vector3(...o.world_min));
    sceneBox.expandByPoint(new THREE.Vector3(...o.world_max));
    triangles += o.triangles.length / 3;
  }
  sceneInfo = { name: msg.name, objects: msg.objects.map(o => ({ id: o.id, name: o.name,
    triangles: o.triangles.length / 3, touch_triangles: o.touch_triangles,
    decimated: o.decimated, stiffness_n_per_m: o.stiffness_n_per_m })), triangles };
  framed = false;
}

// ---- the hand -----------------------------------------------------------------------------
const handGroup = new THREE.Group();
scene3.add(handGroup);
const skinMat = new THREE.MeshStandardMaterial({ color: SKIN, roughness: 0.6 });
const unit = new THREE.CapsuleGeometry(1, 1, 4, 12);  // scaled per phalanx
const phalanges = [];
for (let i = 0; i < 15; ++i) {
  const m = new THREE.Mesh(unit, skinMat);
  handGroup.add(m);
  phalanges.push(m);
}
// The palm: a fan over the wrist's two sides and the bases of the fingers (and the thumb's web).
const palmGeo = new THREE.BufferGeometry();
palmGeo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(8 * 3), 3));
palmGeo.setIndex([0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 1, 1, 7, 2]);
const palmMat = new THREE.MeshStandardMaterial({ color: SKIN, roughness: 0.6, side: THREE.DoubleSide });
const palm = new THREE.Mesh(palmGeo, palmMat);
palm.frustumCulled = false;
handGroup.add(palm);
function placePalm(h) {
  const v = (p) => new THREE.Vector3(p[0], p[1], p[2]);
  const wrist = v(h.wrist), thumb = v(h.phalanges[0]), index = v(h.phalanges[3]);
  const middle = v(h.phalanges[6]), ring = v(h.phalanges[9]), little = v(h.phalanges[12]);
  const across = index.clone().sub(little).multiplyScalar(0.45);
  const radial = wrist.clone().add(across), ulnar = wrist.clone().sub(across);
  const pts = [radial, index, middle, ring, little, ulnar];
  const centre = pts.reduce((a, b) => a.add(b), new THREE.Vector3()).multiplyScalar(1 / pts.length);
  const pos = palmGeo.attributes.position;
  [centre, ...pts, thumb].forEach((p, i) => pos.setXYZ(i, p.x, p.y, p.z));
  pos.needsUpdate = true;
  palmGeo.computeVertexNormals();
}
// Drawn over everything (no depth test): a fingertip stays visible behind the palm or an object.
// Transparent (at opacity 1) so that it is drawn in the last pass, after the see-through proxies.
const tipMat = new THREE.MeshBasicMaterial({ color: TIP, depthTest: false, transparent: true });
const tips = [], proxies = [], links = [], contactDots = [], normals = [], tensions = [], trails = [];
const proxyMat = new THREE.MeshBasicMaterial({ color: 0x3ddc84, wireframe: true, transparent: true,
  opacity: 0.6 });
const contactMat = new THREE.MeshBasicMaterial({ color: 0xff3040 });
for (let f = 0; f < 5; ++f) {
  const t = new THREE.Mesh(new THREE.SphereGeometry(1, 16, 12), tipMat);
  t.renderOrder = 10;
  handGroup.add(t);
  tips.push(t);
  const p = new THREE.Mesh(new THREE.SphereGeometry(1, 12, 8), proxyMat);
  scene3.add(p);
  proxies.push(p);
  const l = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(),
    new THREE.Vector3()]), new THREE.LineBasicMaterial({ color: 0x3ddc84 }));
  scene3.add(l);
  links.push(l);
  const c = new THREE.Mesh(new THREE.SphereGeometry(0.003, 10, 8), contactMat);
  scene3.add(c);
  contactDots.push(c);
  const n = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.03, 0xffe14d);
  scene3.add(n);
  normals.push(n);
  const a = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.01, 0x4dc3ff);
  scene3.add(a);
  tensions.push(a);
  const tg = new THREE.BufferGeometry();
  tg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(TRAIL * 3), 3));
  tg.setAttribute('color', new THREE.BufferAttribute(new Float32Array(TRAIL * 3), 3));
  tg.setDrawRange(0, 0);
  const tl = new THREE.Line(tg, new THREE.LineBasicMaterial({ vertexColors: true }));
  tl.frustumCulled = false;
  scene3.add(tl);
  trails.push({ line: tl, ring: [], next: 0, count: 0 });
}
const wristArrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.01,
  0xff4dd2, 0.02, 0.012);
scene3.add(wristArrow);

const up = new THREE.Vector3(0, 1, 0), va = new THREE.Vector3(), vb = new THREE.Vector3();
function placeCapsule(mesh, p) {
  va.set(p[0], p[1], p[2]);
  vb.set(p[3], p[4], p[5]);
  const r = p[6], len = va.distanceTo(vb);
  mesh.position.copy(va).add(vb).multiplyScalar(0.5);
  // CapsuleGeometry(1, 1) is 3 long along y (two caps of radius 1 and 1 between): x and z scale
  // to the radius, y to the phalanx's whole length (the caps flatten a little).
  mesh.scale.set(r, (len + 2 * r) / 3, r);
  if (len > 1e-9) mesh.quaternion.setFromUnitVectors(up, vb.sub(va).normalize());
}

const arrowVec = new THREE.Vector3();
function setArrow(arrow, from, vec, scale, maxLen) {
  const v = vec.isVector3 ? arrowVec.copy(vec) : arrowVec.set(vec[0], vec[1], vec[2]);
  const len = Math.min(v.length() * scale, maxLen);
  arrow.visible = len > 1e-4;
  if (!arrow.visible) return;
  arrow.position.copy(from);
  arrow.setDirection(v.normalize());
  arrow.setLength(len, Math.min(0.02, len * 0.3), Math.min(0.012, len * 0.2));
}

// A trail is a ring of TRAIL points written into its line's buffers in order, oldest first; the
// fade (older points into the background) is computed into a scratch colour: nothing allocated.
const TIP_COLOUR = new THREE.Color(TIP), fade = new THREE.Color();
function pushTrail(trail, p) {
  trail.ring[trail.next] = trail.ring[trail.next] || new THREE.Vector3();
  trail.ring[trail.next].copy(p);
  trail.next = (trail.next + 1) % TRAIL;
  trail.count = Math.min(trail.count + 1, TRAIL);
  const pos = trail.line.geometry.attributes.position, col = trail.line.geometry.attributes.color;
  const n = trail.count, first = (trail.next - n + TRAIL) % TRAIL;
  for (let i = 0; i < n; ++i) {
    const q = trail.ring[(first + i) % TRAIL];
    pos.setXYZ(i, q.x, q.y, q.z);
    fade.copy(BACKGROUND).lerp(TIP_COLOUR, (i + 1) / n);
    col.setXYZ(i, fade.r, fade.g, fade.b);
  }
  pos.needsUpdate = col.needsUpdate = true;
  trail.line.geometry.setDrawRange(0, n);
}

let framed = false;
function frameView(hand) {
  const box = sceneBox ? sceneBox.clone() : new THREE.Box3();
  for (const t of hand.fingertips) box.expandByPoint(new THREE.Vector3(...t));
  box.expandByPoint(new THREE.Vector3(hand.wrist[0], hand.wrist[1], hand.wrist[2]));
  const c = box.getCenter(new THREE.Vector3());
  const r = Math.max(box.getSize(new THREE.Vector3()).length() * 0.5, 0.1);
  const d = r / Math.sin(THREE.MathUtils.degToRad(camera.fov * 0.5)) * 0.95;
  camera.position.copy(c).add(new THREE.Vector3(0.25, -1, 0.75).normalize().multiplyScalar(d));
  camera.lookAt(c);
  camera.near = d / 50;
  camera.far = d * 10;
  camera.updateProjectionMatrix();
  framed = true;
}

// ---- state, status sentence ---------------------------------------------------------------
let lastFrame = null, status = null, loop = null;
const counts = { frames: 0, contactFrames: 0, touching: 0, scenes: 0 };
let spoken = '';

function objectName(id) {
  const o = sceneInfo && sceneInfo.objects.find(x => x.id === id);
  return o ? o.name : `object ${id}`;
}

function sentence() {
  if (!socketOpen && !frozen) return 'Not connected to hapticd-view: retrying.';
  if (!lastFrame) return 'Connected. Waiting for the hand from the daemon.';
  const h = lastFrame.hand, parts = [];
  parts.push(h.calibrated ? 'Hand calibrated.' : 'Hand not calibrated.');
  if (h.stale) parts.push('Hand data stale: forces are off.');
  const f = lastFrame.force;
  if (!h.stale) parts.push(f && f.enabled ? 'Forces on.' : 'Forces off.');
  const touching = {};
  for (const [i, c] of (lastFrame.contacts || []).entries()) {
    if (!c.in_contact) continue;
    (touching[objectName(c.object)] ??= []).push(FINGERS[i]);
  }
  const t = Object.entries(touching);
  if (t.length === 0) parts.push('No finger touches anything.');
  for (const [obj, fingers] of t) {
    const list = fingers.length > 1 ? fingers.slice(0, -1).join(', ') + ' and ' + fingers.at(-1)
      : fingers[0];
    parts.push(`${list[0].toUpperCase()}${list.slice(1)} ${fingers.length > 1 ? 'touch' : 'touches'} ${obj}.`);
  }
  if (!sceneInfo || sceneInfo.objects.length === 0) parts.push('No scene loaded.');
  return parts.join(' ');
}

function updateText() {
  const s = sentence();
  if (s !== spoken) {  // aria-live: only a change is announced
    statusEl.textContent = s;
    spoken = s;
  }
  const b = [];
  if (lastFrame) {
    b.push(lastFrame.hand.calibrated ? '<span class="ok">calibrated</span>'
      : '<span class="warn">not calibrated</span>');
    b.push(lastFrame.hand.stale ? '<span class="bad">stale</span>' : '<span class="ok">live</span>');
    const f = lastFrame.force;
    b.push(f && f.enabled ? '<span class="ok">forces on</span>' : '<span class="warn">forces off</span>');
  }
  badgesEl.innerHTML = b.join('');
  const lines = [];
  if (loop) {
    lines.push(`servo ${loop.rate_hz.toFixed(0)} Hz  wake-up p50 ${loop.wakeup_p50_us.toFixed(0)} us` +
      `  p99 ${loop.wakeup_p99_us.toFixed(0)} us  compute p99 ${loop.compute_p99_us.toFixed(0)} us` +
      `  overruns ${loop.overruns} (${loop.overruns_total} total)  drops ${loop.publish_drops}`);
  }
  if (lastFrame && lastFrame.force) {
    const f = lastFrame.force, w = Math.hypot(...f.wrist_n);
    lines.push(`wrist ${w.toFixed(2)} N  fingers ${f.tension_n.map(t => t.toFixed(2)).join(' ')} N` +
      `  ramp ${f.ramp.toFixed(2)}`);
  }
  if (sceneInfo) {
    lines.push(`scene ${sceneInfo.name}: ${sceneInfo.objects.map(o =>
      `${o.name} ${o.triangles}${o.decimated ? ` of ${o.touch_triangles}` : ''} triangles`).join(', ')}`);
  }
  figuresEl.textContent = lines.join('\n');
}

function showFrame(fr) {
  lastFrame = fr;
  ++counts.frames;
  const h = fr.hand;
  skinMat.color.copy(h.stale ? STALE : SKIN);
  palmMat.color.copy(h.stale ? STALE : SKIN);
  placePalm(h);
  for (let i = 0; i < 15; ++i) {
    placeCapsule(phalanges[i], h.phalanges[i]);
  }
  for (let f = 0; f < 5; ++f) {
    const r = h.phalanges[f * 3 + 2][6] * 1.15;
    tips[f].position.set(...h.fingertips[f]);
    tips[f].scale.setScalar(r);
    pushTrail(trails[f], tips[f].position);
  }
  const limits = fr.limits || { wrist_n: 10, finger_n: 10 };
  if (fr.contacts) {
    ++counts.contactFrames;
    let any = false;
    for (let f = 0; f < 5; ++f) {
      const c = fr.contacts[f];
      proxies[f].position.set(...c.proxy);
      proxies[f].scale.setScalar(h.phalanges[f * 3 + 2][6] * 1.15);
      const g = links[f].geometry.attributes.position;
      g.setXYZ(0, ...c.proxy);
      g.setXYZ(1, ...c.tracked);
      g.needsUpdate = true;
      contactDots[f].visible = normals[f].visible = c.in_contact;
      if (c.in_contact) {
        any = true;
        contactDots[f].position.set(...c.point);
        normals[f].position.set(...c.point);
        normals[f].setDirection(new THREE.Vector3(...c.normal).normalize());
      }
    }
    if (any) ++counts.touching;
  }
  if (fr.force) {
    const wrist = new THREE.Vector3(h.wrist[0], h.wrist[1], h.wrist[2]);
    setArrow(wristArrow, wrist, fr.force.wrist_n, 0.15 / Math.max(limits.wrist_n, 1e-3), 0.2);
    for (let f = 0; f < 5; ++f) {
      // The CyberGrasp pulls the fingertip back along the finger: drawn from the tip to the wrist.
      const dir = wrist.clone().sub(tips[f].position).normalize();
      setArrow(tensions[f], tips[f].position, dir.multiplyScalar(fr.force.tension_n[f]),
        0.06 / Math.max(limits.finger_n, 1e-3), 0.08);
    }
  }
  if (!framed && sceneInfo) frameView(h);
}

// ---- the WebSocket ------------------------------------------------------------------------
let socket = null, socketOpen = false, frozen = false;
function connect() {
  socket = new WebSocket(`ws://${location.host}/live`);
  socket.onopen = () => { socketOpen = true; updateText(); };
  socket.onclose = () => {
    socketOpen = false;
    updateText();
    if (!frozen) setTimeout(connect, 1000);
  };
  socket.onmessage = (ev) => {
    if (frozen) return;
    const msg = JSON.parse(ev.data);
    if (msg.type === 'scene') { ++counts.scenes; showScene(msg); }
    else if (msg.type === 'frame') showFrame(msg);
    else if (msg.type === 'status') status = msg;
    else if (msg.type === 'loop') loop = msg;
    dirty = true;
    if (selftest) {
      // Headless Chromium may not run animation frames while its virtual time waits: check and
      // draw from here too.
      updateText();
      selfCheck();
    }
  };
}

function selfCheck() {
  if (!selftest || frozen || !sceneInfo || !lastFrame || counts.contactFrames < 5) return;
  // Wait (up to 2400 frames, 40 s at 60 frames/s: counted in frames because a headless browser's
  // clocks may run on virtual time) for a finger touching, so that the picture shows a contact.
  // (The benchmark, minframes, times frames and needs no touch.)
  if (minFrames === 0 && counts.touching === 0 && counts.frames < 2400) return;
  if (frameTimes.render_ms.length < minFrames) return;
  frozen = true;
  fitToWindow();
  renderer.render(scene3, camera);
  const w = renderer.domElement.clientWidth, hgt = renderer.domElement.clientHeight;
  const tipsPx = tips.map(t => {
    const p = t.position.clone().project(camera);
    const edge = t.position.clone().add(camera.up.clone().multiplyScalar(t.scale.x)).project(camera);
    return { x: (p.x + 1) / 2 * w, y: (1 - p.y) / 2 * hgt,
             radius: Math.abs(edge.y - p.y) / 2 * hgt, visible: Math.abs(p.z) <= 1 };
  });
  const report = { type: 'report', scene: sceneInfo, hand_frames: counts.frames,
    contact_frames: counts.contactFrames, touching_frames: counts.touching,
    calibrated: lastFrame.hand.calibrated, stale: lastFrame.hand.stale,
    touching_now: (lastFrame.contacts || []).map(c => c.in_contact),
    fingertips_px: tipsPx, canvas: { width: w, height: hgt }, device_pixel_ratio: window.devicePixelRatio,
    // The translucent status panel darkens what is under it: a fingertip there is not its colour.
    panel: (({ left, top, width, height }) => ({ x: left, y: top, width, height }))(
      document.getElementById('panel').getBoundingClientRect()),
    status_text: statusEl.textContent, aria_live: statusEl.getAttribute('aria-live'),
    loop_seen: loop !== null, status_seen: status !== null, tip_colour: TIP,
    background: BACKGROUND.getHex(),
    frame_interval_ms: timeStats(frameTimes.interval_ms), render_ms: timeStats(frameTimes.render_ms),
    scene_triangles: sceneInfo.triangles, scene_drawn: drawScene, gl_renderer: glName,
    quality, antialias: !fast, pixel_ratio: renderer.getPixelRatio() };
  socket.send(JSON.stringify(report));
  socket.close();
  document.title = 'hapticd-view: self-check sent';
}

// Frame times once the scene is drawn (for the self-check report and docs/BENCHMARKS.md): the
// interval between animation frames, and with ?minframes the time to draw one (render plus a
// one-pixel read, which waits for the GPU, SwiftShader's CPU rasteriser in headless Chromium).
const frameTimes = { interval_ms: [], render_ms: [], last: 0 };
function timeStats(v) {
  if (v.length === 0) return { count: 0 };
  const s = [...v].sort((a, b) => a - b);
  const q = f => s[Math.min(s.length - 1, Math.floor(f * s.length))];
  return { count: s.length, p50: q(0.5), p99: q(0.99), max: s[s.length - 1],
           mean: s.reduce((a, b) => a + b, 0) / s.length };
}
const onePixel = new Uint8Array(4);
function timedRender() {
  // Only the benchmark (minframes) waits for each frame: the page itself keeps the GPU pipelined.
  if (minFrames === 0 || !sceneInfo || frameTimes.render_ms.length >= 100000) {
    renderer.render(scene3, camera);
    return;
  }
  const t0 = performance.now();
  renderer.render(scene3, camera);
  const gl = renderer.getContext();
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, onePixel);
  frameTimes.render_ms.push(performance.now() - t0);
}

let dirty = true;
function animate(now) {
  requestAnimationFrame(animate);
  if (sceneInfo && !frozen && now !== undefined) {
    if (frameTimes.last > 0) frameTimes.interval_ms.push(now - frameTimes.last);
    frameTimes.last = now;
  }
  if (!frozen) selfCheck();
  // Frozen, the picture is drawn again each animation frame, unchanged: the browser composites
  // (and a headless one screenshots) the frozen picture, not an older one.
  if (dirty || frozen) {
    updateText();
    if (frozen) renderer.render(scene3, camera);
    else timedRender();
    dirty = false;
  }
}
function fitToWindow() {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  dirty = true;
}
// Frozen (self-check), the picture keeps its size: the reported fingertip positions stay true even
// when headless Chromium resizes the page for its screenshot.
window.addEventListener('resize', () => { if (!frozen) fitToWindow(); });
// See WebServerOptions::hold_path: one request always pending until the report is sent.
function hold() {
  const again = () => { if (!frozen) hold(); };
  fetch('/hold').then(again, again);
}
if (selftest) hold();
connect();
animate();
