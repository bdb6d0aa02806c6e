// sidestep replay page: plays back one run's trace in 3D. The data (the
// object REPLAY, written into the page by boards/sim/replay.py) holds
// every frame's capsules, closest pair, distances, mode and goal; the page
// computes no kinematics. Frames: robot base frame, z up, metres.
/* global THREE, REPLAY */
(function () {
  "use strict";
  const D = REPLAY;
  const n = D.t.length;
  const hook = { ready: false, error: null, frameCount: n, closestIndex: D.closest_index };
  window.sidestepReplay = hook;

  const el = (id) => document.getElementById(id);
  const view = el("view");
  const COLORS = {
    robot: 0xff7f0e,
    person: 0x1f5fd0,
    nominal: 0x909090,
    tcp: 0x1a9850,
    goal: 0x6a3d9a,
    below: 0xd7191c,
    near: 0xfdae61,
    clear: 0x1a9641,
  };

  // ---- the scene ----
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    el("status").textContent = "This browser has no WebGL: the 3D view cannot be shown (" + e.message + ").";
    hook.error = "no WebGL";
    return;
  }
  renderer.setPixelRatio(1);
  renderer.setClearColor(0xf4f4f4);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
  camera.up.set(0, 0, 1);
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const sun = new THREE.DirectionalLight(0xffffff, 0.5);
  sun.position.set(2, -1.5, 3);
  scene.add(sun);

  // Floor (the first person's floor height) and the robot's table (its top
  // at z = 0; the scenarios do not give its size: drawn 1.2 m x 0.8 m).
  const floorZ = D.floor_z_m === null ? -0.8 : D.floor_z_m;
  const grid = new THREE.GridHelper(8, 16, 0xb0b0b0, 0xd0d0d0);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = floorZ;
  scene.add(grid);
  if (floorZ < -0.05) {
    const h = -floorZ;
    const table = new THREE.Mesh(
      new THREE.BoxGeometry(0.8, 1.2, h),
      new THREE.MeshLambertMaterial({ color: 0xc8b48c, transparent: true, opacity: 0.35 })
    );
    table.position.set(0.1, 0, floorZ + h / 2 - 0.002);
    scene.add(table);
  }

  const line = (points, color) => {
    const g = new THREE.BufferGeometry().setFromPoints(points.map((p) => new THREE.Vector3(p[0], p[1], p[2])));
    const l = new THREE.Line(g, new THREE.LineBasicMaterial({ color }));
    scene.add(l);
    return l;
  };
  line(D.nominal, COLORS.nominal);
  line(D.ee, COLORS.tcp);
  const goal = new THREE.Mesh(new THREE.SphereGeometry(0.012, 16, 12), new THREE.MeshBasicMaterial({ color: COLORS.goal }));
  scene.add(goal);
  const pairGeometry = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]);
  const pairMaterial = new THREE.LineBasicMaterial({ color: COLORS.clear });
  const pair = new THREE.Line(pairGeometry, pairMaterial);
  scene.add(pair);

  // A capsule: a unit cylinder along y and two unit spheres, placed per frame.
  const cylinder = new THREE.CylinderGeometry(1, 1, 1, 20, 1, true);
  const sphere = new THREE.SphereGeometry(1, 20, 14);
  const up = new THREE.Vector3(0, 1, 0);
  function makeCapsule(color) {
    const m = new THREE.MeshLambertMaterial({ color });
    const g = new THREE.Group();
    g.add(new THREE.Mesh(cylinder, m), new THREE.Mesh(sphere, m), new THREE.Mesh(sphere, m));
    scene.add(g);
    return g;
  }
  const a = new THREE.Vector3(),
    b = new THREE.Vector3(),
    d = new THREE.Vector3();
  function placeCapsule(g, c) {
    a.set(c[0], c[1], c[2]);
    b.set(c[3], c[4], c[5]);
    const r = Math.max(c[6], 1e-4);
    d.subVectors(b, a);
    const len = d.length();
    const [cyl, sa, sb] = g.children;
    cyl.visible = len > 1e-6;
    if (cyl.visible) {
      cyl.position.addVectors(a, b).multiplyScalar(0.5);
      cyl.quaternion.setFromUnitVectors(up, d.normalize());
      cyl.scale.set(r, len, r);
    }
    sa.position.copy(a);
    sb.position.copy(b);
    sa.scale.setScalar(r);
    sb.scale.setScalar(r);
    g.visible = true;
  }
  const robotMeshes = [];
  const personMeshes = [];
  const maxRobot = Math.max(0, ...D.robot.map((f) => f.length));
  const maxPeople = Math.max(0, ...D.people.map((f) => f.length));
  for (let i = 0; i < maxRobot; ++i) robotMeshes.push(makeCapsule(COLORS.robot));
  for (let i = 0; i < maxPeople; ++i) personMeshes.push(makeCapsule(COLORS.person));

  // The camera looks at the workspace from the side, a quarter turn from
  // where the first person is at the closest approach, so that the robot
  // and the person stand side by side (from the front left without people).
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.set(0.45, 0.0, 0.25);
  let azimuth = -0.75;
  const first = (D.people[D.closest_index] || [])[0];
  if (first) azimuth = Math.atan2((first[1] + first[4]) / 2, (first[0] + first[3]) / 2) - Math.PI / 2;
  camera.position.set(0.45 + 2.9 * Math.cos(azimuth), 2.9 * Math.sin(azimuth), 1.4);
  controls.update();

  // ---- the plots: d_min against d_cr, and the TCP speed ----
  const plots = [
    { canvas: el("plot-dmin"), values: D.d_min, ref: D.d_cr, cap: 1.5, label: "d_min (m, up to 1.5); dashed: d_cr (effective)" },
    { canvas: el("plot-speed"), values: D.ee_speed, ref: null, cap: Infinity, label: "TCP speed (m/s)" },
  ];
  const pad = { l: 44, r: 8, t: 16, b: 18 };
  const t0 = D.t[0],
    t1 = D.t[n - 1] > D.t[0] ? D.t[n - 1] : D.t[0] + 1;
  const xOf = (p, t) => pad.l + ((t - t0) / (t1 - t0)) * (p.canvas.width - pad.l - pad.r);
  function drawPlot(p, cursor) {
    const c = p.canvas.getContext("2d");
    const w = p.canvas.width,
      h = p.canvas.height;
    c.clearRect(0, 0, w, h);
    const finite = p.values.filter((v) => v !== null && isFinite(v));
    const hi = Math.min(p.cap, Math.max(1e-3, ...finite, ...(p.ref ? p.ref.filter((v) => v !== null) : [])));
    const yOf = (v) => h - pad.b - (Math.min(v, hi) / hi) * (h - pad.t - pad.b);
    c.strokeStyle = "#999";
    c.strokeRect(pad.l, pad.t, w - pad.l - pad.r, h - pad.t - pad.b);
    c.fillStyle = "#333";
    c.font = "11px sans-serif";
    c.fillText(p.label, pad.l, 11);
    c.fillText(hi.toFixed(2), 2, pad.t + 8);
    c.fillText("0", 2, h - pad.b);
    const series = (vals, color, dash) => {
      c.beginPath();
      c.setLineDash(dash);
      c.strokeStyle = color;
      let started = false;
      for (let i = 0; i < n; ++i) {
        const v = vals[i];
        if (v === null || !isFinite(v)) {
          started = false;
          continue;
        }
        const x = xOf(p, D.t[i]),
          y = yOf(v);
        if (started) c.lineTo(x, y);
        else c.moveTo(x, y);
        started = true;
      }
      c.stroke();
      c.setLineDash([]);
    };
    if (p.ref) series(p.ref, "#d7191c", [4, 3]);
    series(p.values, "#2c7bb6", []);
    // The cursor: a magenta line at the scene's time.
    const x = Math.round(xOf(p, D.t[cursor])) + 0.5;
    c.strokeStyle = "#ff00ff";
    c.lineWidth = 2;
    c.beginPath();
    c.moveTo(x, pad.t);
    c.lineTo(x, h - pad.b);
    c.stroke();
    c.lineWidth = 1;
  }
  for (const p of plots) {
    p.canvas.addEventListener("click", (ev) => {
      const rect = p.canvas.getBoundingClientRect();
      const t = t0 + ((ev.clientX - rect.left - pad.l) / (p.canvas.width - pad.l - pad.r)) * (t1 - t0);
      seek(indexAt(t));
    });
  }
  function indexAt(t) {
    let lo = 0,
      hi = n - 1;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (D.t[mid] < t) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }

  // ---- one frame ----
  let frame = 0;
  function show(i) {
    frame = Math.max(0, Math.min(n - 1, i));
    const rf = D.robot[frame] || [];
    robotMeshes.forEach((g, k) => (k < rf.length ? placeCapsule(g, rf[k]) : (g.visible = false)));
    const pf = D.people[frame] || [];
    personMeshes.forEach((g, k) => (k < pf.length ? placeCapsule(g, pf[k]) : (g.visible = false)));
    const g = D.goal[frame];
    goal.position.set(g[0], g[1], g[2]);
    const dm = D.d_min[frame],
      dc = D.d_cr[frame];
    const hasPair = D.robot_point[frame] !== null && D.human_point[frame] !== null && dm !== null && dm >= 0;
    pair.visible = hasPair;
    if (hasPair) {
      const rp = D.robot_point[frame],
        hp = D.human_point[frame];
      pairGeometry.attributes.position.setXYZ(0, rp[0], rp[1], rp[2]);
      pairGeometry.attributes.position.setXYZ(1, hp[0], hp[1], hp[2]);
      pairGeometry.attributes.position.needsUpdate = true;
      pairMaterial.color.setHex(dm < dc ? COLORS.below : dm < dc + 0.1 ? COLORS.near : COLORS.clear);
    }
    el("scrub").value = String(frame);
    el("t").textContent = D.t[frame].toFixed(2) + " s";
    el("mode").textContent = D.mode[frame];
    el("supervisor").textContent = D.supervisor[frame];
    el("dmin").textContent = dm === null ? "—" : dm.toFixed(3) + " m";
    el("dcr").textContent = dc === null ? "—" : dc.toFixed(3) + " m";
    el("speed").textContent = D.ee_speed[frame].toFixed(3) + " m/s";
    el("dmin").className = hasPair && dm < dc ? "alarm" : "";
    for (const p of plots) drawPlot(p, frame);
    renderer.render(scene, camera);
  }
  function seek(i) {
    show(i);
    if (playing) {
      playStart = performance.now();
      playFrom = frame;
    }
  }

  // ---- playback ----
  let playing = false,
    playStart = 0,
    playFrom = 0;
  function tick(now) {
    if (playing) {
      const speed = parseFloat(el("rate").value);
      const t = D.t[playFrom] + ((now - playStart) / 1000) * speed;
      const i = indexAt(t);
      if (i >= n - 1) {
        show(n - 1);
        setPlaying(false);
      } else if (i !== frame) {
        show(i);
      }
    }
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on;
    playStart = performance.now();
    playFrom = frame >= n - 1 ? 0 : frame;
    el("play").textContent = on ? "Pause" : "Play";
  }
  el("play").addEventListener("click", () => setPlaying(!playing));
  el("rate").addEventListener("change", () => setPlaying(playing));
  el("scrub").max = String(n - 1);
  el("scrub").addEventListener("input", () => seek(parseInt(el("scrub").value, 10)));
  el("closest").addEventListener("click", () => {
    setPlaying(false);
    seek(D.closest_index);
  });
  controls.addEventListener("change", () => renderer.render(scene, camera));

  function resize() {
    const w = view.clientWidth,
      h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    renderer.render(scene, camera);
  }
  window.addEventListener("resize", resize);

  // ---- the summary line ----
  const s = D.summary;
  el("title").textContent =
    `${s.scenario} (${s.strategy}, ${s.rate_hz} Hz, human from ${s.human_source}): ` +
    `${s.passed ? "passed" : "failed"}; closest approach ${s.min_distance_m.toFixed(3)} m at ` +
    `${D.t[D.closest_index].toFixed(2)} s; d_cr ${s.critical_distance_m.toFixed(3)} m; ` +
    `${s.steps_below_critical} cycles below d_cr`;

  // ---- hooks for the browser tests ----
  hook.frame = () => frame;
  hook.seek = (i) => {
    setPlaying(false);
    seek(i);
    return frame;
  };
  hook.play = () => setPlaying(true);
  hook.pause = () => setPlaying(false);
  hook.time = (i) => D.t[i];
  /// Where a point (robot base frame) lands on the 3D canvas, in CSS pixels from its top left.
  hook.project = (x, y, z) => {
    const v = new THREE.Vector3(x, y, z).project(camera);
    return { x: ((v.x + 1) / 2) * renderer.domElement.clientWidth, y: ((1 - v.y) / 2) * renderer.domElement.clientHeight };
  };

  resize();
  show(0);
  requestAnimationFrame(tick);
  hook.ready = true;
})();
