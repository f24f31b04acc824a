// Small time plots (mean distance to the goal, minimum separation, messages
// lost per sample) and the replay's timeline of events.

function prepare(canvas) {
  const dpr = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  return { ctx, w, h };
}

// Draws y over t (nulls are gaps), min/max per pixel column so long runs stay
// cheap; `cursor` marks the time shown; `threshold` a horizontal red line.
export function drawPlot(canvas, t, y, { cursor = null, threshold = null, bars = false, colour = "#0072B2" } = {}) {
  const { ctx, w, h } = prepare(canvas);
  const padL = 34, padB = 12, pw = w - padL - 4, ph = h - padB - 4;
  if (!t.length) {
    ctx.fillStyle = "#999"; ctx.font = "11px system-ui"; ctx.fillText("no samples yet", padL, h / 2);
    return;
  }
  const t0 = t[0], t1 = Math.max(t[t.length - 1], t0 + 1);
  let lo = Infinity, hi = -Infinity;
  for (const v of y) if (v != null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (threshold != null) { lo = Math.min(lo, threshold); hi = Math.max(hi, threshold); }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (bars) lo = 0;
  if (hi - lo < 1e-9) hi = lo + 1;
  ctx.fillStyle = "#666"; ctx.font = "10px system-ui";
  ctx.fillText(hi.toPrecision(3), 2, 12); ctx.fillText(lo.toPrecision(3), 2, ph + 4);
  // A margin, so a flat line is not drawn on the frame's edge.
  const pad = 0.06 * (hi - lo);
  hi += pad; if (!bars) lo -= pad;
  const X = tt => padL + ((tt - t0) / (t1 - t0)) * pw, Y = v => 4 + ph - ((v - lo) / (hi - lo)) * ph;
  ctx.fillText(`${t0.toFixed(0)} s`, padL, h - 1); ctx.fillText(`${t1.toFixed(0)} s`, w - 40, h - 1);
  if (threshold != null) {
    ctx.strokeStyle = "#D55E00";
    ctx.beginPath(); ctx.moveTo(padL, Y(threshold)); ctx.lineTo(padL + pw, Y(threshold)); ctx.stroke();
  }
  // One min/max pair per pixel column.
  const cols = Math.max(1, Math.floor(pw));
  const mins = new Array(cols).fill(Infinity), maxs = new Array(cols).fill(-Infinity);
  const gaps = new Array(cols).fill(false);
  for (let i = 0; i < t.length; i++) {
    const c = Math.min(cols - 1, Math.floor(((t[i] - t0) / (t1 - t0)) * cols));
    if (y[i] == null) { gaps[c] = true; continue; }
    mins[c] = Math.min(mins[c], y[i]); maxs[c] = Math.max(maxs[c], y[i]);
  }
  ctx.strokeStyle = colour; ctx.fillStyle = colour; ctx.lineWidth = 1.2;
  ctx.beginPath();
  let started = false;
  for (let c = 0; c < cols; c++) {
    // A column without samples continues the line; one with a gap (null) breaks it.
    if (mins[c] === Infinity) { if (gaps[c]) started = false; continue; }
    const x = padL + c + 0.5;
    if (bars) { if (maxs[c] > 0) ctx.rect(x - 0.5, Y(maxs[c]), 1, Y(lo) - Y(maxs[c])); continue; }
    if (!started) { ctx.moveTo(x, Y(maxs[c])); started = true; } else ctx.lineTo(x, Y(maxs[c]));
    if (mins[c] !== maxs[c]) ctx.lineTo(x, Y(mins[c]));
  }
  bars ? ctx.fill() : ctx.stroke();
  // A line needs two columns: a lone one (the first sample) is drawn as a dot.
  const filled = [];
  for (let c = 0; c < cols && filled.length < 2; c++) if (mins[c] !== Infinity) filled.push(c);
  if (!bars && filled.length === 1) ctx.fillRect(padL + filled[0] - 1, Y(maxs[filled[0]]) - 1.5, 3, 3);
  if (cursor != null) {
    ctx.strokeStyle = "#000";
    ctx.beginPath(); ctx.moveTo(X(cursor), 4); ctx.lineTo(X(cursor), 4 + ph); ctx.stroke();
  }
}

export const MARK_COLOURS = {
  collision: "#D55E00", stale: "#E69F00", resumed: "#009E73", joined: "#56B4E9", left: "#8C8C8C",
  fault_started: "#CC79A7", fault_ended: "#CC79A7", run_resumed: "#0072B2", interrupted: "#000",
};

// The marks of the replay's events over [t0, t1]; returns their x positions for clicks.
export function drawMarks(canvas, marks, t0, t1) {
  const { ctx, w, h } = prepare(canvas);
  const span = Math.max(t1 - t0, 1e-9), pad = 8, pw = w - 2 * pad;
  const xs = [];
  for (const m of marks) {
    const x = pad + ((m.t - t0) / span) * pw;
    xs.push(x);
    ctx.fillStyle = MARK_COLOURS[m.kind] || "#333";
    ctx.fillRect(Math.round(x) - 1, m.kind === "collision" ? 0 : 4, 3, m.kind === "collision" ? h : h - 8);
  }
  return xs;
}
