// The arena: grid, goal, trails, vehicles, neighbour lines, collisions and near
// misses, the selected vehicle's EKF ellipse, a scale bar. World coordinates
// are metres with y up; `View` maps them to canvas pixels and back.

export const COLOURS = {
  running: "#0072B2", stale: "#E69F00", gone: "#8C8C8C", cut: "#CC79A7",
  collision: "#D55E00", near: "#B8860B", goal: "#009E73", neighbour: "#56B4E9",
  background: "#ffffff", grid: "#ececec", gridMajor: "#d6d6d6",
};
export const STATES = ["running", "stale", "gone", "cut"];

export class View {
  constructor(canvas) {
    this.canvas = canvas;
    this.cx = 0; this.cy = 0; this.scale = 10; // px per m
    this.fitted = false;
    this.measure();
  }
  // The canvas's size in CSS pixels, read once per draw: reading clientWidth
  // in every toScreen would lay the page out thousands of times a frame.
  measure() { this.width = this.canvas.clientWidth; this.height = this.canvas.clientHeight; }
  toScreen(x, y) {
    return { x: this.width / 2 + (x - this.cx) * this.scale, y: this.height / 2 - (y - this.cy) * this.scale };
  }
  toWorld(px, py) {
    return { x: this.cx + (px - this.width / 2) / this.scale, y: this.cy - (py - this.height / 2) / this.scale };
  }
  fit(points) {
    if (!points.length || !this.width) return;
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const [x, y] of points) {
      x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
    }
    const w = Math.max(x1 - x0, 4), h = Math.max(y1 - y0, 4);
    this.cx = (x0 + x1) / 2; this.cy = (y0 + y1) / 2;
    this.scale = Math.min(this.width / (w * 1.25), this.height / (h * 1.25));
    this.fitted = true;
  }
  zoomAt(px, py, factor) {
    const before = this.toWorld(px, py);
    this.scale = Math.min(2000, Math.max(0.05, this.scale * factor));
    const after = this.toWorld(px, py);
    this.cx += before.x - after.x; this.cy += before.y - after.y;
  }
  pan(dx, dy) { this.cx -= dx / this.scale; this.cy += dy / this.scale; }
}

function niceStep(minMetres) {
  const p = Math.pow(10, Math.floor(Math.log10(minMetres)));
  for (const m of [1, 2, 5, 10]) if (m * p >= minMetres) return m * p;
  return 10 * p;
}

function drawGrid(ctx, view) {
  const step = niceStep(40 / view.scale);
  const a = view.toWorld(0, view.height), b = view.toWorld(view.width, 0);
  ctx.lineWidth = 1;
  for (const major of [false, true]) {
    const s = major ? step * 5 : step;
    ctx.strokeStyle = major ? COLOURS.gridMajor : COLOURS.grid;
    ctx.beginPath();
    for (let x = Math.ceil(a.x / s) * s; x <= b.x; x += s) {
      const px = Math.round(view.toScreen(x, 0).x) + 0.5;
      ctx.moveTo(px, 0); ctx.lineTo(px, view.height);
    }
    for (let y = Math.ceil(a.y / s) * s; y <= b.y; y += s) {
      const py = Math.round(view.toScreen(0, y).y) + 0.5;
      ctx.moveTo(0, py); ctx.lineTo(view.width, py);
    }
    ctx.stroke();
  }
  return step;
}

function drawScaleBar(ctx, view, step) {
  const len = step * view.scale, x = 16, y = view.height - 18;
  ctx.fillStyle = "rgba(255,255,255,.85)"; ctx.fillRect(x - 6, y - 18, len + 70, 28);
  ctx.strokeStyle = "#222"; ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + len, y); ctx.lineTo(x + len, y - 4);
  ctx.stroke();
  ctx.fillStyle = "#222"; ctx.font = "12px system-ui, sans-serif";
  ctx.fillText(`${step >= 1 ? step : step.toPrecision(2)} m`, x + len + 6, y + 2);
  ctx.fillText(`grid ${step} m`, x, y - 8);
}

function drawGoal(ctx, view, goal) {
  const g = view.toScreen(goal.x, goal.y);
  ctx.strokeStyle = COLOURS.goal; ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.moveTo(g.x - 9, g.y); ctx.lineTo(g.x + 9, g.y); ctx.moveTo(g.x, g.y - 9); ctx.lineTo(g.x, g.y + 9);
  ctx.stroke();
  ctx.lineWidth = 1; ctx.setLineDash([4, 4]);
  ctx.beginPath(); ctx.arc(g.x, g.y, 2 * view.scale, 0, 2 * Math.PI); ctx.stroke();
  ctx.setLineDash([]);
}

// Trails (vehicle id → its points P, {x, y}): one path per state and age
// bucket, so 500 fading trails cost a
// dozen strokes; points nearer than 3 px to the last one drawn are skipped
// (software rasterising is the page's main cost).
function drawTrails(ctx, view, trails, colourOf) {
  const BUCKETS = 4, MIN2 = 9;
  const byState = new Map(STATES.map(st => [st, Array.from({ length: BUCKETS }, () => [])]));
  for (const [id, pts] of trails) {
    const n = pts.length;
    if (n < 2) continue;
    const buckets = byState.get(colourOf(id));
    let last = view.toScreen(pts[0].x, pts[0].y);
    for (let b = 0; b < BUCKETS; b++) {
      const to = Math.floor(((b + 1) * (n - 1)) / BUCKETS), seg = [last];
      for (let k = Math.floor((b * (n - 1)) / BUCKETS) + 1; k <= to; k++) {
        const p = view.toScreen(pts[k].x, pts[k].y);
        if ((p.x - last.x) ** 2 + (p.y - last.y) ** 2 >= MIN2 || k === n - 1) { seg.push(p); last = p; }
      }
      if (seg.length > 1) buckets[b].push(seg);
    }
  }
  ctx.lineWidth = 1;
  for (const [state, buckets] of byState) {
    ctx.strokeStyle = COLOURS[state];
    buckets.forEach((segs, b) => {
      if (!segs.length) return;
      ctx.globalAlpha = 0.1 + 0.6 * (b + 1) / BUCKETS;
      ctx.beginPath();
      for (const seg of segs) {
        ctx.moveTo(seg[0].x, seg[0].y);
        for (let k = 1; k < seg.length; k++) ctx.lineTo(seg[k].x, seg[k].y);
      }
      ctx.stroke();
    });
  }
  ctx.globalAlpha = 1;
}

function drawMarkers(ctx, view, markers, collisionBelow) {
  for (const m of markers) {
    const p = view.toScreen(m.x, m.y);
    if (m.d < collisionBelow) {
      ctx.strokeStyle = COLOURS.collision; ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(p.x - 7, p.y - 7); ctx.lineTo(p.x + 7, p.y + 7);
      ctx.moveTo(p.x + 7, p.y - 7); ctx.lineTo(p.x - 7, p.y + 7);
      ctx.stroke();
    } else {
      ctx.strokeStyle = COLOURS.near; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.arc(p.x, p.y, Math.max(6, m.d * view.scale / 2), 0, 2 * Math.PI); ctx.stroke();
    }
  }
}

function drawEllipse(ctx, view, ekf, goal) {
  // x̂ is relative to the goal; the 2σ ellipse of the position block of P.
  const [ex, ey] = ekf.estimate, c = ekf.covariance;
  const a = c[0][0], b = c[0][1], d = c[1][1];
  const tr = (a + d) / 2, det = Math.sqrt(Math.max(0, ((a - d) / 2) ** 2 + b * b));
  const l1 = tr + det, l2 = Math.max(0, tr - det), angle = 0.5 * Math.atan2(2 * b, a - d);
  const p = view.toScreen(goal.x + ex, goal.y + ey);
  ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5; ctx.setLineDash([5, 3]);
  ctx.beginPath();
  const rx = Math.max(2, 2 * Math.sqrt(l1) * view.scale), ry = Math.max(2, 2 * Math.sqrt(l2) * view.scale);
  ctx.ellipse(p.x, p.y, rx, ry, -angle, 0, 2 * Math.PI);
  ctx.stroke(); ctx.setLineDash([]);
  ctx.fillStyle = "#000"; ctx.beginPath(); ctx.arc(p.x, p.y, 2.5, 0, 2 * Math.PI); ctx.fill();
}

// Draws one frame. `vehicles` are objects {id, x_c, y_c, theta, x_p, y_p, state, neighbour}.
export function drawArena(view, s) {
  const canvas = view.canvas, dpr = window.devicePixelRatio || 1;
  view.measure();
  const w = view.width, h = view.height;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = COLOURS.background; ctx.fillRect(0, 0, w, h);
  // Milliseconds spent in each part of the drawing so far, for the benchmark.
  const prof = s.profile || {};
  const tick = name => {
    const n = performance.now();
    prof[name] = (prof[name] || 0) + n - (prof._t || n);
    prof._t = n;
  };
  prof._t = performance.now();
  const step = drawGrid(ctx, view);
  tick("grid");
  if (!s.scene) return;
  const r = s.scene.params.body_radius_m, rpx = Math.max(3, r * view.scale);
  drawGoal(ctx, view, s.scene.goal);
  const byId = new Map(s.vehicles.map(v => [v.id, v]));
  tick("goal");
  drawTrails(ctx, view, s.trails, id => byId.get(id)?.state ?? "running");
  tick("trails");
  // Sensed neighbours, from P to P.
  ctx.strokeStyle = COLOURS.neighbour; ctx.lineWidth = 1; ctx.globalAlpha = 0.8;
  ctx.beginPath();
  for (const v of s.vehicles) {
    const n = v.neighbour >= 0 ? byId.get(v.neighbour) : null;
    if (!n) continue;
    const a = view.toScreen(v.x_p, v.y_p), b = view.toScreen(n.x_p, n.y_p);
    ctx.moveTo(a.x, a.y); ctx.lineTo(b.x, b.y);
  }
  ctx.stroke(); ctx.globalAlpha = 1;
  tick("neighbours");
  drawMarkers(ctx, view, s.markers, 2 * r);
  tick("markers");
  // Bodies, one fill per state.
  for (const state of STATES) {
    ctx.fillStyle = COLOURS[state];
    ctx.beginPath();
    for (const v of s.vehicles) {
      if (v.state !== state) continue;
      const c = view.toScreen(v.x_c, v.y_c);
      ctx.moveTo(c.x + rpx, c.y); ctx.arc(c.x, c.y, rpx, 0, 2 * Math.PI);
    }
    ctx.fill();
  }
  tick("bodies");
  // Headings (the front half of the body) and points P.
  ctx.strokeStyle = "#fff"; ctx.lineWidth = Math.max(1, rpx / 4);
  ctx.beginPath();
  for (const v of s.vehicles) {
    const c = view.toScreen(v.x_c, v.y_c), dx = Math.cos(v.theta), dy = -Math.sin(v.theta);
    ctx.moveTo(c.x + dx * rpx * 0.35, c.y + dy * rpx * 0.35); ctx.lineTo(c.x + dx * rpx, c.y + dy * rpx);
  }
  ctx.stroke();
  ctx.fillStyle = "#222";
  ctx.beginPath();
  for (const v of s.vehicles) {
    const p = view.toScreen(v.x_p, v.y_p), pr = Math.max(1.5, Math.min(3, rpx / 3));
    ctx.moveTo(p.x + pr, p.y); ctx.arc(p.x, p.y, pr, 0, 2 * Math.PI);
  }
  ctx.fill();
  tick("headings");
  const sel = s.selected != null ? byId.get(s.selected) : null;
  if (sel) {
    const c = view.toScreen(sel.x_c, sel.y_c);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(c.x, c.y, rpx + 4, 0, 2 * Math.PI); ctx.stroke();
    ctx.fillStyle = "#000"; ctx.font = "12px system-ui, sans-serif";
    ctx.fillText(`#${sel.id}`, c.x + rpx + 6, c.y - rpx - 4);
    if (s.ekf) drawEllipse(ctx, view, s.ekf, s.scene.goal);
  }
  drawScaleBar(ctx, view, step);
  tick("rest");
}
