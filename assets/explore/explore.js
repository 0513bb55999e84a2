// flapscape explore: the page. Plain JS, no libraries, nothing fetched but
// this server's /api/*. With window.FLAPSCAPE_DATA set (a static page) the
// same interface is answered from the inlined arrays and nothing is fetched.
(function () {
  "use strict";

  const INLINE = window.FLAPSCAPE_DATA;
  const $ = (id) => document.getElementById(id);

  // Everything a test (or a curious user) may want to read back.
  const state = {
    mode: INLINE ? "static" : "server",
    ready: false, drawn: false, draws: 0,
    field: null, x: null, y: null, at: {},
    slice: null, geometry: null,
    hover: null, cursor: null,
    sim: null, simulating: false, plots: {},
    // Colour limits typed by the user (null: automatic), the overlay of a
    // refined store's simulated points, what the URL asked for but could not get.
    clim: { min: null, max: null }, samples: true, notices: [],
    errors: [],
  };

  // ---------- units and numbers ----------
  // Data carry UDUNITS units; the server sends each with its readable
  // spelling (`unit_text`, from the one Rust function), learnt here.
  const UNIT_TEXT = { "": "", "1": "" };
  function learnUnits(sw) {
    const learn = (o) => { if (o && typeof o.units === "string" && typeof o.unit_text === "string") UNIT_TEXT[o.units] = o.unit_text; };
    for (const g of sw.groups || []) for (const d of g.dims || []) learn(d);
    for (const f of sw.fields || []) learn(f);
  }
  function prettyUnit(u) {
    u = u || "";
    return u in UNIT_TEXT ? UNIT_TEXT[u] : u;
  }
  function withUnit(name, u) { const p = prettyUnit(u); return p ? `${name} [${p}]` : name; }
  function fmt(x, digits) {
    if (x === null || x === undefined || typeof x !== "number" || !isFinite(x)) return "—";
    if (typeof digits !== "number") digits = 4;
    if (x === 0) return "0";
    const a = Math.abs(x);
    if (a >= 1e5 || a < 1e-3) return x.toExponential(digits - 1);
    return String(Number(x.toPrecision(digits)));
  }
  function esc(s) {
    return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
  }
  const DEG = 180 / Math.PI;

  // ---------- data sources ----------
  async function getJson(url) {
    const r = await fetch(url);
    const body = await r.json();
    if (!r.ok) throw new Error(body && body.error ? body.error : `HTTP ${r.status}`);
    return body;
  }
  function query(obj) {
    return Object.entries(obj).map(([k, v]) => encodeURIComponent(k) + "=" + encodeURIComponent(String(v))).join("&");
  }
  const serverApi = {
    sweep: () => getJson("/api/sweep"),
    field: (name, x, y, at) => {
      const q = { name };
      if (x) q.x = x;
      if (y) q.y = y;
      const a = Object.entries(at).map(([k, v]) => `${k}=${v}`).join(",");
      if (a) q.at = a;
      return getJson("/api/field?" + query(q));
    },
    cell: (group, index) => getJson("/api/cell?" + query({ group, index: index.join(",") })),
    simulate: (params) => getJson("/api/simulate?" + query(params)),
  };

  // The static page answers the same questions from the inlined arrays.
  function inlineApi(D) {
    const sweep = D.sweep;
    const groupOf = (name) => sweep.groups.find((g) => g.name === name);
    function percentile95(a) {
      if (!a.length) return null;
      a.sort((p, q) => p - q);
      const lim = a[Math.round((a.length - 1) * 0.95)];
      return lim > 0 ? lim : a[a.length - 1];
    }
    function nearest(dim, text) {
      if (dim.kind === "label") return Math.max(0, dim.values.indexOf(text));
      const x = Number(text);
      let best = 0;
      dim.values.forEach((v, j) => { if (Math.abs(v - x) < Math.abs(dim.values[best] - x)) best = j; });
      return best;
    }
    return {
      sweep: async () => sweep,
      field: async (name, x, y, at) => {
        const f = sweep.fields.find((q) => q.name === name);
        if (!f) throw new Error(`no field ${name}`);
        const g = groupOf(f.group), data = D.groups[f.group];
        const dims = g.dims, shape = dims.map((d) => d.values.length);
        const xi = dims.findIndex((d) => d.name === x), yi = dims.findIndex((d) => d.name === y);
        const fixed = dims.map((d, k) => (d.name in at ? nearest(d, at[d.name]) : Math.floor(shape[k] / 2)));
        const nx = xi >= 0 ? shape[xi] : 1, ny = yi >= 0 ? shape[yi] : 1;
        const vals = f.status ? null : data.vars[f.var];
        const sim = data.simulated || null;
        const values = [], status = [], absOk = [], simulated = sim ? [] : null;
        let lo = Infinity, hi = -Infinity;
        const idx = fixed.slice();
        for (let j = 0; j < ny; j++) {
          const row = [], srow = [], mrow = [];
          for (let i = 0; i < nx; i++) {
            if (xi >= 0) idx[xi] = i;
            if (yi >= 0) idx[yi] = j;
            let flat = 0;
            for (let k = 0; k < shape.length; k++) flat = flat * shape[k] + idx[k];
            const s = data.status[flat];
            const z = vals ? vals[flat] : s;
            if ((f.status || drawn(s)) && z !== null && isFinite(z)) {
              lo = Math.min(lo, z); hi = Math.max(hi, z); absOk.push(Math.abs(z));
            }
            row.push(z); srow.push(s); if (sim) mrow.push(sim[flat] === 1);
          }
          values.push(row); status.push(srow); if (sim) simulated.push(mrow);
        }
        const atOut = {};
        dims.forEach((d, k) => { if (k !== xi && k !== yi) atOut[d.name] = { index: fixed[k], value: d.values[fixed[k]] }; });
        return {
          name, group: f.group, var: f.var, units: f.units, long_name: f.long_name,
          signed: f.signed, zero_contour: f.zero_contour,
          x: xi >= 0 ? dims[xi] : null, y: yi >= 0 ? dims[yi] : null, at: atOut,
          values, status, simulated, range: lo <= hi ? { min: lo, max: hi } : null, limit: percentile95(absOk),
        };
      },
      cell: async (group, index) => {
        const g = groupOf(group), data = D.groups[group];
        const shape = g.dims.map((d) => d.values.length);
        let flat = 0;
        for (let k = 0; k < shape.length; k++) flat = flat * shape[k] + index[k];
        const params = {}, values = {}, units = {}, dimUnits = {};
        g.dims.forEach((d, k) => { params[d.name] = d.values[index[k]]; dimUnits[d.name] = d.units; });
        for (const f of g.fields) if (!f.status) { values[f.var] = data.vars[f.var][flat]; units[f.var] = f.units; }
        const code = data.status[flat];
        const names = { 0: "ok", 1: "not_periodic", 2: "diverged", 4: "symmetry_broken", 5: "inferred", 255: "not_run" };
        return { group, index, params, values, units, dim_units: dimUnits, status: names[code] || "unknown", status_code: code, simulate: null, command: null };
      },
      simulate: async () => { throw new Error("this static page cannot simulate: run flapscape explore DIR"); },
    };
  }
  const api = INLINE ? inlineApi(INLINE) : serverApi;

  // ---------- colour maps ----------
  const RDBU = [[33, 102, 172], [67, 147, 195], [146, 197, 222], [209, 229, 240], [247, 247, 247],
    [253, 219, 199], [244, 165, 130], [214, 96, 77], [178, 24, 43]];
  const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
    [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
  const MASKED = [165, 165, 165];
  const STATUS_COLOURS = { 0: [120, 190, 120], 1: [240, 170, 60], 2: [200, 40, 40], 5: [170, 215, 170], 255: [210, 210, 210] };
  // Status 5 (inferred: a refined sweep's interpolated cell) is drawn like ok.
  const drawn = (st) => st === 0 || st === 5;
  function interp(stops, t) {
    if (!isFinite(t)) t = 0.5;
    t = Math.min(1, Math.max(0, t));
    const x = t * (stops.length - 1), i = Math.min(Math.floor(x), stops.length - 2), f = x - i;
    return stops[i].map((a, c) => Math.round(a + f * (stops[i + 1][c] - a)));
  }
  // The automatic limits: ±(95th percentile of |z|) for a signed field,
  // the ok cells' range otherwise.
  function autoLimits(slice) {
    if (slice.signed) {
      let lim = slice.limit || 1;
      if (slice.var === "authority_ratio") lim = Math.min(lim, 1.2);
      if (!(lim > 0)) lim = 1;
      return { lo: -lim, hi: lim };
    }
    let lo = slice.range ? slice.range.min : 0, hi = slice.range ? slice.range.max : 1;
    if (!(hi > lo)) { lo -= 0.5; hi += 0.5; }
    return { lo, hi };
  }
  // The limits drawn: the user's where given (and min < max), else automatic.
  function colourLimits(slice) {
    const auto = autoLimits(slice);
    const lo = state.clim.min !== null ? state.clim.min : auto.lo;
    const hi = state.clim.max !== null ? state.clim.max : auto.hi;
    return hi > lo ? { lo, hi, auto: state.clim.min === null && state.clim.max === null } : { ...auto, auto: true };
  }
  function colourMap(slice) {
    const isStatus = slice.var === "status";
    if (isStatus) return { kind: "status", colour: (z) => STATUS_COLOURS[z] || MASKED };
    const { lo, hi, auto } = colourLimits(slice);
    if (slice.signed) {
      // White at zero when the limits straddle it (each side its own slope).
      const t = lo < 0 && hi > 0 ? (z) => (z < 0 ? 0.5 * (1 - z / lo) : 0.5 * (1 + z / hi)) : (z) => (z - lo) / (hi - lo);
      return { kind: "diverging", lo, hi, auto, colour: (z) => interp(RDBU, t(z)) };
    }
    return { kind: "sequential", lo, hi, auto, colour: (z) => interp(VIRIDIS, (z - lo) / (hi - lo)) };
  }

  // ---------- axes: value → position ----------
  // Cell edges lie halfway between neighbouring values (in log space for a
  // log-spaced axis); a label axis is evenly spaced by index.
  function makeScale(dim, n) {
    if (!dim) return { n: 1, log: false, label: false, edges: [0, 1], t: (v) => v, dim: null };
    const label = dim.kind === "label";
    const vals = dim.values;
    const log = !label && dim.spacing === "logspace" && vals.every((v) => v > 0);
    const T = log ? Math.log10 : (v) => v;
    const pos = label ? vals.map((_, i) => i) : vals.map(T);
    const edges = [];
    if (n === 1) { edges.push(pos[0] - 0.5, pos[0] + 0.5); }
    else {
      const dir = pos[n - 1] >= pos[0] ? 1 : -1;
      edges.push(pos[0] - (pos[1] - pos[0]) / 2);
      for (let i = 0; i < n - 1; i++) edges.push((pos[i] + pos[i + 1]) / 2);
      edges.push(pos[n - 1] + (pos[n - 1] - pos[n - 2]) / 2);
      void dir;
    }
    return { n, log, label, edges, t: label ? (v) => v : T, pos, dim };
  }
  function niceTicks(lo, hi, count) {
    if (!(hi > lo)) return [lo];
    const step0 = (hi - lo) / count, mag = Math.pow(10, Math.floor(Math.log10(step0)));
    const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= step0) || 10 * mag;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return out;
  }
  function logTicks(lo, hi) {
    const pick = (ms) => {
      const out = [];
      for (let e = Math.floor(Math.log10(lo)); e <= Math.ceil(Math.log10(hi)); e++) {
        for (const m of ms) { const v = m * Math.pow(10, e); if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) out.push(v); }
      }
      return out;
    };
    const coarse = pick([1, 2, 5]);
    return coarse.length >= 4 ? coarse : pick([1, 2, 3, 4, 5, 6, 8]);
  }

  // ---------- the heatmap ----------
  const canvas = $("map");
  const CSS_W = 720, CSS_H = 540;
  const M = { left: 78, right: 118, top: 34, bottom: 58 };
  function setupCanvas() {
    const dpr = window.devicePixelRatio || 1;
    canvas.style.width = CSS_W + "px"; canvas.style.height = CSS_H + "px";
    canvas.width = Math.round(CSS_W * dpr); canvas.height = Math.round(CSS_H * dpr);
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return ctx;
  }
  const ctx = setupCanvas();

  function geometry(slice) {
    const nx = slice.values[0] ? slice.values[0].length : 0, ny = slice.values.length;
    const sx = makeScale(slice.x, nx), sy = makeScale(slice.y, ny);
    const W = CSS_W - M.left - M.right, H = CSS_H - M.top - M.bottom;
    const x0 = Math.min(sx.edges[0], sx.edges[nx]), x1 = Math.max(sx.edges[0], sx.edges[nx]);
    const y0 = Math.min(sy.edges[0], sy.edges[ny]), y1 = Math.max(sy.edges[0], sy.edges[ny]);
    const px = (u) => M.left + (u - x0) / (x1 - x0) * W;
    const py = (u) => M.top + H - (u - y0) / (y1 - y0) * H;
    return { nx, ny, sx, sy, W, H, px, py,
      cellRect: (i, j) => {
        const a = px(sx.edges[i]), b = px(sx.edges[i + 1]), c = py(sy.edges[j]), d = py(sy.edges[j + 1]);
        return { x: Math.min(a, b), y: Math.min(c, d), w: Math.abs(b - a), h: Math.abs(d - c) };
      },
      centre: (i, j) => ({ x: px(nx > 1 || !slice.x ? (sx.edges[i] + sx.edges[i + 1]) / 2 : sx.edges[0] + 0.5), y: py((sy.edges[j] + sy.edges[j + 1]) / 2) }),
    };
  }

  // The cell under pixel (mx, my): binary search over the pixel edges of
  // each axis (monotonic, either direction), so large maps hover quickly.
  function edgeIndex(pix, m) {
    const n = pix.length - 1, up = pix[n] >= pix[0];
    const lo = Math.min(pix[0], pix[n]), hi = Math.max(pix[0], pix[n]);
    if (!(m >= lo && m < hi)) return -1;
    let a = 0, b = n; // invariant: m between pix[a] and pix[b]
    while (b - a > 1) {
      const c = (a + b) >> 1;
      if ((m >= pix[c]) === up) a = c; else b = c;
    }
    return a;
  }
  function cellAt(g, mx, my) {
    const xs = g.sx.edges.map(g.px), ys = g.sy.edges.map(g.py);
    const i = edgeIndex(xs, mx), j = edgeIndex(ys, my);
    return i < 0 || j < 0 ? null : { i, j };
  }

  function drawMap() {
    const s = state.slice;
    ctx.clearRect(0, 0, CSS_W, CSS_H);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, CSS_W, CSS_H);
    if (!s) return;
    const g = geometry(s);
    state.geometry = g;
    const cmap = colourMap(s);
    let drawnCells = 0, maskedCells = 0;
    for (let j = 0; j < g.ny; j++) {
      for (let i = 0; i < g.nx; i++) {
        const z = s.values[j][i], st = s.status[j][i];
        const bad = cmap.kind !== "status" && (!drawn(st) || z === null || !isFinite(z));
        const c = bad ? MASKED : cmap.colour(z);
        const r = g.cellRect(i, j);
        ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
        ctx.fillRect(r.x, r.y, r.w + 0.6, r.h + 0.6);
        drawnCells++; if (bad) maskedCells++;
      }
    }
    let contour = 0;
    if (s.zero_contour) contour = drawZeroContour(s, g);
    const samples = state.samples && s.simulated ? drawSamples(s, g) : 0;
    drawAxes(s, g);
    drawColourBar(s, cmap);
    const at = Object.entries(s.at).filter(([k]) => dimLen(k) > 1).map(([k, v]) => `${k} = ${fmtCoord(v.value)}`);
    ctx.fillStyle = "#111"; ctx.font = "bold 14px DejaVu Sans, sans-serif"; ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
    ctx.fillText(`${s.name}${at.length ? "  at " + at.join(", ") : ""}`, M.left, 20);
    if (state.cursor) drawCursor(g, state.cursor);
    state.drawn = true; state.draws++;
    state.drawnSummary = { cells: drawnCells, masked: maskedCells, contourSegments: contour, colourMap: cmap.kind, lo: cmap.lo, hi: cmap.hi, autoLimits: !!cmap.auto, samples, logX: g.sx.log, logY: g.sy.log };
    showLimits(s, cmap);
  }
  // A refined store's simulated cells: a dot at each centre (issue 19).
  function drawSamples(s, g) {
    let n = 0;
    const r0 = g.cellRect(0, 0), rad = Math.max(1, Math.min(3, Math.min(r0.w, r0.h) / 4));
    ctx.fillStyle = "rgba(17,17,17,0.9)";
    for (let j = 0; j < g.ny; j++) {
      for (let i = 0; i < g.nx; i++) {
        if (!s.simulated[j][i]) continue;
        const p = g.centre(i, j);
        ctx.beginPath(); ctx.arc(p.x, p.y, rad, 0, 2 * Math.PI); ctx.fill();
        n++;
      }
    }
    return n;
  }
  // The colour-limit inputs show the automatic limits as placeholders.
  function showLimits(s, cmap) {
    const box = $("climBox");
    box.hidden = cmap.kind === "status";
    if (box.hidden) return;
    const auto = autoLimits(s);
    $("cmin").placeholder = fmt(auto.lo, 4); $("cmax").placeholder = fmt(auto.hi, 4);
  }
  function fmtCoord(v) { return typeof v === "number" ? fmt(v, 4) : String(v); }
  function dimLen(name) {
    const g = currentGroup();
    const d = g && g.dims.find((q) => q.name === name);
    return d ? d.values.length : 0;
  }

  // Marching squares through the centres of ok cells.
  function drawZeroContour(s, g) {
    const ok = (i, j) => drawn(s.status[j][i]) && s.values[j][i] !== null && isFinite(s.values[j][i]);
    const segs = [];
    for (let j = 0; j + 1 < g.ny; j++) {
      for (let i = 0; i + 1 < g.nx; i++) {
        if (!(ok(i, j) && ok(i + 1, j) && ok(i, j + 1) && ok(i + 1, j + 1))) continue;
        const corners = [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]];
        const v = corners.map(([a, b]) => s.values[b][a]);
        const pts = [];
        for (let e = 0; e < 4; e++) {
          const a = e, b = (e + 1) % 4;
          if ((v[a] < 0) !== (v[b] < 0)) {
            const t = v[a] / (v[a] - v[b]);
            const pa = g.centre(...corners[a]), pb = g.centre(...corners[b]);
            pts.push({ x: pa.x + t * (pb.x - pa.x), y: pa.y + t * (pb.y - pa.y) });
          }
        }
        if (pts.length === 2) segs.push([pts[0], pts[1]]);
        else if (pts.length === 4) {
          const mid = (v[0] + v[1] + v[2] + v[3]) / 4;
          if ((mid < 0) === (v[0] < 0)) { segs.push([pts[0], pts[1]], [pts[2], pts[3]]); }
          else { segs.push([pts[0], pts[3]], [pts[1], pts[2]]); }
        }
      }
    }
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.beginPath();
    for (const [p, q] of segs) { ctx.moveTo(p.x, p.y); ctx.lineTo(q.x, q.y); }
    ctx.stroke();
    return segs.length;
  }

  function ticksFor(scale) {
    if (!scale.dim) return [];
    if (scale.label) return scale.dim.values.map((v, i) => ({ u: i, text: String(v) }));
    const vals = scale.dim.values;
    const lo = Math.min(...vals), hi = Math.max(...vals);
    if (vals.length === 1) return [{ u: scale.t(vals[0]), text: fmt(vals[0], 4) }];
    if (scale.log) {
      let t = logTicks(lo, hi);
      if (t.length < 2) t = [lo, hi];
      return t.map((v) => ({ u: Math.log10(v), text: fmt(v, 3) }));
    }
    return niceTicks(lo, hi, 6).map((v) => ({ u: v, text: fmt(v, 4) }));
  }
  function axisLabel(dim) {
    if (!dim) return "";
    const base = dim.long_name && dim.long_name !== dim.name ? `${dim.name} (${dim.long_name})` : dim.name;
    return withUnit(base, dim.units) + (dim.spacing === "logspace" ? ", log scale" : "");
  }
  function drawAxes(s, g) {
    const bottom = M.top + g.H;
    ctx.strokeStyle = "#333"; ctx.lineWidth = 1;
    ctx.strokeRect(M.left, M.top, g.W, g.H);
    ctx.fillStyle = "#222"; ctx.font = "12px DejaVu Sans, sans-serif";
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    for (const t of ticksFor(g.sx)) {
      const x = g.px(t.u);
      if (x < M.left - 0.5 || x > M.left + g.W + 0.5) continue;
      ctx.beginPath(); ctx.moveTo(x, bottom); ctx.lineTo(x, bottom + 5); ctx.stroke();
      ctx.fillText(t.text, x, bottom + 7);
    }
    ctx.fillText(axisLabel(s.x), M.left + g.W / 2, bottom + 26);
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    for (const t of ticksFor(g.sy)) {
      const y = g.py(t.u);
      if (y < M.top - 0.5 || y > bottom + 0.5) continue;
      ctx.beginPath(); ctx.moveTo(M.left - 5, y); ctx.lineTo(M.left, y); ctx.stroke();
      ctx.fillText(t.text, M.left - 7, y);
    }
    ctx.save(); ctx.translate(16, M.top + g.H / 2); ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText(axisLabel(s.y), 0, 0); ctx.restore();
  }
  function drawColourBar(s, cmap) {
    const x = CSS_W - M.right + 22, w = 16, top = M.top, h = CSS_H - M.top - M.bottom;
    ctx.font = "12px DejaVu Sans, sans-serif"; ctx.fillStyle = "#222";
    if (cmap.kind === "status") {
      const entries = [[0, "ok"], [1, "not periodic"], [2, "diverged"], [255, "not run"]];
      // A refined store's reduction: interpolated cells (issue 19).
      if (s.status.some((row) => row.includes(5))) entries.splice(3, 0, [5, "inferred"]);
      entries.forEach(([code, name], k) => {
        const c = STATUS_COLOURS[code];
        ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`; ctx.fillRect(x, top + k * 22, w, 16);
        ctx.fillStyle = "#222"; ctx.textAlign = "left"; ctx.textBaseline = "middle"; ctx.fillText(name, x + w + 5, top + k * 22 + 8);
      });
      return;
    }
    for (let k = 0; k < h; k++) {
      const z = cmap.hi - (cmap.hi - cmap.lo) * (k / (h - 1));
      const c = cmap.colour(z);
      ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`; ctx.fillRect(x, top + k, w, 1.5);
    }
    ctx.strokeStyle = "#333"; ctx.strokeRect(x, top, w, h);
    ctx.fillStyle = "#222"; ctx.textAlign = "left"; ctx.textBaseline = "middle";
    const ticks = cmap.kind === "diverging" && cmap.lo < 0 && cmap.hi > 0 ? [cmap.hi, cmap.hi / 2, 0, cmap.lo / 2, cmap.lo] : niceTicks(cmap.lo, cmap.hi, 5);
    for (const v of ticks) {
      const y = top + (cmap.hi - v) / (cmap.hi - cmap.lo) * h;
      ctx.beginPath(); ctx.moveTo(x + w, y); ctx.lineTo(x + w + 4, y); ctx.stroke();
      ctx.fillText(fmt(v, 3), x + w + 6, y);
    }
    ctx.save(); ctx.translate(CSS_W - 12, top + h / 2); ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center"; ctx.fillText(withUnit(s.var, s.units), 0, 0); ctx.restore();
    // masked swatch
    ctx.fillStyle = `rgb(${MASKED.join(",")})`; ctx.fillRect(x, top + h + 12, w, 12);
    ctx.fillStyle = "#222"; ctx.fillText("not ok", x + w + 5, top + h + 18);
  }
  function drawCursor(g, c) {
    const r = g.cellRect(c.i, c.j);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.strokeRect(r.x + 1, r.y + 1, Math.max(2, r.w - 2), Math.max(2, r.h - 2));
    ctx.strokeStyle = "#fff"; ctx.lineWidth = 1; ctx.strokeRect(r.x + 2.5, r.y + 2.5, Math.max(1, r.w - 5), Math.max(1, r.h - 5));
  }

  // ---------- selectors and sliders ----------
  let sweep = null;
  function currentField() { return sweep.fields.find((f) => f.name === state.field); }
  function currentGroup() { const f = sweep && currentField(); return f ? sweep.groups.find((g) => g.name === f.group) : null; }

  function fillSelect(sel, options, value) {
    sel.innerHTML = "";
    for (const [v, text] of options) {
      const o = document.createElement("option");
      o.value = v; o.textContent = text; if (v === value) o.selected = true;
      sel.appendChild(o);
    }
  }
  function chooseAxes() {
    const g = currentGroup();
    const names = g.dims.map((d) => d.name);
    const free = g.dims.filter((d) => d.values.length > 1).map((d) => d.name);
    if (!names.includes(state.x)) state.x = free[0] || names[0] || null;
    if (!names.includes(state.y) || state.y === state.x) state.y = free.find((n) => n !== state.x) || names.find((n) => n !== state.x) || null;
    for (const d of g.dims) {
      if (!(d.name in state.at) || state.at[d.name] >= d.values.length) state.at[d.name] = Math.floor(d.values.length / 2);
    }
  }
  function buildControls() {
    const g = currentGroup();
    const dimOpts = g.dims.map((d) => [d.name, withUnit(d.name, d.units)]);
    fillSelect($("xaxis"), dimOpts, state.x);
    fillSelect($("yaxis"), dimOpts, state.y);
    const box = $("sliders");
    box.innerHTML = "";
    g.dims.forEach((d) => {
      if (d.name === state.x || d.name === state.y) return;
      const lab = document.createElement("label");
      const n = d.values.length;
      const text = document.createElement("span");
      const show = () => { text.textContent = `${d.name} = ${fmtCoord(d.values[state.at[d.name]])} ${prettyUnit(d.units)}`; };
      show();
      if (n > 1) {
        const input = document.createElement("input");
        input.type = "range"; input.min = 0; input.max = n - 1; input.step = 1; input.value = state.at[d.name];
        input.id = "slider-" + d.name;
        input.setAttribute("aria-label", `${d.name} (${n} values)`);
        input.addEventListener("input", () => { state.at[d.name] = Number(input.value); show(); refresh(); });
        lab.appendChild(input);
      }
      lab.appendChild(text);
      box.appendChild(lab);
    });
  }

  let seq = 0;
  async function refresh() {
    const my = ++seq;
    const g = currentGroup();
    const at = {};
    for (const d of g.dims) if (d.name !== state.x && d.name !== state.y) at[d.name] = d.values[state.at[d.name]];
    try {
      const slice = await api.field(state.field, state.x, state.y, at);
      if (my !== seq) return;
      state.slice = slice;
      if (state.cursor && (state.cursor.i >= slice.values[0].length || state.cursor.j >= slice.values.length)) state.cursor = null;
      drawMap();
      writeUrl();
    } catch (e) { report(e); }
  }
  function report(e) {
    state.errors.push(String(e && e.message ? e.message : e));
    $("simStatus").innerHTML = `<span class="st-bad">${esc(e && e.message ? e.message : e)}</span>`;
  }

  // ---------- hover ----------
  const tip = $("tooltip");
  function fullIndex(c) {
    const g = currentGroup();
    return g.dims.map((d) => (d.name === state.x ? c.i : d.name === state.y ? c.j : state.at[d.name]));
  }
  let hoverSeq = 0;
  function showCell(c, anchor) {
    const s = state.slice, g = currentGroup();
    const index = fullIndex(c);
    const z = s.values[c.j][c.i], st = s.status[c.j][c.i];
    state.hover = { i: c.i, j: c.j, index, group: g.name, value: z, status: st, cell: null };
    const rows = g.dims.map((d, k) => `<tr><td>${esc(d.name)}</td><td class="v">${esc(fmtCoord(d.values[index[k]]))}</td><td>${esc(prettyUnit(d.units))}</td></tr>`).join("");
    tip.innerHTML = `<table>${rows}<tr><td><b>${esc(s.var)}</b></td><td class="v"><b>${esc(s.var === "status" ? String(z) : fmt(z, 5))}</b></td><td>${esc(prettyUnit(s.units))}</td></tr></table><div class="more">…</div>`;
    placeTip(anchor);
    const my = ++hoverSeq;
    api.cell(g.name, index).then((cell) => {
      if (my !== hoverSeq) return;
      state.hover.cell = cell;
      const vals = Object.entries(cell.values).filter(([k]) => k !== s.var).map(([k, v]) => `<tr><td>${esc(k)}</td><td class="v">${esc(fmt(v, 5))}</td><td>${esc(prettyUnit(cell.units[k]))}</td></tr>`).join("");
      const cls = cell.status === "ok" ? "st-ok" : "st-bad";
      const more = tip.querySelector(".more");
      if (more) more.outerHTML = `<table class="values">${vals}</table><div>status: <span class="${cls}" id="tipStatus">${esc(cell.status)}</span></div>`;
      placeTip(anchor);
    }).catch(report);
  }
  function placeTip(anchor) {
    tip.hidden = false;
    const w = tip.offsetWidth, h = tip.offsetHeight;
    let x = anchor.x + 14, y = anchor.y + 14;
    if (x + w > CSS_W + 200) x = anchor.x - w - 14;
    if (y + h > CSS_H) y = Math.max(0, CSS_H - h);
    tip.style.left = x + "px"; tip.style.top = y + "px";
  }
  // Hidden after a click, on leaving the map, and on Escape; a late
  // answer for the cell hovered before is dropped (hoverSeq).
  function hideTip() { tip.hidden = true; hoverSeq++; }
  function mousePos(ev) {
    const r = canvas.getBoundingClientRect();
    return { x: ev.clientX - r.left, y: ev.clientY - r.top };
  }
  let lastHover = null;
  // The clicked cell: no tooltip over it until the pointer leaves it.
  let clicked = null;
  const same = (a, b) => a && b && a.i === b.i && a.j === b.j;
  canvas.addEventListener("mousemove", (ev) => {
    if (!state.geometry) return;
    const p = mousePos(ev), c = cellAt(state.geometry, p.x, p.y);
    if (!c) { hideTip(); lastHover = null; clicked = null; return; }
    if (same(clicked, c)) return;
    clicked = null;
    if (same(lastHover, c)) { placeTip(p); return; }
    lastHover = c;
    showCell(c, p);
  });
  canvas.addEventListener("mouseleave", () => { hideTip(); lastHover = null; clicked = null; });
  canvas.addEventListener("click", (ev) => {
    if (!state.geometry) return;
    const p = mousePos(ev), c = cellAt(state.geometry, p.x, p.y);
    if (c) { hideTip(); clicked = c; state.cursor = c; drawMap(); simulateCell(c); }
  });
  canvas.addEventListener("keydown", (ev) => {
    const g = state.geometry;
    if (!g) return;
    const c = state.cursor || { i: Math.floor(g.nx / 2), j: Math.floor(g.ny / 2) };
    const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    if (ev.key in moves) {
      const [di, dj] = moves[ev.key];
      state.cursor = { i: Math.min(g.nx - 1, Math.max(0, c.i + di)), j: Math.min(g.ny - 1, Math.max(0, c.j + dj)) };
      drawMap();
      showCell(state.cursor, g.centre(state.cursor.i, state.cursor.j));
      ev.preventDefault();
    } else if (ev.key === "Enter" || ev.key === " ") {
      hideTip(); state.cursor = c; drawMap(); simulateCell(c); ev.preventDefault();
    } else if (ev.key === "Escape") { hideTip(); }
  });

  // ---------- simulation and its plots ----------
  async function simulateCell(c) {
    const g = currentGroup();
    const index = fullIndex(c);
    if (state.mode === "static") {
      $("simStatus").textContent = "This static page has no server: run flapscape explore DIR to simulate a cell.";
      return;
    }
    state.simulating = true;
    $("simStatus").textContent = "simulating…";
    try {
      const cell = await api.cell(g.name, index);
      showCommand(cell);
      const t0 = performance.now();
      const r = await api.simulate(cell.simulate);
      state.sim = { index, group: g.name, cell, query: cell.simulate, response: r, ms: performance.now() - t0 };
      drawSimulation(state.sim);
    } catch (e) { report(e); }
    state.simulating = false;
  }

  // The `flapscape simulate …` line that reproduces the stored cell, and
  // the design's trace (CPU f64 reference) as the CSV `simulate --trace` writes.
  function showCommand(cell) {
    const c = cell.command || null;
    state.command = c;
    $("command").hidden = !c;
    if (!c) return;
    $("commandText").textContent = c.text;
    $("commandNote").textContent = c.note;
    const a = $("traceCsv");
    a.hidden = !cell.simulate;
    if (cell.simulate) {
      a.href = "/api/trace.csv?" + query(cell.simulate);
      a.download = `flapscape-trace-${(cell.group || "sweep").replace(/\//g, "-")}-${cell.index.join("-")}.csv`;
      a.title = "every sample of the averaged cycles, CPU f64 reference; header names carry the units";
    }
  }
  async function copyCommand() {
    const text = $("commandText").textContent;
    try {
      await navigator.clipboard.writeText(text);
      $("commandNote").textContent = "copied";
    } catch (e) {
      // No clipboard (permissions, a file page): select the line instead.
      const r = document.createRange(), sel = window.getSelection();
      r.selectNodeContents($("commandText")); sel.removeAllRanges(); sel.addRange(r);
      $("commandNote").textContent = "selected: press Ctrl-C to copy";
    }
  }

  const SVGNS = "http://www.w3.org/2000/svg";
  function svgEl(tag, attrs, parent) {
    const e = document.createElementNS(SVGNS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (parent) parent.appendChild(e);
    return e;
  }
  // A small line plot; returns what it drew.
  function linePlot(parent, opts) {
    const W = 520, H = opts.height || 92, L = 62, R = 10, T = 17, B = opts.xlabel ? 30 : 8;
    const svg = svgEl("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": opts.title, id: "plot-" + opts.id }, parent);
    const xs = opts.x, ys = opts.y;
    const fin = ys.filter((v) => v !== null && isFinite(v));
    let y0 = fin.length ? Math.min(...fin) : -1, y1 = fin.length ? Math.max(...fin) : 1;
    if (opts.zero) { y0 = Math.min(y0, 0); y1 = Math.max(y1, 0); }
    if (!(y1 > y0)) { y0 -= 1; y1 += 1; }
    const pad = (y1 - y0) * 0.06; y0 -= pad; y1 += pad;
    const x0 = opts.xmin !== undefined ? opts.xmin : Math.min(...xs), x1 = opts.xmax !== undefined ? opts.xmax : Math.max(...xs);
    const px = (x) => L + (x - x0) / (x1 - x0 || 1) * (W - L - R);
    const py = (y) => T + (1 - (y - y0) / (y1 - y0)) * (H - T - B);
    svgEl("rect", { x: L, y: T, width: W - L - R, height: H - T - B, fill: "#fff", stroke: "#999" }, svg);
    if (y0 < 0 && y1 > 0) svgEl("line", { x1: L, x2: W - R, y1: py(0), y2: py(0), stroke: "#bbb", "stroke-dasharray": "3 3" }, svg);
    for (const v of niceTicks(y0, y1, 4)) {
      svgEl("line", { x1: L - 4, x2: L, y1: py(v), y2: py(v), stroke: "#666" }, svg);
      const t = svgEl("text", { x: L - 6, y: py(v) + 4, "text-anchor": "end" }, svg); t.textContent = fmt(v, 3);
    }
    for (const v of opts.xticks || niceTicks(x0, x1, 5)) {
      svgEl("line", { x1: px(v), x2: px(v), y1: H - B, y2: H - B + 4, stroke: "#666" }, svg);
      if (opts.xlabel) { const t = svgEl("text", { x: px(v), y: H - B + 15, "text-anchor": "middle" }, svg); t.textContent = fmt(v, 3); }
    }
    const pts = [];
    for (let k = 0; k < xs.length; k++) if (ys[k] !== null && isFinite(ys[k])) pts.push(`${px(xs[k]).toFixed(2)},${py(ys[k]).toFixed(2)}`);
    svgEl("polyline", { points: pts.join(" "), fill: "none", stroke: opts.colour || "#1f4e9c", "stroke-width": 1.6 }, svg);
    if (opts.markers) for (let k = 0; k < xs.length; k++) if (ys[k] !== null && isFinite(ys[k])) svgEl("circle", { cx: px(xs[k]), cy: py(ys[k]), r: 3, fill: opts.colour || "#1f4e9c" }, svg);
    if (opts.mark) svgEl("circle", { cx: px(opts.mark[0]), cy: py(opts.mark[1]), r: 5, fill: "none", stroke: "#c0392b", "stroke-width": 2 }, svg);
    const title = svgEl("text", { x: L, y: T - 4, "font-weight": "bold" }, svg); title.textContent = opts.title;
    if (opts.xlabel) { const t = svgEl("text", { x: L + (W - L - R) / 2, y: H - 3, "text-anchor": "middle" }, svg); t.textContent = opts.xlabel; }
    return { x: xs.slice(), y: ys.slice(), points: pts.length };
  }

  function drawSimulation(sim) {
    const r = sim.response, s = r.summary, tr = r.trace;
    // The trace covers the averaging window: whole periods, ≥ `average` cycles.
    const T = r.period_ms, cycles = Math.round(tr.t.length / r.numerics.steps) || r.numerics.average;
    const tt = tr.t.map((t) => t / T);
    const st = s.status === "ok" ? s.status : `<span class="st-bad">${esc(s.status)}</span>`;
    const g = sweep.groups.find((q) => q.name === sim.group);
    const unitOf = (k) => { const d = g && g.dims.find((q) => q.name === k); return d ? prettyUnit(d.units) : ""; };
    const params = Object.entries(sim.query).map(([k, v]) => `${k} = ${typeof v === "number" ? fmt(v, 4) : v}${unitOf(k) ? " " + unitOf(k) : ""}`).join(", ");
    const kappaNote = "kappa" in sim.query ? "" : " (κ = 0.5)";
    const settled = s.period ? `period ${s.period}, ${s.cycles} cycles` : `no period ≤ 4 in ${s.cycles} cycles`;
    // A likely unit slip in the cell's parameters, as the CLI warns on stderr.
    const warns = (r.warnings || []).map((w) => `<div class="sim-warning" role="alert">warning: ${esc(w)}</div>`).join("");
    $("simStatus").innerHTML = `<b>${esc(sim.group ? sim.group + " cell" : "cell")}</b> ${esc(params)}${kappaNote} — ${st} (${esc(settled)}); CPU f64 reference` + warns;
    const deg = (v) => (v === null ? null : v * DEG);
    const rows = [
      ["τ_yaw (pair)", s.yaw, "µN·m", s.yaw_err], ["lift L", s.lift, "mN", s.lift_err], ["drag |D|", s.drag_abs, "mN", s.drag_abs_err], ["L/D", s.lift_to_drag, "", s.lift_to_drag_err],
      ["φ peak-to-peak", deg(s.phi_pp), "°", deg(s.phi_pp_err)], ["φ̄ (bias)", deg(s.phi_mean), "°"],
      ["|ψ| max", s.psi_max === null ? null : s.psi_max * DEG, "°"], ["mean |ψ|", s.psi_abs_mean === null ? null : s.psi_abs_mean * DEG, "°"],
      ["power P̄", s.power, "mW"], ["∂τ/∂κ at 0.5", r.kappa_scan.d_yaw_d_kappa, "µN·m"],
    ];
    const half = Math.ceil(rows.length / 2);
    let html = "<table>";
    for (let k = 0; k < half; k++) {
      const a = rows[k], b = rows[k + half];
      // A value and, where it has one, its error bar (± against the periodic steady state).
      const val = (x) => fmt(x[1], 5) + (x[3] === undefined || x[3] === null ? "" : ` ± ${fmt(x[3], 2)}`);
      html += `<tr><td>${a[0]}</td><td class="v">${val(a)}</td><td>${a[2]}</td>` + (b ? `<td>&nbsp;&nbsp;${b[0]}</td><td class="v">${val(b)}</td><td>${b[2]}</td>` : "") + "</tr>";
    }
    $("simSummary").innerHTML = html + "</table>";
    const box = $("plots");
    box.innerHTML = "";
    const xt = []; for (let k = 0; k <= cycles; k++) xt.push(k);
    const series = [
      ["phi", "stroke φ [°]", tr.phi.map((v) => (v === null ? null : v * DEG)), "#1f4e9c"],
      ["psi", "pitch ψ [°]", tr.psi.map((v) => (v === null ? null : v * DEG)), "#8e44ad"],
      ["m_act", "actuator torque M_act [µN·m]", tr.m_act, "#555"],
      ["lift", "lift (one wing) [mN]", tr.lift, "#16803c"],
      ["drag", "drag (one wing) [mN]", tr.drag, "#c0392b"],
    ];
    state.plots = {};
    series.forEach(([id, title, y, colour], k) => {
      const last = k === series.length - 1;
      state.plots[id] = linePlot(box, { id, title, x: tt, y, colour, zero: true, xmin: 0, xmax: cycles, xticks: xt, xlabel: last ? "t / T (averaged cycles)" : "", height: last ? 108 : 84 });
    });
    const ks = r.kappa_scan;
    state.plots.tau_kappa = linePlot(box, {
      id: "tau_kappa", title: "τ_yaw(κ) [µN·m], this design", x: ks.kappa, y: ks.yaw, colour: "#b35900", zero: true, markers: true,
      xlabel: "split-cycle κ", height: 130, mark: s.yaw !== null && sim.query.kappa !== undefined ? [Number(sim.query.kappa), s.yaw] : null,
    });
  }

  // ---------- the view in the URL, colour limits, overlay ----------
  const URL_STATE = window.flapscapeUrl;
  let lastHash = null;
  function currentView() {
    const g = currentGroup(), at = {};
    for (const d of g.dims) if (d.name !== state.x && d.name !== state.y && d.values.length > 1) at[d.name] = d.values[state.at[d.name]];
    return { field: state.field, x: state.x, y: state.y, at, cmin: state.clim.min, cmax: state.clim.max, samples: state.samples };
  }
  function writeUrl() {
    const h = URL_STATE.format(currentView());
    if (h === location.hash) return;
    lastHash = h;
    try { history.replaceState(null, "", h); } catch (e) { location.replace(h); }
  }
  // The index along `d` of the text `text`: exact, nearest (with why), or null (with why).
  function axisIndex(d, text) {
    if (d.kind === "label") {
      const k = d.values.indexOf(text);
      return k >= 0 ? { index: k } : { index: null, why: `not one of ${d.values.join(", ")}` };
    }
    const x = Number(text);
    if (text.trim() === "" || !isFinite(x)) return { index: null, why: "not a finite number" };
    let best = 0;
    d.values.forEach((v, j) => { if (Math.abs(v - x) < Math.abs(d.values[best] - x)) best = j; });
    const v = d.values[best];
    if (Math.abs(v - x) <= 1e-9 * Math.max(1, Math.abs(x))) return { index: best };
    return { index: best, why: `not a value of the axis; showing the nearest, ${fmtCoord(v)} ${prettyUnit(d.units)}`.trim() };
  }
  function applyField(u, notes) {
    if (u.field === undefined) return;
    if (sweep.fields.some((f) => f.name === u.field)) state.field = u.field;
    else notes.push(`field "${u.field}" is not in this store; showing ${state.field}`);
  }
  function applyAxes(u, notes) {
    const names = currentGroup().dims.map((d) => d.name);
    for (const key of ["x", "y"]) {
      if (u[key] === undefined) continue;
      if (names.includes(u[key])) state[key] = u[key];
      else notes.push(`${key} = "${u[key]}" is not a dimension of ${state.field} (${names.join(", ")})`);
    }
    if (u.x !== undefined && u.x === u.y) { notes.push(`x and y are both ${u.x}`); state.y = null; }
    chooseAxes();
  }
  function applySlice(u, notes) {
    const g = currentGroup();
    for (const [name, text] of Object.entries(u.at)) {
      const d = g.dims.find((q) => q.name === name);
      if (!d) { notes.push(`at.${name}: ${state.field} has no dimension ${name}`); continue; }
      if (name === state.x || name === state.y) { notes.push(`at.${name}: ${name} is an axis of the map`); continue; }
      const k = axisIndex(d, text);
      if (k.index !== null) state.at[name] = k.index;
      if (k.why) notes.push(`at.${name} = "${text}": ${k.why}`);
    }
  }
  function applyLimits(u, notes) {
    state.clim = { min: null, max: null };
    const lim = { cmin: null, cmax: null };
    for (const key of ["cmin", "cmax"]) {
      if (u[key] === undefined) continue;
      const v = Number(u[key]);
      if (u[key].trim() === "" || !isFinite(v)) notes.push(`${key} = "${u[key]}" is not a finite number: automatic colour limits`);
      else lim[key] = v;
    }
    if (lim.cmin !== null && lim.cmax !== null && !(lim.cmin < lim.cmax)) notes.push(`cmin = ${lim.cmin} is not below cmax = ${lim.cmax}: automatic colour limits`);
    else state.clim = { min: lim.cmin, max: lim.cmax };
    if (u.samples === undefined) return;
    if (u.samples === "0" || u.samples === "1") state.samples = u.samples === "1";
    else notes.push(`samples = "${u.samples}" is not 0 or 1`);
  }
  // Take the view from the hash; what cannot be used falls back, with a notice.
  function applyUrl(hash) {
    const u = URL_STATE.parse(hash), notes = u.unknown.map((k) => `unknown key "${k}" ignored`);
    applyField(u, notes); applyAxes(u, notes); applySlice(u, notes); applyLimits(u, notes);
    state.notices = notes;
    const box = $("notice");
    box.hidden = !notes.length;
    box.textContent = notes.length ? "This link's view could not be shown as written: " + notes.join("; ") + "." : "";
  }
  function syncViewControls() {
    $("field").value = state.field;
    $("cmin").value = state.clim.min === null ? "" : String(state.clim.min);
    $("cmax").value = state.clim.max === null ? "" : String(state.clim.max);
    $("cmin").classList.remove("bad"); $("cmax").classList.remove("bad");
    $("samplesBox").hidden = !sweep.refine;
    $("samples").checked = state.samples;
  }
  // The typed limits, drawn at once when they make sense (min < max).
  function readLimits() {
    const read = (id) => { const t = $(id).value.trim(); return t === "" ? null : Number(t); };
    const lo = read("cmin"), hi = read("cmax");
    const bad = (lo !== null && !isFinite(lo)) || (hi !== null && !isFinite(hi)) || (lo !== null && hi !== null && !(lo < hi));
    $("cmin").classList.toggle("bad", bad); $("cmax").classList.toggle("bad", bad);
    if (bad) return;
    state.clim = { min: lo, max: hi };
    drawMap(); writeUrl();
  }
  function listenViewControls() {
    $("cmin").addEventListener("change", readLimits);
    $("cmax").addEventListener("change", readLimits);
    $("cauto").addEventListener("click", () => { state.clim = { min: null, max: null }; syncViewControls(); drawMap(); writeUrl(); });
    $("samples").addEventListener("change", (e) => { state.samples = e.target.checked; drawMap(); writeUrl(); });
    $("copyCommand").addEventListener("click", copyCommand);
    window.addEventListener("hashchange", () => {
      if (location.hash === lastHash) return;
      applyUrl(location.hash); syncViewControls(); buildControls(); state.cursor = null; refresh();
    });
  }

  // ---------- start ----------
  function fieldLabel(f) { return withUnit(f.name, f.units); }
  async function init() {
    try {
      sweep = await api.sweep();
      learnUnits(sweep);
      const c = sweep.status_counts;
      $("counts").textContent = `${sweep.groups[0].cells} cells: ${c.ok} ok, ${c.not_periodic} not periodic, ${c.diverged} diverged` + (c.not_run ? `, ${c.not_run} not run` : "") + (state.mode === "static" ? " · static page (no simulation)" : "");
      state.field = sweep.default_field;
      fillSelect($("field"), sweep.fields.map((f) => [f.name, fieldLabel(f)]), state.field);
      applyUrl(location.hash);
      syncViewControls();
      buildControls();
      listenViewControls();
      $("field").addEventListener("change", (e) => {
        state.field = e.target.value; state.clim = { min: null, max: null };
        chooseAxes(); syncViewControls(); buildControls(); state.cursor = null; refresh();
      });
      $("xaxis").addEventListener("change", (e) => { const v = e.target.value; if (v === state.y) state.y = state.x; state.x = v; buildControls(); state.cursor = null; refresh(); });
      $("yaxis").addEventListener("change", (e) => { const v = e.target.value; if (v === state.x) state.x = state.y; state.y = v; buildControls(); state.cursor = null; refresh(); });
      state.ready = true;
      await refresh();
    } catch (e) { report(e); }
  }

  window.flapscape = {
    state,
    // Client coordinates of the centre of cell (i, j) of the drawn slice.
    cellCenter: (i, j) => {
      const r = canvas.getBoundingClientRect(), p = state.geometry.centre(i, j);
      return { x: r.left + p.x, y: r.top + p.y };
    },
    select: (id, value) => { const e = $(id); e.value = value; e.dispatchEvent(new Event("change")); },
    simulateCell,
  };
  init();
})();
