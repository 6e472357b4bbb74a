// wingswarm-view's page: the scene from /api/scene, frames from the event stream /api/stream.
// World frame W is z up (three.js's camera is told so); body x forward, y left, z up; attitude
// as ZYX Euler angles, R_WB = Rz(yaw) Ry(pitch) Rx(roll), which is three.js's order 'ZYX'.
'use strict';

(function () {
  const COLORS = [0xe6194b, 0x3cb44b, 0x4363d8, 0xf58231, 0x911eb4, 0x42d4f4, 0xf032e6,
                  0xbfef45, 0xfabed4, 0x469990, 0xdcbeff, 0x9a6324];
  const BACKGROUND = 0x0d1117;
  const MAX_TRAIL = 256;  // points per trail buffer (the server sends fewer)

  let three = null;  // {scene, camera, renderer, controls}
  let sceneInfo = null;
  const planes = new Map();  // id -> plane objects
  let closest = null;        // {line, positions}
  let framesReceived = 0;
  let sliderHeld = false;

  const $ = (id) => document.getElementById(id);
  const colorOf = (id) => COLORS[(id - 1) % COLORS.length];
  const hex = (c) => '#' + c.toString(16).padStart(6, '0');
  const fixed = (v, digits) => (v === null || v === undefined ? '-' : v.toFixed(digits));

  function setPositions(attribute, points) {
    const n = Math.min(points.length, attribute.count);
    for (let i = 0; i < n; ++i) attribute.setXYZ(i, points[i][0], points[i][1], points[i][2]);
    attribute.needsUpdate = true;
    return n;
  }

  function lineBuffer(capacity, color, opacity) {
    const geometry = new THREE.BufferGeometry();
    const attribute = new THREE.BufferAttribute(new Float32Array(capacity * 3), 3);
    geometry.setAttribute('position', attribute);
    geometry.setDrawRange(0, 0);
    const material = new THREE.LineBasicMaterial({color: color, transparent: opacity < 1,
                                                   opacity: opacity});
    const line = new THREE.Line(geometry, material);
    line.frustumCulled = false;  // its bounding sphere is not kept up to date
    return line;
  }

  // The airframe: fuselage along x_B, wing along y_B, tailplane and fin at the tail, a nose cone
  // so that the heading reads at a glance. Sizes from the aircraft file.
  function airframe(color, size) {
    const [length, span, height] = size;
    const material = new THREE.MeshLambertMaterial({color: color, transparent: true, opacity: 1});
    const group = new THREE.Group();
    const part = (geometry, x, y, z) => {
      const mesh = new THREE.Mesh(geometry, material);
      mesh.position.set(x, y, z);
      group.add(mesh);
    };
    const body = 0.12 * height + 0.03;
    part(new THREE.BoxGeometry(length, body, body), 0, 0, 0);
    part(new THREE.BoxGeometry(0.3 * length, span, 0.02), 0.1 * length, 0, 0);
    part(new THREE.BoxGeometry(0.15 * length, 0.4 * span, 0.015), -0.42 * length, 0, 0);
    part(new THREE.BoxGeometry(0.15 * length, 0.015, 0.6 * height), -0.42 * length, 0,
         0.3 * height);
    const nose = new THREE.Mesh(new THREE.ConeGeometry(body, 0.15 * length, 12), material);
    nose.rotation.z = -Math.PI / 2;  // the cone's axis (y) onto x_B
    nose.position.set(0.575 * length, 0, 0);
    group.add(nose);
    group.userData.material = material;
    return group;
  }

  function ensurePlane(id) {
    if (planes.has(id)) return planes.get(id);
    const color = colorOf(id);
    const body = airframe(color, sceneInfo.airframe);
    body.visible = false;
    body.userData.plane = id;
    const trail = lineBuffer(MAX_TRAIL, color, 0.8);
    const plan = lineBuffer(MAX_TRAIL, color, 0.9);
    const tubeMaterial = new THREE.MeshBasicMaterial({color: color, transparent: true,
                                                      opacity: 0.14, depthWrite: false});
    three.scene.add(body, trail, plan);
    const p = {id, color, body, trail, plan, tube: null, tubeMaterial, planId: 0};
    planes.set(id, p);
    return p;
  }

  function buildScene(info) {
    const view = $('view');
    const renderer = new THREE.WebGLRenderer({antialias: true});
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setClearColor(BACKGROUND);
    view.insertBefore(renderer.domElement, view.firstChild);
    const scene = new THREE.Scene();
    const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 500);
    camera.up.set(0, 0, 1);
    const g = info.geofence;
    const [cx, cy] = g.center;
    const extent = Math.max(g.size_x, g.size_y);
    // From the south-west, high enough to see the whole capture area and the band's depth.
    camera.position.set(cx - 0.45 * extent, cy - 1.45 * extent, g.z_max + 1.05 * extent);
    const controls = new THREE.OrbitControls(camera, renderer.domElement);
    controls.target.set(cx, cy, 0.5 * (g.z_min + g.z_max));
    controls.update();

    scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const sun = new THREE.DirectionalLight(0xffffff, 0.7);
    sun.position.set(-3, -5, 10);
    scene.add(sun);

    // Floor grid, 1 m squares, a margin around the capture area (GridHelper lies in x-z).
    const side = Math.ceil(extent + 4);
    const grid = new THREE.GridHelper(side, side, 0x3d444d, 0x21262d);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(cx, cy, 0);
    scene.add(grid);
    // Geofence: the capture area from the floor to the top of the altitude band.
    const fence = new THREE.LineSegments(
        new THREE.EdgesGeometry(new THREE.BoxGeometry(g.size_x, g.size_y, g.z_max)),
        new THREE.LineBasicMaterial({color: 0xc9d1d9}));
    fence.position.set(cx, cy, 0.5 * g.z_max);
    scene.add(fence);
    // Altitude band: a translucent slab between z_min and z_max, its two faces outlined.
    const band = new THREE.Mesh(
        new THREE.BoxGeometry(g.size_x, g.size_y, g.z_max - g.z_min),
        new THREE.MeshBasicMaterial({color: 0x388bfd, transparent: true, opacity: 0.06,
                                     depthWrite: false}));
    band.position.set(cx, cy, 0.5 * (g.z_min + g.z_max));
    scene.add(band);
    for (const z of [g.z_min, g.z_max]) {
      const face = new THREE.LineSegments(
          new THREE.EdgesGeometry(new THREE.PlaneGeometry(g.size_x, g.size_y)),
          new THREE.LineBasicMaterial({color: 0x388bfd}));
      face.position.set(cx, cy, z);
      scene.add(face);
    }
    const axes = new THREE.AxesHelper(1.0);
    axes.position.set(cx - g.size_x / 2, cy - g.size_y / 2, 0.01);
    scene.add(axes);

    const line = lineBuffer(2, 0xff4040, 1);
    line.visible = false;
    scene.add(line);
    closest = {line};

    three = {scene, camera, renderer, controls};
    resize();
    window.addEventListener('resize', resize);
  }

  function resize() {
    const view = $('view');
    const w = Math.max(1, view.clientWidth), h = Math.max(1, view.clientHeight);
    three.renderer.setSize(w, h);
    three.camera.aspect = w / h;
    three.camera.updateProjectionMatrix();
  }

  function updatePlane(p, v) {
    const silent = v.silent;
    p.body.visible = v.has_state;
    if (v.has_state) {
      p.body.position.set(v.p[0], v.p[1], v.p[2]);
      p.body.rotation.set(v.euler[0] || 0, v.euler[1] || 0, v.euler[2] || 0, 'ZYX');
      p.trail.geometry.setDrawRange(0, setPositions(p.trail.geometry.attributes.position,
                                                    v.trail));
    } else {
      p.trail.geometry.setDrawRange(0, 0);
    }
    // A silent agent's plane is drawn faded: what is shown may no longer be what it does.
    p.body.userData.material.opacity = silent ? 0.35 : 1.0;
    if (v.plan_id !== p.planId) {
      p.planId = v.plan_id;
      if (p.tube) {
        three.scene.remove(p.tube);
        p.tube.geometry.dispose();
        p.tube = null;
      }
      if (v.plan_id && v.plan && v.plan.length >= 2) {
        p.plan.geometry.setDrawRange(0, setPositions(p.plan.geometry.attributes.position,
                                                     v.plan));
        const curve = new THREE.CatmullRomCurve3(
            v.plan.map((q) => new THREE.Vector3(q[0], q[1], q[2])));
        const radius = v.tube || sceneInfo.tube_radius;
        const Tube = THREE.TubeBufferGeometry || THREE.TubeGeometry;
        p.tube = new THREE.Mesh(new Tube(curve, 4 * v.plan.length, radius, 10, false),
                                p.tubeMaterial);
        p.tube.userData.tubeOf = p.id;
        three.scene.add(p.tube);
      } else {
        p.plan.geometry.setDrawRange(0, 0);
      }
    }
  }

  function cell(row, text, cls) {
    const td = document.createElement('td');
    td.textContent = text;
    if (cls) td.className = cls;
    row.appendChild(td);
    return td;
  }

  function updateTable(frame) {
    const body = document.querySelector('#status tbody');
    body.textContent = '';
    for (const v of frame.planes) {
      const row = document.createElement('tr');
      row.dataset.agent = v.id;
      if (v.silent) row.className = 'silent';
      const s = v.status;
      const id = cell(row, '\u25A0 ' + v.id, 'swatch');
      id.style.color = hex(colorOf(v.id));
      const mode = s ? s.mode : 'no status';
      cell(row, v.silent ? 'silent (' + mode + ')' : mode, 'mode mode-' + mode);
      const solve = s && s.solve_time !== null ? s.solve_time * 1000 : null;
      cell(row, s ? fixed(solve, 1) + ' (' + s.iterations + ' it)' : '-');
      cell(row, s ? s.attempt : '-');
      cell(row, s ? fixed(s.plan_age, 2) : '-');
      cell(row, s ? String(s.deadline_misses) : '-');
      cell(row, s && s.peers.length ? s.peers.map((q) => q.id + ': ' + fixed(q.plan_age, 2) +
          ' / ' + fixed(q.loss === null ? null : 100 * q.loss, 0) + '%').join(', ') : '-');
      cell(row, s ? s.state_quality : '-');
      const rtt = v.rc && v.rc.round_trip_time !== null ? v.rc.round_trip_time * 1000 : null;
      // A gateway reports at 10 Hz (0.5 Hz at the slowest setting): a report older than 2.5 s
      // means it has stopped.
      const stale = v.rc && v.rc.age !== null && v.rc.age > 2.5 ?
          ', no report for ' + fixed(v.rc.age, 1) + ' s' : '';
      cell(row, v.rc ? v.rc.state + ' (rtt ' + fixed(rtt, 0) + ' ms' + stale + ')' : '-');
      cell(row, fixed(v.status_age, 2));
      body.appendChild(row);
    }
    document.body.dataset.statusRows = String(frame.planes.length);
  }

  function updateReplay(r, t) {
    $('replay').hidden = false;
    $('play').textContent = r.paused ? 'play' : 'pause';
    const slider = $('slider');
    slider.min = String(r.t_begin);
    slider.max = String(r.t_end);
    if (!sliderHeld) slider.value = String(t);
    $('replay-time').textContent = fixed(t, 2) + ' / ' + fixed(r.t_end, 2) + ' s, ' + r.speed +
                                   'x';
    const speed = $('speed');
    if (document.activeElement !== speed) speed.value = String(r.speed);
  }

  function onFrame(frame) {
    ++framesReceived;
    for (const v of frame.planes) updatePlane(ensurePlane(v.id), v);
    let shown = 0;
    planes.forEach((p) => { if (p.body.visible) ++shown; });
    $('time').textContent = 't = ' + fixed(frame.t, 2) + ' s' +
                            (sceneInfo.source === 'live' ? ' (swarm time)' : ' (run time)');
    const c = frame.closest;
    const label = $('closest-label');
    if (c) {
      const a = planes.get(c.a).body.position, b = planes.get(c.b).body.position;
      setPositions(closest.line.geometry.attributes.position,
                   [[a.x, a.y, a.z], [b.x, b.y, b.z]]);
      closest.line.geometry.setDrawRange(0, 2);
      closest.line.visible = true;
      closest.mid = new THREE.Vector3().addVectors(a, b).multiplyScalar(0.5);
      const text = c.a + '\u2013' + c.b + ': ' + c.distance.toFixed(2) + ' m';
      $('closest').textContent = 'closest pair ' + text;
      label.textContent = text;
    } else {
      closest.line.visible = false;
      closest.mid = null;
      $('closest').textContent = 'closest pair: -';
      label.textContent = '';
    }
    updateTable(frame);
    if (frame.replay) updateReplay(frame.replay, frame.t);
    document.body.dataset.planes = String(shown);
    document.body.dataset.frames = String(framesReceived);
  }

  function placeLabel() {
    const label = $('closest-label');
    if (!closest.mid) {
      label.style.display = 'none';
      return;
    }
    const p = closest.mid.clone().project(three.camera);
    const view = $('view');
    label.style.display = 'block';
    label.style.left = ((p.x + 1) / 2 * view.clientWidth) + 'px';
    label.style.top = ((1 - p.y) / 2 * view.clientHeight) + 'px';
  }

  let rendered = 0;
  function animate() {
    requestAnimationFrame(animate);
    three.controls.update();
    placeLabel();
    three.renderer.render(three.scene, three.camera);
    // Ready once a frame with planes has been drawn (tests wait for this).
    if (framesReceived > 0 && document.body.dataset.planes !== '0' && ++rendered === 2) {
      document.body.dataset.ready = '1';
    }
  }

  function control(query) {
    return fetch('/api/replay?' + query, {method: 'POST'}).then((res) => {
      if (!res.ok) return res.text().then((t) => { $('connection').textContent = t; });
      return null;
    });
  }

  function buildControls() {
    $('play').addEventListener('click', () => {
      control('play=' + ($('play').textContent === 'play' ? '1' : '0'));
    });
    $('speed').addEventListener('change', () => control('speed=' + $('speed').value));
    const slider = $('slider');
    slider.addEventListener('pointerdown', () => { sliderHeld = true; });
    slider.addEventListener('pointerup', () => { sliderHeld = false; });
    slider.addEventListener('input', () => control('seek=' + slider.value));
  }

  function connect() {
    const source = new EventSource('/api/stream');
    const status = $('connection');
    source.onopen = () => {
      status.textContent = 'connected';
      status.className = '';
    };
    source.onmessage = (e) => onFrame(JSON.parse(e.data));
    source.onerror = () => {
      // EventSource reconnects by itself; the page says so meanwhile.
      status.textContent = 'connection lost: reconnecting';
      status.className = 'lost';
    };
  }

  fetch('/api/scene').then((res) => res.json()).then((info) => {
    sceneInfo = info;
    document.title = 'wingswarm view: ' + info.title;
    $('title').textContent = 'wingswarm ' + info.source + ': ' + info.title;
    buildScene(info);
    for (let i = 1; i <= info.planes; ++i) ensurePlane(i);
    buildControls();
    connect();
    animate();
  });
})();
