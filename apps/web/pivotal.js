// The page of `pivotal ... --serve`: one WebSocket carries the live state
// (docs/live-page.md has its schema); three.js draws the mesh, the tip, the
// landmarks and the sweep. Everything it loads comes from pivotal itself.
'use strict';
(function () {
  const query = location.search; // carries the token when pivotal asks for one
  const $ = (id) => document.getElementById(id);
  const fmt = (v, d) => (typeof v === 'number' && isFinite(v) ? v.toFixed(d) : '–');
  const fmtVec = (v, d) => (Array.isArray(v) ? v.map((x) => fmt(x, d)).join(', ') : '–');
  let last = null;

  // ---- 3D view -----------------------------------------------------------
  const view = { ok: false };
  function webglAvailable() {
    try {
      const c = document.createElement('canvas');
      return !!(window.WebGLRenderingContext && (c.getContext('webgl') || c.getContext('experimental-webgl')));
    } catch (e) {
      return false;
    }
  }
  function initView() {
    if (typeof THREE === 'undefined' || !webglAvailable()) {
      $('view-note').textContent = '3D view unavailable (no WebGL in this browser)';
      return;
    }
    const el = $('view');
    view.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    view.renderer.setPixelRatio(window.devicePixelRatio || 1);
    el.appendChild(view.renderer.domElement);
    view.scene = new THREE.Scene();
    view.scene.background = new THREE.Color(0x15181c);
    view.camera = new THREE.PerspectiveCamera(40, 1, 0.1, 1e6);
    view.scene.add(new THREE.AmbientLight(0xffffff, 0.45));
    view.light = new THREE.DirectionalLight(0xffffff, 0.7);
    view.scene.add(view.light);
    view.model = new THREE.Group(); // model frame: the mesh, the next patch, the next landmark
    view.ref = new THREE.Group(); // the frame the points are in (placed by model_from_reference)
    view.ref.matrixAutoUpdate = false;
    view.scene.add(view.model);
    view.scene.add(view.ref);
    view.tip = new THREE.Mesh(new THREE.SphereGeometry(1, 16, 12), new THREE.MeshPhongMaterial({ color: 0xff4040 }));
    view.tip.visible = false;
    view.ref.add(view.tip);
    view.landmarks = new THREE.Group();
    view.ref.add(view.landmarks);
    view.sweep = null;
    view.target = new THREE.Vector3();
    view.radius = 0;
    view.az = 0.6;
    view.el = 0.5;
    view.dist = 300;
    let drag = null;
    el.addEventListener('mousedown', (e) => (drag = { x: e.clientX, y: e.clientY }));
    window.addEventListener('mouseup', () => (drag = null));
    window.addEventListener('mousemove', (e) => {
      if (!drag) return;
      view.az -= (e.clientX - drag.x) * 0.01;
      view.el = Math.max(-1.5, Math.min(1.5, view.el + (e.clientY - drag.y) * 0.01));
      drag = { x: e.clientX, y: e.clientY };
      draw();
    });
    el.addEventListener('wheel', (e) => {
      view.dist *= e.deltaY > 0 ? 1.1 : 0.9;
      e.preventDefault();
      draw();
    }, { passive: false });
    window.addEventListener('resize', draw);
    view.ok = true;
  }
  let pending = false;
  function draw() {
    if (!view.ok || pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      const el = $('view');
      const w = el.clientWidth, h = el.clientHeight;
      view.renderer.setSize(w, h);
      view.camera.aspect = w / Math.max(1, h);
      const d = view.dist;
      const t = view.target;
      view.camera.position.set(t.x + d * Math.cos(view.el) * Math.cos(view.az),
        t.y + d * Math.cos(view.el) * Math.sin(view.az), t.z + d * Math.sin(view.el));
      view.camera.up.set(0, 0, 1);
      view.camera.lookAt(t);
      view.camera.near = Math.max(0.1, d / 1000);
      view.camera.far = d * 100;
      view.camera.updateProjectionMatrix();
      view.light.position.copy(view.camera.position);
      view.renderer.render(view.scene, view.camera);
    });
  }
  // Frames the content when it first appears or outgrows the view.
  function fit(box) {
    if (box.isEmpty()) return;
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const r = Math.max(sphere.radius, 10);
    if (view.radius > 0 && r < 1.5 * view.radius && sphere.center.distanceTo(view.target) < view.radius) return;
    view.radius = r;
    view.target.copy(sphere.center);
    view.dist = r * 3;
    view.tip.scale.setScalar(Math.max(0.5, r / 80));
  }

  // The mesh (model frame), for distances and the next patch.
  const mesh = { loaded: false, grid: null, cell: 5, patches: null };
  function loadMesh(path) {
    mesh.loaded = true;
    fetch(path.replace(/^\//, '') + query).then((r) => r.json()).then((m) => {
      mesh.vertices = m.vertices;
      mesh.triangles = m.triangles;
      mesh.patches = m.patch_of_triangle || null;
      document.body.dataset.mesh = 'loaded';
      mesh.grid = new Map();
      const v = m.vertices;
      for (let i = 0; i < v.length; i += 3) {
        const key = cellKey(v[i], v[i + 1], v[i + 2]);
        if (!mesh.grid.has(key)) mesh.grid.set(key, []);
        mesh.grid.get(key).push(i);
      }
      if (!view.ok) return;
      const pos = new Float32Array(m.triangles.length * 3);
      for (let t = 0; t < m.triangles.length; ++t) for (let k = 0; k < 3; ++k) pos[3 * t + k] = v[3 * m.triangles[t] + k];
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(pos.length).fill(0.75), 3));
      g.computeVertexNormals();
      view.meshGeometry = g;
      view.model.add(new THREE.Mesh(g, new THREE.MeshPhongMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide,
        transparent: true, opacity: 0.85 })));
      g.computeBoundingBox();
      fit(g.boundingBox.clone());
      if (last) render(last);
    }).catch((e) => { $('view-note').textContent = 'mesh not loaded: ' + e.message; });
  }
  function cellKey(x, y, z) {
    const c = mesh.cell;
    return Math.floor(x / c) + ',' + Math.floor(y / c) + ',' + Math.floor(z / c);
  }
  // Distance to the nearest mesh vertex within 3 cells (null beyond: far).
  function meshDistance(p) {
    const c = mesh.cell, v = mesh.vertices;
    const cx = Math.floor(p[0] / c), cy = Math.floor(p[1] / c), cz = Math.floor(p[2] / c);
    let best = Infinity;
    for (let dx = -2; dx <= 2; ++dx) for (let dy = -2; dy <= 2; ++dy) for (let dz = -2; dz <= 2; ++dz) {
      const list = mesh.grid.get((cx + dx) + ',' + (cy + dy) + ',' + (cz + dz));
      if (!list) continue;
      for (const i of list) {
        const d = Math.hypot(v[i] - p[0], v[i + 1] - p[1], v[i + 2] - p[2]);
        if (d < best) best = d;
      }
    }
    return best;
  }
  function toModel(m, p) {
    if (!m) return p;
    return [m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3], m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
      m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11]];
  }

  function render3d(s, g) {
    if (!view.ok) return;
    const m = g.model_from_reference && g.model_from_reference.length === 16 ? g.model_from_reference : null;
    view.ref.matrix.identity();
    if (m) view.ref.matrix.set(...m);
    view.ref.matrixWorldNeedsUpdate = true;
    const box = new THREE.Box3();
    if (s.tip_mm) {
      view.tip.position.set(...s.tip_mm);
      view.tip.visible = true;
      if (!view.meshGeometry) box.expandByPoint(new THREE.Vector3(...toModel(m, s.tip_mm)));
    }
    const scale = Math.max(0.5, view.radius / 60);
    view.landmarks.clear ? view.landmarks.clear() : view.landmarks.children.slice().forEach((c) => view.landmarks.remove(c));
    for (const l of s.landmarks || []) {
      const ball = new THREE.Mesh(new THREE.SphereGeometry(Math.max(scale, l.uncertainty_mm || 0), 12, 8),
        new THREE.MeshPhongMaterial({ color: 0xffd24a }));
      ball.position.set(...l.position_mm);
      view.landmarks.add(ball);
      if (!view.meshGeometry) box.expandByPoint(new THREE.Vector3(...toModel(m, l.position_mm)));
    }
    if (s.sweep) {
      const pts = s.sweep.points;
      const pos = new Float32Array(pts.length * 3), col = new Float32Array(pts.length * 3);
      for (let i = 0; i < pts.length; ++i) {
        pos.set(pts[i], 3 * i);
        let r = 0.2, gg = 0.6, b = 1.0;
        if (mesh.grid) { // coloured by distance to the mesh: green 0 mm to red 5 mm and beyond
          const d = Math.min(meshDistance(toModel(m, pts[i])) / 5, 1);
          r = d; gg = 1 - d; b = 0.1;
        } else { // by capture order
          const f = pts.length > 1 ? i / (pts.length - 1) : 0;
          r = 0.2; gg = 0.3 + 0.7 * f; b = 1 - 0.5 * f;
        }
        col.set([r, gg, b], 3 * i);
        if (!view.meshGeometry) box.expandByPoint(new THREE.Vector3(...toModel(m, pts[i])));
      }
      if (view.sweep) view.ref.remove(view.sweep);
      const geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      geo.setAttribute('color', new THREE.BufferAttribute(col, 3));
      view.sweep = new THREE.Points(geo, new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: THREE.VertexColors }));
      view.ref.add(view.sweep);
    }
    // Guidance in the model frame.
    if (view.guides) view.model.remove(view.guides);
    view.guides = new THREE.Group();
    view.model.add(view.guides);
    if (g.next_landmark && g.next_landmark.model_mm) {
      const ball = new THREE.Mesh(new THREE.SphereGeometry(scale * 1.5, 16, 12), new THREE.MeshPhongMaterial({ color: 0x3cff6e }));
      ball.position.set(...g.next_landmark.model_mm);
      view.guides.add(ball);
    }
    if (g.next_patch && g.next_patch.center_mm) {
      const n = new THREE.Vector3(...(g.next_patch.normal || [0, 0, 1])).normalize();
      const len = Math.max(10, view.radius / 4);
      const origin = new THREE.Vector3(...g.next_patch.center_mm).addScaledVector(n, len);
      view.guides.add(new THREE.ArrowHelper(n.clone().negate(), origin, len, 0x3cff6e, len / 4, len / 8));
    }
    if (view.meshGeometry && mesh.patches) { // the next-best patch highlighted on the mesh
      const id = g.next_patch ? g.next_patch.id : null;
      const colors = view.meshGeometry.getAttribute('color');
      for (let t = 0; t < mesh.patches.length; ++t) {
        const hit = mesh.patches[t] === id;
        for (let k = 0; k < 3; ++k) colors.setXYZ(3 * t + k, hit ? 0.2 : 0.75, hit ? 0.9 : 0.75, hit ? 0.35 : 0.75);
      }
      colors.needsUpdate = true;
    }
    fit(box);
    draw();
  }

  // ---- panels ------------------------------------------------------------
  function setText(id, text) {
    const e = $(id);
    if (e.textContent !== text) e.textContent = text;
  }
  function rows(table, list) {
    table.replaceChildren(...list.map((cells) => {
      const tr = document.createElement('tr');
      for (const c of cells) {
        const td = document.createElement('td');
        td.textContent = c;
        tr.appendChild(td);
      }
      return tr;
    }));
  }
  function render(s) {
    last = s;
    const g = s.guidance || {};
    setText('command', s.command || '');
    setText('phase', s.phase);
    setText('clock', fmt(s.time_s, 1) + ' s · ' + s.frames + ' frames');
    setText('frame', s.frame || 'tracker');
    setText('tip', fmtVec(s.tip_mm, 2));
    const tools = Object.entries(s.tools || {});
    rows($('tools'), tools.map(([name, t]) => [name, t.tracked ? 'tracked' : 'lost (' + t.status + ')',
      typeof t.age_s === 'number' ? fmt(t.age_s, 1) + ' s ago' : '']));
    for (const tr of $('tools').children) tr.className = tr.children[1].textContent === 'tracked' ? '' : 'lostrow';
    $('calibration-panel').classList.toggle('hidden', !s.calibration);
    const c = s.calibration || {};
    $('calib-progress').classList.toggle('hidden', c.samples === undefined);
    setText('calib-samples', c.samples === undefined ? '–' : String(c.samples));
    setText('calib-rms', fmt(c.rms_mm, 3));
    setText('calib-tip', fmtVec(c.tip_offset_mm, 3));
    const cov = $('coverage');
    if (Array.isArray(c.coverage_deg)) {
      const target = c.target_coverage_deg || 60;
      const scale = Math.max(target * 1.5, ...c.coverage_deg);
      cov.replaceChildren(...c.coverage_deg.map((d, i) => {
        const wrap = document.createElement('div');
        wrap.innerHTML = '<small>coverage ' + (i + 1) + ': <span class="cov">' + fmt(d, 1) + '</span>° (target ' + fmt(target, 0) +
          '°)</small><div class="bar"><div></div><span></span></div>';
        const bar = wrap.querySelector('.bar > div');
        bar.style.width = (100 * Math.min(d, scale) / scale) + '%';
        if (d >= target) bar.className = 'met';
        wrap.querySelector('.bar > span').style.left = (100 * target / scale) + '%';
        return wrap;
      }));
    } else cov.replaceChildren();
    $('landmarks-panel').classList.toggle('hidden', s.phase !== 'landmarks');
    rows($('landmarks').tBodies[0], (s.landmarks || []).map((l) =>
      [l.label, fmt(l.position_mm[0], 2), fmt(l.position_mm[1], 2), fmt(l.position_mm[2], 2), fmt(l.uncertainty_mm, 2)]));
    const next = g.next_landmark;
    $('next-landmark').innerHTML = '';
    if (next && next.label) {
      const b = document.createElement('span');
      b.className = 'next';
      b.textContent = 'Next: touch ' + next.label;
      $('next-landmark').appendChild(b);
    }
    $('sweep-panel').classList.toggle('hidden', s.phase !== 'sweep');
    if (s.sweep) {
      setText('sweep-count', String(s.sweep.count));
      setText('sweep-note', s.sweep.stride > 1 ? '(every ' + s.sweep.stride + 'th drawn)' : '');
    }
    const guided = Object.keys(g).length > 0;
    $('guidance-panel').classList.toggle('hidden', !guided);
    const tre = (g.predicted_tre || []).map((t) => 'predicted TRE at ' + t.target + ': ' + fmt(t.tre_mm, 2) + ' mm');
    if (g.landmark_fit) {
      tre.push('landmark fit: ' + g.landmark_fit.count + ' landmarks, FRE ' + fmt(g.landmark_fit.fre_mm, 2) + ' mm');
      for (const [k, v] of Object.entries(g.landmark_fit.loo_mm || {})) tre.push('  leave out ' + k + ': ' + fmt(v, 2) + ' mm');
    }
    setText('tre', tre.join('\n'));
    $('tre').style.whiteSpace = 'pre';
    setText('weak', g.weak_directions && g.weak_directions.length ? 'weak: ' + g.weak_directions.join('; ') : '');
    setText('stop', g.stop ? (g.stop.met ? 'goal met: ' : 'goal: ') + fmt(g.stop.goal_mm, 2) + ' mm' : '');
    setText('tilt', g.tilt && g.tilt.text ? g.tilt.text : '');
    $('messages').replaceChildren(...(g.messages || []).map((m) => {
      const li = document.createElement('li');
      li.textContent = m;
      return li;
    }));
    if (s.mesh && !mesh.loaded) loadMesh(s.mesh);
    render3d(s, g);
    const conn = $('connection');
    if (s.finished) {
      conn.textContent = 'capture finished';
      conn.className = 'badge done';
    }
    document.body.dataset.phase = s.phase;
    document.body.dataset.frames = String(s.frames);
    document.body.dataset.finished = String(!!s.finished);
  }

  // ---- the WebSocket -----------------------------------------------------
  function connect() {
    const ws = new WebSocket('ws://' + location.host + '/ws' + query);
    const conn = $('connection');
    ws.onopen = () => { conn.textContent = 'live'; conn.className = 'badge ok'; };
    ws.onmessage = (e) => render(JSON.parse(e.data));
    ws.onclose = () => {
      if (last && last.finished) return;
      conn.textContent = 'pivotal stopped or unreachable';
      conn.className = 'badge lost';
    };
  }
  initView();
  connect();
})();
