// The live view's page logic: listens to /events and draws; it sends nothing back (the page is read-only).
"use strict";

const CHART_WINDOW_S = 20;
const STALE_AFTER_MS = 3000; // no telemetry for this long: the speeds are greyed out
const SVG = "http://www.w3.org/2000/svg";

const $ = (id) => document.getElementById(id);
const samples = []; // {t, a, b, target}: the rolling chart's data
let lastTelAt = 0;
let live = false;
let chartDirty = false; // redraw only when a sample came: twenty idle pages cost nothing

function signed(v, places) {
  return (v >= 0 ? "+" : "") + v.toFixed(places);
}

function svgEl(parent, name, attrs, text) {
  const el = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
  if (text !== undefined) el.textContent = text;
  parent.appendChild(el);
  return el;
}

function clear(el) {
  while (el.firstChild) el.removeChild(el.firstChild);
}

// A linear map from [d0, d1] to [r0, r1].
function scale(d0, d1, r0, r1) {
  return (v) => r0 + ((v - d0) / (d1 - d0 || 1)) * (r1 - r0);
}

// ---------------------------------------------------------------- the rig: state, speeds, chart

function showState(msg) {
  const state = $("state");
  state.textContent = msg.state;
  state.className = "state state-" + msg.state;
  $("reason").textContent = msg.reason ? msg.reason.replace(/_/g, " ").toLowerCase() : "";
  $("history").textContent = (msg.history || [])
    .slice(-5)
    .map((h) => h.at.slice(11, 19) + "  " + h.state + (h.reason ? " (" + h.reason + ")" : ""))
    .join("\n");
}

function showTelemetry(tel) {
  lastTelAt = Date.now();
  $("rig").classList.remove("stale");
  $("speed-a").textContent = signed(tel.a_hz, 2);
  $("speed-b").textContent = signed(tel.b_hz, 2);
  $("target").textContent = signed(tel.target_hz, 2);
  samples.push({ t: tel.t, a: tel.a_hz, b: tel.b_hz, target: tel.target_hz });
  chartDirty = true;
  while (samples.length && tel.t - samples[0].t > CHART_WINDOW_S) samples.shift();
}

function drawChart() {
  const canvas = $("speed-chart");
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height;
  ctx.fillStyle = "#050505";
  ctx.fillRect(0, 0, w, h);
  if (!samples.length) return;
  const end = samples[samples.length - 1].t;
  let lo = Math.min(0, ...samples.map((s) => Math.min(s.a, s.b, s.target)));
  let hi = Math.max(0, ...samples.map((s) => Math.max(s.a, s.b, s.target)));
  if (hi - lo < 4) { hi += 2; lo -= 2; }
  const pad = (hi - lo) * 0.08;
  const x = scale(end - CHART_WINDOW_S, end, 50, w - 8);
  const y = scale(lo - pad, hi + pad, h - 24, 8);
  ctx.strokeStyle = "#333";
  ctx.fillStyle = "#b8b8b8";
  ctx.font = "18px DejaVu Sans, sans-serif";
  ctx.lineWidth = 1;
  const step = hi - lo > 20 ? 10 : hi - lo > 8 ? 5 : 2;
  for (let v = Math.ceil((lo - pad) / step) * step; v <= hi + pad; v += step) {
    ctx.beginPath(); ctx.moveTo(50, y(v)); ctx.lineTo(w - 8, y(v)); ctx.stroke();
    ctx.fillText(String(v), 4, y(v) + 6);
  }
  ctx.fillText("−" + CHART_WINDOW_S + " s", 52, h - 4);
  ctx.fillText("now", w - 44, h - 4);
  const line = (key, colour, dash) => {
    ctx.strokeStyle = colour;
    ctx.lineWidth = 3;
    ctx.setLineDash(dash);
    ctx.beginPath();
    samples.forEach((s, i) => (i ? ctx.lineTo(x(s.t), y(s[key])) : ctx.moveTo(x(s.t), y(s[key]))));
    ctx.stroke();
    ctx.setLineDash([]);
  };
  line("target", "#ffffff", [10, 8]);
  line("a", "#4fc3ff", []);
  line("b", "#ffb000", []);
}

// ---------------------------------------------------------------- the prediction

function showForecast(which, f) {
  const set = (name, text) => ($("pred-" + which + "-" + name).textContent = text);
  if (!f) {
    for (const name of ["spin", "distance", "spread", "first"]) set(name, "—");
    return;
  }
  set("spin", f.text.spin);
  set("distance", f.text.distance);
  set("spread", f.text.spread);
  set("first", f.text.first);
}

function drawFlight(pred) {
  const svg = $("flight");
  clear(svg);
  const shown = [pred.set, pred.measured].filter(Boolean);
  if (!shown.length) return;
  const far = Math.max(...shown.map((f) => Math.max(f.high_m, ...f.path.map((p) => p[0])))) * 1.06;
  const top = Math.max(1.2, ...shown.map((f) => Math.max(...f.path.map((p) => p[1])))) * 1.08;
  const x = scale(0, far, 40, 650), y = scale(0, top, 262, 10);
  svgEl(svg, "line", { class: "floor", x1: 0, y1: y(0), x2: 660, y2: y(0) });
  for (let m = 0; m <= far; m += 1) {
    svgEl(svg, "line", { class: "grid", x1: x(m), y1: y(0), x2: x(m), y2: y(0) + 8 });
    svgEl(svg, "text", { x: x(m) - 6, y: 290 }, m + " m");
  }
  svgEl(svg, "rect", { class: "launcher", x: x(0) - 14, y: y(1) - 6, width: 14, height: y(0) - y(1) + 6 });
  shown.forEach((f, i) => {
    const cls = f === pred.set ? "set" : "measured";
    if (i === shown.length - 1) {
      svgEl(svg, "rect", { class: "spread", x: x(f.low_m), y: y(0) - 16, width: Math.max(2, x(f.high_m) - x(f.low_m)), height: 16 });
    }
    svgEl(svg, "polyline", { class: "path-" + cls, points: f.path.map((p) => x(p[0]) + "," + y(p[1])).join(" ") });
    svgEl(svg, "circle", { class: "first", cx: x(f.first_bounce_m), cy: y(0), r: 8 });
    svgEl(svg, "circle", { class: "landing", cx: x(f.distance_m), cy: y(0), r: 10 });
  });
  const last = shown[shown.length - 1];
  svgEl(svg, "text", { class: "landing-label", x: x(last.distance_m) - 40, y: y(0) - 24 }, last.text.distance + " m");
}

function showPrediction(pred) {
  showForecast("set", pred.set);
  showForecast("measured", pred.measured);
  drawFlight(pred);
}

// ---------------------------------------------------------------- shots and the campaign

function showShot(shot) {
  const when = shot.at ? shot.at.slice(11, 19) : "";
  const speeds = shot.a_hz === null ? "" : " A " + signed(shot.a_hz, 2) + " B " + signed(shot.b_hz, 2) + " Hz";
  const valve = shot.valve_ms ? "valve " + shot.valve_ms + " ms" : "manual valve";
  $("last-shot").className = "last-shot";
  $("last-shot").textContent = "#" + shot.shot + " at " + when + ": target " + signed(shot.target_hz, 2) + " Hz," + speeds + ", " + valve;
}

function showLastRecord(rec) {
  if (!rec) return;
  const el = $("last-shot");
  el.className = "last-shot";
  const slot = signed(rec.setting_hz, 1) + " Hz trial " + rec.trial;
  if (rec.status === "ok") {
    const model = rec.predicted_m ? " (model " + rec.predicted_m.toFixed(2) + " m)" : "";
    el.textContent = slot + ": " + rec.distance_m.toFixed(3) + " m at " + signed(rec.spin_hz, 2) + " Hz" + model;
  } else if (rec.status === "pending") {
    el.textContent = slot + ": fired at " + rec.recorded_at.slice(11, 19) + ", waiting for the measured distance";
  } else {
    el.textContent = slot + ": " + rec.status;
  }
}

function showSession(s) {
  document.body.classList.remove("no-session");
  $("session-none").hidden = true;
  $("session-name").textContent = s.name;
  $("session-progress").textContent = s.measured + " of " + s.planned + " measured";
  $("session-model").textContent = s.model ? "model: " + s.model : "";
  const latest = s.last && s.last.status === "ok" ? s.last.setting_hz : null;
  const table = $("table4");
  clear(table);
  const head = table.insertRow();
  for (const h of ["set Hz", "n", "spin Hz", "dist m", "± m", "model m", "resid m"]) {
    const th = document.createElement("th");
    th.textContent = h;
    head.appendChild(th);
  }
  for (const r of s.rows) {
    const row = table.insertRow();
    if (r.setting_hz === latest) row.className = "latest";
    for (const k of ["setting", "n", "spin", "distance", "distance_unc", "predicted", "residual"]) {
      row.insertCell().textContent = k === "n" ? r.n : r.text[k];
    }
  }
  drawGraph4(s, latest);
  showLastRecord(s.last);
}

function drawGraph4(s, latest) {
  const svg = $("graph4");
  clear(svg);
  const dists = s.curve.map((c) => c[1]).concat(s.shots.map((p) => p[1]));
  const lo = Math.floor(Math.min(...dists) * 2) / 2, hi = Math.ceil(Math.max(...dists) * 2) / 2;
  const x = scale(-16, 16, 60, 625), y = scale(lo, hi, 480, 14);
  for (let v = lo; v <= hi + 1e-9; v += 0.5) {
    svgEl(svg, "line", { class: "grid", x1: 60, y1: y(v), x2: 625, y2: y(v) });
    svgEl(svg, "text", { x: 8, y: y(v) + 6 }, v.toFixed(1));
  }
  for (let v = -16; v <= 16; v += 4) svgEl(svg, "text", { x: x(v) - 12, y: 504 }, String(v));
  svgEl(svg, "line", { class: "axis", x1: 60, y1: 480, x2: 625, y2: 480 });
  svgEl(svg, "line", { class: "axis", x1: 60, y1: 14, x2: 60, y2: 480 });
  svgEl(svg, "text", { x: 500, y: 472 }, "spin Hz");
  svgEl(svg, "text", { x: 66, y: 34 }, "2nd bounce m");
  svgEl(svg, "polyline", { class: "curve", points: s.curve.map((c) => x(c[0]) + "," + y(c[1])).join(" ") });
  for (const p of s.shots) svgEl(svg, "circle", { class: "shot", cx: x(p[0]), cy: y(p[1]), r: 4 });
  for (const r of s.rows) {
    const cx = x(r.spin_hz), cy = y(r.distance_m);
    if (r.distance_unc_m) svgEl(svg, "line", { class: "errbar", x1: cx, y1: y(r.distance_m - r.distance_unc_m), x2: cx, y2: y(r.distance_m + r.distance_unc_m) });
    if (r.spin_unc_hz) svgEl(svg, "line", { class: "errbar", x1: x(r.spin_hz - r.spin_unc_hz), y1: cy, x2: x(r.spin_hz + r.spin_unc_hz), y2: cy });
    svgEl(svg, "circle", {
      class: "mean" + (r.setting_hz === latest ? " latest" : ""),
      cx, cy, r: 9,
      "data-setting": r.setting_hz, "data-spin": r.spin_hz, "data-distance": r.distance_m, "data-n": r.n,
    });
  }
}

// ---------------------------------------------------------------- the stream

function showCommand(c) {
  // a new command (the page reconnected after a restart): nothing of the last one stays
  $("command").textContent = c.command;
  document.body.classList.add("no-session");
  showPrediction({ set: null, measured: null });
  $("last-shot").textContent = "none yet";
  $("last-shot").className = "last-shot dim";
  document.body.classList.toggle("no-rig", !c.live);
  if (!c.predicts) {
    clear($("flight"));
    svgEl($("flight"), "text", { x: 20, y: 150 }, "no prediction: " + c.command + " only watches the rig");
  }
  live = c.live;
}

function showLink(l) {
  $("link").textContent = l.port + " · firmware " + l.firmware + (l.encoders ? "" : " · open loop (no encoders)");
}

function connect() {
  const events = new EventSource("/events");
  const on = (name, fn) => events.addEventListener(name, (e) => fn(JSON.parse(e.data)));
  on("history", (list) => { samples.length = 0; list.forEach(showTelemetry); });
  on("command", showCommand);
  on("link", showLink);
  on("state", showState);
  on("tel", showTelemetry);
  on("prediction", showPrediction);
  on("shot", showShot);
  on("session", showSession);
  on("fault", (f) => ($("reason").textContent = "fault: " + f.faults.join(", ")));
  on("session_error", (e) => {
    document.body.classList.remove("no-session");
    $("session-none").textContent = e.error;
  });
  events.onopen = () => { $("connection").textContent = "live"; $("connection").className = "connection live"; };
  events.onerror = () => { $("connection").textContent = "offline: the command has ended?"; $("connection").className = "connection offline"; };
}

function tick() {
  if (live && lastTelAt && Date.now() - lastTelAt > STALE_AFTER_MS) $("rig").classList.add("stale");
  if (chartDirty) {
    chartDirty = false;
    drawChart();
  }
  requestAnimationFrame(() => setTimeout(tick, 100));
}

connect();
tick();
