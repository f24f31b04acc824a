// The side panel: the run, its faults (and an operator's controls), the
// selected vehicle's details.

const $ = id => document.getElementById(id);
const fmt = (x, d = 2) => (x == null || Number.isNaN(x) ? "—" : Number(x).toFixed(d));
const deg = r => (r == null ? "—" : `${(r * 180 / Math.PI).toFixed(1)}°`);
const esc = s => String(s).replace(/[&<>"]/g, c => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));

// A sample's lost bits (1: the Sense, 2: the Cmd) as words.
function lostText(lost) {
  if (!lost) return "delivered";
  return [lost & 1 ? "Sense lost" : "", lost & 2 ? "Cmd lost" : ""].filter(Boolean).join(", ");
}

export function controllersText(scene) {
  const counts = new Map();
  for (const c of scene.controllers) counts.set(c, (counts.get(c) || 0) + 1);
  return [...counts].map(([c, n]) => (counts.size === 1 ? c : `${c} ×${n}`)).join(", ");
}

export function showInfo(rows) {
  $("info").innerHTML = rows.map(([k, v]) => `<dt>${esc(k)}</dt><dd>${esc(v)}</dd>`).join("");
}

export function faultText(f) {
  const who = f.ids ? `ids ${f.ids.join(",")}` : f.fraction != null ? `${f.fraction * 100}% of vehicles` : "all";
  const p = f.probability != null ? ` p=${f.probability}` : "";
  const end = f.duration_s != null ? `${f.start_s + f.duration_s} s` : "end";
  return `#${f.index} ${f.kind}${p} (${f.direction ?? "both"}, ${who}) ${f.start_s} s → ${end}`;
}

export function showFaults(faults) {
  const ul = $("faults");
  if (!faults.length) { ul.innerHTML = '<li class="muted">none</li>'; return; }
  ul.innerHTML = faults
    .map(f => {
      const text = esc(f.text ?? faultText(f)) + (f.active ? " — in force" : "");
      return `<li class="${f.active ? "active" : ""}">${text}</li>`;
    })
    .join("");
}

// The selected vehicle ({id, x_c, ..., lost}), what it measured ({phi, range,
// alpha}, or null) and (live) its agent's own state.
export function showVehicle(v, agent, sense) {
  const el = $("vehicle");
  if (!v) { el.className = "muted"; el.textContent = "click a vehicle"; return; }
  el.className = "";
  const rows = [
    ["vehicle", `#${v.id} (${v.state})`],
    ["C", `(${fmt(v.x_c)}, ${fmt(v.y_c)}) m`],
    ["θ", deg(v.theta)],
    ["P", `(${fmt(v.x_p)}, ${fmt(v.y_p)}) m`],
    ["held u1, u2", `${fmt(v.u1, 3)}, ${fmt(v.u2, 3)} m/s`],
    ["neighbour", v.neighbour >= 0 ? `#${v.neighbour}` : "none in range"],
    ["this sample", lostText(v.lost)],
  ];
  if (sense) {
    const range = sense.range == null ? "—" : `${fmt(sense.range)} m`;
    rows.push(["measured φ̃, r̃, α̃", `${deg(sense.phi)}, ${range}, ${deg(sense.alpha)}`]);
  }
  if (agent && agent.error) rows.push(["agent", agent.error]);
  else if (agent) {
    rows.push(["controller", agent.controller]);
    const s = agent.last_sense, c = agent.last_cmd;
    if (s) {
      const range = s.range_m == null ? "—" : `${fmt(s.range_m)} m`;
      const text = `φ̃ ${deg(s.goal_bearing)}, r̃ ${range}, α̃ ${deg(s.neighbour_bearing)}`;
      rows.push([`last Sense (tick ${s.tick})`, text]);
    }
    if (c) rows.push([`last Cmd (tick ${c.tick})`, `u1 ${fmt(c.u1, 3)}, u2 ${fmt(c.u2, 3)} m/s`]);
    for (const [k, n] of Object.entries(agent.counters || {})) rows.push([k.replace(/_/g, " "), n]);
    if (agent.ekf) {
      const [x, y, th] = agent.ekf.estimate, P = agent.ekf.covariance;
      rows.push(["EKF x̂ (from goal)", `(${fmt(x)}, ${fmt(y)}) m, ${deg(th)}`]);
      rows.push(["EKF σx, σy", `${fmt(Math.sqrt(P[0][0]), 3)}, ${fmt(Math.sqrt(P[1][1]), 3)} m`]);
    }
  } else if (agent === undefined) rows.push(["agent", "asking…"]);
  const cells = rows.map(([k, x]) => `<tr><td class="muted">${esc(k)}</td><td>${esc(x)}</td></tr>`);
  el.innerHTML = `<table>${cells.join("")}</table>`;
}

// The operator's buttons: each a POST on /api/faults (the server puts on ctl/faults).
export function wireControls(getSelected) {
  const msg = $("control-msg");
  const send = async body => {
    msg.textContent = "asking the world…";
    try {
      const r = await fetch("/api/faults", {
        method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body),
      });
      const j = await r.json();
      msg.textContent = j.ok ?? j.error;
    } catch (e) { msg.textContent = `failed: ${e}`; }
  };
  $("cut").onclick = () => {
    const s = getSelected();
    if (s != null) send({ action: "add", kind: "partition", ids: [s] });
  };
  $("loss").onclick = () => {
    const p = Number($("loss-p").value), s = getSelected();
    const body = { action: "add", kind: "loss", probability: p };
    if ($("loss-sel").checked && s != null) body.ids = [s];
    send(body);
  };
  $("clear").onclick = () => send({ action: "clear" });
}
