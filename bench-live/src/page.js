// The live page: one EventSource, plain canvas plots, no libraries and no network beyond the bench.
"use strict";

const PLOTS = [
  { id: "speed", title: "Speed vs reference", unit: "km/h",
    series: [["ref_speed_kph", "reference", "#9aa3ad", true], ["speed_kph", "speed", "#1565c0"]] },
  { id: "pedals", title: "Pedals", unit: "%",
    series: [["brake_pedal_pct", "brake", "#b3261e"], ["accel_pedal_pct", "accelerator", "#1f7a3a"]] },
  { id: "regen", title: "Regen current and its command", unit: "A",
    series: [["regen_current_cmd_a", "command", "#9aa3ad", true], ["regen_current_a", "regen current (−armature)", "#6a1b9a"]] },
  { id: "friction", title: "Friction torques", unit: "N·m",
    series: [["friction_front_nm", "front", "#e65100"], ["friction_rear_nm", "rear", "#00838f"]] },
  { id: "soc", title: "State of charge", unit: "-", series: [["soc", "SOC", "#2e7d32"]] },
  { id: "pack", title: "Charge current against the BMS limit", unit: "A",
    series: [["max_charge_current_a", "BMS limit", "#b3261e", true], ["charge_current_a", "charge current", "#1565c0"]] },
  { id: "slip", title: "Slip per axle", unit: "-",
    series: [["slip_front", "front", "#e65100"], ["slip_rear", "rear", "#00838f"]] },
  { id: "states", title: "States (plant safe, controller state, fault window)", unit: "-",
    series: [["controller_state", "controller state", "#6a1b9a"], ["plant_safe_state", "plant safe", "#b3261e"],
             ["fault_active", "fault window", "#f0a53c"]] },
  { id: "latency", title: "Wake-up latency, worst per point (real time)", unit: "µs", series: [["latency_us", "latency", "#37474f"]] },
];

const state = { meta: null, columns: [], index: {}, points: [], status: null, verdict: null, dirty: true };

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function fmt(v, digits) {
  if (v === null || v === undefined) return "-";
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v)) return String(v);
  return v.toFixed(digits === undefined ? 3 : digits);
}

function rows(table, pairs) {
  table.replaceChildren();
  for (const [k, v, cls] of pairs) {
    const tr = el("tr");
    tr.append(el("th", {}, k), el("td", { class: "num" + (cls ? " " + cls : "") }, v));
    table.append(tr);
  }
}

function buildPlots() {
  const box = document.getElementById("plots");
  for (const p of PLOTS) {
    const div = el("div", { class: "plot", id: "plot-" + p.id });
    div.append(el("h2", {}, p.title + " (" + p.unit + ")"));
    const c = el("canvas", { id: "canvas-" + p.id, "data-points": "0", "data-drawn": "0" });
    div.append(c);
    box.append(div);
  }
}

function niceTicks(lo, hi, n) {
  const span = hi - lo || 1;
  const step0 = span / n;
  const mag = Math.pow(10, Math.floor(Math.log10(step0)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0);
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-6; v += step) ticks.push(+v.toPrecision(12));
  return ticks;
}

function drawPlot(p) {
  const c = document.getElementById("canvas-" + p.id);
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); }
  const g = c.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  const t = state.index["t_s"];
  const cols = p.series.map((s) => state.index[s[0]]);
  const pts = state.points;
  let lo = Infinity, hi = -Infinity, drawn = 0;
  for (const q of pts) for (const i of cols) { const v = q[i]; if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (lo > 0 && lo < hi * 0.5) lo = 0;
  if (hi === lo) { hi += 1; lo -= lo === 0 ? 0 : 1; }
  const pad = (hi - lo) * 0.06; hi += pad; if (lo !== 0) lo -= pad;
  const duration = (state.meta && state.meta.duration_s) || 0;
  const tmax = Math.max(duration, pts.length ? pts[pts.length - 1][t] : 1, 1e-3);
  const L = 52, R = 8, T = 18, B = 22;
  const X = (v) => L + (v / tmax) * (w - L - R);
  const Y = (v) => T + (1 - (v - lo) / (hi - lo)) * (h - T - B);
  g.font = "11px system-ui, sans-serif"; g.fillStyle = "#5b6673"; g.strokeStyle = "#eef0f3"; g.lineWidth = 1;
  for (const v of niceTicks(lo, hi, 4)) { const y = Y(v); g.beginPath(); g.moveTo(L, y); g.lineTo(w - R, y); g.stroke(); g.fillText(fmt(v, Math.abs(v) < 1 && v !== 0 ? 3 : 0), 4, y + 4); }
  for (const v of niceTicks(0, tmax, 6)) { const x = X(v); g.fillText(String(v), x - 6, h - 6); }
  g.fillText("s", w - R - 8, h - 6);
  let lx = L + 4;
  for (let k = 0; k < p.series.length; k++) {
    const [, label, color, dashed] = p.series[k];
    const i = cols[k];
    g.strokeStyle = color; g.lineWidth = 1.5; g.setLineDash(dashed ? [5, 3] : []);
    g.beginPath(); let pen = false;
    for (const q of pts) {
      const v = q[i];
      if (v === null || !isFinite(v)) { pen = false; continue; }
      const x = X(q[t]), y = Y(v);
      if (pen) g.lineTo(x, y); else g.moveTo(x, y);
      pen = true; drawn++;
    }
    g.stroke(); g.setLineDash([]);
    g.fillStyle = color; g.fillRect(lx, 5, 10, 3); g.fillStyle = "#1d232b"; g.fillText(label, lx + 13, 11);
    lx += 22 + g.measureText(label).width;
  }
  c.dataset.points = String(pts.length);
  c.dataset.drawn = String(drawn);
}

function showStatus() {
  const s = state.status || {};
  const m = state.meta || {};
  document.getElementById("t-sim").textContent = fmt(s.t_s, 2);
  rows(document.getElementById("now"), [
    ["speed", fmt(s.speed_kph, 1) + " km/h"], ["reference", fmt(s.ref_speed_kph, 1) + " km/h"],
    ["brake pedal", fmt(s.brake_pedal_pct, 1) + " %"], ["accelerator", fmt(s.accel_pedal_pct, 1) + " %"],
    ["armature current", fmt(s.armature_current_a, 1) + " A"], ["regen command", fmt(s.regen_current_cmd_a, 1) + " A"],
    ["boost duty", fmt(s.boost_duty)], ["DC link", fmt(s.dc_link_voltage_v, 1) + " V"],
    ["SOC", fmt(s.soc, 4)], ["pack", fmt(s.pack_current_a, 1) + " A, " + fmt(s.pack_voltage_v, 1) + " V"],
    ["BMS charge limit", fmt(s.max_charge_current_a, 1) + " A"], ["pack temperature", fmt(s.pack_temperature_degc, 1) + " °C"],
    ["plant safe state", fmt(s.plant_safe_state), s.plant_safe_state ? "bad" : ""],
  ]);
  const c = s.controller || { faults: {} };
  const flags = Object.entries(c.faults || {}).filter(([, v]) => v).map(([k]) => k);
  rows(document.getElementById("controller"), [
    ["heard", fmt(c.heard)], ["state", fmt(c.state), c.state === "SafeState" ? "bad" : ""],
    ["fuzzy ratio", fmt(c.fuzzy_ratio)], ["fault flags", flags.length ? flags.join(", ") : "none", flags.length ? "bad" : "ok"],
  ]);
  const link = s.link || {};
  const lrows = [];
  for (const [side, cnt] of [["plant ← controller", link.plant_rx], ["controller ← plant", link.controller_rx]]) {
    if (!cnt) { lrows.push([side, "not supervised here"]); continue; }
    lrows.push([side, "ok " + cnt.ok + (cnt.ok_some_lost ? ", some lost " + cnt.ok_some_lost : ""), cnt.errors ? "bad" : "ok"]);
    for (const k of ["lost_frames", "repeated", "wrong_sequence", "wrong_crc", "invalid_counter", "wrong_length", "unknown_id", "timeouts"]) {
      if (cnt[k]) lrows.push(["  " + k.replace(/_/g, " "), String(cnt[k]), "bad"]);
    }
  }
  rows(document.getElementById("link"), lrows);
  const tm = s.timing || {};
  rows(document.getElementById("timing"), [
    ["mode", fmt(m.mode)],
    ["latency p50 / p99 / max", tm.latency_samples ? fmt(tm.latency_p50_us) + " / " + fmt(tm.latency_p99_us) + " / " + fmt(tm.latency_max_us) + " µs" : "- (lockstep: not paced)"],
    ["overruns", fmt(tm.overruns), tm.overruns ? "bad" : ""],
    ["late commands", fmt(tm.late_commands), tm.late_commands ? "bad" : ""],
    ["steps shown / dropped", fmt(s.steps) + " / " + fmt(s.dropped), s.dropped ? "bad" : ""],
  ]);
  const inj = s.injected || {};
  const frows = Object.entries(inj).filter(([, v]) => v).map(([k, v]) => [k, String(v)]);
  const windows = m.fault_windows || [];
  if (!windows.length) frows.unshift(["faults", "none in this scenario"]);
  rows(document.getElementById("faults"), frows);
  const tl = document.getElementById("timeline");
  tl.replaceChildren();
  tl.classList.toggle("hidden", !windows.length);
  const dur = m.duration_s || 1;
  for (const w of windows) {
    const d = el("div", { class: "win", title: w.label + ": " + w.from_s + "–" + w.until_s + " s" });
    d.style.left = (100 * w.from_s / dur) + "%";
    d.style.width = Math.max(0.5, 100 * (w.until_s - w.from_s) / dur) + "%";
    tl.append(d);
  }
  const now = el("div", { class: "now" });
  now.style.left = (100 * (s.t_s || 0) / dur) + "%";
  tl.append(now);
}

function showVerdict() {
  const v = state.verdict;
  const badge = document.getElementById("verdict");
  if (!v) { badge.textContent = "RUNNING"; badge.className = ""; return; }
  badge.textContent = v.verdict;
  badge.className = v.verdict === "PASS" ? "pass" : v.verdict === "FAIL" ? "fail" : "none";
  document.getElementById("verdict-text").textContent = v.text || "";
  const ul = document.getElementById("outcomes");
  ul.replaceChildren();
  for (const o of v.outcomes || []) ul.append(el("li", { class: o.pass ? "pass" : "fail" }, (o.pass ? "pass " : "FAIL ") + o.name + ": " + o.detail));
}

function showMonitor(t) {
  document.getElementById("run-view").classList.add("hidden");
  document.getElementById("monitor-view").classList.remove("hidden");
  document.getElementById("monitor-summary").textContent =
    t.frames + " frames in " + fmt(t.elapsed_s, 1) + " s; " + t.undecodable + " not decodable with the DBC";
  const table = document.getElementById("monitor");
  table.replaceChildren();
  const head = el("tr");
  for (const h of ["id", "message", "count", "rate (Hz)", "E2E", "signals"]) head.append(el("th", {}, h));
  table.append(head);
  for (const m of t.messages) {
    const tr = el("tr", { "data-id": m.id });
    const sig = m.signals.map((s) => s.name + " = " + (s.label || fmt(s.value)) + (s.unit && s.unit !== "-" ? " " + s.unit : "")).join(", ");
    tr.append(el("td", {}, m.id), el("td", {}, m.name || "?"), el("td", { class: "num" }, String(m.count)),
      el("td", { class: "num" }, fmt(m.rate_hz, 1)), el("td", { class: m.e2e_ok ? "ok" : "bad" }, m.e2e), el("td", {}, m.error || sig));
    table.append(tr);
  }
}

function apply(msg) {
  if (msg.reset) {
    state.meta = msg.meta; state.columns = msg.columns; state.points = [];
    state.index = {}; msg.columns.forEach((c, i) => { state.index[c] = i; });
    const m = msg.meta || {};
    document.getElementById("title").textContent = m.kind === "monitor" ? "hilbench monitor" : "hilbench: " + (m.scenario || "");
    document.getElementById("meta").textContent = m.kind === "monitor" ? (m.source || "") :
      [m.mode, m.bus, m.controller, "seed " + m.seed, m.rate_hz + " Hz"].join(" · ");
  }
  for (const p of msg.points) state.points.push(p);
  state.status = msg.status; state.verdict = msg.verdict;
  if (msg.monitor) showMonitor(msg.monitor);
  state.dirty = true;
}

function frame() {
  if (state.dirty && state.meta && state.meta.kind !== "monitor") {
    for (const p of PLOTS) drawPlot(p);
    showStatus();
    showVerdict();
    state.dirty = false;
  }
  requestAnimationFrame(frame);
}

buildPlots();
const source = new EventSource("/api/events");
const conn = document.getElementById("conn");
source.onopen = () => { conn.textContent = "live"; };
source.onmessage = (e) => { apply(JSON.parse(e.data)); conn.textContent = "live"; };
source.onerror = () => {
  conn.textContent = state.verdict ? "run ended; the bench has exited" : "connection lost";
  if (state.verdict) source.close();
};
requestAnimationFrame(frame);
