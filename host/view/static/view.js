// The live view's page logic: listens to /events and draws; it sends nothing back (the page is read-only).
"use strict";

const CHART_WINDOW_S = 20;
const STALE_AFTER_MS = 3000; // no telemetry for this long: the speeds are greyed out
const SVG = "http://www.w3.org/2000/svg";
const DESIGN_W = 1920, DESIGN_H = 1080; // the page is laid out for this, then scaled to the window
const TABLE_SIZES = { run: [22, 20, 18], alone: [28, 25, 22, 20] }; // Table 4's type, largest first
const GRAPH_MIN = 0.45; // beside the rig, Graph 4 keeps at least this share of the campaign's height

const $ = (id) => document.getElementById(id);
const samples = []; // {t, a, b, target}: the rolling chart's data
let lastTelAt = 0;
let live = false;
let chartDirty = false; // redraw only when a sample came: twenty idle pages cost nothing
let shownSession = null; // the last campaign drawn: laid out again when the window changes size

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
  shownSession = s;
  layoutSession();
  showLastRecord(s.last);
}

// Table 4 in the largest type that leaves Graph 4 its room; when even the smallest is too tall,
// the rows around the latest setting and a line saying how many more there are (the graph shows all).
function layoutSession() {
  const s = shownSession;
  if (!s) return;
  const latest = s.last && s.last.status === "ok" ? s.last.setting_hz : null;
  const table = $("table4");
  const box = table.parentElement;
  const alone = document.body.classList.contains("no-rig");
  const room = alone ? box.clientHeight : box.clientHeight * (1 - GRAPH_MIN);
  const fits = () => table.offsetHeight <= room && table.getBoundingClientRect().right <= box.getBoundingClientRect().right + 0.5;
  const sizes = TABLE_SIZES[alone ? "alone" : "run"];
  for (const size of sizes) {
    table.style.fontSize = size + "px";
    fillTable(table, s.rows, latest, 0, s.rows.length, s.name);
    if (fits()) break;
  }
  const at = Math.max(0, s.rows.findIndex((r) => r.setting_hz === latest));
  const rowHeight = s.rows.length ? (table.offsetHeight - table.rows[0].offsetHeight) / s.rows.length : 1;
  // from an estimate (the rows that fit, less one for the line saying how many more), then row by row
  const estimate = Math.floor((room - table.rows[0].offsetHeight) / rowHeight) - 1;
  for (let shown = Math.min(s.rows.length - 1, Math.max(1, estimate)); shown >= 1 && !fits(); shown--) {
    const first = Math.min(Math.max(0, at - Math.floor(shown / 2)), s.rows.length - shown);
    fillTable(table, s.rows, latest, first, shown, s.name);
  }
  drawGraph4(s, latest);
}

function fillTable(table, rows, latest, first, shown, name) {
  clear(table);
  const head = table.insertRow();
  for (const h of ["set Hz", "n", "spin Hz", "dist m", "± m", "model m", "resid m"]) {
    const th = document.createElement("th");
    th.textContent = h;
    head.appendChild(th);
  }
  for (const r of rows.slice(first, first + shown)) {
    const row = table.insertRow();
    if (r.setting_hz === latest) row.className = "latest";
    for (const k of ["setting", "n", "spin", "distance", "distance_unc", "predicted", "residual"]) {
      row.insertCell().textContent = k === "n" ? r.n : r.text[k];
    }
  }
  if (shown < rows.length) {
    const more = table.insertRow();
    more.className = "more";
    const cell = more.insertCell();
    cell.colSpan = 7;
    cell.textContent = "+" + (rows.length - shown) + " more settings: all on Graph 4, listed by rig report " + name;
  }
}

// Graph 4 drawn at the size its box has now (the viewBox is its size in CSS pixels, so the type
// keeps its size whatever room the table left).
function drawGraph4(s, latest) {
  const svg = $("graph4");
  clear(svg);
  const w = Math.max(200, svg.clientWidth || 640), h = Math.max(160, svg.clientHeight || 520);
  svg.setAttribute("viewBox", "0 0 " + w + " " + h);
  const left = 64, right = w - 16, top = 14, bottom = h - 40;
  const dists = s.curve.map((c) => c[1]).concat(s.shots.map((p) => p[1]));
  let lo = Math.min(...dists), hi = Math.max(...dists);
  // grid lines at least 44 px apart
  const step = [0.25, 0.5, 1, 2, 5].find((st) => ((bottom - top) * st) / (Math.ceil(hi / st) * st - Math.floor(lo / st) * st || st) >= 44) || 5;
  lo = Math.floor(lo / step) * step;
  hi = Math.ceil(hi / step) * step;
  if (hi === lo) hi = lo + step;
  const x = scale(-16, 16, left, right), y = scale(lo, hi, bottom, top);
  for (let v = lo; v <= hi + 1e-9; v += step) {
    svgEl(svg, "line", { class: "grid", x1: left, y1: y(v), x2: right, y2: y(v) });
    svgEl(svg, "text", { x: 6, y: y(v) + 7 }, v.toFixed(step < 0.5 ? 2 : 1));
  }
  for (let v = -16; v <= 16; v += 4) svgEl(svg, "text", { x: x(v) - 12, y: h - 12 }, String(v));
  svgEl(svg, "line", { class: "axis", x1: left, y1: bottom, x2: right, y2: bottom });
  svgEl(svg, "line", { class: "axis", x1: left, y1: top, x2: left, y2: bottom });
  svgEl(svg, "text", { x: right - 80, y: bottom - 10 }, "spin Hz");
  svgEl(svg, "text", { x: left + 8, y: top + 22 }, "2nd bounce m");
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

// The whole page scaled so that its 1920x1080 layout fills the window (a 1280x720 laptop, a 4K
// projector): the longer side gets the room to spare.
function fitWindow() {
  const k = Math.min(innerWidth / DESIGN_W, innerHeight / DESIGN_H);
  const body = document.body;
  body.style.width = innerWidth / k + "px";
  body.style.height = innerHeight / k + "px";
  body.style.transform = k === 1 ? "" : "scale(" + k + ")";
  layoutSession();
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
  shownSession = null;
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

fitWindow();
addEventListener("resize", fitWindow);
connect();
tick();
