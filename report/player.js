// trajaug player: decodes the clips the page loaded (TAPC format 1, see
// docs/FORMATS.md "Player clip") and draws them side by side in sync with
// three.js: skeleton, ground grid, root path, the stick's desired direction
// (yellow arrow) and the contact joints (green below their Eq. 5 height
// threshold, red while also moving faster than the clip's display floor).
// A clip that fails its checks is refused with a visible error.
(function () {
  'use strict';
  const COLORS = {background: 0x1d2026, grid: 0x3a3f4a, bone: 0xe8e8e8, path: 0x3fa7d6, stick: 0xf2c14e,
                  air: 0x7f8fa6, planted: 0x3fbf5f, skating: 0xff3030};

  // --- Decoding ------------------------------------------------------------
  const CRC_TABLE = new Uint32Array(256).map((_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c;
  });
  function crc32(bytes) {
    let c = 0xffffffff;
    for (let i = 0; i < bytes.length; i++) c = CRC_TABLE[(c ^ bytes[i]) & 0xff] ^ (c >>> 8);
    return (c ^ 0xffffffff) >>> 0;
  }

  class Reader {
    constructor(bytes) { this.bytes = bytes; this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.length); this.pos = 0; }
    need(n, what) { if (this.pos + n > this.bytes.length) throw new Error(`truncated: ${what} at offset ${this.pos}`); }
    u8(w) { this.need(1, w); return this.view.getUint8(this.pos++); }
    i32(w) { this.need(4, w); const v = this.view.getInt32(this.pos, true); this.pos += 4; return v; }
    u32(w) { this.need(4, w); const v = this.view.getUint32(this.pos, true); this.pos += 4; return v; }
    f32(w) { this.need(4, w); const v = this.view.getFloat32(this.pos, true); this.pos += 4; return v; }
    f64(w) { this.need(8, w); const v = this.view.getFloat64(this.pos, true); this.pos += 8; return v; }
    str(w) { const n = this.u32(w); this.need(n, w); const s = new TextDecoder().decode(this.bytes.subarray(this.pos, this.pos + n)); this.pos += n; return s; }
    varint(w) {  // arithmetic, not bit operations: values may pass 2^31
      let v = 0, scale = 1;
      for (;;) {
        const b = this.u8(w);
        v += (b & 0x7f) * scale;
        if (!(b & 0x80)) return v;
        scale *= 128;
      }
    }
  }

  // The framing (magic, version, body size, CRC-32), then the header; the payload stays compressed.
  function decodeHeader(base64) {
    const bytes = Uint8Array.from(atob(base64), ch => ch.charCodeAt(0));
    if (bytes.length < 20) throw new Error(`truncated: ${bytes.length} bytes`);
    const magic = String.fromCharCode(...bytes.subarray(0, 4));
    if (magic !== 'TAPC') throw new Error(`not a player clip (magic '${magic}', expected 'TAPC')`);
    const r = new Reader(bytes);
    r.pos = 4;
    const version = r.u32('version');
    if (version !== 1) throw new Error(`format version ${version}; this player reads version 1 (rewrite the clip with this trajaug)`);
    const size = r.u32('size') + r.u32('size') * 4294967296;
    if (size + 20 !== bytes.length) throw new Error(`body of ${size} bytes in a file of ${bytes.length} (truncated or padded)`);
    const stored = new DataView(bytes.buffer).getUint32(bytes.length - 4, true), crc = crc32(bytes.subarray(0, bytes.length - 4));
    if (stored !== crc) throw new Error(`CRC-32 mismatch (stored ${stored.toString(16)}, computed ${crc.toString(16)}): the file is corrupt`);
    const c = {};
    for (const k of ['label', 'group', 'dataset', 'controller', 'source', 'follow']) c[k] = r.str(k);
    c.fps = r.f32('fps'); c.frames = r.i32('frames'); c.joints = r.i32('joints'); c.contacts = r.i32('contacts');
    c.root = r.i32('root'); c.hasStick = r.u8('stick') !== 0;
    c.fs = r.f64('FS'); c.r = r.f64('R'); c.turns = r.i32('turns'); c.completed = r.i32('completed');
    c.skateFloor = r.f32('skate floor');
    c.names = []; c.parents = []; c.contactJoints = []; c.thresholds = [];
    for (let j = 0; j < c.joints; j++) { c.names.push(r.str('name')); c.parents.push(r.i32('parent')); }
    for (let k = 0; k < c.contacts; k++) { c.contactJoints.push(r.i32('contact')); c.thresholds.push(r.f32('threshold')); }
    c.payloadSize = r.u32('payload size');
    const packed = r.u32('packed size');
    r.need(packed, 'payload');
    c.packed = bytes.subarray(r.pos, r.pos + packed);
    if (r.pos + packed !== bytes.length - 4) throw new Error('bytes after the payload');
    return c;
  }

  async function decodePayload(c) {
    const stream = new Blob([c.packed]).stream().pipeThrough(new DecompressionStream('deflate'));
    const raw = new Uint8Array(await new Response(stream).arrayBuffer());
    if (raw.length !== c.payloadSize) throw new Error(`payload of ${raw.length} bytes, expected ${c.payloadSize}`);
    const r = new Reader(raw), n = c.frames, nj = c.joints;
    c.positions = new Float32Array(n * nj * 3);  // [(frame * joints + joint) * 3 + axis], metres
    const q = new Float64Array(n);
    for (let j = 0; j < nj; j++) {
      for (let a = 0; a < 3; a++) {
        for (let f = 0; f < n; f++) {
          const u = r.varint('position');
          const residual = u % 2 ? -(u + 1) / 2 : u / 2;  // zigzag
          q[f] = residual + (f === 0 ? 0 : f === 1 ? q[0] : 2 * q[f - 1] - q[f - 2]);
          c.positions[(f * nj + j) * 3 + a] = q[f] / 1000;
        }
      }
    }
    c.speed = new Float32Array(n * c.contacts).fill(-1);  // [frame * contacts + c]: -1 above the threshold, else m/s
    for (let k = 0; k < c.contacts; k++) {
      for (let f = 0; f < n; f++) { r.need(2, 'contact'); const v = r.view.getUint16(r.pos, true); r.pos += 2; c.speed[f * c.contacts + k] = v ? (v - 1) / 1000 : -1; }
    }
    if (c.hasStick) {
      c.stick = new Float32Array(n * 2);
      for (let i = 0; i < n * 2; i++) { r.need(2, 'stick'); c.stick[i] = r.view.getInt16(r.pos, true) / 32767; r.pos += 2; }
    }
    if (r.pos !== raw.length) throw new Error(`${raw.length - r.pos} payload bytes left over`);
    delete c.packed;
    return c;
  }

  // A floor of 1 m squares, +-half metres, as 1 m pieces: SwiftShader (headless
  // Chromium) drops a line that passes behind the camera, a long grid line would.
  function groundGrid(half) {
    const v = [];
    for (let i = -half; i <= half; i++) {
      for (let k = -half; k < half; k++) v.push(i, 0, k, i, 0, k + 1, k, 0, i, k + 1, 0, i);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
    return new THREE.LineSegments(g, new THREE.LineBasicMaterial({color: COLORS.grid}));
  }

  // --- One view: a scene and a camera following its clip's root -----------
  class View {
    constructor(clip, cell) {
      this.clip = clip; this.cell = cell;
      this.scene = new THREE.Scene();
      this.scene.background = new THREE.Color(COLORS.background);
      this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 500);
      this.grid = groundGrid(20);
      this.scene.add(this.grid);
      const nj = clip.joints, P = clip.positions, root = clip.root;
      this.links = [];
      for (let j = 0; j < nj; j++) if (clip.parents[j] >= 0 && clip.parents[j] !== root && j !== root) this.links.push(j, clip.parents[j]);
      this.bones = new THREE.LineSegments(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({color: COLORS.bone}));
      this.bones.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(this.links.length * 3), 3));
      this.bones.frustumCulled = false;
      this.scene.add(this.bones);
      this.points = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({color: COLORS.bone, size: 5, sizeAttenuation: false}));
      this.points.geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(nj * 3), 3));
      this.points.frustumCulled = false;
      this.scene.add(this.points);
      const sphere = new THREE.SphereGeometry(0.045, 12, 8);
      this.feet = clip.contactJoints.map(() => { const m = new THREE.Mesh(sphere, new THREE.MeshBasicMaterial({color: COLORS.air})); this.scene.add(m); return m; });
      const path = new Float32Array(clip.frames * 3);
      for (let f = 0; f < clip.frames; f++) { path[f * 3] = P[(f * nj + root) * 3]; path[f * 3 + 1] = 0.005; path[f * 3 + 2] = P[(f * nj + root) * 3 + 2]; }
      const pathGeometry = new THREE.BufferGeometry();
      pathGeometry.setAttribute('position', new THREE.BufferAttribute(path, 3));
      this.path = new THREE.Line(pathGeometry, new THREE.LineBasicMaterial({color: COLORS.path}));
      this.path.frustumCulled = false;
      this.scene.add(this.path);
      this.arrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 1, COLORS.stick, 0.2, 0.12);
      this.arrow.visible = false;
      this.scene.add(this.arrow);
      this.status = cell.querySelector('.status');
      this.frame = -1;
    }

    setFrame(f) {
      const c = this.clip, nj = c.joints, P = c.positions;
      f = Math.max(0, Math.min(c.frames - 1, f));
      this.frame = f;
      const at = j => (f * nj + j) * 3;
      const bones = this.bones.geometry.attributes.position;
      this.links.forEach((j, i) => bones.array.set(P.subarray(at(j), at(j) + 3), i * 3));
      bones.needsUpdate = true;
      this.points.geometry.attributes.position.array.set(P.subarray(at(0), at(nj)));
      this.points.geometry.attributes.position.needsUpdate = true;
      let skating = [];
      this.feet.forEach((m, k) => {
        const j = c.contactJoints[k], v = c.speed[f * c.contacts + k];
        m.position.set(P[at(j)], P[at(j) + 1], P[at(j) + 2]);
        const skates = v >= 0 && v >= c.skateFloor;
        if (skates) skating.push(c.names[j]);
        m.material.color.setHex(v < 0 ? COLORS.air : skates ? COLORS.skating : COLORS.planted);
      });
      const rx = P[at(c.root)], rz = P[at(c.root) + 2];
      this.grid.position.set(Math.round(rx), 0, Math.round(rz));  // an endless floor: the grid follows in whole metres
      if (c.stick) {
        const sx = c.stick[f * 2], sz = c.stick[f * 2 + 1], m = Math.hypot(sx, sz);
        this.arrow.visible = m > 0.01;
        if (m > 0.01) {
          this.arrow.position.set(rx, 0.02, rz);
          this.arrow.setDirection(new THREE.Vector3(sx / m, 0, sz / m));
          this.arrow.setLength(0.3 + 0.9 * m, 0.2, 0.12);
        }
      }
      this.status.textContent = skating.length ? `skating: ${skating.join(', ')}` : '';
      this.target = new THREE.Vector3(rx, 0.9, rz);
    }

    aim(orbit, aspect) {
      const t = this.target, cp = Math.cos(orbit.pitch);
      this.camera.aspect = aspect;
      this.camera.position.set(t.x + orbit.dist * cp * Math.sin(orbit.yaw), t.y + orbit.dist * Math.sin(orbit.pitch),
                               t.z + orbit.dist * cp * Math.cos(orbit.yaw));
      this.camera.lookAt(t);
      this.camera.updateProjectionMatrix();
    }
  }

  // --- The player ----------------------------------------------------------
  function el(tag, attrs, parent) {
    const e = document.createElement(tag);
    Object.assign(e, attrs || {});
    if (parent) parent.appendChild(e);
    return e;
  }
  function fmt(x, digits) { return Number.isFinite(x) ? x.toFixed(digits) : '\u2013'; }

  const player = {errors: [], views: [], frame: 0, playing: false, speed: 1, ready: false};
  let readyResolve;
  player.whenReady = new Promise(resolve => { readyResolve = resolve; });

  function showError(root, message) {
    player.errors.push(message);
    el('div', {className: 'trajaug-error', textContent: message}, root.querySelector('.errors') || root);
    console.error('trajaug player: ' + message);
  }

  player.start = function (root, options) {
    const headers = [];
    root.appendChild(el('div', {className: 'errors'}));
    const scripts = [...document.querySelectorAll('script[src]')].map(s => s.getAttribute('src')).filter(s => !s.startsWith('player/'));
    const loaded = self.trajaugClips || [];
    if (loaded.length !== scripts.length) showError(root, `${scripts.length - loaded.length} of ${scripts.length} clip files did not load`);
    loaded.forEach((data, i) => {
      try { headers.push(decodeHeader(data)); } catch (e) { showError(root, `${scripts[i] || 'clip ' + (i + 1)} refused: ${e.message}`); }
    });
    const groups = [...options.groups.filter(g => headers.some(h => h.group === g))];
    headers.forEach(h => { if (!groups.includes(h.group)) groups.push(h.group); });
    if (!groups.length) { showError(root, 'no clips to play'); readyResolve(player); return; }

    const bar = el('div', {className: 'controls'}, root);
    const select = el('select', {id: 'trajaug-group', title: 'test set'}, bar);
    groups.forEach(g => el('option', {value: g, textContent: g || '(clips)'}, select));
    if (groups.length < 2) select.style.display = 'none';
    const back = el('button', {textContent: '\u25c0', title: 'previous frame (\u2190)'}, bar);
    const play = el('button', {id: 'trajaug-play', textContent: '\u25b6', title: 'play / pause (space)'}, bar);
    const next = el('button', {textContent: '\u25b6|', title: 'next frame (\u2192)'}, bar);
    const scrub = el('input', {id: 'trajaug-scrub', type: 'range', min: 0, max: 0, value: 0, step: 1}, bar);
    const speed = el('select', {id: 'trajaug-speed', title: 'speed'}, bar);
    [0.1, 0.25, 0.5, 1, 2, 4].forEach(s => el('option', {value: s, textContent: s + '\u00d7', selected: s === 1}, speed));
    const label = el('span', {id: 'trajaug-frame', className: 'frame'}, bar);
    const stage = el('div', {className: 'stage'}, root);
    const canvas = el('canvas', {}, stage);
    const grid = el('div', {className: 'grid'}, stage);
    el('div', {className: 'legend', innerHTML:
      '<span class="swatch" style="background:#3fa7d6"></span>root path ' +
      '<span class="swatch" style="background:#f2c14e"></span>stick (desired direction) ' +
      '<span class="swatch" style="background:#7f8fa6"></span>contact joint in the air ' +
      '<span class="swatch" style="background:#3fbf5f"></span>below its Eq. 5 height threshold ' +
      `<span class="swatch" style="background:#ff3030"></span>skating: below it and moving at ${(headers[0].skateFloor * 100).toFixed(0)} cm/s or more. ` +
      'Drag to orbit, wheel to zoom.'}, root);

    const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setScissorTest(true);
    const orbit = {yaw: 0.6, pitch: 0.35, dist: 4};
    let fps = 60, frames = 1, dirty = true, clock = 0, last = null;

    function render() {
      const w = stage.clientWidth, h = stage.clientHeight;
      if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) renderer.setSize(w, h, false);
      const box = stage.getBoundingClientRect();
      renderer.setScissor(0, 0, w, h);
      renderer.setClearColor(COLORS.background);
      renderer.clear();
      for (const v of player.views) {
        const r = v.cell.getBoundingClientRect(), x = r.left - box.left, y = box.bottom - r.bottom;
        renderer.setViewport(x, y, r.width, r.height);
        renderer.setScissor(x, y, r.width, r.height);
        v.aim(orbit, r.width / Math.max(1, r.height));
        renderer.render(v.scene, v.camera);
      }
    }
    function setFrame(f) {
      player.frame = Math.max(0, Math.min(frames - 1, Math.round(f)));
      clock = player.frame / fps;
      for (const v of player.views) v.setFrame(Math.round(player.frame * v.clip.fps / fps));
      scrub.value = player.frame;
      label.textContent = `frame ${player.frame} / ${frames - 1} \u00b7 ${(player.frame / fps).toFixed(2)} s`;
      dirty = true;
    }
    player.setFrame = f => { setFrame(f); render(); dirty = false; };
    function setPlaying(p) { player.playing = p; play.textContent = p ? '\u275a\u275a' : '\u25b6'; last = null; }
    function tick(now) {
      if (player.playing) {
        if (last !== null) clock += (now - last) / 1000 * player.speed;
        last = now;
        const f = Math.floor(clock * fps);
        if (f >= frames) { setFrame(frames - 1); setPlaying(false); } else if (f !== player.frame) { const c = clock; setFrame(f); clock = c; }
      }
      if (dirty) { render(); dirty = false; }
      requestAnimationFrame(tick);
    }

    const dispose = views => views.forEach(v => v.scene.traverse(o => { if (o.geometry) o.geometry.dispose(); if (o.material) o.material.dispose(); }));
    let showing = 0;  // the latest show(): an earlier one still decoding gives way
    async function show(group) {
      const token = ++showing;
      dispose(player.views);
      player.views = [];
      grid.textContent = '';
      const clips = headers.filter(h => h.group === group);
      const views = [];  // shown together once all are decoded: a frame drawn meanwhile would find them half made
      const columns = options.columns > 0 ? options.columns : Math.min(4, clips.length);
      grid.style.gridTemplateColumns = `repeat(${columns}, 1fr)`;
      stage.style.height = `${Math.ceil(clips.length / columns) * (columns > 2 ? 300 : 420) + 8}px`;
      for (const c of clips) {
        try { if (!c.positions) await decodePayload(c); } catch (e) { showError(root, `${c.label}: refused: ${e.message}`); continue; }
        if (token !== showing) { dispose(views); return; }
        const cell = el('div', {className: 'cell', title: c.source}, grid);
        const r = Number.isFinite(c.r) ? `${fmt(c.r, 3)} s` : '\u2013';
        el('div', {className: 'label', innerHTML: `<b></b><br>FS ${fmt(c.fs, 4)} m/frame@30Hz \u00b7 R ${r}` +
          (c.turns ? ` (${c.completed}/${c.turns} turns)` : '') + '<br><span class="follow"></span>'}, cell);
        cell.querySelector('b').textContent = c.label;
        cell.querySelector('.follow').textContent = c.follow ? (c.follow === 'follows' ? 'follows the stick' : c.follow) : '';
        if (c.follow && c.follow !== 'follows') cell.querySelector('.follow').className = 'follow no';
        el('div', {className: 'status'}, cell);
        views.push(new View(c, cell));
      }
      player.views = views;
      fps = player.views.length ? player.views[0].clip.fps : 60;
      frames = Math.max(1, ...player.views.map(v => Math.round(v.clip.frames * fps / v.clip.fps)));
      scrub.max = frames - 1;
      setFrame(Math.min(player.frame, frames - 1));
    }

    select.onchange = () => show(select.value).then(() => render());
    play.onclick = () => { if (!player.playing && player.frame >= frames - 1) setFrame(0); setPlaying(!player.playing); };
    back.onclick = () => { setPlaying(false); setFrame(player.frame - 1); };
    next.onclick = () => { setPlaying(false); setFrame(player.frame + 1); };
    scrub.oninput = () => { setPlaying(false); setFrame(Number(scrub.value)); };
    speed.onchange = () => { player.speed = Number(speed.value); };
    document.addEventListener('keydown', e => {
      if (e.target.tagName === 'SELECT' || e.target.tagName === 'INPUT' && e.key !== ' ') return;  // the slider steps itself
      if (e.key === ' ') { e.preventDefault(); play.onclick(); }
      if (e.key === 'ArrowLeft') back.onclick();
      if (e.key === 'ArrowRight') next.onclick();
    });
    let drag = null;
    stage.addEventListener('pointerdown', e => { drag = {x: e.clientX, y: e.clientY}; stage.setPointerCapture(e.pointerId); });
    stage.addEventListener('pointerup', () => { drag = null; });
    stage.addEventListener('pointermove', e => {
      if (!drag) return;
      orbit.yaw -= (e.clientX - drag.x) * 0.01;
      orbit.pitch = Math.max(0.02, Math.min(1.5, orbit.pitch + (e.clientY - drag.y) * 0.01));
      drag = {x: e.clientX, y: e.clientY};
      dirty = true;
    });
    stage.addEventListener('wheel', e => { e.preventDefault(); orbit.dist = Math.max(1, Math.min(60, orbit.dist * Math.exp(e.deltaY * 0.001))); dirty = true; }, {passive: false});
    window.addEventListener('resize', () => { dirty = true; });

    show(groups[0]).then(() => {
      render();
      player.ready = true;
      readyResolve(player);
      requestAnimationFrame(tick);
    });
  };

  self.trajaugPlayer = player;
})();
