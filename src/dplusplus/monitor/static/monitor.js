// dpp monitor: draws the run's messages on a canvas and sends the page's commands.
// The message format is described in dplusplus/monitor/encode.py and docs/monitor.md.
"use strict";
(function () {
  const FREE = 0, BLOCKED = 1, UNKNOWN = 2;
  const COLOURS = {
    free: [255, 255, 255], blocked: [43, 43, 43], unknownFree: [201, 201, 201],
    unknownBlocked: [110, 110, 110], old: [242, 220, 162], unknownOld: [212, 196, 158],
    select: "#2ca02c", window: "#1f77b4", path: "#1f77b4", trail: "#ff7f0e", waypoint: "#c2185b",
    goal: "#17becf", robot: "#d62728", heading: "#ffffff", object: "#8e44ad", beam: "#e377c2",
    hit: "#b3261e",
  };
  const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 2000];
  const S = {
    run: null, truth: null, know: null, old: null, trail: [], frame: null, cs: 10,
    view: "truth", errors: [], messages: 0, controls: [], ws: null, closedByServer: false,
  };
  const $ = (id) => document.getElementById(id);
  const canvas = $("map"), ctx = canvas.getContext("2d");
  const base = document.createElement("canvas"), bctx = base.getContext("2d");

  function send(msg) {
    if (S.ws && S.ws.readyState === WebSocket.OPEN) S.ws.send(typeof msg === "string" ? msg : JSON.stringify(msg));
  }

  function connect() {
    const params = new URLSearchParams(location.search);
    const token = params.get("token");
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${proto}//${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : ""));
    S.ws = ws;
    ws.onopen = () => { $("conn").textContent = "connected"; };
    ws.onmessage = (ev) => { S.messages++; handle(JSON.parse(ev.data)); };
    ws.onclose = (ev) => {
      if (ev.code === 1008) { $("conn").textContent = "refused: the URL's token is needed"; return; }
      $("conn").textContent = "disconnected, retrying";
      setTimeout(connect, 1000);
    };
  }

  function fromRows(rows) {
    const w = S.run.width, a = new Uint8Array(w * S.run.height);
    rows.forEach((row, y) => { for (let x = 0; x < w; x++) a[y * w + x] = row.charCodeAt(x) - 48; });
    return a;
  }

  function setControls(controls) {
    S.controls = controls || [];
    const has = (c) => S.controls.includes(c);
    $("controls").disabled = !(has("play") || has("pause") || has("step"));
    $("restart-box").disabled = !has("restart");
    $("replay").hidden = !has("seek");
  }

  function handle(m) {
    switch (m.type) {
      case "hello": {
        const sel = $("planner");
        sel.innerHTML = "";
        for (const p of m.planners) { const o = document.createElement("option"); o.textContent = p; sel.appendChild(o); }
        break;
      }
      case "run": {
        S.run = m;
        const n = m.width * m.height;
        S.truth = m.truth ? fromRows(m.truth) : null;
        S.know = new Uint8Array(n).fill(UNKNOWN);
        S.old = new Uint8Array(n);
        S.trail = [m.start.slice()];
        S.frame = null;
        $("run-name").textContent = `${m.mode}: ${m.name || "map"} ${m.width}x${m.height}, ${m.planner}` +
          (m.range ? ` R=${m.range}` : "");
        $("planner").value = m.planner;
        if (m.range) $("range-input").value = m.range;
        $("view").value = S.truth ? S.view : "knowledge";
        $("view").disabled = !S.truth;
        if (m.frames !== undefined) { $("seek").max = Math.max(0, m.frames - 1); }
        setControls(m.controls);
        if (m.speed) {
          let best = 0;
          SPEEDS.forEach((v, i) => { if (Math.abs(Math.log(v / m.speed)) < Math.abs(Math.log(SPEEDS[best] / m.speed))) best = i; });
          $("speed").value = best; $("speed-label").textContent = `${SPEEDS[best]}/s`;
        }
        layout();
        break;
      }
      case "frame": applyFrame(m); break;
      case "world":
        applyTruth(m.truth);
        if (S.run && m.goal) S.run.goal = m.goal;
        if (S.frame && m.goal) S.frame.goal = m.goal;
        if (S.frame && m.status) { S.frame.status = m.status; }
        panel(); draw();
        break;
      case "error":
        S.errors.push(m.error);
        $("errors").textContent = m.error;
        break;
      case "feed_closed":
        $("conn").textContent = "the run's feed has ended";
        setControls([]);
        break;
      default: break;
    }
  }

  function applyTruth(cells) {
    if (!S.truth || !cells) return;
    const w = S.run.width;
    for (const [x, y, v] of cells) S.truth[y * w + x] = v;
  }

  function applyFrame(m) {
    if (!S.run) return;
    const w = S.run.width;
    for (const [x, y, v] of m.changed || []) S.know[y * w + x] = v;
    applyTruth(m.truth);
    if (m.old) {
      if (m.old_reset) S.old.fill(0);
      for (const [x, y] of m.old) S.old[y * w + x] = 1;
    }
    if (m.trail) S.trail = m.trail.map((c) => c.slice());
    else {
      const last = S.trail[S.trail.length - 1];
      if (!last || last[0] !== m.robot[0] || last[1] !== m.robot[1]) S.trail.push(m.robot.slice());
    }
    if (m.goal) S.run.goal = m.goal;
    S.frame = m;
    if (S.controls.includes("seek")) {
      $("seek").value = Math.max(0, m.index);
      $("seek-label").textContent = `${m.index} / ${$("seek").max}`;
    }
    panel(); draw();
  }

  function us(s) {
    if (s === null || s === undefined) return "-";
    return s < 1e-3 ? `${(s * 1e6).toFixed(1)} µs` : `${(s * 1e3).toFixed(2)} ms`;
  }

  function panel() {
    const f = S.frame;
    if (!f) return;
    const st = $("status");
    st.textContent = f.status; st.className = f.status;
    $("step").textContent = `${f.index} (${f.steps} moves, t = ${f.t.toFixed(2)} s)`;
    $("length").textContent = f.length.toFixed(2);
    $("compute-last").textContent = us(f.compute.last);
    $("compute-median").textContent = us(f.compute.median);
    $("compute-p99").textContent = us(f.compute.p99);
    $("closed").textContent = f.closed === null ? "-" : f.closed;
    const r = $("range"), set = S.run.range;
    if (f.range_used === null || f.range_used === undefined) { r.textContent = "-"; r.className = ""; }
    else {
      const widened = set > 0 && f.range_used > set;
      r.textContent = f.range_used === 0 ? "0 (kept to the path to the goal)" :
        `${f.range_used}` + (widened ? ` (widened from ${set})` : "");
      r.className = widened ? "widened" : "";
    }
    const l = f.link;
    $("link").textContent = l ? Object.entries(l).map(([k, v]) =>
      `${k} ${typeof v === "number" && !Number.isInteger(v) ? v.toFixed(2) : v}`).join(", ") : "-";
  }

  function layout() {
    if (!S.run) return;
    const w = S.run.width, h = S.run.height;
    const availW = Math.max(200, window.innerWidth - 360), availH = Math.max(200, window.innerHeight - 90);
    S.cs = Math.max(2, Math.min(48, Math.floor(Math.min(availW / w, availH / h))));
    canvas.width = w * S.cs; canvas.height = h * S.cs;
    canvas.dataset.cell = S.cs;
    base.width = w; base.height = h;
    draw();
  }

  function drawBase() {
    const w = S.run.width, h = S.run.height, img = bctx.createImageData(w, h), d = img.data;
    const truthView = S.view === "truth" && S.truth;
    for (let i = 0; i < w * h; i++) {
      const k = S.know[i];
      let c;
      if (truthView) {
        const t = S.truth[i];
        c = k === UNKNOWN ? (t !== FREE ? COLOURS.unknownBlocked : S.old[i] ? COLOURS.unknownOld : COLOURS.unknownFree)
          : (t === FREE ? (S.old[i] ? COLOURS.old : COLOURS.free) : COLOURS.blocked);
      } else {
        c = k === UNKNOWN ? (S.old[i] ? COLOURS.unknownOld : COLOURS.unknownFree) : k === BLOCKED ? COLOURS.blocked
          : (S.old[i] ? COLOURS.old : COLOURS.free);
      }
      d[4 * i] = c[0]; d[4 * i + 1] = c[1]; d[4 * i + 2] = c[2]; d[4 * i + 3] = 255;
    }
    bctx.putImageData(img, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(base, 0, 0, w * S.cs, h * S.cs);
  }

  const centre = (c) => [(c[0] + 0.5) * S.cs, (c[1] + 0.5) * S.cs];

  function line(cells, colour, width) {
    if (!cells || cells.length < 2) return;
    ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.lineJoin = "round"; ctx.beginPath();
    cells.forEach((c, i) => { const [x, y] = centre(c); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.stroke();
  }

  function disc(c, r, colour) {
    const [x, y] = centre(c);
    ctx.fillStyle = colour; ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fill();
  }

  function draw() {
    if (!S.run) return;
    const cs = S.cs, f = S.frame;
    drawBase();
    if (cs >= 6) {  // a faint grid where cells are big enough to see it
      ctx.strokeStyle = "rgba(0,0,0,0.07)"; ctx.lineWidth = 1; ctx.beginPath();
      for (let x = 1; x < S.run.width; x++) { ctx.moveTo(x * cs + 0.5, 0); ctx.lineTo(x * cs + 0.5, canvas.height); }
      for (let y = 1; y < S.run.height; y++) { ctx.moveTo(0, y * cs + 0.5); ctx.lineTo(canvas.width, y * cs + 0.5); }
      ctx.stroke();
    }
    if (f && f.window) {
      const [x0, y0, x1, y1] = f.window;
      ctx.strokeStyle = COLOURS.window; ctx.lineWidth = 2; ctx.setLineDash([5, 4]);
      ctx.strokeRect(x0 * cs + 1, y0 * cs + 1, (x1 - x0 + 1) * cs - 2, (y1 - y0 + 1) * cs - 2);
      ctx.setLineDash([]);
    }
    line(S.trail, COLOURS.trail, Math.max(2, cs * 0.25));
    if (f && f.path) line(f.path, COLOURS.path, Math.max(2, cs * 0.2));
    if (f && f.select) {
      ctx.fillStyle = COLOURS.select;
      const s = Math.max(2, cs * 0.4);
      for (const c of f.select) { const [x, y] = centre(c); ctx.fillRect(x - s / 2, y - s / 2, s, s); }
    }
    if (S.run.goal) disc(S.run.goal, Math.max(3, cs * 0.42), COLOURS.goal);
    if (f && f.waypoint) {
      const [x, y] = centre(f.waypoint);
      ctx.strokeStyle = COLOURS.waypoint; ctx.lineWidth = 2; ctx.beginPath();
      ctx.arc(x, y, Math.max(4, cs * 0.55), 0, 2 * Math.PI); ctx.stroke();
    }
    if (f && f.objects) {
      ctx.fillStyle = COLOURS.object;
      for (const [x, y] of f.objects) ctx.fillRect(x * cs + 1, y * cs + 1, cs - 2, cs - 2);
    }
    if (f) {
      const [rx, ry] = centre(f.robot);
      for (const [angle, length, hit] of f.beams || []) {
        const a = angle * Math.PI / 180, ex = rx + Math.cos(a) * length * cs, ey = ry - Math.sin(a) * length * cs;
        ctx.strokeStyle = COLOURS.beam; ctx.lineWidth = 1.5; ctx.beginPath(); ctx.moveTo(rx, ry); ctx.lineTo(ex, ey); ctx.stroke();
        if (hit) { ctx.fillStyle = COLOURS.hit; ctx.beginPath(); ctx.arc(ex, ey, Math.max(2, cs * 0.15), 0, 2 * Math.PI); ctx.fill(); }
      }
      const r = Math.max(3, cs * 0.42);
      disc(f.robot, r, COLOURS.robot);
      const a = (f.heading || 0) * Math.PI / 180;  // counter-clockwise from east; y grows downwards
      ctx.fillStyle = COLOURS.heading; ctx.beginPath();
      ctx.arc(rx + Math.cos(a) * r * 0.62, ry - Math.sin(a) * r * 0.62, Math.max(1.5, r * 0.28), 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  function cellAt(ev) {
    const rect = canvas.getBoundingClientRect();
    return [Math.floor((ev.clientX - rect.left) / S.cs), Math.floor((ev.clientY - rect.top) / S.cs)];
  }

  canvas.addEventListener("click", (ev) => {
    const type = ev.shiftKey ? "goal" : "obstacle";
    if (!S.run || !S.controls.includes(type)) return;  // a run that takes no edits (a robot's world)
    send({ type, cell: cellAt(ev) });
  });
  $("play").onclick = () => send({ type: "play" });
  $("pause").onclick = () => send({ type: "pause" });
  $("stepbtn").onclick = () => send({ type: "step" });
  $("speed").oninput = () => {
    const v = SPEEDS[+$("speed").value];
    $("speed-label").textContent = `${v}/s`;
    send({ type: "speed", value: v });
  };
  $("restart").onclick = () => send({ type: "restart", planner: $("planner").value, range: +$("range-input").value });
  $("view").onchange = () => { S.view = $("view").value; draw(); };
  $("seek").oninput = () => send({ type: "seek", index: +$("seek").value });
  window.addEventListener("resize", layout);

  // For tests and for the curious: the state, a sender, and where a cell is on the page.
  window.dppMonitor = {
    state: S, send,
    cellCentre(x, y) {
      const rect = canvas.getBoundingClientRect();
      return { x: rect.left + (x + 0.5) * S.cs, y: rect.top + (y + 0.5) * S.cs };
    },
  };
  connect();
})();
