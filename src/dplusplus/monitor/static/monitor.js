// dpp monitor: draws the run's messages on a canvas and sends the page's commands.
// The message format is described in dplusplus/monitor/encode.py and docs/monitor.md.
"use strict";
(function () {
  const FREE = 0, BLOCKED = 1, UNKNOWN = 2;
  const COLOURS = {
    free: [255, 255, 255], blocked: [43, 43, 43], unknownFree: [201, 201, 201],
    unknownBlocked: [110, 110, 110], old: [242, 220, 162], unknownOld: [212, 196, 158],
    select: "#2ca02c", window: "#1f77b4", path: "#1f77b4", trail: "#ff7f0e", waypoint: "#c2185b",
    goal: "#17becf", robot: "#d62728", estimate: "#d62728", heading: "#ffffff", object: "#8e44ad", beam: "#e377c2",
    hit: "#b3261e",
  };
  // Evidence levels (encode.py): tenths of log-odds; a tile's byte is the level minus EV_LOW.
  const EV_LOW = -15, EV_FREE = -4, EV_BLOCKED = 4, EV_HIGH = 40;
  const SPEEDS = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 2000];
  const DPP = ["dpp", "dppm"];  // the planners with a detective range, OLD cells and SELECT cells
  const S = {
    run: null, truth: null, know: null, old: null, ev: null, trail: [], frame: null, cs: 10,
    view: "truth", errors: [], messages: 0, controls: [], ws: null, closedByServer: false,
    zoom: 1, ox: 0, oy: 0, img: null, dirty: null, playing: null, tiles: 0,
    queue: Promise.resolve(),
    drawn: null,  // the frame the canvas shows: drawn at the next screen frame after it came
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
    // one message at a time, in order: a tile is inflated asynchronously before the next
    ws.onmessage = (ev) => {
      S.messages++;
      const m = JSON.parse(ev.data);
      S.queue = S.queue.then(() => (m.type === "tiles" ? applyTiles(m) : handle(m))).catch((e) => {
        S.errors.push(String(e)); $("errors").textContent = String(e);
      });
    };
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

  // A band of rows of one layer: base64 of a zlib stream, one byte a cell (navigation/tiles.py).
  async function applyTiles(m) {
    if (!S.run) return;
    const bin = atob(m.data), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    const cells = new Uint8Array(await new Response(stream).arrayBuffer());
    const w = S.run.width;
    if (m.layer === "evidence") evidenceLayer();
    const layer = { truth: S.truth, knowledge: S.know, old: S.old, evidence: S.ev }[m.layer];
    if (!layer || cells.length !== w * m.rows) return;
    layer.set(cells, m.y * w);
    S.tiles++;
    touch(0, m.y, w - 1, m.y + m.rows - 1);
    scheduleDraw();
  }

  // The host's evidence, one byte a cell (level - EV_LOW), from its first tile or list on.
  function evidenceLayer() {
    if (S.ev || !S.run) return;
    S.ev = new Uint8Array(S.run.width * S.run.height).fill(-EV_LOW);
    $("legend-evidence").hidden = false;
    touchAll();
  }

  function touch(x0, y0, x1, y1) {  // cells to repaint in the base picture
    const d = S.dirty;
    S.dirty = d ? [Math.min(d[0], x0), Math.min(d[1], y0), Math.max(d[2], x1), Math.max(d[3], y1)] : [x0, y0, x1, y1];
  }
  const touchAll = () => { if (S.run) touch(0, 0, S.run.width - 1, S.run.height - 1); };
  function touchCells(cells) { for (const c of cells) touch(c[0], c[1], c[0], c[1]); }

  let drawPending = false;
  function scheduleDraw() {  // at most one redraw a screen frame, however many messages came
    if (drawPending) return;
    drawPending = true;
    requestAnimationFrame(() => { drawPending = false; draw(); });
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
        if (m.playing !== undefined) S.playing = m.playing;
        const sel = $("planner");
        sel.innerHTML = "";
        for (const p of m.planners) { const o = document.createElement("option"); o.textContent = p; sel.appendChild(o); }
        break;
      }
      case "run": {
        S.run = m;
        const n = m.width * m.height;
        S.truth = Array.isArray(m.truth) ? fromRows(m.truth) : m.truth ? new Uint8Array(n) : null;
        S.know = new Uint8Array(n).fill(UNKNOWN);
        S.old = new Uint8Array(n);
        S.ev = null;
        $("legend-evidence").hidden = true;
        $("legend-estimate").hidden = true;
        S.trail = [m.start.slice()];
        S.frame = null;
        $("run-name").textContent = `${m.mode}: ${m.name || "map"} ${m.width}x${m.height}, ${m.planner}` +
          (m.range && DPP.includes(m.planner) ? ` R=${m.range}` : "");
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
        S.zoom = 1; S.ox = 0; S.oy = 0;
        layout();
        break;
      }
      case "frame": applyFrame(m); break;
      case "world":
        applyTruth(m.truth);
        if (S.run && m.goal) S.run.goal = m.goal;
        if (S.frame && m.goal) S.frame.goal = m.goal;
        if (S.frame && m.status) { S.frame.status = m.status; }
        panel(); scheduleDraw();
        break;
      case "playback":
        S.playing = m.playing;
        panel();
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
    touchCells(cells);
  }

  function applyFrame(m) {
    if (!S.run) return;
    const w = S.run.width;
    for (const [x, y, v] of m.changed || []) S.know[y * w + x] = v;
    touchCells(m.changed || []);
    if (m.evidence) {
      evidenceLayer();
      for (const [x, y, v] of m.evidence) S.ev[y * w + x] = v - EV_LOW;
      touchCells(m.evidence);
    }
    applyTruth(m.truth);
    if (m.old) {
      if (m.old_reset) { S.old.fill(0); touchAll(); }
      for (const [x, y] of m.old) S.old[y * w + x] = 1;
      touchCells(m.old);
    }
    if (m.trail) S.trail = m.trail.map((c) => c.slice());
    else {
      const last = S.trail[S.trail.length - 1];
      if (!last || last[0] !== m.robot[0] || last[1] !== m.robot[1]) S.trail.push(m.robot.slice());
    }
    if (m.goal) S.run.goal = m.goal;
    $("legend-estimate").hidden = !(m.true_pose && m.estimate);
    S.frame = m;
    if (S.controls.includes("seek")) {
      $("seek").value = Math.max(0, m.index);
      $("seek-label").textContent = `${m.index} / ${$("seek").max}`;
    }
    panel(); scheduleDraw();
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
    const paused = S.playing === false && f.status === "running";
    $("paused").hidden = !paused;
    $("step").textContent = `${f.index} (${f.steps} moves, t = ${f.t.toFixed(2)} s)`;
    $("length").textContent = f.length.toFixed(2);
    $("compute-last").textContent = us(f.compute.last);
    $("compute-median").textContent = us(f.compute.median);
    $("compute-p99").textContent = us(f.compute.p99);
    $("closed").textContent = f.closed === null ? "-" : f.closed;
    const r = $("range"), set = S.run.range;
    if (!DPP.includes(S.run.planner)) { r.textContent = `- (${S.run.planner} has no detective range)`; r.className = ""; }
    else if (f.range_used === null || f.range_used === undefined) { r.textContent = "-"; r.className = ""; }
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
    const availW = Math.max(200, window.innerWidth - 360), availH = Math.max(200, window.innerHeight - 110);
    const fit = Math.min(48, availW / w, availH / h);
    S.cs = fit >= 2 ? Math.floor(fit) : fit;  // whole pixels a cell where cells are that big
    canvas.width = Math.max(1, Math.round(w * S.cs)); canvas.height = Math.max(1, Math.round(h * S.cs));
    canvas.dataset.cell = S.cs;
    base.width = w; base.height = h;
    S.img = bctx.createImageData(w, h);
    touchAll();
    draw();
  }

  // A grey for a known state shaded by the evidence: each state keeps its own band (the
  // thresholds split them), and within it a cell more likely occupied is darker.
  const BANDS = [  // per state: the levels it spans, its lightest and darkest grey
    [EV_LOW, EV_FREE, 255, 222], [EV_BLOCKED, EV_HIGH, 110, 20], [EV_FREE, EV_BLOCKED, 214, 150],
  ];
  function shaded(k, i, rgb) {
    const [lo, hi, light, dark] = BANDS[k], level = S.ev[i] + EV_LOW;
    const f = Math.min(1, Math.max(0, (level - lo) / (hi - lo)));
    const g = light + (dark - light) * f;
    if (!rgb) return [g, g, g];
    const top = BANDS[k][2];  // an OLD cell keeps its tint, darkened by as much
    return rgb.map((c) => Math.round(c * g / top));
  }

  function colour(i, truthView) {
    const k = S.know[i];
    if (S.ev && !truthView) {
      return k === BLOCKED ? shaded(k, i, null) : shaded(k, i, S.old[i] ? (k === UNKNOWN ? COLOURS.unknownOld : COLOURS.old) : null);
    }
    if (truthView) {
      const t = S.truth[i];
      return k === UNKNOWN ? (t !== FREE ? COLOURS.unknownBlocked : S.old[i] ? COLOURS.unknownOld : COLOURS.unknownFree)
        : (t === FREE ? (S.old[i] ? COLOURS.old : COLOURS.free) : COLOURS.blocked);
    }
    return k === UNKNOWN ? (S.old[i] ? COLOURS.unknownOld : COLOURS.unknownFree) : k === BLOCKED ? COLOURS.blocked
      : (S.old[i] ? COLOURS.old : COLOURS.free);
  }

  function drawBase(k) {
    const w = S.run.width, h = S.run.height, d = S.img.data;
    if (S.dirty) {  // repaint only the cells that changed since the last draw
      const truthView = S.view === "truth" && S.truth;
      const [x0, y0, x1, y1] = S.dirty.map((v, j) => Math.max(0, Math.min(v, j % 2 ? h - 1 : w - 1)));
      for (let y = y0; y <= y1; y++) {
        for (let x = x0, i = y * w + x0; x <= x1; x++, i++) {
          const c = colour(i, truthView);
          d[4 * i] = c[0]; d[4 * i + 1] = c[1]; d[4 * i + 2] = c[2]; d[4 * i + 3] = 255;
        }
      }
      bctx.putImageData(S.img, 0, 0, x0, y0, x1 - x0 + 1, y1 - y0 + 1);
      S.dirty = null;
    }
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(base, 0, 0, w * k, h * k);
  }

  let K = 10;  // pixels a cell as drawn: the fitted size times the zoom
  const centre = (c) => [(c[0] + 0.5) * K, (c[1] + 0.5) * K];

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
    if (!S.run || !S.img) return;
    const f = S.frame;
    K = S.cs * S.zoom;
    const cs = K;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#e8e8e4"; ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.setTransform(1, 0, 0, 1, S.ox, S.oy);  // pan; the zoom is in K
    drawBase(cs);
    if (cs >= 6) {  // a faint grid where cells are big enough to see it, over the visible cells only
      const [vx0, vy0] = cellOfPixel(0, 0), [vx1, vy1] = cellOfPixel(canvas.width, canvas.height);
      const W = S.run.width * cs, H = S.run.height * cs;
      ctx.strokeStyle = "rgba(0,0,0,0.07)"; ctx.lineWidth = 1; ctx.beginPath();
      for (let x = Math.max(1, vx0); x < Math.min(S.run.width, vx1 + 1); x++) { ctx.moveTo(x * cs + 0.5, 0); ctx.lineTo(x * cs + 0.5, H); }
      for (let y = Math.max(1, vy0); y < Math.min(S.run.height, vy1 + 1); y++) { ctx.moveTo(0, y * cs + 0.5); ctx.lineTo(W, y * cs + 0.5); }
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
      if (f.true_pose && f.estimate) {  // a body that knows both: the truth filled, the estimate outlined
        robotMark(f.true_pose[0] * cs, f.true_pose[1] * cs, f.true_pose[2], r, true);
        robotMark(f.estimate[0] * cs, f.estimate[1] * cs, f.estimate[2], r, false);
      } else robotMark(rx, ry, f.heading || 0, r, true);
    }
    S.drawn = f;
  }

  // The robot at pixel (x, y) with its heading (degrees counter-clockwise from east; y grows
  // downwards): a filled disc with a white dot ahead, or (an estimate) a ring with a tick ahead.
  function robotMark(x, y, heading, r, filled) {
    const a = heading * Math.PI / 180, c = Math.cos(a), s = -Math.sin(a);
    if (filled) {
      ctx.fillStyle = COLOURS.robot; ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fill();
      ctx.fillStyle = COLOURS.heading; ctx.beginPath();
      ctx.arc(x + c * r * 0.62, y + s * r * 0.62, Math.max(1.5, r * 0.28), 0, 2 * Math.PI); ctx.fill();
      return;
    }
    const lw = Math.max(1.5, r * 0.22);
    ctx.strokeStyle = COLOURS.estimate; ctx.lineWidth = lw; ctx.beginPath();
    ctx.arc(x, y, r - lw / 2, 0, 2 * Math.PI); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(x + c * r * 0.2, y + s * r * 0.2); ctx.lineTo(x + c * r, y + s * r); ctx.stroke();
  }

  function cellOfPixel(px, py) {  // canvas pixel -> cell, through the pan and the zoom
    const k = S.cs * S.zoom;
    return [Math.floor((px - S.ox) / k), Math.floor((py - S.oy) / k)];
  }

  function cellAt(ev) {
    const rect = canvas.getBoundingClientRect();
    return cellOfPixel(ev.clientX - rect.left - canvas.clientLeft, ev.clientY - rect.top - canvas.clientTop);
  }

  // the cell under the cursor, and its centre in metres where the map has a resolution (ROS: y up)
  canvas.addEventListener("mousemove", (ev) => {
    if (!S.run) return;
    const [x, y] = cellAt(ev), w = S.run.width, h = S.run.height;
    if (x < 0 || y < 0 || x >= w || y >= h) { $("cursor").textContent = "-"; return; }
    let text = `cell (${x}, ${y})`;
    const res = S.run.resolution, o = S.run.origin || [0, 0, 0];
    if (res) text += `, (${(o[0] + (x + 0.5) * res).toFixed(2)}, ${(o[1] + (h - 1 - y + 0.5) * res).toFixed(2)}) m`;
    const i = y * w + x, k = S.know[i];
    text += `; known: ${k === FREE ? "free" : k === BLOCKED ? "blocked" : "unknown"}`;
    if (S.truth) text += `, true: ${S.truth[i] === FREE ? "free" : "blocked"}`;
    $("cursor").textContent = text;
  });

  // zoom about the cursor with the wheel; drag to pan; "fit" shows the whole map again
  canvas.addEventListener("wheel", (ev) => {
    if (!S.run) return;
    ev.preventDefault();
    const rect = canvas.getBoundingClientRect(), px = ev.clientX - rect.left, py = ev.clientY - rect.top;
    const maxZoom = Math.max(1, 64 / S.cs);
    const zoom = Math.min(maxZoom, Math.max(1, S.zoom * (ev.deltaY < 0 ? 1.25 : 0.8)));
    S.ox = px - (px - S.ox) * (zoom / S.zoom); S.oy = py - (py - S.oy) * (zoom / S.zoom);
    S.zoom = zoom;
    if (zoom === 1) { S.ox = 0; S.oy = 0; }
    $("zoom").textContent = `${zoom.toFixed(zoom < 10 ? 2 : 0)}x`;
    scheduleDraw();
  }, { passive: false });
  let drag = null;
  canvas.addEventListener("mousedown", (ev) => { drag = { x: ev.clientX, y: ev.clientY, ox: S.ox, oy: S.oy, moved: false }; });
  window.addEventListener("mousemove", (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 4) drag.moved = true;
    if (drag.moved && S.zoom > 1) { S.ox = drag.ox + dx; S.oy = drag.oy + dy; scheduleDraw(); }
  });
  window.addEventListener("mouseup", () => { setTimeout(() => { drag = null; }, 0); });
  $("fit").onclick = () => { S.zoom = 1; S.ox = 0; S.oy = 0; $("zoom").textContent = "1x"; scheduleDraw(); };

  canvas.addEventListener("click", (ev) => {
    if (drag && drag.moved) return;  // the end of a pan, not a click on a cell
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
  $("view").onchange = () => { S.view = $("view").value; touchAll(); draw(); };
  $("seek").oninput = () => send({ type: "seek", index: +$("seek").value });
  window.addEventListener("resize", layout);

  // For tests and for the curious: the state, a sender, and where a cell is on the page.
  window.dppMonitor = {
    state: S, send,
    cellCentre(x, y) {
      const rect = canvas.getBoundingClientRect(), k = S.cs * S.zoom;
      return { x: rect.left + canvas.clientLeft + S.ox + (x + 0.5) * k, y: rect.top + canvas.clientTop + S.oy + (y + 0.5) * k };
    },
  };
  connect();
})();
