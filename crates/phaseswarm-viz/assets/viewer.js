// phaseswarm viewer: plays a run directory embedded in this page (see docs/viewer.md).
// Plain JavaScript, no libraries, no network.
(function () {
  'use strict';

  const $ = (id) => document.getElementById(id);

  function fail(err) {
    const box = $('error');
    box.hidden = false;
    box.textContent = 'The viewer failed: ' + (err && err.stack ? err.stack : err);
    console.error(err);
  }

  // ---------------------------------------------------------------------------------------
  // Data.

  function bytes(b64) {
    const s = atob(b64);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  const f32 = (b64) => new Float32Array(bytes(b64).buffer);
  const f64 = (b64) => new Float64Array(bytes(b64).buffer);

  const VIRIDIS = [
    [68, 1, 84], [72, 36, 117], [65, 68, 135], [53, 95, 141], [42, 120, 142], [33, 145, 140],
    [34, 168, 132], [68, 191, 112], [122, 209, 81], [189, 223, 38], [253, 231, 37],
  ];
  function viridis(u) {
    u = Number.isNaN(u) ? 0 : Math.min(1, Math.max(0, u));
    const s = u * (VIRIDIS.length - 1);
    const k = Math.min(Math.floor(s), VIRIDIS.length - 2);
    const f = s - k;
    const a = VIRIDIS[k], b = VIRIDIS[k + 1];
    const m = (i) => Math.round(a[i] + f * (b[i] - a[i]));
    return 'rgb(' + m(0) + ',' + m(1) + ',' + m(2) + ')';
  }
  // 256 precomputed colours, so drawing does not build strings per robot.
  const RAMP = Array.from({ length: 256 }, (_, k) => viridis(k / 255));

  const fmt = (v, d) => (v === null || v === undefined || !Number.isFinite(v)) ? '—'
    : v.toFixed(d).replace(/^-(?=\d)/, '−').replace(/^−(0\.?0*)$/, '$1');

  function load() {
    const D = JSON.parse($('run-data').textContent);
    if (D.format !== 1) throw new Error('unknown data format ' + D.format);
    const F = D.frames;
    const run = {
      D,
      n: F.robots,
      count: F.count,
      ids: F.ids,
      leader: F.leader,
      t: f64(F.t),
      x: f32(F.x), y: f32(F.y), vx: f32(F.vx), vy: f32(F.vy),
      phase: f32(F.phase), ux: f32(F.ux), uy: f32(F.uy),
      qp: bytes(F.qp),
      series: {
        t: f64(D.series.t),
        min: f32(D.series.min_pair_distance),
        clearance: f32(D.series.min_obstacle_clearance),
        center: f32(D.series.center_distance),
        speed: f32(D.series.mean_speed),
      },
    };
    const expect = run.count * run.n;
    for (const k of ['x', 'y', 'vx', 'vy', 'phase', 'ux', 'uy', 'qp']) {
      if (run[k].length !== expect) throw new Error('frames.' + k + ' has ' + run[k].length + ' values, expected ' + expect);
    }
    // The leader's heading per frame: its velocity's direction when it moves faster than
    // heading_min_speed, else the previous heading (initially towards its second waypoint).
    const wp = D.scene.waypoints;
    let hx = wp[1][0] - wp[0][0], hy = wp[1][1] - wp[0][1];
    run.heading = new Float32Array(run.count * 2);
    for (let f = 0; f < run.count; f++) {
      const j = f * run.n + run.leader;
      const vx = run.vx[j], vy = run.vy[j];
      const s = Math.hypot(vx, vy);
      if (s > D.params.heading_min_speed) { hx = vx; hy = vy; }
      const h = Math.hypot(hx, hy) || 1;
      run.heading[2 * f] = hx / h;
      run.heading[2 * f + 1] = hy / h;
    }
    // The leader's trail, thinned to points at least 2 cm apart (frame index of each).
    run.trail = [];
    let lx = NaN, ly = NaN;
    for (let f = 0; f < run.count; f++) {
      const j = f * run.n + run.leader;
      if (!(Math.hypot(run.x[j] - lx, run.y[j] - ly) < 0.02)) {
        run.trail.push(f);
        lx = run.x[j]; ly = run.y[j];
      }
    }
    return run;
  }

  // ---------------------------------------------------------------------------------------
  // The viewer.

  function start() {
    const run = load();
    const D = run.D;
    const P = D.params;
    const S = D.scene;
    const state = {
      t: run.t[0], playing: false, speed: 10, selected: null,
      phase: true, discs: true, links: false, heading: true, trail: true,
    };
    const t0 = run.t[0], t1 = run.t[run.count - 1];

    // Header, notice, summary.
    $('subtitle').textContent = D.subtitle;
    if (D.downsampling) {
      const n = $('notice');
      n.hidden = false;
      n.textContent = D.downsampling.message;
    }
    const sumRows = D.summary_rows.map(([k, v]) => '<tr><td>' + esc(k) + '</td><td>' + esc(v) + '</td></tr>').join('');
    $('summary').innerHTML = '<table>' + sumRows + '</table>';

    // Colour bar.
    const [plo, phi] = D.phase_scale;
    {
      const cb = $('colorbar-canvas');
      const g = cb.getContext('2d');
      for (let x = 0; x < cb.width; x++) {
        g.fillStyle = viridis(x / (cb.width - 1));
        g.fillRect(x, 0, 1, cb.height);
      }
      const d = Math.max(0, Math.min(6, 2 - Math.floor(Math.log10(Math.max(1e-12, phi - plo)))));
      $('cb-lo').textContent = fmt(plo, d);
      $('cb-hi').textContent = fmt(phi, d);
    }
    const phaseColor = (rel) => RAMP[Math.max(0, Math.min(255, Math.round((rel - plo) / (phi - plo) * 255))) | 0];

    // Frame lookup: the last recorded frame at or before t, and the weight of the next one.
    function locate(t) {
      let lo = 0, hi = run.count - 1;
      if (t <= run.t[0]) return [0, 0];
      if (t >= run.t[hi]) return [hi, 0];
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (run.t[mid] <= t) lo = mid; else hi = mid;
      }
      const a = run.t[lo], b = run.t[lo + 1];
      return [lo, b > a ? Math.min(1, Math.max(0, (t - a) / (b - a))) : 0];
    }
    const nearest = (t) => { const [k, w] = locate(t); return w > 0.5 ? Math.min(k + 1, run.count - 1) : k; };

    // ------------------------------------------------------------------ field canvas
    const canvas = $('field');
    const ctx = canvas.getContext('2d');
    const [[fx0, fy0], [fx1, fy1]] = S.field;
    const pad = 0.02 * Math.max(fx1 - fx0, fy1 - fy0);
    const wx0 = fx0 - pad, wy0 = fy0 - pad, ww = fx1 - fx0 + 2 * pad, wh = fy1 - fy0 + 2 * pad;
    let view = { s: 1, ox: 0, oy: 0, dpr: 1, w: 0, h: 0 };
    let staticLayer = null;
    const px = (x, y) => [view.ox + (x - wx0) * view.s, view.oy + (wy0 + wh - y) * view.s];

    function layout() {
      const dpr = window.devicePixelRatio || 1;
      const cssW = Math.max(280, canvas.parentElement.clientWidth || 600);
      // The field, its controls and the colour bar fit in the window without scrolling.
      const below = ['controls', 'toggles', 'colorbar']
        .map((id) => (document.getElementById(id) || { offsetHeight: 0 }).offsetHeight)
        .reduce((a, b) => a + b, 0) + 28;
      const top = canvas.getBoundingClientRect().top + window.scrollY;
      const room = window.innerHeight - top - below;
      const cssH = Math.min((cssW - 34) * wh / ww + 22, Math.max(280, room));
      canvas.style.height = cssH + 'px';
      canvas.width = Math.round(cssW * dpr);
      canvas.height = Math.round(cssH * dpr);
      // Room for the metre ticks left of and below the field.
      const ml = 30 * dpr, mb = 18 * dpr, mr = 4 * dpr, mt = 4 * dpr;
      const aw = canvas.width - ml - mr, ah = canvas.height - mt - mb;
      const s = Math.min(aw / ww, ah / wh);
      view = { s, dpr, w: canvas.width, h: canvas.height,
        ox: ml + (aw - ww * s) / 2, oy: mt + (ah - wh * s) / 2 };
      staticLayer = document.createElement('canvas');
      staticLayer.width = canvas.width;
      staticLayer.height = canvas.height;
      drawStatic(staticLayer.getContext('2d'));
      for (const p of plots) p.layout();
    }

    function drawStatic(g) {
      const d = view.dpr;
      g.fillStyle = '#fff';
      g.fillRect(0, 0, view.w, view.h);
      const [ax, ay] = px(fx0, fy1), [bx, by] = px(fx1, fy0);
      g.fillStyle = '#fafafa';
      g.fillRect(ax, ay, bx - ax, by - ay);
      g.strokeStyle = '#c8c8c8';
      g.lineWidth = d;
      g.strokeRect(ax, ay, bx - ax, by - ay);
      // Target.
      const [tx, ty] = px(S.target[0], S.target[1]);
      g.beginPath();
      g.arc(tx, ty, S.target_radius * view.s, 0, 2 * Math.PI);
      g.fillStyle = 'rgba(217,95,2,0.10)';
      g.fill();
      g.strokeStyle = 'rgb(217,95,2)';
      g.lineWidth = 2 * d;
      g.stroke();
      // Planned path.
      g.beginPath();
      S.waypoints.forEach(([x, y], i) => { const [a, b] = px(x, y); if (i) g.lineTo(a, b); else g.moveTo(a, b); });
      g.setLineDash([7 * d, 5 * d]);
      g.strokeStyle = '#3c3c3c';
      g.lineWidth = 1.5 * d;
      g.stroke();
      g.setLineDash([]);
      // Obstacles.
      for (const o of S.obstacles) {
        g.fillStyle = '#a0a0a0';
        g.strokeStyle = '#5a5a5a';
        g.lineWidth = d;
        if (o.type === 'rect' || o.type === 'polygon') {
          const pts = o.type === 'rect'
            ? [[o.min[0], o.min[1]], [o.max[0], o.min[1]], [o.max[0], o.max[1]], [o.min[0], o.max[1]]]
            : o.vertices;
          g.beginPath();
          pts.forEach(([x, y], i) => { const [a, b] = px(x, y); if (i) g.lineTo(a, b); else g.moveTo(a, b); });
          g.closePath();
          g.fill();
          g.stroke();
        } else if (o.type === 'circle') {
          const [cx, cy] = px(o.center[0], o.center[1]);
          g.beginPath();
          g.arc(cx, cy, o.radius * view.s, 0, 2 * Math.PI);
          g.fill();
          g.stroke();
        } else if (o.type === 'segment') {
          const [a, b] = px(o.a[0], o.a[1]), [c, e] = px(o.b[0], o.b[1]);
          g.beginPath();
          g.moveTo(a, b);
          g.lineTo(c, e);
          g.lineWidth = 3 * d;
          g.stroke();
        }
      }
      // Metre ticks.
      g.fillStyle = '#444';
      g.font = (10 * d) + 'px system-ui, sans-serif';
      g.textAlign = 'center';
      g.textBaseline = 'top';
      const step = niceStep(fx1 - fx0, 8);
      for (let v = Math.ceil(fx0 / step) * step; v <= fx1 + 1e-9; v += step) {
        const [x, y] = px(v, fy0);
        g.fillRect(x - d / 2, y, d, 4 * d);
        g.fillText(fmt(v, decimals(step)), x, y + 5 * d);
      }
      g.textAlign = 'right';
      g.textBaseline = 'middle';
      for (let v = Math.ceil(fy0 / step) * step; v <= fy1 + 1e-9; v += step) {
        const [x, y] = px(fx0, v);
        g.fillRect(x - 4 * d, y - d / 2, 4 * d, d);
        g.fillText(fmt(v, decimals(step)), x - 6 * d, y);
      }
    }

    // Neighbour pairs within r_v at frame f (interpolated positions xs, ys).
    function links(xs, ys) {
      const rv = P.r_v, rv2 = rv * rv, n = run.n, out = [];
      if (n <= 300) {
        for (let i = 0; i < n; i++) for (let j = i + 1; j < n; j++) {
          const dx = xs[i] - xs[j], dy = ys[i] - ys[j];
          if (dx * dx + dy * dy <= rv2) out.push(i, j);
        }
        return out;
      }
      const cells = new Map();
      const key = (cx, cy) => cx * 73856093 ^ cy * 19349663;
      for (let i = 0; i < n; i++) {
        const k = key(Math.floor(xs[i] / rv), Math.floor(ys[i] / rv));
        if (!cells.has(k)) cells.set(k, []);
        cells.get(k).push(i);
      }
      for (let i = 0; i < n; i++) {
        const cx = Math.floor(xs[i] / rv), cy = Math.floor(ys[i] / rv);
        for (let a = -1; a <= 1; a++) for (let b = -1; b <= 1; b++) {
          const c = cells.get(key(cx + a, cy + b));
          if (!c) continue;
          for (const j of c) {
            if (j <= i) continue;
            const dx = xs[i] - xs[j], dy = ys[i] - ys[j];
            if (dx * dx + dy * dy <= rv2) out.push(i, j);
          }
        }
      }
      return out;
    }

    const xs = new Float64Array(run.n), ys = new Float64Array(run.n), rel = new Float64Array(run.n);

    function positions(t) {
      const [k, w] = locate(t);
      const k1 = Math.min(k + 1, run.count - 1);
      const a = k * run.n, b = k1 * run.n;
      for (let i = 0; i < run.n; i++) {
        xs[i] = run.x[a + i] + w * (run.x[b + i] - run.x[a + i]);
        ys[i] = run.y[a + i] + w * (run.y[b + i] - run.y[a + i]);
      }
      const L = run.leader;
      const lp = run.phase[a + L] + w * (run.phase[b + L] - run.phase[a + L]);
      for (let i = 0; i < run.n; i++) {
        rel[i] = run.phase[a + i] + w * (run.phase[b + i] - run.phase[a + i]) - lp;
      }
      return [k, w];
    }

    function draw() {
      const d = view.dpr;
      ctx.drawImage(staticLayer, 0, 0);
      const [k, w] = positions(state.t);
      const L = run.leader;
      const rpx = Math.max(0.5 * P.r_s * view.s, 1);
      // Trail.
      if (state.trail) {
        ctx.beginPath();
        let first = true;
        for (const f of run.trail) {
          if (f > k) break;
          const [a, b] = px(run.x[f * run.n + L], run.y[f * run.n + L]);
          if (first) { ctx.moveTo(a, b); first = false; } else ctx.lineTo(a, b);
        }
        const [a, b] = px(xs[L], ys[L]);
        if (first) ctx.moveTo(a, b); else ctx.lineTo(a, b);
        ctx.strokeStyle = 'rgb(200,40,40)';
        ctx.lineWidth = 1.8 * d;
        ctx.stroke();
      }
      // Robots.
      const near = nearest(state.t);
      const rr = state.discs ? rpx : Math.max(3 * d, 0.12 * rpx);
      ctx.lineWidth = Math.max(1, 0.9 * d);
      ctx.strokeStyle = '#000';
      for (let i = 0; i < run.n; i++) {
        const [a, b] = px(xs[i], ys[i]);
        ctx.beginPath();
        ctx.arc(a, b, rr, 0, 2 * Math.PI);
        ctx.fillStyle = state.phase ? phaseColor(rel[i]) : '#8aa4c8';
        ctx.fill();
        ctx.stroke();
      }
      // Links (over the discs, so they show).
      if (state.links) {
        const pairs = links(xs, ys);
        ctx.beginPath();
        for (let m = 0; m < pairs.length; m += 2) {
          const [a, b] = px(xs[pairs[m]], ys[pairs[m]]), [c, e] = px(xs[pairs[m + 1]], ys[pairs[m + 1]]);
          ctx.moveTo(a, b);
          ctx.lineTo(c, e);
        }
        ctx.strokeStyle = 'rgba(31,95,191,0.8)';
        ctx.lineWidth = 1.3 * d;
        ctx.stroke();
      }
      // QP relaxed in the nearest recorded frame.
      for (let i = 0; i < run.n; i++) {
        if (run.qp[near * run.n + i] !== 2) continue;
        const [a, b] = px(xs[i], ys[i]);
        ctx.beginPath();
        ctx.arc(a, b, Math.max(2.5 * d, 0.25 * rr), 0, 2 * Math.PI);
        ctx.fillStyle = '#fff';
        ctx.fill();
        ctx.stroke();
      }
      // Leader ring and heading.
      const [la, lb] = px(xs[L], ys[L]);
      ctx.beginPath();
      ctx.arc(la, lb, Math.max(rr * 1.35, rr + 3 * d), 0, 2 * Math.PI);
      ctx.strokeStyle = 'rgb(230,0,0)';
      ctx.lineWidth = 2.5 * d;
      ctx.stroke();
      if (state.heading) {
        const hf = w > 0.5 ? Math.min(k + 1, run.count - 1) : k;
        const hx = run.heading[2 * hf], hy = run.heading[2 * hf + 1];
        const len = Math.max(1.0 * view.s, rr * 2.5);
        const ex = la + hx * len, ey = lb - hy * len;
        ctx.beginPath();
        ctx.moveTo(la + hx * rr * 1.35, lb - hy * rr * 1.35);
        ctx.lineTo(ex, ey);
        const ang = Math.atan2(-hy, hx), hl = 9 * d;
        ctx.moveTo(ex, ey);
        ctx.lineTo(ex - hl * Math.cos(ang - 0.45), ey - hl * Math.sin(ang - 0.45));
        ctx.moveTo(ex, ey);
        ctx.lineTo(ex - hl * Math.cos(ang + 0.45), ey - hl * Math.sin(ang + 0.45));
        ctx.strokeStyle = 'rgb(230,0,0)';
        ctx.lineWidth = 2 * d;
        ctx.stroke();
      }
      // Selected robot.
      if (state.selected !== null) {
        const [a, b] = px(xs[state.selected], ys[state.selected]);
        ctx.beginPath();
        ctx.arc(a, b, rr + 5 * d, 0, 2 * Math.PI);
        ctx.setLineDash([4 * d, 3 * d]);
        ctx.strokeStyle = '#1f5fbf';
        ctx.lineWidth = 2 * d;
        ctx.stroke();
        ctx.setLineDash([]);
      }
      // Time.
      ctx.font = (13 * d) + 'px system-ui, sans-serif';
      ctx.textAlign = 'left';
      ctx.textBaseline = 'top';
      const label = 't = ' + state.t.toFixed(1) + ' s';
      const tw = ctx.measureText(label).width;
      const lx = view.ox + ww * view.s - tw - 16 * d;
      ctx.fillStyle = 'rgba(255,255,255,0.85)';
      ctx.fillRect(lx, view.oy + 6 * d, tw + 10 * d, 19 * d);
      ctx.fillStyle = '#111';
      ctx.fillText(label, lx + 5 * d, view.oy + 9 * d);

      // Controls and panels.
      $('clock').textContent = 't = ' + state.t.toFixed(1) + ' s';
      const tl = $('timeline');
      if (document.activeElement !== tl || !dragging) tl.value = String(k + (w > 0.5 ? 1 : 0));
      $('play').textContent = state.playing ? '❚❚ Pause' : '▶ Play';
      $('colorbar').classList.toggle('off', !state.phase);
      details(near);
      for (const p of plots) p.draw(state.t);
    }

    function details(f) {
      const box = $('details');
      if (state.selected === null) {
        if (box.dataset.robot !== '') {
          box.dataset.robot = '';
          box.innerHTML = '<p class="hint">Click a robot to see its state.</p>';
        }
        return;
      }
      const i = state.selected, j = f * run.n + i, L = f * run.n + run.leader;
      const id = run.ids[i];
      const role = i === run.leader ? 'leader' : 'follower';
      const qp = ['none (no QP: method forces)', 'solved', 'relaxed', 'failed (faults.failures)'][run.qp[j]] || '?';
      const sp = Math.hypot(run.vx[j], run.vy[j]);
      const um = Math.hypot(run.ux[j], run.uy[j]);
      const rows = [
        ['role', role],
        ['recorded at', 't = ' + fmt(run.t[f], 2) + ' s'],
        ['position', '(' + fmt(run.x[j], 3) + ', ' + fmt(run.y[j], 3) + ') m'],
        ['phase φ', fmt(run.phase[j], 4) + ' rad'],
        ['φ − φ_leader', fmt(run.phase[j] - run.phase[L], 5) + ' rad'],
        ['speed', fmt(sp, 4) + ' m/s  (' + fmt(run.vx[j], 3) + ', ' + fmt(run.vy[j], 3) + ')'],
        ['input u', '(' + fmt(run.ux[j], 3) + ', ' + fmt(run.uy[j], 3) + ') N,  |u| = ' + fmt(um, 3) + ' N'],
        ['QP', qp],
      ];
      box.dataset.robot = String(id);
      box.innerHTML = '<h2 id="details-title">Robot ' + id + ' <small>(' + role + ')</small></h2><table>' +
        rows.map(([k, v]) => '<tr><td>' + esc(k) + '</td><td' + (k === 'QP' && run.qp[j] === 2 ? ' class="qp-relaxed"' : '') +
          '>' + esc(v) + '</td></tr>').join('') + '</table>';
    }

    // ------------------------------------------------------------------ plots
    function Plot(canvasId, readoutId, ys, unit, refs) {
      const cv = $(canvasId);
      const g = cv.getContext('2d');
      const T = run.series.t;
      let layer = null, m = null;
      let ylo = Infinity, yhi = -Infinity;
      for (const v of ys) if (Number.isFinite(v)) { ylo = Math.min(ylo, v); yhi = Math.max(yhi, v); }
      for (const r of refs) { ylo = Math.min(ylo, r.value); yhi = Math.max(yhi, r.value); }
      if (!Number.isFinite(ylo)) { ylo = 0; yhi = 1; }
      ylo = Math.min(ylo, 0);
      if (yhi - ylo < 1e-9) yhi = ylo + 1;
      yhi += 0.06 * (yhi - ylo);
      const xs = (t) => m.l + (t - t0) / (t1 - t0 || 1) * (m.w - m.l - m.r);
      const yv = (v) => m.h - m.b - (v - ylo) / (yhi - ylo) * (m.h - m.t - m.b);
      this.layout = function () {
        const d = window.devicePixelRatio || 1;
        cv.width = Math.round((cv.clientWidth || 360) * d);
        cv.height = Math.round((cv.clientHeight || 130) * d);
        m = { d, w: cv.width, h: cv.height, l: 40 * d, r: 8 * d, t: 6 * d, b: 30 * d };
        layer = document.createElement('canvas');
        layer.width = cv.width;
        layer.height = cv.height;
        const c = layer.getContext('2d');
        c.fillStyle = '#fff';
        c.fillRect(0, 0, m.w, m.h);
        c.strokeStyle = '#bbb';
        c.lineWidth = d;
        c.strokeRect(m.l, m.t, m.w - m.l - m.r, m.h - m.t - m.b);
        c.font = (9.5 * d) + 'px system-ui, sans-serif';
        c.fillStyle = '#555';
        c.textAlign = 'right';
        c.textBaseline = 'middle';
        const ys_ = niceStep(yhi - ylo, 4);
        for (let v = Math.ceil(ylo / ys_) * ys_; v <= yhi + 1e-12; v += ys_) {
          c.fillText(fmt(v, decimals(ys_)), m.l - 4 * d, yv(v));
          c.fillStyle = '#eee';
          c.fillRect(m.l + d, yv(v), m.w - m.l - m.r - 2 * d, d);
          c.fillStyle = '#555';
        }
        c.textAlign = 'center';
        c.textBaseline = 'top';
        const xs_ = niceStep(t1 - t0, 6);
        for (let v = Math.ceil(t0 / xs_) * xs_; v <= t1 + 1e-9; v += xs_) {
          c.fillText(fmt(v, decimals(xs_)), xs(v), m.h - m.b + 3 * d);
        }
        // The x-axis label, under the tick labels.
        c.fillText('time t (s)', (m.l + m.w - m.r) / 2, m.h - m.b + 15 * d);
        for (const r of refs) {
          c.strokeStyle = r.color;
          c.setLineDash([6 * d, 4 * d]);
          c.lineWidth = 1.5 * d;
          c.beginPath();
          c.moveTo(m.l, yv(r.value));
          c.lineTo(m.w - m.r, yv(r.value));
          c.stroke();
          c.setLineDash([]);
          c.fillStyle = r.color;
          c.textAlign = 'right';
          c.textBaseline = 'bottom';
          c.fillText(r.label, m.w - m.r - 3 * d, yv(r.value) - 2 * d);
        }
        c.strokeStyle = '#1f5fbf';
        c.lineWidth = 1.4 * d;
        c.beginPath();
        let pen = false;
        for (let k = 0; k < T.length; k++) {
          const v = ys[k];
          if (!Number.isFinite(v)) { pen = false; continue; }
          if (pen) c.lineTo(xs(T[k]), yv(v)); else { c.moveTo(xs(T[k]), yv(v)); pen = true; }
        }
        c.stroke();
      };
      this.draw = function (t) {
        g.drawImage(layer, 0, 0);
        const x = xs(t);
        g.fillStyle = '#d62728';
        g.fillRect(x - m.d / 2, m.t, m.d, m.h - m.t - m.b);
        // Readout: the series row at or before t.
        let lo = 0, hi = T.length - 1;
        while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (T[mid] <= t) lo = mid; else hi = mid; }
        const k = T[hi] <= t ? hi : lo;
        $(readoutId).textContent = fmt(ys[k], 3) + ' ' + unit;
      };
      this.timeAt = function (clientX) {
        const rect = cv.getBoundingClientRect();
        const x = (clientX - rect.left) * (cv.width / rect.width);
        return t0 + (x - m.l) / (m.w - m.l - m.r) * (t1 - t0);
      };
      cv.addEventListener('click', (e) => seek(this.timeAt(e.clientX)));
    }

    const plots = [
      new Plot('plot-min-distance', 'ro-min', run.series.min, 'm',
        [{ value: P.r_s, color: '#c0392b', label: 'r_s = ' + P.r_s + ' m' }]),
      new Plot('plot-center', 'ro-center', run.series.center, 'm',
        [{ value: S.target_radius, color: '#c0392b', label: 'target radius ' + S.target_radius + ' m' }]),
      new Plot('plot-speed', 'ro-speed', run.series.speed, 'm/s', []),
    ];

    // ------------------------------------------------------------------ interaction
    let dirty = true;
    function seek(t) {
      state.t = Math.min(t1, Math.max(t0, Number.isFinite(t) ? t : t0));
      dirty = true;
    }
    function setPlaying(p) {
      if (p && state.t >= t1) state.t = t0;
      state.playing = p;
      dirty = true;
    }
    $('play').addEventListener('click', () => setPlaying(!state.playing));
    const tl = $('timeline');
    tl.max = String(run.count - 1);
    let dragging = false;
    tl.addEventListener('pointerdown', () => { dragging = true; });
    window.addEventListener('pointerup', () => { dragging = false; });
    tl.addEventListener('input', () => seek(run.t[Number(tl.value)]));
    $('speed').addEventListener('change', (e) => { state.speed = Number(e.target.value); });
    for (const [id, key] of [['show-phase', 'phase'], ['show-discs', 'discs'], ['show-links', 'links'],
      ['show-heading', 'heading'], ['show-trail', 'trail']]) {
      const box = $(id);
      state[key] = box.checked;
      box.addEventListener('change', () => { state[key] = box.checked; dirty = true; });
    }
    state.speed = Number($('speed').value);

    function robotAt(clientX, clientY) {
      const rect = canvas.getBoundingClientRect();
      const cx = (clientX - rect.left) * (canvas.width / rect.width);
      const cy = (clientY - rect.top) * (canvas.height / rect.height);
      positions(state.t);
      const reach = Math.max(0.5 * P.r_s * view.s, 10 * view.dpr);
      let best = null, bd = Infinity;
      for (let i = 0; i < run.n; i++) {
        const [a, b] = px(xs[i], ys[i]);
        const dd = Math.hypot(a - cx, b - cy);
        if (dd < bd) { bd = dd; best = i; }
      }
      return bd <= reach ? best : null;
    }
    canvas.addEventListener('click', (e) => {
      state.selected = robotAt(e.clientX, e.clientY);
      dirty = true;
    });
    document.addEventListener('keydown', (e) => {
      if (e.target && (e.target.tagName === 'SELECT' || (e.target.tagName === 'INPUT' && e.target.type !== 'checkbox' && e.key !== ' '))) return;
      const [k] = locate(state.t);
      if (e.key === ' ') { setPlaying(!state.playing); e.preventDefault(); }
      else if (e.key === 'ArrowRight') { seek(run.t[Math.min(run.count - 1, k + 1)]); e.preventDefault(); }
      else if (e.key === 'ArrowLeft') { seek(run.t[Math.max(0, run.t[k] < state.t ? k : k - 1)]); e.preventDefault(); }
      else if (e.key === 'Home') { seek(t0); e.preventDefault(); }
      else if (e.key === 'End') { seek(t1); e.preventDefault(); }
    });
    window.addEventListener('resize', () => { layout(); dirty = true; });

    let last = null;
    function tick(now) {
      if (state.playing) {
        if (last !== null) {
          const dt = Math.min(0.25, (now - last) / 1000);
          state.t = Math.min(t1, state.t + dt * state.speed);
          if (state.t >= t1) state.playing = false;
          dirty = true;
        }
        last = now;
      } else {
        last = null;
      }
      if (dirty) {
        dirty = false;
        draw();
      }
      requestAnimationFrame(tick);
    }

    layout();
    draw();
    requestAnimationFrame(tick);

    // For scripts and tests (docs/viewer.md).
    window.phaseswarmViewer = {
      ready: true,
      frames: run.count,
      robots: run.n,
      duration: [t0, t1],
      time: () => state.t,
      playing: () => state.playing,
      seek: (t) => { seek(t); draw(); },
      play: () => setPlaying(true),
      pause: () => setPlaying(false),
      selected: () => (state.selected === null ? null : run.ids[state.selected]),
      // Where robot `id` is drawn now, in CSS pixels of the page (for clicking it).
      robotClientPosition: (id) => {
        const i = run.ids.indexOf(id);
        if (i < 0) return null;
        positions(state.t);
        const [a, b] = px(xs[i], ys[i]);
        const rect = canvas.getBoundingClientRect();
        return { x: rect.left + a * rect.width / canvas.width, y: rect.top + b * rect.height / canvas.height };
      },
    };
  }

  function niceStep(span, target) {
    if (!(span > 0) || !Number.isFinite(span)) return 1;
    const raw = span / Math.max(1, target);
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 2.5, 5, 10]) if (m * mag >= raw * (1 - 1e-9)) return m * mag;
    return 10 * mag;
  }
  function decimals(step) {
    let d = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    if (Math.abs(step * Math.pow(10, d) - Math.round(step * Math.pow(10, d))) > 1e-6) d += 1;
    return Math.min(d, 6);
  }
  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
  }

  try {
    start();
  } catch (e) {
    fail(e);
  }
})();
