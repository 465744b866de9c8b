// bt-probe run report: one time cursor that moves every view (plan, time plots, tree).
async function unpack(id) {  // gzipped JSON in base64 (page.py's _packed_json_script)
  const text = document.getElementById(id).textContent.trim();
  const bytes = Uint8Array.from(atob(text), (c) => c.charCodeAt(0));
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  return JSON.parse(await new Response(stream).text());
}

function column(D, ref) {  // a trace's meta.series entry: a column name, or [name, index]
  return Array.isArray(ref) ? D[ref[0]][ref[1]] : D[ref];
}

function fillSeries(D, traces) {  // traces drawn from the page data carry no points of their own
  traces.forEach((tr) => {
    const ref = tr.meta && tr.meta.series;
    if (ref) { tr.x = column(D, ref.x); tr.y = column(D, ref.y); }
  });
}

(async function () {
  "use strict";
  const D = await unpack("bt-data");
  const F = JSON.parse(document.getElementById("bt-figures").textContent);
  fillSeries(D, F.plan.data);
  fillSeries(D, F.time.data);
  const COLOURS = {S: "#9be29b", F: "#f08c8c", R: "#ffd966", "-": "#ececec"};
  const NAMES = {S: "SUCCESS", F: "FAILURE", R: "RUNNING", "-": "not ticked"};
  const STATUS_WORDS = new Set(Object.values(NAMES));
  const plan = document.getElementById("plan");
  const timeFig = document.getElementById("time");
  const slider = document.getElementById("cursor");
  const label = document.getElementById("cursor-label");
  const config = {responsive: true, displaylogo: false};
  const n = D.t.length;

  Plotly.newPlot(plan, F.plan.data, F.plan.layout, config);
  Plotly.newPlot(timeFig, F.time.data, F.time.layout, config);
  const traceIndex = (name) => plan.data.findIndex((d) => d.name === name);
  const feetTrace = traceIndex("feet now");
  const supportTrace = traceIndex("support now");
  const comTrace = traceIndex("CoM now");

  // each node's drawn shape and its status text, found once
  const nodes = D.node_ids.map((id) => {
    const g = document.getElementById(id);
    if (!g) return null;
    const shape = g.querySelector("polygon, ellipse, path");
    const texts = Array.from(g.querySelectorAll("text")).filter((t) => STATUS_WORDS.has(t.textContent));
    return {shape: shape, text: texts.length ? texts[texts.length - 1] : null};
  });

  function hull(points) {  // the support polygon: convex hull of the stance feet (monotone chain)
    const p = points.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
    if (p.length < 3) return p;
    const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    const lower = [], upper = [];
    for (const q of p) {
      while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
      lower.push(q);
    }
    for (let i = p.length - 1; i >= 0; i--) {
      const q = p[i];
      while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
      upper.push(q);
    }
    return lower.slice(0, -1).concat(upper.slice(0, -1));
  }

  let current = -1;
  function setTick(k) {
    k = Math.max(0, Math.min(n - 1, Math.round(k)));
    current = k;
    if (Number(slider.value) !== k) slider.value = String(k);
    const t = D.t[k];
    const path = D.paths[D.node[k]] || "(nothing running)";
    label.textContent = "tick " + k + ", t = " + t.toFixed(2) + " s: " + path;
    // plan view: feet (filled in stance), their support polygon, the CoM
    const fx = D.fx[k], fy = D.fy[k], st = D.stance[k];
    const stance = [];
    for (let i = 0; i < fx.length; i++) if (st[i] === "1") stance.push([fx[i], fy[i]]);
    const poly = hull(stance);
    if (poly.length) poly.push(poly[0]);
    Plotly.restyle(plan, {
      x: [fx, poly.map((q) => q[0]), [D.cx[k]]],
      y: [fy, poly.map((q) => q[1]), [D.cy[k]]],
      text: [D.legs, null, null],
      "marker.color": [Array.from(st).map((c) => (c === "1" ? "#2e9e44" : "#ffffff")), null, null],
    }, [feetTrace, supportTrace, comTrace]);
    // time plots: the cursor line is the first shape
    Plotly.relayout(timeFig, {"shapes[0].x0": t, "shapes[0].x1": t});
    // the tree, coloured as BT.CPP shows statuses
    const row = D.statuses[k];
    nodes.forEach((node, i) => {
      if (!node) return;
      const s = row[i];
      if (node.shape) node.shape.setAttribute("fill", COLOURS[s] || "#ffffff");
      if (node.text) node.text.textContent = NAMES[s] || s;
    });
    document.querySelectorAll("#probes tbody tr").forEach((tr) => {
      const a = Number(tr.dataset.start), b = Number(tr.dataset.end);
      tr.classList.toggle("now", t >= a && t <= b);
    });
  }

  function tickAt(time) {  // the last tick at or before `time`
    let lo = 0, hi = n - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (D.t[mid] <= time) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  slider.max = String(n - 1);
  slider.addEventListener("input", () => setTick(Number(slider.value)));
  timeFig.on("plotly_click", (ev) => { if (ev.points.length) setTick(tickAt(ev.points[0].x)); });
  document.querySelectorAll("#probes tbody tr").forEach((tr) => {
    tr.addEventListener("click", () => setTick(tickAt(Number(tr.dataset.start))));
  });
  let timer = null;
  const play = document.getElementById("play");
  play.addEventListener("click", () => {
    if (timer) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
    play.textContent = "pause";
    timer = setInterval(() => {
      if (current >= n - 1) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
      setTick(current + 5);
    }, 50);
  });
  window.btReport = {setTick: setTick, tick: () => current, ticks: n, data: D};
  setTick(D.start_tick);
  window.btReport.readyMs = performance.now();  // page drawn (bench/bench_report.py)
})();
