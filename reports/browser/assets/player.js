// A scenario page: two planners' closed-loop simulations side by side, one shared time slider.
// Data: the page's <script id="scene"> JSON (cafe_ad/browse/scene.py documents its layout:
// integer coordinates = metres * scale.xy relative to the first ego position).
(function () {
  const S = JSON.parse(document.getElementById("scene").textContent);
  const XY = S.scale.xy, HD = S.scale.heading;
  const [L, W, REAR_TO_CENTER] = S.ego_size;
  const COLOURS = {
    lane: "#9e9e9e", connector: "#cfcfcf", route: "#c5e1a5", crosswalk: "#e3e3e3",
    ego: "#ff7f0e", footprint: "rgba(255,127,14,0.25)", expert: "#2ca02c", plan: "#9467bd",
    light: { G: "#2ca02c", Y: "#ffbf00", R: "#d62728", U: "#9e9e9e" },
    category: ["#1f77b4", "#e377c2", "#17becf", "#8c564b", "#8c564b", "#8c564b", "#7f7f7f"],  // TrackedObjectType
  };
  const FOOTPRINT_EVERY = 10;  // frames between the drawn footprints of the ego's history (1 s at 10 Hz)
  const VELOCITY_HORIZON_S = 1.0;  // an agent's velocity arrow shows where it is in this many seconds
  decode();
  const planners = Object.keys(S.planners);
  const slider = document.getElementById("slider");
  const clock = document.getElementById("time");
  const panes = ["a", "b"].map(side => ({
    side, select: document.getElementById("planner-" + side), canvas: document.getElementById("canvas-" + side),
  }));

  // --- choice of planners: the URL hash (#a=...&b=...), else the index row's and the default second
  const hash = new URLSearchParams(location.hash.slice(1));
  const wanted = {
    a: planners.includes(hash.get("a")) ? hash.get("a") : planners[0],
    b: planners.includes(hash.get("b")) ? hash.get("b")
      : (planners.includes(S.defaults.second) ? S.defaults.second : planners[planners.length > 1 ? 1 : 0]),
  };
  for (const p of panes) {
    planners.forEach(name => p.select.add(new Option(name, name)));
    p.select.value = wanted[p.side];
    p.select.addEventListener("change", () => { setup(); draw(); metrics(); });
  }

  // --- the page's delta encoding (scene.py: first value, then differences; null gaps kept)
  function undelta(a, n) {  // n: the series' length (trailing zero differences were dropped)
    let last = 0;
    const out = a.map(v => v === null ? null : (last += v));
    while (out.length < n) out.push(last);
    return out;
  }
  function undeltaLine(flat) {
    const xs = undelta(flat.filter((_, i) => i % 2 === 0)), ys = undelta(flat.filter((_, i) => i % 2 === 1));
    return xs.flatMap((x, i) => [x, ys[i]]);
  }
  function decode() {
    for (const key of ["x", "y", "h"]) S.expert[key] = undelta(S.expert[key], S.expert.frames);
    for (const t of S.tracks) for (const key of ["x", "y", "h", "vx", "vy"]) t[key] = undelta(t[key], t.n);
    for (const run of Object.values(S.planners)) {
      for (const key of ["x", "y", "h"]) run[key] = undelta(run[key], run.n);
      run.v = undelta(run.v, run.n).map(v => v / XY);
      run.plan = run.plan.map(undeltaLine);
    }
  }

  // --- world (page integers) -> canvas pixels: the scene's fixed bounding box, y up
  const [vx0, vx1, vy0, vy1] = S.view;
  function transform(canvas) {
    const s = Math.min(canvas.width / (vx1 - vx0), canvas.height / (vy1 - vy0));
    const ox = (canvas.width - s * (vx1 - vx0)) / 2, oy = (canvas.height - s * (vy1 - vy0)) / 2;
    return { s, px: x => ox + s * (x - vx0), py: y => canvas.height - oy - s * (y - vy0) };
  }
  function polyline(ctx, T, flat, close) {
    if (flat.length < 4) return;
    ctx.beginPath();
    ctx.moveTo(T.px(flat[0]), T.py(flat[1]));
    for (let i = 2; i < flat.length; i += 2) ctx.lineTo(T.px(flat[i]), T.py(flat[i + 1]));
    if (close) ctx.closePath();
  }
  function box(ctx, T, cx, cy, h, length, width) {  // centre (page ints), heading (rad), size (m)
    const c = Math.cos(h), s = Math.sin(h), hl = length * XY / 2, hw = width * XY / 2;
    ctx.beginPath();
    [[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]].forEach(([a, b], i) => {
      const x = T.px(cx + a * c - b * s), y = T.py(cy + a * s + b * c);
      i ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
    });
    ctx.closePath();
  }
  function egoCentre(x, y, h) {  // the history's rear axle -> the box centre
    return [x + REAR_TO_CENTER * XY * Math.cos(h), y + REAR_TO_CENTER * XY * Math.sin(h)];
  }

  function drawMap(ctx, T, lights, frame) {
    ctx.fillStyle = COLOURS.crosswalk;
    for (const ring of S.map.crosswalks) { polyline(ctx, T, ring, true); ctx.fill(); }
    ctx.lineWidth = Math.max(2, 3 * XY * T.s);
    ctx.strokeStyle = COLOURS.route;
    for (const line of S.map.route) { polyline(ctx, T, line); ctx.stroke(); }
    ctx.lineWidth = 1;
    ctx.strokeStyle = COLOURS.lane;
    for (const line of S.map.lanes) { polyline(ctx, T, line); ctx.stroke(); }
    ctx.strokeStyle = COLOURS.connector;
    ctx.setLineDash([4, 4]);
    for (const line of S.map.connectors) { polyline(ctx, T, line); ctx.stroke(); }
    ctx.setLineDash([]);
    ctx.lineWidth = 3;
    for (const [index, states] of Object.entries(lights)) {
      const state = states[Math.min(frame, states.length - 1)];
      if (!COLOURS.light[state]) continue;
      ctx.strokeStyle = COLOURS.light[state];
      polyline(ctx, T, S.map.light_lanes[Number(index)]);
      ctx.stroke();
    }
  }

  function drawAgents(ctx, T, tracks, frame, dt) {
    for (const a of tracks) {
      const i = frame - a.f;
      if (i < 0 || i >= a.x.length || a.x[i] === null) continue;
      const h = a.h[i] / HD;
      ctx.fillStyle = COLOURS.category[a.c] || COLOURS.category[6];
      ctx.globalAlpha = 0.8;
      box(ctx, T, a.x[i], a.y[i], h, a.l, a.w);
      ctx.fill();
      ctx.globalAlpha = 1;
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 0.5;
      ctx.stroke();
      if (a.vx[i] !== null && (a.vx[i] || a.vy[i])) {
        ctx.beginPath();
        ctx.moveTo(T.px(a.x[i]), T.py(a.y[i]));
        ctx.lineTo(T.px(a.x[i] + a.vx[i] * VELOCITY_HORIZON_S), T.py(a.y[i] + a.vy[i] * VELOCITY_HORIZON_S));
        ctx.stroke();
      }
    }
  }

  function drawPane(p, frame) {
    const run = S.planners[p.select.value];
    const ctx = p.canvas.getContext("2d"), T = transform(p.canvas);
    const f = Math.min(frame, run.x.length - 1);
    ctx.clearRect(0, 0, p.canvas.width, p.canvas.height);
    drawMap(ctx, T, S.light_sets[run.lights], f);
    // the expert: whole logged path, and its box at this time
    ctx.strokeStyle = COLOURS.expert; ctx.lineWidth = 1.5;
    polyline(ctx, T, S.expert.x.flatMap((x, i) => [x, S.expert.y[i]])); ctx.stroke();
    const e = Math.min(f * S.expert.stride, S.expert.frames - 1);
    const eh = S.expert.h[e] / HD, [ex, ey] = egoCentre(S.expert.x[e], S.expert.y[e], eh);
    box(ctx, T, ex, ey, eh, L, W); ctx.setLineDash([3, 2]); ctx.stroke(); ctx.setLineDash([]);
    drawAgents(ctx, T, run.agents.map(i => S.tracks[i]), f);
    // the ego: footprint history, trail, box now, and the trajectory the planner chose now
    ctx.fillStyle = COLOURS.footprint;
    for (let i = 0; i < f; i += FOOTPRINT_EVERY) {
      const h = run.h[i] / HD, [cx, cy] = egoCentre(run.x[i], run.y[i], h);
      box(ctx, T, cx, cy, h, L, W); ctx.fill();
    }
    ctx.strokeStyle = COLOURS.ego; ctx.lineWidth = 2;
    polyline(ctx, T, run.x.slice(0, f + 1).flatMap((x, i) => [x, run.y[i]])); ctx.stroke();
    const h = run.h[f] / HD, [cx, cy] = egoCentre(run.x[f], run.y[f], h);
    ctx.fillStyle = COLOURS.ego; box(ctx, T, cx, cy, h, L, W); ctx.fill();
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.stroke();
    ctx.strokeStyle = COLOURS.plan; ctx.lineWidth = 2; ctx.setLineDash([6, 3]);
    polyline(ctx, T, run.plan[f]); ctx.stroke(); ctx.setLineDash([]);
    p.canvas.dataset.egoPx = T.px(cx).toFixed(1) + "," + T.py(cy).toFixed(1);  // read by the browser test
    const m = S.metrics.by_planner[p.select.value];
    ctx.fillStyle = "#000"; ctx.font = "12px sans-serif";
    ctx.fillText(p.select.value + "  t=" + run.t[f].toFixed(1) + " s  v=" + run.v[f].toFixed(1) + " m/s" +
      (m && m.score !== null ? "  CLS " + (100 * m.score).toFixed(1) : ""), 6, 14);
  }

  function setup() {
    const n = Math.max(...panes.map(p => S.planners[p.select.value].x.length));
    slider.max = n - 1;
    if (Number(slider.value) > n - 1) slider.value = n - 1;
  }
  function draw() {
    const frame = Number(slider.value);
    panes.forEach(p => drawPane(p, frame));
    const run = S.planners[panes[0].select.value];
    clock.textContent = "t = " + run.t[Math.min(frame, run.t.length - 1)].toFixed(1) + " s";
  }

  function metrics() {  // the per-metric breakdown: planner A, planner B and the expert
    const table = document.getElementById("metrics");
    const cols = [panes[0].select.value, panes[1].select.value, S.metrics.expert];
    table.replaceChildren();
    const head = table.createTHead().insertRow();
    ["metric", ...cols.map((c, i) => i === 2 ? c + " (expert)" : c)].forEach(t => {
      const th = document.createElement("th"); th.textContent = t; head.appendChild(th);
    });
    const body = table.createTBody();
    const fmt = v => v === null || v === undefined ? "" : (100 * v).toFixed(1);
    ["score", ...S.metrics.names].forEach((name, k) => {
      const tr = body.insertRow();
      tr.insertCell().textContent = name === "score" ? "CLS (x100)" : name;
      for (const c of cols) {
        const m = S.metrics.by_planner[c], td = tr.insertCell();
        const v = !m ? null : (k === 0 ? m.score : m.metrics[k - 1]);
        td.textContent = m ? fmt(v) : "not run";
        td.className = "num" + (v !== null && v !== undefined && v < 1 ? " bad" : "");
      }
    });
  }

  let timer = null;
  document.getElementById("play").addEventListener("click", ev => {
    if (timer) { clearInterval(timer); timer = null; ev.target.textContent = "play"; return; }
    const t = S.planners[panes[0].select.value].t, step = t.length > 1 ? (t[1] - t[0]) * 1000 : 100;
    ev.target.textContent = "pause";
    timer = setInterval(() => {
      slider.value = (Number(slider.value) + 1) % (Number(slider.max) + 1);
      draw();
    }, step);
  });
  slider.addEventListener("input", draw);
  panes.forEach(p => { p.canvas.width = p.canvas.height = S.canvas_px; });
  setup(); draw(); metrics();
})();
