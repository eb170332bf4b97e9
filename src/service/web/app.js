// rigmap's live view: the state from /events (server-sent events), drawn as it comes.
"use strict";

const token = new URLSearchParams(location.search).get("token");
const q = token ? "?token=" + encodeURIComponent(token) : "";
const $ = (id) => document.getElementById(id);
const svgNS = "http://www.w3.org/2000/svg";
let statics = null;

function el(tag, attrs, text) {
  const e = tag.startsWith("svg:") ? document.createElementNS(svgNS, tag.slice(4))
    : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function fmt(x, digits) {
  return x === null || x === undefined ? "–" : Number(x).toFixed(digits);
}

// A view of points: front (x, y), as seen facing them (+X, their left, on the viewer's right);
// side (z, y), facing right.
function project(p, side) {
  return side ? [p[2], -p[1]] : [p[0], -p[1]];
}

function drawHuman(state) {
  for (const side of [false, true]) {
    const svg = $(side ? "human-side" : "human-front");
    svg.replaceChildren();
    const joints = state.joints;
    if (!joints || !statics) continue;
    // Centred on the hips: the head above, the feet below.
    const root = joints[statics.human_root] || [0, 0, 0, 0];
    for (const [a, b] of statics.human_bones) {
      const pa = joints[a], pb = joints[b];
      if (!pa || !pb || pa[3] < 0.5 || pb[3] < 0.5) continue;
      const [x1, y1] = project([pa[0] - root[0], pa[1] - root[1], pa[2] - root[2]], side);
      const [x2, y2] = project([pb[0] - root[0], pb[1] - root[1], pb[2] - root[2]], side);
      svg.append(el("svg:line", { x1, y1, x2, y2, class: "human" }));
    }
  }
}

function drawArmature(state) {
  if (!statics || !state.bones) return;
  const bones = state.bones;
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (const b of bones) for (let k = 0; k < 3; k++) {
    lo[k] = Math.min(lo[k], b[k], b[k + 3]); hi[k] = Math.max(hi[k], b[k], b[k + 3]);
  }
  const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-3) * 1.2;
  for (const side of [false, true]) {
    const svg = $(side ? "arm-side" : "arm-front");
    const c = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    const [cx, cy] = project(c, side);
    svg.setAttribute("viewBox", `${cx - size / 2} ${cy - size / 2} ${size} ${size}`);
    svg.replaceChildren();
    bones.forEach((b, i) => {
      const [x1, y1] = project(b.slice(0, 3), side);
      const [x2, y2] = project(b.slice(3, 6), side);
      const line = el("svg:line", { x1, y1, x2, y2, class: b[6] ? "driven" : "rest",
        "stroke-width": size / 90 });
      line.append(el("svg:title", {}, statics.bone_names[i]));
      svg.append(line);
    });
  }
}

function drawOutputs(state) {
  const box = $("outputs");
  box.replaceChildren();
  (state.outputs || []).forEach((o) => {
    box.append(el("div", { class: "status" }, o.status));
    if (!o.channels.length) return;
    const t = el("table", { class: "channels" });
    const head = el("tr");
    for (const h of ["channel", "bone", "axis", "angle °", "value", "limits", "", ""]) head.append(el("th", {}, h));
    t.append(head);
    for (const c of o.channels) {
      const tr = el("tr", { class: "channel" });
      tr.append(el("td", { class: "num" }, c.ch), el("td", {}, c.bone), el("td", {}, c.axis),
        el("td", { class: "num" }, fmt(c.angle, 1)),
        el("td", { class: "num value" }, fmt(c.value, c.unit === "µs" ? 1 : 0) + " " + c.unit),
        el("td", { class: "num" }, fmt(c.min, 0) + " … " + fmt(c.max, 0)));
      const bar = el("div", { class: "bar" });
      const at = c.max > c.min ? (c.value - c.min) / (c.max - c.min) : 0.5;
      bar.append(el("i", { style: `left: calc(${(100 * Math.min(Math.max(at, 0), 1)).toFixed(1)}% - 2px)` }));
      const tdBar = el("td"); tdBar.append(bar); tr.append(tdBar);
      const marks = el("td");
      if (c.at_limit) marks.append(el("span", { class: "mark limit" }, "at limit"));
      if (c.slewing) marks.append(el("span", { class: "mark slew" }, "slewing"));
      tr.append(marks);
      t.append(tr);
    }
    box.append(t);
  });
}

function show(state) {
  $("source").textContent = state.source;
  $("source-state").textContent = state.source_state;
  $("user").textContent = state.user === null ? "none" : state.user;
  $("phase").textContent = state.phase;
  $("fps").textContent = fmt(state.fps, 1);
  $("profile").textContent = state.profile || "";
  document.body.classList.toggle("estopped", !!state.estop);
  $("estop-state").textContent = state.estop ? "E-STOP engaged" : "";
  $("estop-state").className = state.estop ? "bad" : "";
  drawHuman(state);
  drawArmature(state);
  drawOutputs(state);
  if (state.depth && $("depth-section").hidden) {
    $("depth-section").hidden = false;
    const refresh = () => { $("depth").src = "depth.png" + q + (q ? "&" : "?") + "t=" + Date.now(); };
    refresh();
    setInterval(refresh, 500);
  }
}

async function loadStatics() {
  const r = await fetch("static" + q);
  statics = await r.json();
  $("armature").textContent = statics.armature;
  const ul = $("warnings");
  ul.replaceChildren();
  for (const w of statics.warnings) ul.append(el("li", {}, w));
  if (!statics.warnings.length) ul.append(el("li", {}, "none"));
  $("mapping").src = "mapping.svg" + q;
}

function connect() {
  const es = new EventSource("events" + q);
  es.onopen = () => { $("link").textContent = "live"; $("link").className = "good"; };
  es.onmessage = (e) => {
    const state = JSON.parse(e.data);
    if (!statics || state.config !== statics.config) loadStatics().then(() => show(state));
    else show(state);
  };
  es.onerror = () => { $("link").textContent = "reconnecting…"; $("link").className = "bad"; };
}

$("estop").addEventListener("click", () => {
  fetch("estop" + q, { method: "POST" });
});

async function sign(secret, stamp) {
  const key = await crypto.subtle.importKey("raw", new TextEncoder().encode(secret),
    { name: "HMAC", hash: "SHA-256" }, false, ["sign"]);
  const mac = await crypto.subtle.sign("HMAC", key, new TextEncoder().encode("/rigmap/web/release\n" + stamp));
  return Array.from(new Uint8Array(mac)).map((b) => b.toString(16).padStart(2, "0")).join("");
}

$("release-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const secret = $("secret").value.trim();
  let body;
  if (window.crypto && crypto.subtle) {
    const stamp = Date.now();
    body = "stamp=" + stamp + "&mac=" + await sign(secret, stamp);
  } else {
    // No WebCrypto outside a secure context: the secret goes over this connection.
    body = "secret=" + encodeURIComponent(secret);
  }
  const r = await fetch("release" + q, { method: "POST", body,
    headers: { "Content-Type": "application/x-www-form-urlencoded" } });
  $("estop-state").textContent = await r.text();
  $("secret").value = "";
});

loadStatics().then(connect, connect);
