// asad serve: the page. Plain JavaScript, no build step, no libraries.
// It draws the world on canvases, and drives the agent one look-up per
// step through the same HTTP API other clients use (docs/serve.md).
"use strict";

const COLORS = {
  free: "#a6cef0", blocked: "#162c70", start: "#2caa48", goal: "#fad41e",
  path: "#28c4b8", agent: "#c81e96", ink: "#222228", obstacle: "#28c4b8",
  arm: "#f0be0a", reach: "#c8cad2", workspace: "#f2f3f6",
};
const STEP_MS = 60;

const state = {
  world: null, byCell: new Map(), cellPx: 1, agent: 0, goal: null, trail: [],
  steps: 0, driving: null, distances: null, status: null, fetchingHeat: false,
  changes: 0, drag: null, dragged: false,
};

const $ = (id) => document.getElementById(id);

async function api(path, init) {
  const r = await fetch(path, init);
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || r.statusText);
  return body;
}

function fmt(x) {
  if (x === null || x === undefined) return "unknown";
  return Number.isInteger(x) ? String(x) : x.toFixed(2);
}

// ---- cells ------------------------------------------------------------

function setupCells() {
  const w = state.world, c = $("cells");
  if (w.kind === "graph") {
    c.width = c.height = 420;
    $("cells-caption").textContent = "States (click one)";
    return;
  }
  const { rows, cols } = w.cells;
  state.cellPx = Math.max(1, Math.floor(480 / Math.max(rows, cols)));
  c.width = cols * state.cellPx;
  c.height = rows * state.cellPx;
  state.byCell.clear();
  w.cells.place.forEach(([r, col], s) => state.byCell.set(r * cols + col, s));
  $("cells-caption").textContent = w.kind === "arm"
    ? `Configuration space: ${w.cells.row_label} down, ${w.cells.col_label} across`
    : `Cells: ${w.cells.col_label} across, ${w.cells.row_label} down`;
}

function graphPos(s) {
  const n = state.world.states, a = (2 * Math.PI * s) / n - Math.PI / 2;
  return [210 + 170 * Math.cos(a), 210 + 170 * Math.sin(a)];
}

function heatColor(d, max) {
  // Near: yellow-white; far: deep blue. Unknown stays plain free colour.
  const t = max > 0 ? Math.min(1, d / max) : 0;
  const a = [255, 247, 188], b = [150, 40, 80];
  const m = a.map((v, i) => Math.round(v + (b[i] - v) * t));
  return `rgb(${m[0]},${m[1]},${m[2]})`;
}

function drawCells() {
  const w = state.world, c = $("cells"), g = c.getContext("2d");
  g.fillStyle = "#fff";
  g.fillRect(0, 0, c.width, c.height);
  if (w.kind === "graph") return drawGraph(g);
  const { rows, cols, free } = w.cells, p = state.cellPx;
  const heat = $("heat").checked && state.distances;
  for (let r = 0; r < rows; r++) {
    for (let col = 0; col < cols; col++) {
      let color = free[r * cols + col] === "1" ? COLORS.free : COLORS.blocked;
      if (heat && color === COLORS.free) {
        const s = state.byCell.get(r * cols + col);
        const d = s === undefined ? null : state.distances.distances[s];
        if (d !== null && d !== undefined) color = heatColor(d, state.distances.max);
      }
      g.fillStyle = color;
      g.fillRect(col * p, r * p, p, p);
    }
  }
  const centre = (s) => { const [r, col] = w.cells.place[s]; return [(col + 0.5) * p, (r + 0.5) * p]; };
  if (state.trail.length > 1) {
    g.strokeStyle = COLORS.path;
    g.lineWidth = Math.max(2, p * 0.45);
    g.lineCap = "round";
    g.beginPath();
    state.trail.forEach((s, i) => {
      const [x, y] = centre(s);
      if (i === 0) { g.moveTo(x, y); return; }
      const [px, py] = centre(state.trail[i - 1]);
      // A step that wraps around a torus is not drawn across the picture.
      if (Math.abs(px - x) > 1.5 * p || Math.abs(py - y) > 1.5 * p) g.moveTo(x, y); else g.lineTo(x, y);
    });
    g.stroke();
  }
  const disc = (s, color, rad) => {
    const [x, y] = centre(s);
    g.beginPath(); g.arc(x, y, rad + 1.5, 0, 2 * Math.PI); g.fillStyle = COLORS.ink; g.fill();
    g.beginPath(); g.arc(x, y, rad, 0, 2 * Math.PI); g.fillStyle = color; g.fill();
  };
  const rad = Math.max(4, p * 0.42);
  if (state.goal !== null) disc(state.goal, COLORS.goal, rad);
  disc(state.agent, COLORS.agent, rad);
}

function drawGraph(g) {
  const w = state.world;
  g.strokeStyle = "#999"; g.lineWidth = 1;
  for (const [a, b] of w.edges) {
    const [x0, y0] = graphPos(a), [x1, y1] = graphPos(b);
    g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
  }
  g.strokeStyle = COLORS.path; g.lineWidth = 4;
  for (let i = 1; i < state.trail.length; i++) {
    const [x0, y0] = graphPos(state.trail[i - 1]), [x1, y1] = graphPos(state.trail[i]);
    g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke();
  }
  for (let s = 0; s < w.states; s++) {
    const [x, y] = graphPos(s);
    g.beginPath(); g.arc(x, y, 14, 0, 2 * Math.PI);
    g.fillStyle = s === state.agent ? COLORS.agent : s === state.goal ? COLORS.goal : COLORS.free;
    g.fill(); g.strokeStyle = COLORS.ink; g.lineWidth = 1; g.stroke();
    g.fillStyle = COLORS.ink; g.font = "12px sans-serif"; g.textAlign = "center"; g.textBaseline = "middle";
    g.fillText(w.labels[s], x, y);
  }
}

// Where a state's cell is on the cells canvas, in CSS pixels from its
// top-left corner (the browser test clicks there).
function cellCenter(label) {
  const w = state.world, s = w.labels.indexOf(label);
  if (s < 0) throw new Error(`no state ${label}`);
  if (w.kind === "graph") { const [x, y] = graphPos(s); return { x, y }; }
  const [r, col] = w.cells.place[s], c = $("cells"), k = c.clientWidth / c.width;
  return { x: (col + 0.5) * state.cellPx * k, y: (r + 0.5) * state.cellPx * k };
}

function cellsClick(ev) {
  const w = state.world, c = $("cells"), rect = c.getBoundingClientRect();
  const x = ((ev.clientX - rect.left) * c.width) / rect.width;
  const y = ((ev.clientY - rect.top) * c.height) / rect.height;
  if (w.kind === "graph") {
    let best = null, bd = Infinity;
    for (let s = 0; s < w.states; s++) {
      const [px, py] = graphPos(s), d = Math.hypot(px - x, py - y);
      if (d < bd) { bd = d; best = s; }
    }
    if (best !== null && bd < 30) drive(best);
    return;
  }
  const col = Math.floor(x / state.cellPx), r = Math.floor(y / state.cellPx);
  if (w.changeable && w.kind === "grid" && (ev.shiftKey || $("edit").checked)) { toggleCell(col, r); return; }
  const s = state.byCell.get(r * w.cells.cols + col);
  if (s === undefined || w.cells.free[r * w.cells.cols + col] !== "1") {
    $("status").textContent = "that cell is prohibited: click a free one"; return;
  }
  drive(s);
}

// ---- changing the world -------------------------------------------------

async function change(body) {
  try {
    const r = await api("/api/change", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    $("status").textContent = `changed: ${r.what}`;
    await reloadWorld();
  } catch (e) { $("status").textContent = `cannot change that: ${e.message}`; }
}

// A grid cell: blocked if free, freed if blocked (labels are x,y).
function toggleCell(x, y) {
  const c = state.world.cells;
  if (x < 0 || y < 0 || x >= c.cols || y >= c.rows) return;
  const label = `${x},${y}`;
  return change(c.free[y * c.cols + x] === "1" ? { block: [label] } : { free: [label] });
}

// The world after a change: ids stay, new states come after the old ones.
async function reloadWorld() {
  const w = await api("/api/world");
  state.world = w;
  if (w.kind !== "graph") {
    setupCells();
    const here = (s) => { const [r, col] = w.cells.place[s]; return w.cells.free[r * w.cells.cols + col] === "1"; };
    if (!here(state.agent)) state.agent = w.labels.indexOf(w.start);
  }
  state.distances = null;
  redraw();
  refreshHeat();
}

function wsPoint(ev) {
  const c = $("workspace"), rect = c.getBoundingClientRect();
  const px = ((ev.clientX - rect.left) * c.width) / rect.width;
  const py = ((ev.clientY - rect.top) * c.height) / rect.height;
  return wsTransform().from(px, py);
}

function insidePolygon([x, y], ps) {
  let inside = false;
  for (let i = 0, j = ps.length - 1; i < ps.length; j = i++) {
    const [xi, yi] = ps[i], [xj, yj] = ps[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

// The obstacle under workspace point p, by index (or -1).
function obstacleAt(p) {
  const obs = state.world.arm.obstacles;
  for (let k = obs.length - 1; k >= 0; k--) {
    const o = obs[k];
    if (o.circle ? Math.hypot(p[0] - o.circle[0], p[1] - o.circle[1]) <= o.circle[2] : insidePolygon(p, o.polygon)) return k;
  }
  return -1;
}

function dragStart(ev) {
  if (!state.world.changeable) return;
  const p = wsPoint(ev), k = obstacleAt(p);
  if (k < 0) return;
  state.drag = { k, from: p, by: [0, 0] };
  ev.preventDefault();
}

function dragMove(ev) {
  if (!state.drag) return;
  const p = wsPoint(ev);
  state.drag.by = [p[0] - state.drag.from[0], p[1] - state.drag.from[1]];
  drawWorkspace();
}

function dragEnd(ev) {
  const d = state.drag;
  if (!d) return;
  state.drag = null;
  const t = wsTransform();
  if (Math.hypot(...d.by) * t.scale < 3) { drawWorkspace(); return; }
  state.dragged = true;
  change({ move_obstacle: d.k + 1, by: d.by });
}

// ---- the arm's workspace ------------------------------------------------

function wsTransform() {
  const [x0, y0, x1, y1] = state.world.arm.workspace, c = $("workspace");
  const scale = Math.min(c.width / (x1 - x0), c.height / (y1 - y0));
  return {
    scale,
    to: ([x, y]) => [(x - x0) * scale, (y1 - y) * scale],
    from: (px, py) => [x0 + px / scale, y1 - py / scale],
  };
}

function drawArmAt(g, t, s, color, alpha, width) {
  const a = state.world.arm, [ex, ey, tx, ty] = a.poses[s];
  const pts = [a.base, [ex, ey], [tx, ty]].map(t.to);
  g.globalAlpha = alpha; g.lineCap = "round";
  if (alpha === 1) {
    g.strokeStyle = COLORS.ink; g.lineWidth = width + 3;
    g.beginPath(); g.moveTo(...pts[0]); g.lineTo(...pts[1]); g.lineTo(...pts[2]); g.stroke();
  }
  g.strokeStyle = color; g.lineWidth = width;
  g.beginPath(); g.moveTo(...pts[0]); g.lineTo(...pts[1]); g.lineTo(...pts[2]); g.stroke();
  g.globalAlpha = 1;
}

function drawWorkspace() {
  const a = state.world.arm, c = $("workspace"), g = c.getContext("2d"), t = wsTransform();
  g.fillStyle = COLORS.workspace; g.fillRect(0, 0, c.width, c.height);
  const [bx, by] = t.to(a.base);
  g.strokeStyle = COLORS.reach; g.lineWidth = 1.5;
  g.beginPath(); g.arc(bx, by, (a.links[0] + a.links[1]) * t.scale, 0, 2 * Math.PI); g.stroke();
  g.fillStyle = COLORS.obstacle;
  a.obstacles.forEach((o, k) => {
    const by = state.drag && state.drag.k === k ? state.drag.by : [0, 0];
    const to = ([x, y]) => t.to([x + by[0], y + by[1]]);
    g.globalAlpha = by[0] || by[1] ? 0.6 : 1;
    g.beginPath();
    if (o.circle) { const [x, y] = to(o.circle); g.arc(x, y, o.circle[2] * t.scale, 0, 2 * Math.PI); }
    else o.polygon.forEach((p, i) => (i ? g.lineTo(...to(p)) : g.moveTo(...to(p))));
    g.fill();
    g.globalAlpha = 1;
  });
  const lw = Math.max(3, c.width / 90);
  if (state.goal !== null) drawArmAt(g, t, state.goal, COLORS.goal, 0.45, lw);
  if (state.trail.length > 1) {
    g.strokeStyle = "#6e6e7d"; g.lineWidth = 1.5; g.beginPath();
    state.trail.forEach((s, i) => { const p = t.to(a.poses[s].slice(2)); i ? g.lineTo(...p) : g.moveTo(...p); });
    g.stroke();
  }
  drawArmAt(g, t, state.agent, COLORS.arm, 1, lw);
  g.fillStyle = COLORS.ink; g.beginPath(); g.arc(bx, by, lw * 0.8, 0, 2 * Math.PI); g.fill();
}

async function workspaceClick(ev) {
  if (state.dragged) { state.dragged = false; return; }
  const c = $("workspace"), rect = c.getBoundingClientRect();
  const px = ((ev.clientX - rect.left) * c.width) / rect.width;
  const py = ((ev.clientY - rect.top) * c.height) / rect.height;
  const [x, y] = wsTransform().from(px, py);
  try {
    const from = encodeURIComponent(state.world.labels[state.agent]);
    const pick = await api(`/api/pick?x=${x}&y=${y}&from=${from}`);
    drive(pick.state_id);
  } catch (e) { $("status").textContent = `cannot reach there: ${e.message}`; }
}

// ---- driving -----------------------------------------------------------

function redraw() {
  drawCells();
  if (state.world.kind === "arm") drawWorkspace();
  $("position").textContent = state.world.labels[state.agent];
  $("goal").textContent = state.goal === null ? "–" : state.world.labels[state.goal];
  $("steps").textContent = String(state.steps);
}

async function drive(goal) {
  const token = {};
  state.driving = token;
  state.goal = goal;
  state.steps = 0;
  state.trail = [state.agent];
  const labels = state.world.labels;
  $("learned").textContent = "…"; $("true").textContent = "…";
  redraw();
  if (goal === state.agent) {
    // Already there: no step to take (the table's diagonal is the shortest
    // cycle, not this trip).
    $("learned").textContent = "0"; $("true").textContent = "0";
    $("status").textContent = "arrived";
    return;
  }
  $("status").textContent = "driving";
  try {
    const route = await api(`/api/route?from=${encodeURIComponent(labels[state.agent])}&goal=${encodeURIComponent(labels[goal])}`);
    $("learned").textContent = fmt(route.learned_distance);
    $("true").textContent = fmt(route.true_distance);
    // In a world that changes, a missing path or a bump is waited out: the
    // learner notices the change and repairs the table, and the next
    // look-up re-plans (at most 60 s of waiting).
    let waited = 0;
    while (state.driving === token && state.agent !== goal) {
      const names = state.world.labels;
      const next = await api(`/api/next?from=${encodeURIComponent(names[state.agent])}&goal=${encodeURIComponent(names[goal])}`);
      if (state.driving !== token) return;
      const bumped = next.action !== null && next.to_id === state.agent;
      if (state.world.changeable && (next.action === null || bumped) && waited < 60000) {
        $("status").textContent = next.action === null ? "re-planning: the table knows no path yet" : "bumped: the world changed here; re-planning";
        waited += 250;
        await new Promise((r) => setTimeout(r, 250));
        if (next.action === null) continue;
      } else if (next.action === null) { $("status").textContent = `stuck: ${next.reason || "no action"}`; return; }
      else $("status").textContent = "driving";
      state.agent = next.to_id;
      state.steps += 1;
      state.trail.push(state.agent);
      redraw();
      await new Promise((r) => setTimeout(r, STEP_MS));
    }
    if (state.driving === token) { $("status").textContent = "arrived"; refreshHeat(); }
  } catch (e) {
    if (state.driving === token) $("status").textContent = `error: ${e.message}`;
  }
}

// ---- learning progress -------------------------------------------------

async function refreshHeat() {
  if (!$("heat").checked || state.fetchingHeat || state.world.kind === "graph") return;
  state.fetchingHeat = true;
  try {
    state.distances = await api(`/api/distances?from=${encodeURIComponent(state.world.labels[state.agent])}`);
    if (!state.driving || $("status").textContent !== "driving") drawCells();
  } catch (e) { /* the next event tries again */ }
  state.fetchingHeat = false;
}

function drawCurve(curve) {
  const c = $("curve"), g = c.getContext("2d");
  g.fillStyle = "#fff"; g.fillRect(0, 0, c.width, c.height);
  g.fillStyle = "#555"; g.font = "10px sans-serif";
  g.fillText("fraction of pairs known", 4, 11);
  if (!curve.length) return;
  const maxX = Math.max(1, curve[curve.length - 1][0]);
  g.strokeStyle = COLORS.path; g.lineWidth = 2; g.beginPath();
  curve.forEach(([x, y], i) => {
    const px = 4 + (x / maxX) * (c.width - 8), py = c.height - 4 - y * (c.height - 18);
    i ? g.lineTo(px, py) : g.moveTo(px, py);
  });
  g.stroke();
}

function showStatus(s) {
  state.status = s;
  $("phase").textContent = s.phase;
  $("steps-learned").textContent = s.steps.toLocaleString("en");
  const f = s.fraction_known;
  $("fraction").textContent = f === null ? "–" : `${(100 * f).toFixed(1)}%`;
  $("fraction").dataset.fraction = f === null ? "" : String(f);
  $("exact").textContent = s.fraction_exact === null ? "–" : `${(100 * s.fraction_exact).toFixed(1)}%`;
  $("bar").style.width = `${Math.round(300 * (f || 0))}px`;
  drawCurve(s.curve);
  if (s.live) {
    $("live-row").hidden = false;
    $("changes").textContent = String(s.live.changes);
    $("detections").textContent = String(s.live.detections_total);
    $("detections").dataset.detections = String(s.live.detections_total);
    $("raised").textContent = s.live.detections.raised.toLocaleString("en");
    // Another client changed the world: draw it as it is.
    if (s.live.changes !== state.changes) { state.changes = s.live.changes; reloadWorld(); }
  }
  refreshHeat();
}

async function main() {
  const w = await api("/api/world");
  state.world = w;
  state.agent = w.labels.indexOf(w.start);
  document.title = `asad serve: ${w.name}`;
  $("title").textContent = `${w.name}: ${w.states.toLocaleString("en")} states, ${w.mode === "learning" ? "learning in the background" : "a learned table"}`;
  if (w.kind === "arm") {
    $("workspace-fig").hidden = false;
    $("workspace").addEventListener("click", workspaceClick);
    $("workspace").addEventListener("mousedown", dragStart);
    window.addEventListener("mousemove", dragMove);
    window.addEventListener("mouseup", dragEnd);
  }
  if (w.changeable && w.kind !== "graph") {
    $("edit-row").hidden = false;
    $("edit-help").textContent = w.kind === "grid"
      ? "change the world: a click blocks or frees a cell (or shift-click)"
      : "change the world: drag an obstacle in the workspace";
    if (w.kind === "arm") $("edit").hidden = true;
  }
  if (w.mode === "table") $("learning-title").textContent = "The table";
  setupCells();
  $("cells").addEventListener("click", cellsClick);
  $("heat").addEventListener("change", () => { if ($("heat").checked) refreshHeat(); else drawCells(); });
  redraw();
  showStatus(await api("/api/status"));
  const es = new EventSource("/api/events");
  es.addEventListener("progress", (ev) => showStatus(JSON.parse(ev.data)));
  $("status").textContent = "ready";
}

window.asad = { cellCenter, state, drive, toggleCell };
main().catch((e) => { $("status").textContent = `error: ${e.message}`; });
