// chasecam's operator page: telemetry over a WebSocket, overlays and the map on canvases,
// commands as JSON POSTs with the token. Nothing is fetched from anywhere but this server.
"use strict";
(function () {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const video = $("video"), overlay = $("overlay"), map = $("map");
  const LABELS = { engage: "slide to engage", stop: "slide to stop the chase",
    hold: "slide to hold (BRAKE)", rtl: "slide to return home (RTL)", land: "slide to land" };
  let last = null, role = null, drag = null, sliders = {}, seqSeen = -1;
  window.chasecam = { last: () => last, frames: 0 };

  video.src = "/video.mjpg?token=" + encodeURIComponent(token);

  // ------------------------------------------------------------------ telemetry
  function connect() {
    const proto = location.protocol === "https:" ? "wss://" : "ws://";
    const ws = new WebSocket(proto + location.host + "/ws?token=" + encodeURIComponent(token));
    ws.onmessage = (ev) => {
      const m = JSON.parse(ev.data);
      if (m.type) { showResult(m); return; }
      last = m;
      window.chasecam.frames += 1;
      if (role !== m.role) { role = m.role; setRole(); }
      hud(m); drawOverlay(m); drawMap(m); controls(m); lists(m);
    };
    ws.onclose = () => { $("hud-link").textContent = "page offline"; setTimeout(connect, 1000); };
  }

  function setRole() {
    document.body.classList.toggle("viewer", role !== "operator");
    $("hud-role").textContent = role === "operator" ? "operator" : "viewer (read-only)";
  }

  function fmt(x, d) { return x === null || x === undefined ? "–" : Number(x).toFixed(d); }

  function hud(m) {
    const v = m.vehicle;
    $("hud-mode").textContent = v ? v.mode : "–";
    $("hud-armed").textContent = v ? (v.armed ? "ARMED" : "disarmed") : "–";
    $("hud-alt").textContent = v ? fmt(v.alt_m, 1) : "–";
    $("hud-gs").textContent = v ? fmt(v.ground_speed_m_s, 1) : "–";
    $("hud-vs").textContent = v ? fmt(v.climb_m_s, 1) : "–";
    $("hud-bat").textContent = v && v.battery_pct >= 0 ? fmt(v.battery_pct, 0) + " %" : "–";
    const fix = v ? ["no GPS", "no fix", "2D", "3D", "DGPS", "RTK float", "RTK"][v.gps_fix] || v.gps_fix : "–";
    $("hud-gps").textContent = v ? fix + (v.gps_sats >= 0 ? " · " + v.gps_sats + " sats" : "") : "–";
    const hb = m.link.heartbeat_age_s;
    const lk = hb === null ? "none" : hb < 2 ? "ok" + (m.link.rtt_ms !== null ? " " + fmt(m.link.rtt_ms, 0) + " ms" : "") : "lost " + fmt(hb, 0) + " s";
    $("hud-link").textContent = lk;
    $("hud-link").className = hb === null || hb >= 2 ? "bad" : "";
    $("hud-state").textContent = m.chasecam.state + (m.chasecam.subject_id !== null ? " · subject " + m.chasecam.subject_id : "");
    $("hud-state").className = ["YIELD", "LOST", "CAMERA_LOST", "WAIT_LINK"].includes(m.chasecam.state) ? "warn" : "";
    $("reason").textContent = m.chasecam.reason;
  }

  function ellipse(ctx, x, y, cov, k, sx, sy) {
    const a = cov[0], b = cov[1], c = cov[2];
    const t = Math.sqrt(((a - c) / 2) ** 2 + b * b);
    const l1 = Math.max((a + c) / 2 + t, 0), l2 = Math.max((a + c) / 2 - t, 0);
    const ang = 0.5 * Math.atan2(2 * b, a - c);
    ctx.beginPath();
    ctx.ellipse(x, y, Math.max(k * Math.sqrt(l1) * sx, 2), Math.max(k * Math.sqrt(l2) * sy, 2), ang, 0, 2 * Math.PI);
    ctx.stroke();
  }

  function fitCanvas(cv) {
    const r = window.devicePixelRatio || 1;
    const w = Math.round(cv.clientWidth * r), h = Math.round(cv.clientHeight * r);
    if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
    return r;
  }

  function drawOverlay(m) {
    const r = fitCanvas(overlay);
    const ctx = overlay.getContext("2d");
    ctx.clearRect(0, 0, overlay.width, overlay.height);
    const im = m.image, s = overlay.width / im.w, sy = overlay.height / im.h;
    ctx.lineWidth = 1.5 * r;
    ctx.strokeStyle = "rgba(255,230,90,0.9)";
    for (const d of im.detections) ctx.strokeRect(d[0] * s, d[1] * sy, d[2] * s, d[3] * sy);
    let subj = null;
    for (const t of im.tracks) {
      if (t.subject) subj = t;
      ctx.strokeStyle = t.subject ? "#ff3df5" : t.status === "confirmed" ? "#5cf" : "#8899aa";
      ctx.lineWidth = (t.subject ? 3 : 1.5) * r;
      ellipse(ctx, t.u * s, t.v * sy, t.cov, 2, s, sy);
      ctx.fillStyle = ctx.strokeStyle;
      ctx.font = (12 * r) + "px sans-serif";
      ctx.fillText((t.subject ? "subject " : "") + t.id, t.u * s + 8 * r, t.v * sy - 8 * r);
    }
    const tx = im.target[0] * s, ty = im.target[1] * sy;  // the framing target
    ctx.strokeStyle = "rgba(255,255,255,0.8)"; ctx.lineWidth = 1 * r;
    ctx.beginPath(); ctx.moveTo(tx - 12 * r, ty); ctx.lineTo(tx + 12 * r, ty);
    ctx.moveTo(tx, ty - 12 * r); ctx.lineTo(tx, ty + 12 * r); ctx.stroke();
    if (subj) {
      ctx.setLineDash([4 * r, 4 * r]);
      ctx.beginPath(); ctx.moveTo(tx, ty); ctx.lineTo(subj.u * s, subj.v * sy); ctx.stroke();
      ctx.setLineDash([]);
    }
    if (drag && drag.moved) {
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 2 * r; ctx.setLineDash([6 * r, 3 * r]);
      ctx.strokeRect(drag.x0 * r, drag.y0 * r, (drag.x1 - drag.x0) * r, (drag.y1 - drag.y0) * r);
      ctx.setLineDash([]);
    }
  }

  function niceStep(span) {
    const raw = span / 6, p = Math.pow(10, Math.floor(Math.log10(raw)));
    return [1, 2, 5, 10].map((k) => k * p).find((x) => x >= raw);
  }

  function drawMap(m) {
    const r = fitCanvas(map);
    const ctx = map.getContext("2d"), W = map.width, H = map.height;
    ctx.fillStyle = "#17301a"; ctx.fillRect(0, 0, W, H);
    const v = m.vehicle, mp = m.map;
    const subj = mp.tracks.find((t) => t.subject);
    const pts = [[0, 0]];
    if (v) pts.push([v.n_m, v.e_m]);
    if (subj) pts.push([subj.n, subj.e]);
    const ns = pts.map((p) => p[0]), es = pts.map((p) => p[1]);
    const n0 = (Math.min(...ns) + Math.max(...ns)) / 2, e0 = (Math.min(...es) + Math.max(...es)) / 2;
    const span = Math.max(40, 1.4 * Math.max(Math.max(...ns) - Math.min(...ns), Math.max(...es) - Math.min(...es)));
    const sc = Math.min(W, H) / span;
    const X = (e) => W / 2 + (e - e0) * sc, Y = (n) => H / 2 - (n - n0) * sc;
    const step = niceStep(span);
    ctx.strokeStyle = "rgba(255,255,255,0.12)"; ctx.lineWidth = 1;
    for (let e = Math.ceil((e0 - span) / step) * step; e <= e0 + span; e += step) {
      ctx.beginPath(); ctx.moveTo(X(e), 0); ctx.lineTo(X(e), H); ctx.stroke();
    }
    for (let n = Math.ceil((n0 - span) / step) * step; n <= n0 + span; n += step) {
      ctx.beginPath(); ctx.moveTo(0, Y(n)); ctx.lineTo(W, Y(n)); ctx.stroke();
    }
    ctx.strokeStyle = "#ff6b6b"; ctx.lineWidth = 2 * r;  // fence, and its margin
    ctx.beginPath(); ctx.arc(X(0), Y(0), mp.fence_radius_m * sc, 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([5 * r, 5 * r]); ctx.lineWidth = 1 * r;
    ctx.beginPath(); ctx.arc(X(0), Y(0), (mp.fence_radius_m - mp.fence_margin_m) * sc, 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([]);
    ctx.strokeStyle = "rgba(127,209,255,0.7)"; ctx.lineWidth = 1.5 * r;  // flight path
    ctx.beginPath();
    mp.path.forEach((p, i) => (i ? ctx.lineTo(X(p[1]), Y(p[0])) : ctx.moveTo(X(p[1]), Y(p[0]))));
    ctx.stroke();
    ctx.strokeStyle = "rgba(255,61,245,0.6)";  // subject trail
    ctx.beginPath();
    mp.trail.forEach((p, i) => (i ? ctx.lineTo(X(p[1]), Y(p[0])) : ctx.moveTo(X(p[1]), Y(p[0]))));
    ctx.stroke();
    ctx.fillStyle = "#fff"; ctx.font = (13 * r) + "px sans-serif";  // home
    ctx.fillText("H", X(0) - 4 * r, Y(0) + 5 * r);
    for (const t of mp.tracks) {
      ctx.strokeStyle = t.subject ? "#ff3df5" : t.status === "confirmed" ? "#5cf" : "#8899aa";
      ctx.lineWidth = (t.subject ? 2.5 : 1) * r;
      // NED covariance [nn, ne, ee] drawn in screen axes (x east, y south)
      ellipse(ctx, X(t.e), Y(t.n), [t.cov[2], -t.cov[1], t.cov[0]], 2, sc, sc);
      ctx.fillStyle = ctx.strokeStyle;
      ctx.beginPath(); ctx.arc(X(t.e), Y(t.n), 3 * r, 0, 2 * Math.PI); ctx.fill();
    }
    if (v) {  // vehicle with its heading
      const a = (v.yaw_deg * Math.PI) / 180, x = X(v.e_m), y = Y(v.n_m), L = 12 * r;
      ctx.fillStyle = "#ffe45c"; ctx.beginPath();
      ctx.moveTo(x + L * Math.sin(a), y - L * Math.cos(a));
      ctx.lineTo(x + 0.6 * L * Math.sin(a + 2.4), y - 0.6 * L * Math.cos(a + 2.4));
      ctx.lineTo(x + 0.6 * L * Math.sin(a - 2.4), y - 0.6 * L * Math.cos(a - 2.4));
      ctx.closePath(); ctx.fill();
    }
    const bar = step * sc;  // scale bar
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 2 * r; ctx.fillStyle = "#fff";
    ctx.beginPath(); ctx.moveTo(10 * r, H - 12 * r); ctx.lineTo(10 * r + bar, H - 12 * r); ctx.stroke();
    ctx.fillText(step + " m", 12 * r, H - 18 * r);
    ctx.beginPath(); ctx.moveTo(W - 20 * r, 32 * r); ctx.lineTo(W - 20 * r, 10 * r);  // north arrow
    ctx.lineTo(W - 26 * r, 18 * r); ctx.moveTo(W - 20 * r, 10 * r); ctx.lineTo(W - 14 * r, 18 * r); ctx.stroke();
    ctx.fillText("N", W - 24 * r, 46 * r);
  }

  function lists(m) {
    const fill = (ul, items) => {
      ul.innerHTML = "";
      for (const e of items.slice().reverse()) {
        const li = document.createElement("li");
        li.className = e[1];
        li.textContent = e[0].toFixed(1) + " " + e[3];
        ul.appendChild(li);
      }
    };
    fill($("texts"), m.statustexts);
    fill($("events"), m.events);
  }

  // ------------------------------------------------------------------ commands
  async function send(cmd, args) {
    try {
      const r = await fetch("/api/command", {
        method: "POST",
        headers: { "Content-Type": "application/json", Authorization: "Bearer " + token },
        body: JSON.stringify({ cmd: cmd, args: args || {} }),
      });
      showResult(await r.json());
    } catch (e) { showResult({ ok: false, text: String(e) }); }
  }

  function showResult(m) {
    const el = $("result");
    el.textContent = m.text || "";
    el.className = m.ok ? "ok" : "fail";
  }

  function controls(m) {
    const box = $("controls");
    for (const [name, c] of Object.entries(m.controls)) {
      let s = sliders[name];
      if (!s) { s = sliders[name] = makeSlider(name); box.appendChild(s.el); }
      s.enabled = c.enabled;
      s.el.classList.toggle("disabled", !c.enabled);
      s.why.textContent = c.enabled ? "" : c.why;
      s.el.title = c.enabled ? c.doc : c.why;
    }
  }

  function makeSlider(name) {
    const el = document.createElement("div");
    el.className = "slide" + (["rtl", "land", "hold", "stop"].includes(name) ? " danger" : "");
    el.id = "slide-" + name;
    el.innerHTML = '<div class="label"><span>' + LABELS[name] + ' <span class="why"></span></span></div><div class="thumb"></div>';
    const thumb = el.querySelector(".thumb");
    const s = { el: el, why: el.querySelector(".why"), enabled: false };
    let x0 = null, dx = 0;
    thumb.addEventListener("pointerdown", (e) => {
      if (!s.enabled) return;
      x0 = e.clientX; dx = 0; thumb.setPointerCapture(e.pointerId);
    });
    thumb.addEventListener("pointermove", (e) => {
      if (x0 === null) return;
      const max = el.clientWidth - thumb.clientWidth - 4;
      dx = Math.min(Math.max(e.clientX - x0, 0), max);
      thumb.style.left = 2 + dx + "px";
    });
    const end = () => {
      if (x0 === null) return;
      const max = el.clientWidth - thumb.clientWidth - 4;
      if (dx >= 0.9 * max) send(name);
      x0 = null; dx = 0; thumb.style.left = "2px";
    };
    thumb.addEventListener("pointerup", end);
    thumb.addEventListener("pointercancel", end);
    return s;
  }

  // touch or drag on the video
  function toImage(x, y) {
    const im = last ? last.image : { w: 640, h: 480 };
    return [(x / overlay.clientWidth) * im.w, (y / overlay.clientHeight) * im.h];
  }
  overlay.addEventListener("pointerdown", (e) => {
    if (role !== "operator") return;
    const b = overlay.getBoundingClientRect();
    seqSeen = last ? last.image.seq : -1;  // the frame the operator is looking at
    drag = { x0: e.clientX - b.left, y0: e.clientY - b.top, x1: e.clientX - b.left, y1: e.clientY - b.top, moved: false, seq: seqSeen };
    overlay.setPointerCapture(e.pointerId);
  });
  overlay.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const b = overlay.getBoundingClientRect();
    drag.x1 = e.clientX - b.left; drag.y1 = e.clientY - b.top;
    drag.moved = drag.moved || Math.hypot(drag.x1 - drag.x0, drag.y1 - drag.y0) > 8;
  });
  overlay.addEventListener("pointerup", () => {
    if (!drag) return;
    const d = drag; drag = null;
    if (!d.moved) {
      const p = toImage(d.x0, d.y0);
      send("select", { u: p[0], v: p[1], seq: seqSeen });
      return;
    }
    const a = toImage(Math.min(d.x0, d.x1), Math.min(d.y0, d.y1));
    const b = toImage(Math.max(d.x0, d.x1), Math.max(d.y0, d.y1));
    const im = last ? last.image : { w: 640, h: 480 };
    const x = Math.max(0, a[0]), y = Math.max(0, a[1]);
    send("select_box", { x: x, y: y, w: Math.min(im.w, b[0]) - x, h: Math.min(im.h, b[1]) - y, seq: d.seq });
  });

  connect();
})();
