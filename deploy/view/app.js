// The page: one source (a live run over server-sent events, or a run directory
// fetched in chunks), one state object, one draw loop. Everything drawn is also
// in `window.scentswarm`, for tests and users' own scripts.

import { View, drawArena, COLOURS, STATES } from "./draw.js";
import { drawPlot, drawMarks } from "./plots.js";
import { showInfo, showFaults, showVehicle, wireControls, controllersText, faultText } from "./panel.js";

const $ = id => document.getElementById(id);
const TRAIL = 40;          // samples of trail behind each vehicle
const CHUNK = 64;          // replay frames per fetch
const MAX_SERIES = 50000;  // live plot points kept
const MAX_MARKERS = 2000;  // collision and near-miss marks kept

const S = (window.scentswarm = {
  run: null, mode: null, t: null, tick: null, vehicles: [], faults: [], status: "connecting",
  operator: false, selected: null, rafs: 0, draws: 0, draw_ms_total: 0, frames_received: 0,
  colours: COLOURS, profile: {},
  toScreen(x, y) { return view.toScreen(x, y); },
  select(id) { select(id); },
});
const view = new View($("arena"));
// What the page holds beyond the public object.
const P = { dirty: true, scene: null, frame: null, trails: new Map(), markers: [], inClose: new Set(),
  series: { t: [], dist: [], sep: [], lost: [] }, agent: null, ekf: null, state: null };

function vehiclesOf(f) {
  return f.v.map(a => ({ id: a[0], x_c: a[1], y_c: a[2], theta: a[3], x_p: a[4], y_p: a[5],
    state: STATES[a[6]], neighbour: a[7], u1: a[8], u2: a[9], lost: a[10] }));
}

// Shows frame `f` (and, in replay, the trail frames before it).
function show(f, trailFrames = null) {
  P.frame = f; P.dirty = true;
  S.t = f.t; S.tick = f.tick; S.vehicles = vehiclesOf(f);
  if (trailFrames) {
    P.trails = new Map();
    for (const g of trailFrames) for (const a of g.v) {
      if (!P.trails.has(a[0])) P.trails.set(a[0], []);
      P.trails.get(a[0]).push([a[4], a[5]]);
    }
  } else {
    for (const a of f.v) {
      let tr = P.trails.get(a[0]);
      if (!tr) P.trails.set(a[0], (tr = []));
      tr.push([a[4], a[5]]);
      if (tr.length > TRAIL) tr.shift();
    }
  }
  if (!view.fitted && view.width) view.fit([...S.vehicles.map(v => [v.x_c, v.y_c]), [P.scene.goal.x, P.scene.goal.y]]);
  if (S.selected != null) showSelected();
}

function select(id) {
  S.selected = id; P.agent = undefined; P.ekf = null; P.dirty = true;
  $("cut").disabled = id == null;
  showSelected();
  if (id != null && S.mode === "live") askAgent();
}

function showSelected() {
  const v = S.vehicles.find(x => x.id === S.selected);
  const i = S.vehicles.findIndex(x => x.id === S.selected);
  showVehicle(v, S.mode === "live" ? P.agent : null, P.frame?.sense ? P.frame.sense[i] : null);
}

async function askAgent() {
  const id = S.selected;
  if (id == null) return;
  try {
    const r = await fetch(`/api/agent/${id}`);
    const j = await r.json();
    if (S.selected !== id) return;
    P.agent = j; P.ekf = j.ekf ?? null; P.dirty = true;
  } catch (e) { P.agent = { error: String(e) }; }
  showSelected();
}
setInterval(() => { if (S.mode === "live" && S.selected != null) askAgent(); }, 1000);

function banner(text) {
  const b = $("banner");
  b.hidden = !text; b.textContent = text || "";
}

function infoRows(extra) {
  const sc = P.scene;
  return [["run", S.run], ["scenario", sc ? sc.scenario : "—"], ["controller", sc ? controllersText(sc) : "—"], ...extra];
}

// ---- live ---------------------------------------------------------------
function noteClose(f) {
  const now = new Set();
  for (const [a, b, x, y, d] of f.close) {
    const key = `${a}-${b}`;
    now.add(key);
    if (!P.inClose.has(key)) P.markers.push({ t: f.t, a, b, x, y, d });
    else if (d < 2 * P.scene.params.body_radius_m) {
      const m = P.markers.findLast(m => m.a === a && m.b === b);
      if (m && d < m.d) { m.d = d; m.x = x; m.y = y; }
    }
  }
  P.inClose = now;
  if (P.markers.length > MAX_MARKERS) P.markers.splice(0, P.markers.length - MAX_MARKERS);
}

function startLive() {
  $("conn").textContent = "live"; $("conn").className = "pill live";
  const es = new EventSource("/api/stream");
  es.addEventListener("status", e => {
    const s = JSON.parse(e.data);
    S.status = s.live ? "live" : "waiting";
    banner(s.live ? "" : s.message);
    $("conn").className = s.live ? "pill live" : "pill down";
    $("conn").textContent = s.live ? "live" : "waiting";
  });
  es.addEventListener("state", e => {
    const st = JSON.parse(e.data);
    P.state = st; P.scene = st.scene; P.dirty = true;
    S.faults = st.faults.map(f => ({ ...f, text: faultText(f) }));
    showFaults(S.faults);
    const clock = st.clock;
    showInfo(infoRows([
      ["clock", clock], ["phase", st.phase],
      ["time", `${st.t.toFixed(1)} s (tick ${st.tick} of ${st.last_tick})`],
      ["ticks/s", st.ticks_per_s.toFixed(1)],
      ["agents alive", `${st.agents_alive} of ${st.scene.ids.length}`],
      ["collisions", st.collisions],
    ]));
    $("title").textContent = `run ${st.run} · ${st.scene.scenario} · ${clock}`;
  });
  es.addEventListener("frame", e => {
    if (!P.scene) return;
    const f = JSON.parse(e.data);
    S.frames_received++;
    const s = P.series;
    if (s.t.length && f.t < s.t[s.t.length - 1]) { for (const k in s) s[k].length = 0; P.trails.clear(); P.markers = []; }
    s.t.push(f.t); s.dist.push(f.mean_goal_distance); s.sep.push(f.min_separation); s.lost.push(f.lost);
    if (s.t.length > MAX_SERIES) for (const k in s) s[k].shift();
    noteClose(f);
    show(f);
  });
  es.onerror = () => { S.status = "disconnected"; banner("the viewer is not reachable (stopped?); retrying…"); $("conn").className = "pill down"; $("conn").textContent = "offline"; };
  if (S.operator) { $("controls").hidden = false; wireControls(() => S.selected); }
}

// ---- replay -------------------------------------------------------------
const R = { info: null, cache: new Map(), loading: new Map(), k: 0, pos: 0, playing: false, speed: 10, marksX: [] };

function chunkOf(k) { return Math.floor(k / CHUNK) * CHUNK; }
function loadChunk(from) {
  if (R.cache.has(from)) return Promise.resolve();
  if (R.loading.has(from)) return R.loading.get(from);
  const p = fetch(`/api/frames?from=${from}&count=${CHUNK}`).then(r => r.json()).then(fs => {
    fs.forEach((f, i) => R.cache.set(from + i, f));
    R.loading.delete(from);
    if (R.cache.size > 40 * CHUNK) for (const key of [...R.cache.keys()].slice(0, 20 * CHUNK)) R.cache.delete(key);
  });
  R.loading.set(from, p);
  return p;
}
async function ensure(k) {
  const need = new Set([chunkOf(k), chunkOf(Math.max(0, k - TRAIL + 1))]);
  await Promise.all([...need].filter(c => !(R.cache.has(c) && R.cache.has(Math.min(c + CHUNK - 1, R.info.samples - 1)))).map(loadChunk));
}
function indexOf(t) {
  const ts = R.info.series.t;
  let lo = 0, hi = ts.length - 1;
  while (lo < hi) { const m = (lo + hi) >> 1; if (ts[m] < t - 1e-9) lo = m + 1; else hi = m; }
  return lo;
}
function replayFaults(t) {
  const on = new Map();
  for (const m of R.info.marks) {
    if (m.t > t) break;
    if (m.kind === "fault_started") on.set(m.fault, m.text.replace(" started", ""));
    if (m.kind === "fault_ended") on.delete(m.fault);
  }
  return [...on].map(([index, text]) => ({ index, active: true, text }));
}
function showIndex(k) {
  const f = R.cache.get(k);
  if (!f) return false;
  const trail = [];
  for (let j = Math.max(0, k - TRAIL + 1); j <= k; j++) if (R.cache.has(j)) trail.push(R.cache.get(j));
  R.k = k;
  show(f, trail);
  P.markers = R.info.close.filter(m => m.t <= f.t);
  S.faults = replayFaults(f.t); showFaults(S.faults);
  $("slider").value = k;
  $("clock").textContent = `t = ${f.t.toFixed(1)} s · tick ${f.tick}`;
  showInfo(infoRows([["samples", R.info.samples], ["time", `${f.t.toFixed(1)} of ${R.info.series.t[R.info.samples - 1].toFixed(0)} s`], ["tick", f.tick], ["speed", `×${R.speed}`]]));
  return true;
}
async function seekIndex(k) {
  k = Math.max(0, Math.min(R.info.samples - 1, k));
  R.target = k;
  await ensure(k);
  if (R.target !== k) return;
  showIndex(k); R.pos = k;
  draw();
  await new Promise(r => requestAnimationFrame(() => r()));
}
S.seek = t => seekIndex(indexOf(t)).then(() => S.t);

async function startReplay() {
  $("conn").textContent = "replay"; $("conn").className = "pill replay";
  banner("loading the run…");
  const info = await (await fetch("/api/replay")).json();
  R.info = info; P.scene = info.scene;
  // Collisions and near misses: the first sample each pair came close, and its nearest approach.
  info.close = info.series.close.map(([t, a, b, x, y, d]) => ({ t, a, b, x, y, d }));
  $("title").textContent = `replay ${info.run} · ${info.scene.scenario} · ${controllersText(info.scene)}`;
  $("timeline").hidden = false;
  const slider = $("slider");
  slider.max = info.samples - 1;
  slider.oninput = () => seekIndex(Number(slider.value));
  $("speed").onchange = () => { R.speed = Number($("speed").value); };
  $("play").onclick = () => setPlaying(!R.playing);
  document.addEventListener("keydown", e => {
    if (e.target.tagName === "INPUT" && e.target.type !== "range") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!R.playing); }
    if (e.key === "ArrowRight") seekIndex(R.k + 1);
    if (e.key === "ArrowLeft") seekIndex(R.k - 1);
  });
  $("marks").onclick = e => {
    const x = e.offsetX;
    let best = -1, bd = 7;
    R.marksX.forEach((mx, i) => { if (Math.abs(mx - x) < bd) { bd = Math.abs(mx - x); best = i; } });
    if (best >= 0) { setPlaying(false); S.seek(info.marks[best].t); }
  };
  $("marks").onmousemove = e => {
    const x = e.offsetX, i = R.marksX.findIndex(mx => Math.abs(mx - x) < 5);
    $("marks").title = i >= 0 ? `${info.marks[i].t} s: ${info.marks[i].text}` : "";
  };
  S.marks = info.marks;
  await seekIndex(0);
  banner("");
}
function setPlaying(on) {
  R.playing = on; $("play").textContent = on ? "❚❚" : "▶"; $("play").setAttribute("aria-label", on ? "pause" : "play");
  if (on && R.k >= R.info.samples - 1) seekIndex(0);
  R.last = performance.now();
}
function stepReplay(now) {
  if (!R.playing) return;
  const dt = (now - (R.last ?? now)) / 1000; R.last = now;
  const want = R.pos + (dt * R.speed) / P.scene.sample_period_s;
  const k = Math.min(R.info.samples - 1, Math.floor(want));
  // Two chunks ahead: at ×100 a chunk lasts well under a second.
  for (const ahead of [CHUNK, 2 * CHUNK]) loadChunk(chunkOf(Math.min(R.info.samples - 1, k + ahead)));
  if (k !== R.k) {
    if (R.cache.has(k)) { showIndex(k); R.pos = want; } else loadChunk(chunkOf(k));
  } else R.pos = want;
  if (k >= R.info.samples - 1) setPlaying(false);
}

// ---- drawing and input ----------------------------------------------------
// The arena is drawn again only when something changed (a sample, the view, a
// selection): a page left open costs the machine, and the swarm on it, little.
function draw() {
  P.dirty = false;
  const t0 = performance.now();
  drawArena(view, { scene: P.scene, vehicles: S.vehicles, trails: P.trails, markers: P.markers,
    selected: S.selected, ekf: P.ekf, profile: S.profile });
  S.draws++;
  S.draw_ms_total += performance.now() - t0;
}
let plotsAt = 0;
function drawPlots(now) {
  if (now - plotsAt < 250) return;
  plotsAt = now;
  const r = P.scene ? 2 * P.scene.params.body_radius_m : null;
  if (S.mode === "replay" && R.info) {
    const s = R.info.series, cur = S.t;
    drawPlot($("plot-dist"), s.t, s.mean_goal_distance, { cursor: cur });
    drawPlot($("plot-sep"), s.t, s.min_separation, { cursor: cur, threshold: r });
    drawPlot($("plot-lost"), s.t, s.lost, { cursor: cur, bars: true, colour: "#CC79A7" });
    R.marksX = drawMarks($("marks"), R.info.marks, s.t[0], s.t[s.t.length - 1]);
  } else {
    const s = P.series;
    drawPlot($("plot-dist"), s.t, s.dist);
    drawPlot($("plot-sep"), s.t, s.sep, { threshold: r });
    drawPlot($("plot-lost"), s.t, s.lost, { bars: true, colour: "#CC79A7" });
  }
}
function loop(now) {
  S.rafs++;
  if (S.mode === "replay" && R.info) stepReplay(now);
  const c = view.canvas;
  if (P.dirty || c.clientWidth !== view.width || c.clientHeight !== view.height) draw();
  drawPlots(now);
  requestAnimationFrame(loop);
}

function wireArena() {
  const c = $("arena");
  let drag = null;
  c.addEventListener("mousedown", e => { drag = { x: e.offsetX, y: e.offsetY, moved: false }; c.style.cursor = "grabbing"; });
  window.addEventListener("mouseup", e => {
    c.style.cursor = "grab";
    if (drag && !drag.moved && e.target === c) pick(e.offsetX, e.offsetY);
    drag = null;
  });
  c.addEventListener("mousemove", e => {
    if (!drag) return;
    const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    if (drag.moved) { view.pan(dx, dy); drag.x = e.offsetX; drag.y = e.offsetY; P.dirty = true; }
  });
  c.addEventListener("wheel", e => { e.preventDefault(); view.zoomAt(e.offsetX, e.offsetY, Math.exp(-e.deltaY * 0.0015)); P.dirty = true; }, { passive: false });
  c.addEventListener("dblclick", () => { view.fitted = false; P.dirty = true; if (P.frame) view.fit([...S.vehicles.map(v => [v.x_c, v.y_c]), [P.scene.goal.x, P.scene.goal.y]]); });
}
function pick(px, py) {
  if (!P.scene) return;
  const reach = Math.max(P.scene.params.body_radius_m * view.scale, 8);
  let best = null, bd = reach;
  for (const v of S.vehicles) {
    const p = view.toScreen(v.x_c, v.y_c), d = Math.hypot(p.x - px, p.y - py);
    if (d <= bd) { bd = d; best = v.id; }
  }
  select(best);
}

async function main() {
  wireArena();
  requestAnimationFrame(loop);
  let info;
  try { info = await (await fetch("/api/info")).json(); }
  catch (e) { banner(`the viewer does not answer: ${e}`); return; }
  S.run = info.run; S.mode = info.mode; S.operator = info.operator;
  showInfo(infoRows([]));
  if (info.mode === "live") startLive(); else await startReplay();
}
main().catch(e => banner(`the page failed: ${e}`));
