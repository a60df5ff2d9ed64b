/* webtension designer: the line drawn as its web path (SVG), its elements editable through
   the simulator's schema (POST /api/line), and "simulate on the line" (POST /api/jobs). */
"use strict";

(function () {
  const SVG_NS = "http://www.w3.org/2000/svg";
  const app = window.webtensionApp;
  const line = app.line = { view: null, text: "", filename: "design.toml", source: "design",
                            edited: false, draws: 0, selected: null, errors: 0 };
  const sim = app.sim = { job: null, timer: null, done: 0 };
  const $ = (id) => document.getElementById(id);

  async function post(url, body) {
    const response = await fetch(url, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    });
    let payload;
    try { payload = await response.json(); } catch (e) { payload = { ok: false, error: {
      message: `HTTP ${response.status}` } }; }
    return [response.status, payload];
  }

  // ------------------------------------------------------------------ loading
  async function load(body, source) {
    const [, answer] = await post("/api/line", body);
    if (!answer.ok) {
      line.errors += 1;
      $("line-error").textContent = answer.error.message;
      return false;
    }
    $("line-error").textContent = "";
    line.view = answer;
    line.text = answer.text;
    line.filename = answer.filename;
    if (source) setSource(source);
    draw();
    if (line.selected) openEditor(line.selected.table, line.selected.name);
    if (line.source !== "design") adoptSection(answer);
    return true;
  }

  function loadDesign() {
    line.edited = false;
    setSource("design");
    return load({ design: app.collect() });
  }

  // The "Draw" menu names what is drawn: the design's own line, a built-in one, a loaded
  // file or an edited line (one entry, replaced on every load or edit), and can go back.
  function setSource(source) {
    line.source = source;
    const menu = $("line-source");
    let current = menu.querySelector("option[data-current]");
    if (source === "design" || source.startsWith("builtin:")) {
      if (current) current.remove();
      menu.value = source;
      return;
    }
    if (!current) {
      current = document.createElement("option");
      current.dataset.current = "1";
      menu.appendChild(current);
    }
    current.value = source;
    current.textContent = source === "file" ? `loaded file “${line.filename}”`
                                            : `edited line “${line.filename}”`;
    menu.value = source;
  }

  // The drawn line is the design: its dancer section (spans, speed, tension, E·A, roller,
  // dancer) goes into the form, so every plot and the tuner use it.
  function adoptSection(view) {
    const section = view.design_fields || { values: {} };
    line.keys = section.keys || {};
    line.synced = Object.assign({}, section.values);
    if (!Object.keys(section.values).length) {
      $("line-sync").textContent = "This line has no dancer: the plots keep the form's section.";
      return;
    }
    app.setValues(section.values);
    $("line-sync").textContent = `The form and every plot now show this line's dancer ` +
      `“${section.dancer}” (spans ${line.keys.L1 ? line.keys.L1.name : "?"} → ` +
      `${line.keys.L2 ? line.keys.L2.name : "?"}); "Simulate on the line" runs this line.`;
    app.schedule();
  }

  // A form change while another line is drawn is written into that line (the same keys the
  // form was read from), so the drawing, the plots and the simulation stay one design.
  let syncing = false;
  async function syncToLine() {
    if (syncing || line.source === "design" || !line.keys) return;
    const values = app.collect();
    const changes = Object.entries(line.keys).filter(([field]) => {
      const a = String(values[field] || "").trim(), b = String(line.synced[field] || "");
      return a !== "" && a !== b && !(Number(a) === Number(b));
    });
    if (!changes.length) return;
    syncing = true;
    let text = line.text, answer = null;
    try {
      for (const [field, where] of changes) {
        const raw = String(values[field]).trim();
        const value = Number.isFinite(Number(raw)) ? `"${raw} ${where.unit}"` : `"${raw}"`;
        const [, a] = await post("/api/line", { text, filename: line.filename,
          edit: { table: where.table, name: where.name, key: where.key, value } });
        if (!a.ok) {
          line.errors += 1;
          $("line-error").textContent = `${field}: ${a.error.message}`;
          return;
        }
        text = a.text;
        answer = a;
        line.synced[field] = raw;
      }
      $("line-error").textContent = "";
      line.view = answer;
      line.text = text;
      line.edited = true;
      if (line.source !== "file") setSource("edited");
      draw();
    } finally { syncing = false; }
  }

  // ------------------------------------------------------------------ drawing
  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG_NS, name);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  function text(parent, x, y, content, attrs) {
    const t = el("text", Object.assign({ x, y, "text-anchor": "middle" }, attrs || {}), parent);
    t.textContent = content;
    return t;
  }

  function clickable(g, table, name, label) {
    g.setAttribute("class", "el");
    g.setAttribute("tabindex", "0");
    g.setAttribute("role", "button");
    g.setAttribute("aria-label", label);
    g.dataset.table = table;
    g.dataset.name = name;
    const open = () => openEditor(table, name);
    g.addEventListener("click", open);
    g.addEventListener("keydown", (ev) => {
      if (ev.key === "Enter" || ev.key === " ") { ev.preventDefault(); open(); }
    });
  }

  // ------------------------------------------------------------------ to scale
  // The web path is drawn to scale: element centres at their distance along the web (the sum
  // of the span lengths), roller radii at the same scale (at least MIN_R px so that a small
  // roller stays visible: said under the drawing). A line too long for one row at KMIN px/m
  // snakes over several rows at the same scale. Labels are placed in rows above (spans) or
  // below (elements, load cells) and moved to the next row until they overlap nothing placed.
  const KMIN = 45, MIN_R = 2.5, ROW_H = 118, MARGIN = 26, TOP = 58;

  function layout(view, width) {
    const n = view.elements.length;
    const endless = view.topology === "endless" && n > 1;
    const along = [0];
    for (let i = 0; i < n - 1; i++) along.push(along[i] + view.spans[i].length_m);
    const total = Math.max(along[n - 1], 1e-6);
    const avail = width - 2 * MARGIN;
    const k = Math.max(avail / total, KMIN);
    const rowLen = avail / k;
    const rows = Math.max(1, Math.ceil(total / rowLen - 1e-9));
    const P = (sv) => {
      const r = Math.min(rows - 1, Math.max(0, Math.floor(sv / rowLen - 1e-12)));
      const u = sv - r * rowLen;
      return [MARGIN + (r % 2 ? rowLen - u : u) * k, TOP + r * ROW_H, r];
    };
    // Polyline of the web from sa to sb, turning at the row ends.
    const path = (sa, sb) => {
      const pts = [P(sa)];
      for (let r = pts[0][2]; r < P(sb)[2]; r++) {
        const xEnd = r % 2 ? MARGIN : MARGIN + rowLen * k;
        pts.push([xEnd, TOP + r * ROW_H], [xEnd, TOP + (r + 1) * ROW_H]);
      }
      pts.push(P(sb));
      return pts;
    };
    const height = TOP + (rows - 1) * ROW_H + (endless ? 96 : 70);
    return { n, endless, along, k, rows, P, path, height, total };
  }

  function overlaps(a, b) {
    return a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
  }

  // Place a text label at the first free row (offsets dy from y), inside the drawing's width.
  function placeLabel(parent, placed, x, y, content, offsets, attrs, width) {
    const t = text(parent, x, y, content, attrs);
    let box = null;
    for (const dy of offsets) {
      t.setAttribute("y", y + dy);
      t.setAttribute("x", x);
      let b = t.getBBox();
      const shift = Math.max(0, 2 - b.x) - Math.max(0, b.x + b.width - (width - 2));
      if (shift) { t.setAttribute("x", x + shift); b = t.getBBox(); }
      box = { x: b.x - 1, y: b.y - 1, w: b.width + 2, h: b.height + 2 };
      if (!placed.some((p) => overlaps(p, box))) break;
    }
    placed.push(box);
    return t;
  }

  const ROW_DOWN = [0, 12, 24, 36, 48, 60, 72];
  // The visible name of an element (its accessible name starts with it).
  function elementLabel(e) {
    return e.kind === "driven" ? `${e.name} (M)` : e.kind === "dancer" && e.dancer
      ? `${e.name} (${e.dancer})` : e.name;
  }
  function glyph(g, e, x, y, rPx, hit) {
    const kind = e.kind;
    const boxes = [{ x: x - rPx - 1, y: y - rPx - 1, w: 2 * rPx + 2, h: 2 * rPx + 2 }];
    if (kind === "unwind" || kind === "rewind") {
      el("circle", { cx: x, cy: y, r: rPx, fill: "#e0e7ff", stroke: "#1e3a8a",
                     "stroke-width": 1.5, class: "glyph" }, g);
    } else if (kind === "driven") {
      el("circle", { cx: x, cy: y, r: rPx, fill: "#1d4ed8", stroke: "#1e3a8a", class: "glyph" }, g);
    } else if (kind === "dancer") {
      el("circle", { cx: x, cy: y, r: rPx, fill: "#fde68a", stroke: "#92400e", "stroke-width": 1.5,
                     class: "glyph" }, g);
      el("path", { d: `M${x} ${y + rPx + 2} v14 m-4 -5 l4 5 l4 -5 M${x - 4} ${y + rPx + 7} l4 -5 l4 5`,
                   stroke: "#92400e", fill: "none", "stroke-width": 1.5 }, g);
      boxes.push({ x: x - 5, y: y + rPx, w: 10, h: 17 });
    } else {
      el("circle", { cx: x, cy: y, r: rPx, fill: "#ffffff", stroke: "#374151",
                     "stroke-width": 1.5, class: "glyph" }, g);
    }
    if (e.nip) {
      const rn = Math.max(MIN_R, 0.6 * rPx);
      el("circle", { cx: x, cy: y - rPx - rn, r: rn, fill: "#9ca3af", stroke: "#374151" }, g);
      boxes.push({ x: x - rn, y: y - rPx - 2 * rn, w: 2 * rn, h: 2 * rn });
    }
    // an invisible hit area, so that a small roller is still easy to click
    el("circle", { cx: x, cy: y, r: Math.max(rPx, hit), fill: "transparent" }, g);
    return boxes;
  }

  function draw() {
    const view = line.view;
    const box = $("line-drawing");
    box.innerHTML = "";
    if (!view) return;
    const width = Math.max(280, box.clientWidth || 600);
    const L = layout(view, width);
    const { n, P, k } = L;
    const svg = el("svg", { viewBox: `0 0 ${width} ${L.height}`, height: L.height, role: "group",
                            "aria-label": `web path of the line ${view.name}, to scale` }, box);
    const radius = view.elements.map((e) => Math.max(MIN_R, e.radius_m * k));
    const pos = view.elements.map((e, i) => P(L.along[i]));
    const placed = [];
    const glyphs = [];
    const elementLayer = el("g", {}, null);
    view.elements.forEach((e, i) => {
      const g = el("g", {}, elementLayer);
      // the hit circle stops halfway to the nearest neighbour (never over another roller)
      const near = Math.min(...pos.filter((p, j) => j !== i).map((p) =>
        Math.hypot(p[0] - pos[i][0], p[1] - pos[i][1])), 1e9);
      glyphs.push(...glyph(g, e, pos[i][0], pos[i][1], radius[i], Math.min(9, 0.45 * near)));
      clickable(g, "element", e.name, `${elementLabel(e)}: ${e.kind}, radius ${e.radius_m} m, edit`);
      e._g = g;
    });
    placed.push(...glyphs);
    // Spans: the web between consecutive elements (endless: the return from the last to the first).
    view.spans.forEach((sp, i) => {
      const g = el("g", {}, svg);
      let pts, mid;
      if (i >= n - 1) {
        if (!L.endless) return;
        const a = pos[n - 1], b = pos[0];
        const yLow = TOP + (L.rows - 1) * ROW_H + 62;
        const xSide = 8;
        pts = [a, [a[0], yLow], [xSide, yLow], [xSide, b[1]], b];
        mid = [width / 2, yLow];
      } else {
        pts = L.path(L.along[i], L.along[i + 1]);
        const m = P(0.5 * (L.along[i] + L.along[i + 1]));
        mid = [m[0], m[1]];
      }
      const d = pts.map((p, j) => `${j ? "L" : "M"}${p[0].toFixed(1)} ${p[1].toFixed(1)}`).join(" ");
      el("path", { d, class: "span-line" }, g);
      el("path", { d, class: "span-hit", stroke: "transparent", "stroke-width": 12, fill: "none" }, g);
      const label = `${sp.name} ${Number(sp.length_m.toPrecision(3))} m` + (i >= n - 1 ? " (return)" : "");
      const offsets = i >= n - 1 ? [-5, 14, 26, 38] : [-10, -22, -34, -46, -58, -70, -82];
      const t = placeLabel(g, placed, mid[0], mid[1], label, offsets, { class: "span-label" }, width);
      t.classList.add("label");
      clickable(g, "span", sp.name, `${label}: span from ${sp.from} to ${sp.to}, edit`);
    });
    svg.appendChild(elementLayer);
    view.elements.forEach((e, i) => {
      const [x, y] = pos[i];
      const rPx = radius[i];
      const extra = e.kind === "dancer" ? 20 : 0;
      const label = elementLabel(e);
      const t = placeLabel(e._g, placed, x, y, label,
                           ROW_DOWN.map((dy) => rPx + extra + 12 + dy), {}, width);
      t.classList.add("label");
      delete e._g;
    });
    view.load_cells.forEach((c) => {
      const at = view.elements.findIndex((e) => e.name === c.roller);
      const si = view.spans.findIndex((s) => s.name === c.span);
      let p;
      if (at >= 0) p = pos[at];
      else if (si >= 0 && si < n - 1) p = P(0.5 * (L.along[si] + L.along[si + 1]));
      else return;
      const g = el("g", {}, svg);
      const t = placeLabel(g, placed, p[0], p[1], `LC ${c.name}`,
                           [36, 48, 60, 72, 84, 96, 108].map((dy) => dy + (at >= 0 ? radius[at] : 0)),
                           { class: "lc-label" }, width);
      t.classList.add("label");
      const b = t.getBBox();
      el("rect", { x: b.x - 2, y: b.y - 1, width: b.width + 4, height: b.height + 2, rx: 2,
                   fill: "#dcfce7", stroke: "#166534", class: "glyph" }, g).after(t);
      g.appendChild(t);
      clickable(g, "load_cell", c.name, `LC ${c.name}: load cell on span ${c.span}, edit`);
    });
    // Scale bar (1 m, or more metres when one is under 60 px) under everything drawn; the
    // drawing's box then fits its content (labels may have moved a few rows out).
    const content = svg.getBBox();
    const barM = k >= 60 ? 1 : Math.ceil(60 / k);
    const bx = width - MARGIN - barM * k, by = content.y + content.height + 20;
    el("path", { d: `M${bx} ${by - 4} v4 h${barM * k} v-4`, stroke: "#1f2937", fill: "none" }, svg);
    text(svg, bx + barM * k / 2, by - 7, `${barM} m`, { class: "scale-label" });
    const top = Math.min(0, content.y - 4), bottom = by + 4;
    svg.setAttribute("viewBox", `0 ${top} ${width} ${bottom - top}`);
    svg.setAttribute("height", bottom - top);
    line.scale = { px_per_m: k, min_radius_px: MIN_R, rows: L.rows };
    if (line.selected) {
      svg.querySelectorAll(".el").forEach((g) => g.classList.toggle("selected",
        g.dataset.table === line.selected.table && g.dataset.name === line.selected.name));
    }
    const counts = {};
    view.elements.forEach((e) => { counts[e.kind] = (counts[e.kind] || 0) + 1; });
    $("line-summary").textContent = `${view.filename}: line "${view.name}" (${view.topology}), ` +
      Object.entries(counts).map(([kk, v]) => `${v} ${kk}`).join(", ") +
      `, ${view.spans.length} spans, ${view.load_cells.length} load cell(s)` +
      (view.control ? `, control: ${view.control.sensor} → ${view.control.actuator}` : "") +
      `. To scale: 1 m = ${k.toFixed(0)} px along the web and in the roller radii ` +
      `(radii under ${MIN_R} px drawn at ${MIN_R} px)` + (L.rows > 1 ? `, in ${L.rows} rows` : "") +
      ". Click an element, span or load cell (or Tab to it and press Enter) to edit it.";
    line.draws += 1;
  }

  // ------------------------------------------------------------------ editing
  function itemOf(table, name) {
    const list = { element: line.view.elements, span: line.view.spans,
                   load_cell: line.view.load_cells }[table];
    return list.find((x) => x.name === name);
  }

  function openEditor(table, name) {
    const item = line.view && itemOf(table, name);
    const box = $("line-editor");
    if (!item) { box.classList.add("hidden"); line.selected = null; return; }
    line.selected = { table, name };
    box.classList.remove("hidden");
    box.innerHTML = "";
    const h = document.createElement("h3");
    h.textContent = `${table.replace("_", " ")} “${name}”` + (item.kind ? ` (${item.kind})` : "");
    box.appendChild(h);
    const grid = document.createElement("div");
    grid.className = "kv";
    let k = 0;
    for (const [sub, keys] of Object.entries(item.tables)) {
      if (sub) {
        const h4 = document.createElement("h4");
        h4.textContent = `[${table}.${sub}]`;
        grid.appendChild(h4);
      }
      for (const [key, value] of Object.entries(keys)) {
        if (typeof value === "object") continue;
        const id = `le-${k++}`;
        const label = document.createElement("label");
        label.htmlFor = id;
        label.textContent = key;
        const input = document.createElement("input");
        input.type = "text";
        input.id = id;
        input.value = value;
        input.dataset.key = sub ? `${sub}.${key}` : key;
        input.dataset.original = value;
        input.spellcheck = false;
        if (key === "name" || key === "type") input.readOnly = true;
        grid.append(label, input);
      }
    }
    box.appendChild(grid);
    const apply = document.createElement("button");
    apply.type = "button";
    apply.id = "line-apply";
    apply.textContent = "Apply";
    apply.addEventListener("click", () => applyEdits(table, name));
    box.appendChild(apply);
    grid.addEventListener("keydown", (ev) => {
      if (ev.key === "Enter") { ev.preventDefault(); applyEdits(table, name); }
    });
    document.querySelectorAll("#line-drawing .el").forEach((g) => g.classList.toggle("selected",
      g.dataset.table === table && g.dataset.name === name));
  }

  async function applyEdits(table, name) {
    const inputs = [...document.querySelectorAll("#line-editor input")]
      .filter((i) => !i.readOnly && i.value !== i.dataset.original);
    let text = line.text;
    for (const input of inputs) {
      const [, answer] = await post("/api/line", { text, filename: line.filename,
        edit: { table, name, key: input.dataset.key, value: input.value } });
      if (!answer.ok) {
        line.errors += 1;
        $("line-error").textContent = answer.error.message;
        input.classList.add("invalid");
        input.focus();
        return;
      }
      text = answer.text;
      line.view = answer;
    }
    $("line-error").textContent = "";
    line.text = text;
    line.edited = true;
    setSource("edited");
    draw();
    openEditor(table, name);
    adoptSection(line.view);
  }

  function saveText() {
    const url = URL.createObjectURL(new Blob([line.text], { type: "text/plain" }));
    const a = document.createElement("a");
    a.href = url;
    a.download = line.filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  // ------------------------------------------------------------------ simulate on the line
  function fmt(v) { return v === null || v === undefined ? "—" : Number(v).toPrecision(3); }

  // What a run ran: the form and the line. A result whose key differs from the page's is out
  // of date and greyed; a failed run greys the previous result too.
  function designKey() {
    return JSON.stringify([app.collect(), line.source === "design" ? "" : line.text]);
  }

  function markSim(failed) {
    const shown = !$("fig-simtime").classList.contains("hidden");
    const stale = shown && (failed || (sim.key !== undefined && sim.key !== designKey()));
    for (const id of ["fig-simtime", "fig-simtimeX", "fig-simspectrum", "sim-comparison",
                      "sim-files"]) {
      const node = $(id);
      if (node) node.classList.toggle("stale", !!stale);
    }
    const flag = $("sim-stale");
    flag.classList.toggle("hidden", !stale);
    flag.textContent = !stale ? "" : failed
      ? "The last run failed: the plots below are from an earlier run (greyed)."
      : "Out of date: the design changed since this run; the plots below are from the " +
        "earlier design (greyed). Simulate again.";
    sim.stale = !!stale;
  }

  async function startSim() {
    const body = { design: app.collect(), duration: $("sim-duration").value };
    if (line.source !== "design") body.line = { text: line.text, filename: line.filename };
    sim.pendingKey = designKey();
    const [status, answer] = await post("/api/jobs", body);
    if (!answer.ok) {
      $("sim-status").textContent = `not started: ${answer.error.message}`;
      $("sim-status").classList.add("error");
      markSim(true);
      return;
    }
    $("sim-status").classList.remove("error");
    markSim();
    sim.job = answer.id;
    $("sim-cancel").disabled = false;
    $("sim-start").disabled = true;
    $("sim-files").innerHTML = "";
    showStatus(answer);
    poll();
    return status;
  }

  function showStatus(job) {
    $("sim-progress").value = job.progress;
    $("sim-status").textContent = `${job.state}: ${job.phase} — ${Math.round(100 * job.progress)} %` +
      ` (${job.elapsed_s} s)` + (job.message ? ` — ${job.message}` : "");
  }

  async function poll() {
    clearTimeout(sim.timer);
    const id = sim.job;
    if (!id) return;
    let job;
    try {
      const response = await fetch(`/api/jobs/${id}`);
      job = await response.json();
    } catch (e) {
      if (sim.job === id) sim.timer = setTimeout(poll, 500);
      return;
    }
    if (sim.job !== id) return;  // an older poll answering late, or the job already ended
    showStatus(job);
    if (job.state === "queued" || job.state === "running") {
      clearTimeout(sim.timer);
      sim.timer = setTimeout(poll, 250);
      return;
    }
    sim.job = null;
    $("sim-cancel").disabled = true;
    $("sim-start").disabled = false;
    sim.last = job;
    if (job.state === "done") {
      sim.key = sim.pendingKey;
      showResult(job);
      markSim();
    } else {
      $("sim-status").classList.toggle("error", job.state === "failed");
      markSim(job.state === "failed");
    }
    sim.done += 1;
  }

  function showResult(job) {
    const r = job.result;
    $("sim-status").classList.remove("error");
    $("sim-status").textContent = `done in ${job.elapsed_s} s: reduction at f0 on the line ` +
      `${fmt(r.reduction_percent)} % (linear model ${fmt(r.linear_reduction_percent)} %)` +
      (r.events.length ? `; events: ${r.events.join("; ")}` : "");
    app.renderComparison($("sim-comparison"), Object.assign(
      { title: "The paper's linear model and the line" }, r.comparison));
    for (const name of ["simtime", "simspectrum"]) $(`fig-${name}`).classList.remove("hidden");
    window.webtensionPlots.draw("simtime", r.time, { model: "nonlinear simulator, saved line" });
    window.webtensionPlots.draw("simspectrum", r.spectrum,
      { model: "FFT of the simulated load-cell tension" });
    const files = $("sim-files");
    files.innerHTML = "Result files: ";
    for (const name of job.files) {
      const a = document.createElement("a");
      a.href = `/api/jobs/${job.id}/files/${name}`;
      a.download = name;
      a.textContent = name;
      a.className = "result-file";
      files.append(a, " ");
    }
  }

  async function cancelSim() {
    if (!sim.job) return;
    await post(`/api/jobs/${sim.job}/cancel`, {});
  }

  // ------------------------------------------------------------------ start
  async function start() {
    const menu = $("line-source");
    try {
      const lines = (await (await fetch("/api/lines")).json()).lines;
      for (const name of lines) {
        const o = document.createElement("option");
        o.value = `builtin:${name}`;
        o.textContent = `built-in line “${name}”`;
        menu.appendChild(o);
      }
    } catch (e) { /* the design's line still works */ }
    menu.addEventListener("change", () => {
      line.selected = null;
      $("line-editor").classList.add("hidden");
      if (menu.value === "design") {
        $("line-sync").textContent = "";
        loadDesign();
      } else if (menu.value.startsWith("builtin:")) {
        load({ builtin: menu.value.slice(8) }, menu.value);
      }
    });
    $("line-file").addEventListener("change", async (ev) => {
      const file = ev.target.files && ev.target.files[0];
      if (!file) return;
      const text = await file.text();
      line.selected = null;
      $("line-editor").classList.add("hidden");
      line.filename = file.name;
      await load({ text, filename: file.name }, "file");
      ev.target.value = "";
    });
    $("line-save").addEventListener("click", saveText);
    $("sim-start").addEventListener("click", startSim);
    $("sim-cancel").addEventListener("click", cancelSim);
    // The design's line follows the form; another drawn line takes the form's changes.
    app.renderHooks.push(() => {
      if (line.source === "design") loadDesign(); else syncToLine();
      markSim();
    });
    let resizeTimer = null;
    window.addEventListener("resize", () => {
      clearTimeout(resizeTimer);
      resizeTimer = setTimeout(draw, 80);
    });
    if (app.lastResult) loadDesign();
  }
  start();
})();
