// The live page served at "/": one HTML document with a canvas scene and a
// metrics panel, both fed by the server-sent events of "/events", or, when
// the stream fails, by polling "/scene.json" and "/metrics.json".
//
// Every string from the wire (server ids, class names) is text, never
// markup: the page writes it with textContent or through esc(), so a peer
// on the DDS domain cannot script the page (the evaluator also drops samples
// whose server id breaks the protocol's rule, DdsSource).
#include "navsafe/evaluator/monitor.h"

namespace navsafe {
namespace eval {

const char* LivePageHtml() {
  return R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>navsafe live evaluator</title>
<style>
body{font-family:sans-serif;margin:16px;color:#222}
#wrap{display:flex;gap:20px;flex-wrap:wrap}
canvas{border:1px solid #aaa;background:#fff}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
td:first-child,th:first-child{text-align:left}
#status{font-size:13px;color:#555}.legend span{display:inline-block;margin-right:12px;font-size:13px}
.dot{display:inline-block;width:10px;height:10px;border-radius:5px;margin-right:4px}
</style></head><body>
<h2>navsafe live evaluator</h2>
<div id="status">connecting to /events ...</div>
<div id="wrap">
<div><canvas id="scene" width="760" height="600"></canvas>
<div class="legend" id="legend"></div>
<div id="scenetext" style="font-size:13px"></div></div>
<div id="panel"><h3>Rolling metrics</h3><div id="metrics">no episodes yet</div></div>
</div>
<script>
"use strict";
const COLORS = {adult: "#9467bd", child: "#ff7f0e", elder: "#8c564b"};
const EXTRA = ["#e377c2", "#006d2c", "#fdae6b", "#17becf"];
function classColor(name, i) {
  if (Object.prototype.hasOwnProperty.call(COLORS, name)) return COLORS[name];
  const k = Number.isInteger(i) && i >= 0 ? i : 0;
  return EXTRA[k % EXTRA.length];
}
// Text for HTML: what innerHTML gets from the wire goes through here.
function esc(v) {
  return String(v).replace(/[&<>"']/g, c => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"})[c]);
}
function int(v) { return Number.isFinite(v) ? String(Math.trunc(v)) : "–"; }
function fmt(v, d) { return (v === null || v === undefined || !isFinite(v)) ? "–" : Number(v).toFixed(d); }
function pct(v) { return (v === null || v === undefined || !isFinite(v)) ? "–" : (100 * v).toFixed(1) + " %"; }
let bounds = null;
function drawScene(s) {
  const cv = document.getElementById("scene"), g = cv.getContext("2d");
  g.clearRect(0, 0, cv.width, cv.height);
  // World bounds: the walls when known, else around the robot, goal and humans.
  let xs = [], ys = [];
  if (s.walls && s.walls.length) for (const w of s.walls) { xs.push(w[0], w[2]); ys.push(w[1], w[3]); }
  else {
    xs.push(s.robot.x - 6, s.robot.x + 6, s.goal.x); ys.push(s.robot.y - 6, s.robot.y + 6, s.goal.y);
    for (const h of s.humans) { xs.push(h.x); ys.push(h.y); }
  }
  const b = {x0: Math.min(...xs) - 0.5, x1: Math.max(...xs) + 0.5, y0: Math.min(...ys) - 0.5, y1: Math.max(...ys) + 0.5};
  if (!bounds || !(s.walls && s.walls.length)) bounds = b;
  const sc = Math.min(cv.width / (bounds.x1 - bounds.x0), cv.height / (bounds.y1 - bounds.y0));
  const X = x => (x - bounds.x0) * sc, Y = y => cv.height - (y - bounds.y0) * sc;
  // Walls.
  g.strokeStyle = "#444"; g.lineWidth = 2;
  for (const w of (s.walls || [])) { g.beginPath(); g.moveTo(X(w[0]), Y(w[1])); g.lineTo(X(w[2]), Y(w[3])); g.stroke(); }
  // Scan.
  const rs = (s.scan && s.scan.ranges) || [];
  if (rs.length) {
    const inc = 2 * Math.PI / rs.length;
    g.strokeStyle = "rgba(214,39,40,0.18)"; g.lineWidth = 1;
    g.fillStyle = "rgba(214,39,40,0.7)";
    for (let i = 0; i < rs.length; i++) {
      if (rs[i] === null) continue;
      const a = s.robot.theta + s.scan.first + i * inc;
      const ex = s.robot.x + rs[i] * Math.cos(a), ey = s.robot.y + rs[i] * Math.sin(a);
      g.beginPath(); g.moveTo(X(s.robot.x), Y(s.robot.y)); g.lineTo(X(ex), Y(ey)); g.stroke();
      g.fillRect(X(ex) - 1, Y(ey) - 1, 2, 2);
    }
  }
  // Humans: dynamic zone sector, static zone circle, body.
  for (const h of s.humans) {
    const name = s.classes[h.c] || ("class" + h.c), col = classColor(name, h.c);
    if (h.zd !== undefined && h.zd !== null) {
      g.beginPath();
      if (h.zo >= 2 * Math.PI - 1e-6) g.arc(X(h.x), Y(h.y), h.zd * sc, 0, 2 * Math.PI);
      else { g.moveTo(X(h.x), Y(h.y)); g.arc(X(h.x), Y(h.y), h.zd * sc, -(h.zh + h.zo / 2), -(h.zh - h.zo / 2)); g.closePath(); }
      g.fillStyle = col + (h.d ? "55" : "1c"); g.fill();
      g.strokeStyle = col; g.lineWidth = h.d ? 2.5 : 1; g.stroke();
    }
    if (h.zs !== undefined && h.zs !== null) {
      g.setLineDash([5, 4]); g.beginPath(); g.arc(X(h.x), Y(h.y), h.zs * sc, 0, 2 * Math.PI);
      g.strokeStyle = col; g.lineWidth = h.s ? 2.5 : 1; g.stroke(); g.setLineDash([]);
    }
    g.beginPath(); g.arc(X(h.x), Y(h.y), Math.max(2, h.r * sc), 0, 2 * Math.PI);
    g.fillStyle = col; g.fill();
  }
  // Goal and robot.
  g.beginPath(); g.arc(X(s.goal.x), Y(s.goal.y), 6, 0, 2 * Math.PI); g.fillStyle = "#ffd700"; g.fill();
  g.strokeStyle = "#333"; g.lineWidth = 1; g.stroke();
  g.beginPath(); g.arc(X(s.robot.x), Y(s.robot.y), Math.max(3, s.robot.r * sc), 0, 2 * Math.PI);
  g.fillStyle = "#1f77b4"; g.fill();
  g.beginPath(); g.moveTo(X(s.robot.x), Y(s.robot.y));
  g.lineTo(X(s.robot.x + 0.8 * Math.cos(s.robot.theta)), Y(s.robot.y + 0.8 * Math.sin(s.robot.theta)));
  g.strokeStyle = "#000"; g.lineWidth = 2; g.stroke();
  document.getElementById("scenetext").textContent =
    "server " + s.server + ", env " + s.env + ", episode " + s.episode + ", step " + s.step +
    " (t = " + fmt(s.t, 1) + " s), v = " + fmt(s.robot.v, 2) + " m/s, w = " + fmt(s.robot.w, 2) + " rad/s";
  const legend = document.getElementById("legend");
  legend.replaceChildren();
  const item = (color, text) => {
    const span = document.createElement("span");
    if (color) {
      const dot = document.createElement("span");
      dot.className = "dot"; dot.style.background = color; span.appendChild(dot);
    }
    span.appendChild(document.createTextNode(text)); legend.appendChild(span);
  };
  s.classes.forEach((n, i) => item(classColor(n, i), String(n)));
  item("#1f77b4", "robot");
  item("", "dashed: static zone, filled sector: dynamic zone (bold: robot inside), red: scan");
}
function drawMetrics(m) {
  // Counts through int(), names through esc(): nothing from the wire is markup.
  let h = "<table><tr><th>complete episodes</th><td>" + int(m.complete) + "</td></tr>" +
    "<tr><th>incomplete</th><td>" + int(m.incomplete) + "</td></tr>" +
    "<tr><th>open</th><td>" + int(m.open) + "</td></tr>" +
    "<tr><th>success (all)</th><td>" + int(m.success) + "</td></tr>" +
    "<tr><th>collision (all)</th><td>" + int(m.collision) + "</td></tr>" +
    "<tr><th>timeout (all)</th><td>" + int(m.timeout) + "</td></tr>" +
    "<tr><th>rolling success (last " + int(m.rolling.n) + ")</th><td>" + pct(m.rolling.success) + "</td></tr>" +
    "<tr><th>rolling collision</th><td>" + pct(m.rolling.collision) + "</td></tr>" +
    "<tr><th>rolling timeout</th><td>" + pct(m.rolling.timeout) + "</td></tr>" +
    "<tr><th>rejected samples</th><td>" + int(m.rejected) + "</td></tr>" +
    "<tr><th>laser-only / geometry-only</th><td>" + int(m.laser_only) + " / " + int(m.geometry_only) + "</td></tr></table>";
  h += "<h4>Servers</h4><table><tr><th>server</th><th>samples</th><th>steps/s</th></tr>" +
    m.servers.map(s => "<tr><td>" + esc(s.name) + "</td><td>" + int(s.samples) + "</td><td>" + fmt(s.steps_per_s, 0) + "</td></tr>").join("") + "</table>";
  h += "<h4>Per class (mean per episode)</h4><table><tr><th>class</th><th>episodes</th><th>min dist m</th>" +
    "<th>t human-steps static s</th><th>t human-steps dynamic s</th><th>t any-step static s</th><th>t any-step dynamic s</th></tr>" +
    m.classes.map(c => "<tr><td>" + esc(c.name) + "</td><td>" + int(c.episodes) + "</td><td>" + fmt(c.min_dist, 2) + "</td><td>" +
      fmt(c.t_hs, 2) + "</td><td>" + fmt(c.t_hd, 2) + "</td><td>" + fmt(c.t_as, 2) + "</td><td>" + fmt(c.t_ad, 2) + "</td></tr>").join("") + "</table>";
  document.getElementById("metrics").innerHTML = h;
}
// Feeds: server-sent events first; when the stream fails (an error, not
// open within 2 s, or open but silent for 5 s while the monitor sends
// metrics every second: a proxy that buffers, the monitor's stream limit)
// the page polls /scene.json and /metrics.json every 0.5 s, drawing the same
// way, and tries the stream again every 30 s.
const statusEl = document.getElementById("status");
function setStatus(text) { statusEl.textContent = text; }
function onScene(text) {
  try { const s = JSON.parse(text); if (s && s.robot) drawScene(s); } catch (err) { console.log(err); }
}
function onMetrics(text) {
  try { drawMetrics(JSON.parse(text)); } catch (err) { console.log(err); }
}
let es = null, watchTimer = null, pollTimer = null, retryTimer = null;
function stopStream() {
  if (watchTimer !== null) { clearInterval(watchTimer); watchTimer = null; }
  if (es) { es.close(); es = null; }
}
function startStream() {
  stopStream();
  const src = new EventSource("/events");
  const started = Date.now();
  let heard = 0;  // when the last event came (0: none yet)
  es = src;
  src.onopen = () => {
    if (es !== src) return;
    heard = Date.now();
    stopPolling();
    setStatus("live (server-sent events)");
  };
  src.onerror = () => { if (es === src) startPolling(); };
  src.addEventListener("scene", e => { heard = Date.now(); onScene(e.data); });
  src.addEventListener("metrics", e => { heard = Date.now(); onMetrics(e.data); });
  watchTimer = setInterval(() => {
    if (es !== src) return;
    const now = Date.now();
    if (src.readyState !== EventSource.OPEN ? now - started > 2000 : now - heard > 5000) startPolling();
  }, 500);
}
function poll() {
  pollTimer = null;
  const get = path => fetch(path, {cache: "no-store"}).then(r => {
    if (!r.ok) throw new Error(path + ": HTTP " + r.status);
    return r.text();
  });
  Promise.all([get("/scene.json"), get("/metrics.json")])
    .then(([scene, metrics]) => {
      if (retryTimer === null) return;  // the stream came back meanwhile
      onScene(scene); onMetrics(metrics);
      setStatus("live (polling every 0.5 s; server-sent events unavailable)");
    })
    .catch(err => { if (retryTimer !== null) setStatus("disconnected (" + err.message + "); retrying ..."); })
    .finally(() => { if (retryTimer !== null) pollTimer = setTimeout(poll, 500); });
}
function startPolling() {
  stopStream();
  if (retryTimer !== null) return;
  setStatus("server-sent events failed; polling ...");
  retryTimer = setInterval(startStream, 30000);
  poll();
}
function stopPolling() {
  if (retryTimer !== null) { clearInterval(retryTimer); retryTimer = null; }
  if (pollTimer !== null) { clearTimeout(pollTimer); pollTimer = null; }
}
startStream();
</script></body></html>
)HTML";
}

}  // namespace eval
}  // namespace navsafe
