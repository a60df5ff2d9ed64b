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
  async function load(body) {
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
    draw();
    if (line.selected) openEditor(line.selected.table, line.selected.name);
    return true;
  }

  function loadDesign() {
    line.source = "design";
    line.edited = false;
    return load({ design: app.collect() });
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

  function glyph(g, e, x, y) {
    const kind = e.kind;
    if (kind === "unwind" || kind === "rewind") {
      el("circle", { cx: x, cy: y, r: 22, fill: "#e0e7ff", stroke: "#1e3a8a", "stroke-width": 1.5,
                     class: "glyph" }, g);
      el("circle", { cx: x, cy: y, r: 7, fill: "#1e3a8a" }, g);
    } else if (kind === "driven") {
      el("circle", { cx: x, cy: y, r: 14, fill: "#1d4ed8", stroke: "#1e3a8a", class: "glyph" }, g);
      text(g, x, y + 4, "M", { fill: "#ffffff", style: "fill:#fff;font-weight:bold" });
    } else if (kind === "dancer") {
      el("circle", { cx: x, cy: y, r: 14, fill: "#fde68a", stroke: "#92400e", "stroke-width": 1.5,
                     class: "glyph" }, g);
      el("path", { d: `M${x} ${y + 16} v18 m-4 -5 l4 5 l4 -5 M${x - 4} ${y + 21} l4 -5 l4 5`,
                   stroke: "#92400e", fill: "none", "stroke-width": 1.5 }, g);
      text(g, x, y + 46, e.dancer || "dancer");
    } else {
      el("circle", { cx: x, cy: y, r: 11, fill: "#ffffff", stroke: "#374151",
                     "stroke-width": 1.5, class: "glyph" }, g);
    }
    if (e.nip) {
      el("circle", { cx: x, cy: y - 21, r: 6, fill: "#9ca3af", stroke: "#374151" }, g);
    }
    text(g, x, y - (e.nip ? 31 : 26), e.name);
  }

  function draw() {
    const view = line.view;
    const box = $("line-drawing");
    box.innerHTML = "";
    if (!view) return;
    const width = Math.max(300, box.clientWidth || 600);
    const n = view.elements.length;
    const perRow = Math.max(2, Math.min(n, Math.floor((width - 50) / 92) + 1));
    const rows = Math.ceil(n / perRow);
    const dx = perRow > 1 ? (width - 95) / (perRow - 1) : 0;  // room for a load cell at the right
    const rowH = 120;
    const height = rows * rowH + 20;
    const svg = el("svg", { viewBox: `0 0 ${width} ${height}`, height, role: "group",
                            "aria-label": `web path of the line ${view.name}` }, box);
    const pos = view.elements.map((e, i) => {
      const row = Math.floor(i / perRow);
      let col = i % perRow;
      if (row % 2) col = perRow - 1 - col;
      return [35 + col * dx, 60 + row * rowH];
    });
    // Spans: web path between consecutive elements (endless: the last back to the first).
    view.spans.forEach((s, i) => {
      const a = pos[i], b = pos[(i + 1) % n];
      const g = el("g", {}, svg);
      let mid;
      if (i === n - 1 && view.topology === "endless" && n > 1) {
        const yLow = 60 + rows * rowH - 40;
        el("path", { d: `M${a[0]} ${a[1]} V${yLow} H12 V${b[1]} H${b[0]}`, class: "span-line",
                     "stroke-dasharray": "0" }, g);
        mid = [width / 2, yLow - 4];
      } else {
        el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], class: "span-line" }, g);
        mid = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2 - 6];
        if (Math.abs(a[1] - b[1]) > 1) mid = [a[0] + (a[0] > width / 2 ? -30 : 30), mid[1] + 6];
      }
      text(g, mid[0], mid[1], `${s.name} ${Number(s.length_m.toPrecision(3))} m`,
           { class: "span-label" });
      el("rect", { x: mid[0] - 34, y: mid[1] - 11, width: 68, height: 15, fill: "transparent",
                   class: "glyph" }, g);
      clickable(g, "span", s.name, `span ${s.name}, ${s.length_m} m, from ${s.from} to ${s.to}: edit`);
    });
    view.elements.forEach((e, i) => {
      const g = el("g", {}, svg);
      glyph(g, e, pos[i][0], pos[i][1]);
      clickable(g, "element", e.name, `${e.kind} ${e.name}: edit`);
    });
    view.load_cells.forEach((c) => {
      const at = view.elements.findIndex((e) => e.name === c.roller);
      const si = view.spans.findIndex((s) => s.name === c.span);
      let p;
      if (at >= 0) p = [pos[at][0] + 16, pos[at][1] + 12];
      else if (si >= 0) p = [(pos[si][0] + pos[(si + 1) % n][0]) / 2, pos[si][1] + 12];
      else return;
      const g = el("g", {}, svg);
      el("rect", { x: p[0] - 2, y: p[1] - 2, width: 22, height: 14, rx: 2, fill: "#dcfce7",
                   stroke: "#166534", class: "glyph" }, g);
      text(g, p[0] + 9, p[1] + 9, "LC", { style: "font-size:9px" });
      clickable(g, "load_cell", c.name, `load cell ${c.name} on span ${c.span}: edit`);
    });
    if (line.selected) {
      svg.querySelectorAll(".el").forEach((g) => g.classList.toggle("selected",
        g.dataset.table === line.selected.table && g.dataset.name === line.selected.name));
    }
    const counts = {};
    view.elements.forEach((e) => { counts[e.kind] = (counts[e.kind] || 0) + 1; });
    $("line-summary").textContent = `${view.filename}: line "${view.name}" (${view.topology}), ` +
      Object.entries(counts).map(([k, v]) => `${v} ${k}`).join(", ") +
      `, ${view.spans.length} spans, ${view.load_cells.length} load cell(s)` +
      (view.control ? `, control: ${view.control.sensor} → ${view.control.actuator}` : "") +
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
    line.source = "edited";
    draw();
    openEditor(table, name);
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

  async function startSim() {
    const [status, answer] = await post("/api/jobs", { design: app.collect(),
                                                       duration: $("sim-duration").value });
    if (!answer.ok) {
      $("sim-status").textContent = answer.error.message;
      $("sim-status").classList.add("error");
      return;
    }
    $("sim-status").classList.remove("error");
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
    if (job.state === "done") showResult(job);
    sim.done += 1;
  }

  function showResult(job) {
    const r = job.result;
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
      if (menu.value === "design") loadDesign();
      else if (menu.value.startsWith("builtin:")) {
        line.source = menu.value;
        load({ builtin: menu.value.slice(8) });
      }
    });
    $("line-file").addEventListener("change", async (ev) => {
      const file = ev.target.files && ev.target.files[0];
      if (!file) return;
      const text = await file.text();
      line.selected = null;
      $("line-editor").classList.add("hidden");
      if (await load({ text, filename: file.name })) line.source = "file";
      ev.target.value = "";
    });
    $("line-save").addEventListener("click", saveText);
    $("sim-start").addEventListener("click", startSim);
    $("sim-cancel").addEventListener("click", cancelSim);
    // The design's line follows the form until the user loads or edits another line.
    app.onRender = () => { if (line.source === "design") loadDesign(); };
    let resizeTimer = null;
    window.addEventListener("resize", () => {
      clearTimeout(resizeTimer);
      resizeTimer = setTimeout(draw, 80);
    });
    if (app.lastResult) loadDesign();
  }
  start();
})();
