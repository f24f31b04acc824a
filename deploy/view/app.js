// The page: one source (a live run over server-sent events, or a run directory
// fetched in chunks), one draw loop, and a small state object per concern:
// `page` (public, as `window.scentswarm`: everything drawn, for tests and
// users' scripts), `arena` (what the canvas shows), `livePlots` (the live run's
// series) and `replay` (the run directory's cache and playback).

import { View, drawArena, COLOURS } from "./draw.js";
import { drawPlot, drawMarks } from "./plots.js";
import { closeOf, closeSeriesOf, sensesOf, vehiclesOf } from "./sample.js";
import {
  showInfo, showFaults, showVehicle, wireControls, controllersText, faultText,
} from "./panel.js";

const $ = id => document.getElementById(id);
const TRAIL = 40;          // samples of trail behind each vehicle
const CHUNK = 64;          // replay samples per fetch
const MAX_SERIES = 50000;  // live plot points kept
const MAX_MARKERS = 2000;  // collision and near-miss marks kept

const view = new View($("arena"));

// Public: what the page shows, read by the tests and by users' scripts.
const page = (window.scentswarm = {
  run: null, mode: null, t: null, tick: null, vehicles: [], faults: [], status: "connecting",
  operator: false, selected: null, rafs: 0, draws: 0, draw_ms_total: 0, frames_received: 0,
  colours: COLOURS, profile: {},
  toScreen(x, y) { return view.toScreen(x, y); },
  select(id) { select(id); },
});

// What the canvas shows beyond the public object.
const arena = {
  dirty: true,           // something changed since the last draw
  scene: null,           // the run's scene (goal, parameters, vehicles)
  sample: null,          // the sample shown
  senses: [],            // what each vehicle measured in it, {phi, range, alpha}
  trails: new Map(),     // vehicle id → its last points P, [{x, y}]
  markers: [],           // collisions and near misses, {t, a, b, x, y, d}
  inClose: new Set(),    // the pairs close now (live), "a-b"
  agent: null,           // the selected vehicle's agent state (live), or undefined while asked
  ekf: null,             // its EKF estimate, when it has one
};

// The live run's plots: one point per sample.
const livePlots = { t: [], dist: [], sep: [], lost: [], drawnAt: 0 };

// The run directory being replayed.
const replay = {
  info: null,            // /api/replay: scene, marks, series
  cache: new Map(),      // sample index → sample
  loading: new Map(),    // chunk start → its fetch
  k: 0,                  // the sample shown
  pos: 0,                // where playback is, in samples (fractional)
  target: 0,             // the sample last asked for
  playing: false,
  speed: 10,             // simulated seconds per second
  last: null,            // the time of the last playback step
  marksX: [],            // the timeline's marks, x positions
};

// Shows sample `s` (and, in replay, the trail samples before it).
function show(s, trailSamples = null) {
  arena.sample = s; arena.dirty = true;
  arena.senses = sensesOf(s);
  page.t = s.t; page.tick = s.tick; page.vehicles = vehiclesOf(s);
  if (trailSamples) {
    arena.trails = new Map();
    for (const g of trailSamples) for (const v of vehiclesOf(g)) {
      if (!arena.trails.has(v.id)) arena.trails.set(v.id, []);
      arena.trails.get(v.id).push({ x: v.x_p, y: v.y_p });
    }
  } else {
    for (const v of page.vehicles) {
      let trail = arena.trails.get(v.id);
      if (!trail) arena.trails.set(v.id, (trail = []));
      trail.push({ x: v.x_p, y: v.y_p });
      if (trail.length > TRAIL) trail.shift();
    }
  }
  if (!view.fitted && view.width) fitView();
  if (page.selected != null) showSelected();
}

function fitView() {
  const goal = arena.scene.goal;
  view.fit([...page.vehicles.map(v => [v.x_c, v.y_c]), [goal.x, goal.y]]);
}

function select(id) {
  page.selected = id; arena.agent = undefined; arena.ekf = null; arena.dirty = true;
  $("cut").disabled = id == null;
  showSelected();
  if (id != null && page.mode === "live") askAgent();
}

function showSelected() {
  const i = page.vehicles.findIndex(v => v.id === page.selected);
  showVehicle(page.vehicles[i], page.mode === "live" ? arena.agent : null, arena.senses[i] ?? null);
}

async function askAgent() {
  const id = page.selected;
  if (id == null) return;
  try {
    const r = await fetch(`/api/agent/${id}`);
    const j = await r.json();
    if (page.selected !== id) return;
    arena.agent = j; arena.ekf = j.ekf ?? null; arena.dirty = true;
  } catch (e) { arena.agent = { error: String(e) }; }
  showSelected();
}
setInterval(() => { if (page.mode === "live" && page.selected != null) askAgent(); }, 1000);

function banner(text) {
  const b = $("banner");
  b.hidden = !text; b.textContent = text || "";
}

function infoRows(extra) {
  const sc = arena.scene;
  return [
    ["run", page.run],
    ["scenario", sc ? sc.scenario : "—"],
    ["controller", sc ? controllersText(sc) : "—"],
    ...extra,
  ];
}

// ---- live ---------------------------------------------------------------
function noteClose(s) {
  const now = new Set();
  for (const { a, b, x, y, d } of closeOf(s)) {
    const key = `${a}-${b}`;
    now.add(key);
    if (!arena.inClose.has(key)) arena.markers.push({ t: s.t, a, b, x, y, d });
    else if (d < 2 * arena.scene.params.body_radius_m) {
      const m = arena.markers.findLast(m => m.a === a && m.b === b);
      if (m && d < m.d) { m.d = d; m.x = x; m.y = y; }
    }
  }
  arena.inClose = now;
  if (arena.markers.length > MAX_MARKERS) arena.markers.splice(0, arena.markers.length - MAX_MARKERS);
}

function connection(text, kind) {
  $("conn").textContent = text; $("conn").className = `pill ${kind}`;
}

function onState(st) {
  arena.scene = st.scene; arena.dirty = true;
  page.faults = st.faults.map(f => ({ ...f, text: faultText(f) }));
  showFaults(page.faults);
  showInfo(infoRows([
    ["clock", st.clock], ["phase", st.phase],
    ["time", `${st.t.toFixed(1)} s (tick ${st.tick} of ${st.last_tick})`],
    ["ticks/s", st.ticks_per_s.toFixed(1)],
    ["agents alive", `${st.agents_alive} of ${st.scene.ids.length}`],
    ["collisions", st.collisions],
  ]));
  $("title").textContent = `run ${st.run} · ${st.scene.scenario} · ${st.clock}`;
}

function onSample(s) {
  page.frames_received++;
  const p = livePlots;
  if (p.t.length && s.t < p.t[p.t.length - 1]) {
    // A new run under the same name: start the page over.
    for (const series of [p.t, p.dist, p.sep, p.lost]) series.length = 0;
    arena.trails.clear(); arena.markers = [];
  }
  p.t.push(s.t); p.dist.push(s.mean_goal_distance); p.sep.push(s.min_separation); p.lost.push(s.lost);
  if (p.t.length > MAX_SERIES) for (const series of [p.t, p.dist, p.sep, p.lost]) series.shift();
  noteClose(s);
  show(s);
}

function startLive() {
  connection("live", "live");
  const es = new EventSource("/api/stream");
  es.addEventListener("status", e => {
    const s = JSON.parse(e.data);
    page.status = s.live ? "live" : "waiting";
    banner(s.live ? "" : s.message);
    connection(s.live ? "live" : "waiting", s.live ? "live" : "down");
  });
  es.addEventListener("state", e => onState(JSON.parse(e.data)));
  es.addEventListener("frame", e => { if (arena.scene) onSample(JSON.parse(e.data)); });
  es.onerror = () => {
    page.status = "disconnected";
    banner("the viewer is not reachable (stopped?); retrying…");
    connection("offline", "down");
  };
  if (page.operator) { $("controls").hidden = false; wireControls(() => page.selected); }
}

// ---- replay -------------------------------------------------------------
function chunkOf(k) { return Math.floor(k / CHUNK) * CHUNK; }

function loadChunk(from) {
  if (replay.cache.has(from)) return Promise.resolve();
  if (replay.loading.has(from)) return replay.loading.get(from);
  const p = fetch(`/api/frames?from=${from}&count=${CHUNK}`).then(r => r.json()).then(samples => {
    samples.forEach((s, i) => replay.cache.set(from + i, s));
    replay.loading.delete(from);
    if (replay.cache.size > 40 * CHUNK) {
      for (const key of [...replay.cache.keys()].slice(0, 20 * CHUNK)) replay.cache.delete(key);
    }
  });
  replay.loading.set(from, p);
  return p;
}

async function ensure(k) {
  const last = replay.info.samples - 1;
  const need = new Set([chunkOf(k), chunkOf(Math.max(0, k - TRAIL + 1))]);
  const missing = [...need].filter(c => !(replay.cache.has(c) && replay.cache.has(Math.min(c + CHUNK - 1, last))));
  await Promise.all(missing.map(loadChunk));
}

function indexOf(t) {
  const ts = replay.info.series.t;
  let lo = 0, hi = ts.length - 1;
  while (lo < hi) { const m = (lo + hi) >> 1; if (ts[m] < t - 1e-9) lo = m + 1; else hi = m; }
  return lo;
}

// The faults in force at time t, from the replay's marks.
function faultsAt(t) {
  const on = new Map();
  for (const m of replay.info.marks) {
    if (m.t > t) break;
    if (m.kind === "fault_started") on.set(m.fault, m.text.replace(" started", ""));
    if (m.kind === "fault_ended") on.delete(m.fault);
  }
  return [...on].map(([index, text]) => ({ index, active: true, text }));
}

function showIndex(k) {
  const s = replay.cache.get(k);
  if (!s) return false;
  const trail = [];
  for (let j = Math.max(0, k - TRAIL + 1); j <= k; j++) if (replay.cache.has(j)) trail.push(replay.cache.get(j));
  replay.k = k;
  show(s, trail);
  arena.markers = replay.info.close.filter(m => m.t <= s.t);
  page.faults = faultsAt(s.t); showFaults(page.faults);
  $("slider").value = k;
  $("clock").textContent = `t = ${s.t.toFixed(1)} s · tick ${s.tick}`;
  const end = replay.info.series.t[replay.info.samples - 1];
  showInfo(infoRows([
    ["samples", replay.info.samples],
    ["time", `${s.t.toFixed(1)} of ${end.toFixed(0)} s`],
    ["tick", s.tick],
    ["speed", `×${replay.speed}`],
  ]));
  return true;
}

async function seekIndex(k) {
  k = Math.max(0, Math.min(replay.info.samples - 1, k));
  replay.target = k;
  await ensure(k);
  if (replay.target !== k) return;
  showIndex(k); replay.pos = k;
  draw();
  await new Promise(r => requestAnimationFrame(() => r()));
}
page.seek = t => seekIndex(indexOf(t)).then(() => page.t);

function wireTimeline(info) {
  const slider = $("slider");
  slider.max = info.samples - 1;
  slider.oninput = () => seekIndex(Number(slider.value));
  $("speed").onchange = () => { replay.speed = Number($("speed").value); };
  $("play").onclick = () => setPlaying(!replay.playing);
  document.addEventListener("keydown", e => {
    if (e.target.tagName === "INPUT" && e.target.type !== "range") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!replay.playing); }
    if (e.key === "ArrowRight") seekIndex(replay.k + 1);
    if (e.key === "ArrowLeft") seekIndex(replay.k - 1);
  });
  $("marks").onclick = e => {
    const x = e.offsetX;
    let best = -1, bd = 7;
    replay.marksX.forEach((mx, i) => { if (Math.abs(mx - x) < bd) { bd = Math.abs(mx - x); best = i; } });
    if (best >= 0) { setPlaying(false); page.seek(info.marks[best].t); }
  };
  $("marks").onmousemove = e => {
    const x = e.offsetX, i = replay.marksX.findIndex(mx => Math.abs(mx - x) < 5);
    $("marks").title = i >= 0 ? `${info.marks[i].t} s: ${info.marks[i].text}` : "";
  };
}

async function startReplay() {
  connection("replay", "replay");
  banner("loading the run…");
  const info = await (await fetch("/api/replay")).json();
  // Collisions and near misses: the first sample each pair came close, and its nearest approach.
  info.close = closeSeriesOf(info.series);
  replay.info = info; arena.scene = info.scene;
  $("title").textContent = `replay ${info.run} · ${info.scene.scenario} · ${controllersText(info.scene)}`;
  $("timeline").hidden = false;
  wireTimeline(info);
  page.marks = info.marks;
  await seekIndex(0);
  banner("");
}

function setPlaying(on) {
  replay.playing = on;
  $("play").textContent = on ? "❚❚" : "▶"; $("play").setAttribute("aria-label", on ? "pause" : "play");
  if (on && replay.k >= replay.info.samples - 1) seekIndex(0);
  replay.last = performance.now();
}

function stepReplay(now) {
  if (!replay.playing) return;
  const last = replay.info.samples - 1;
  const dt = (now - (replay.last ?? now)) / 1000; replay.last = now;
  const want = replay.pos + (dt * replay.speed) / arena.scene.sample_period_s;
  const k = Math.min(last, Math.floor(want));
  // Two chunks ahead: at ×100 a chunk lasts well under a second.
  for (const ahead of [CHUNK, 2 * CHUNK]) loadChunk(chunkOf(Math.min(last, k + ahead)));
  if (k !== replay.k) {
    if (replay.cache.has(k)) { showIndex(k); replay.pos = want; } else loadChunk(chunkOf(k));
  } else replay.pos = want;
  if (k >= last) setPlaying(false);
}

// ---- drawing and input ----------------------------------------------------
// The arena is drawn again only when something changed (a sample, the view, a
// selection): a page left open costs the machine, and the swarm on it, little.
function draw() {
  arena.dirty = false;
  const t0 = performance.now();
  drawArena(view, {
    scene: arena.scene, vehicles: page.vehicles, trails: arena.trails, markers: arena.markers,
    selected: page.selected, ekf: arena.ekf, profile: page.profile,
  });
  page.draws++;
  page.draw_ms_total += performance.now() - t0;
}

function drawPlots(now) {
  if (now - livePlots.drawnAt < 250) return;
  livePlots.drawnAt = now;
  const r = arena.scene ? 2 * arena.scene.params.body_radius_m : null;
  if (page.mode === "replay" && replay.info) {
    const s = replay.info.series, cursor = page.t;
    drawPlot($("plot-dist"), s.t, s.mean_goal_distance, { cursor });
    drawPlot($("plot-sep"), s.t, s.min_separation, { cursor, threshold: r });
    drawPlot($("plot-lost"), s.t, s.lost, { cursor, bars: true, colour: "#CC79A7" });
    replay.marksX = drawMarks($("marks"), replay.info.marks, s.t[0], s.t[s.t.length - 1]);
  } else {
    const p = livePlots;
    drawPlot($("plot-dist"), p.t, p.dist);
    drawPlot($("plot-sep"), p.t, p.sep, { threshold: r });
    drawPlot($("plot-lost"), p.t, p.lost, { bars: true, colour: "#CC79A7" });
  }
}

function loop(now) {
  page.rafs++;
  if (page.mode === "replay" && replay.info) stepReplay(now);
  const c = view.canvas;
  if (arena.dirty || c.clientWidth !== view.width || c.clientHeight !== view.height) draw();
  drawPlots(now);
  requestAnimationFrame(loop);
}

function wireArena() {
  const c = $("arena");
  let drag = null;
  c.addEventListener("mousedown", e => {
    drag = { x: e.offsetX, y: e.offsetY, moved: false };
    c.style.cursor = "grabbing";
  });
  window.addEventListener("mouseup", e => {
    c.style.cursor = "grab";
    if (drag && !drag.moved && e.target === c) pick(e.offsetX, e.offsetY);
    drag = null;
  });
  c.addEventListener("mousemove", e => {
    if (!drag) return;
    const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    if (drag.moved) { view.pan(dx, dy); drag.x = e.offsetX; drag.y = e.offsetY; arena.dirty = true; }
  });
  c.addEventListener("wheel", e => {
    e.preventDefault();
    view.zoomAt(e.offsetX, e.offsetY, Math.exp(-e.deltaY * 0.0015));
    arena.dirty = true;
  }, { passive: false });
  c.addEventListener("dblclick", () => {
    view.fitted = false; arena.dirty = true;
    if (arena.sample) fitView();
  });
}

function pick(px, py) {
  if (!arena.scene) return;
  const reach = Math.max(arena.scene.params.body_radius_m * view.scale, 8);
  let best = null, bd = reach;
  for (const v of page.vehicles) {
    const p = view.toScreen(v.x_c, v.y_c), d = Math.hypot(p.x - px, p.y - py);
    if (d <= bd) { bd = d; best = v.id; }
  }
  select(best);
}

async function main() {
  wireArena();
  requestAnimationFrame(loop);
  let info;
  try {
    const r = await fetch("/api/info");
    info = await r.json();
    if (!r.ok) {
      page.status = r.status === 401 ? "needs its token" : "refused";
      $("title").textContent = page.status === "refused" ? `refused (${r.status})` : "needs its token";
      banner(info.error ?? `the viewer answered ${r.status}`);
      return;
    }
  } catch (e) { banner(`the viewer does not answer: ${e}`); return; }
  // The token is in the page's cookie now: keep it out of the address bar.
  if (new URLSearchParams(location.search).has("token")) history.replaceState(null, "", location.pathname);
  page.run = info.run; page.mode = info.mode; page.operator = info.operator;
  showInfo(infoRows([]));
  if (info.mode === "live") startLive(); else await startReplay();
}
main().catch(e => banner(`the page failed: ${e}`));
