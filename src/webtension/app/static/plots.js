/* webtension designer: the plots, drawn with the vendored uPlot (static/vendor/uplot).
   Hover read-out (the legend under each plot follows the cursor), drag to zoom, double-click
   or "Reset zoom" to go back, log axes where the data are magnitudes, export as PNG and CSV.
   Limit lines (stroke ends) are thin, dark and dotted; traces are coloured and each has its own
   dash pattern and width, so that curves lying on top of each other stay distinguishable. */
"use strict";

window.webtensionPlots = (function () {
  // Colour-blind-safe trace colours (Okabe-Ito), each with its own dash and width.
  const TRACE_STYLES = [
    { stroke: "#0062b8", width: 2.4, dash: null },
    { stroke: "#c2410c", width: 2.0, dash: [9, 5] },
    { stroke: "#6b21a8", width: 2.0, dash: [2, 4] },
    { stroke: "#047857", width: 1.6, dash: [12, 4, 3, 4] },
  ];
  const SECONDARY_STYLE = { stroke: "#047857", width: 1.4, dash: null };
  const LIMIT_STYLE = { stroke: "#1f2937", width: 1.2, dash: [3, 3] };
  const PINNED_STYLE = { stroke: "#6b7280", width: 1.6 };
  const PINNED_DASHES = [[6, 3], [2, 3], [10, 3, 2, 3]];
  const MIN_HEIGHT = 220;

  const charts = {};

  function finiteOrNull(values, log) {
    return values.map((v) => (v === null || !Number.isFinite(v) || (log && v <= 0)) ? null : v);
  }

  function tickText(v) {
    if (v === null || v === undefined) return "";
    const a = Math.abs(v);
    if (v === 0) return "0";
    if (a >= 1e4 || a < 1e-2) return v.toExponential(0).replace("e+", "e");
    return String(parseFloat(v.toPrecision(3)));
  }

  function valueText(v) {
    if (v === null || v === undefined || !Number.isFinite(v)) return "—";
    return Number(v).toPrecision(4);
  }

  // Turn the server's plot spec into uPlot data, series and the CSV columns.
  // Linear interpolation of a pinned design's trace onto this plot's abscissa.
  function resample(bx, by, xs) {
    if (bx.length === xs.length && bx.every((v, i) => v === xs[i])) return by;
    return xs.map((x) => {
      if (x === null || x < bx[0] || x > bx[bx.length - 1]) return null;
      let lo = 0, hi = bx.length - 1;
      while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (bx[mid] <= x) lo = mid; else hi = mid; }
      const a = by[lo], b = by[hi];
      if (a === null || b === null) return null;
      const f = bx[hi] === bx[lo] ? 0 : (x - bx[lo]) / (bx[hi] - bx[lo]);
      return a + f * (b - a);
    });
  }

  function build(spec, logX, pinned) {
    const xs = spec.x || [];
    const data = [finiteOrNull(xs, logX)];
    const series = [{ label: spec.xlabel || "x", value: (u, v) => valueText(v) }];
    const columns = [spec.xlabel || "x"];
    spec.series.forEach((s, i) => {
      const style = s.style === "secondary" ? SECONDARY_STYLE : TRACE_STYLES[i % TRACE_STYLES.length];
      data.push(finiteOrNull(s.values, spec.log_y));
      series.push({ label: s.name, scale: "y", stroke: style.stroke, width: style.width,
                    dash: style.dash || undefined, value: (u, v) => valueText(v),
                    points: { show: false }, spanGaps: false });
      columns.push(s.name);
    });
    if (spec.limit) {
      for (const sign of [1, -1]) {
        data.push(xs.map(() => sign * spec.limit));
        series.push({ label: `${sign > 0 ? "+" : "−"}stroke/2 (limit)`, scale: "y",
                      stroke: LIMIT_STYLE.stroke, width: LIMIT_STYLE.width,
                      dash: LIMIT_STYLE.dash, value: () => tickText(sign * spec.limit),
                      points: { show: false } });
        columns.push(`${sign > 0 ? "+" : "-"}stroke/2`);
      }
    }
    if (pinned && pinned.x && pinned.x.length) {
      pinned.series.forEach((s, i) => {
        data.push(finiteOrNull(resample(pinned.x, s.values, xs), spec.log_y));
        series.push({ label: `B (pinned): ${s.name}`, scale: "y", stroke: PINNED_STYLE.stroke,
                      width: PINNED_STYLE.width, dash: PINNED_DASHES[i % PINNED_DASHES.length],
                      value: (u, v) => valueText(v), points: { show: false } });
        columns.push(`B: ${s.name}`);
      });
    }
    const sec = spec.secondary;
    if (sec) {
      data.push(finiteOrNull(sec.values, false));
      series.push({ label: sec.name, scale: "sec", stroke: SECONDARY_STYLE.stroke,
                    width: SECONDARY_STYLE.width, value: (u, v) => valueText(v),
                    points: { show: false } });
      columns.push(sec.name);
      if (sec.limit) {
        for (const sign of [1, -1]) {
          data.push(xs.map(() => sign * sec.limit));
          series.push({ label: `${sign > 0 ? "+" : "−"}stroke/2 (limit, mm)`, scale: "sec",
                        stroke: LIMIT_STYLE.stroke, width: LIMIT_STYLE.width,
                        dash: LIMIT_STYLE.dash, value: () => tickText(sign * sec.limit),
                        points: { show: false } });
          columns.push(`${sign > 0 ? "+" : "-"}stroke/2 (mm)`);
        }
      }
    }
    return { data, series, columns };
  }

  // The disturbance band, under the traces (drawClear).
  function drawBand(u, spec) {
    if (!spec.band) return;
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    const a = u.valToPos(spec.band[0], "x", true), b = u.valToPos(spec.band[1], "x", true);
    ctx.fillStyle = "rgba(230, 159, 0, 0.16)";
    ctx.fillRect(Math.min(a, b), top, Math.abs(b - a), height);
    ctx.restore();
  }

  // Markers (resonance, f0, actuator bandwidth, margins) over the grid and the traces: a
  // dashed line, and its label on a white halo, moved down a row until it overlaps no other
  // label. The label boxes (CSS px in the canvas) are kept for the layout test.
  function drawMarkers(u, spec, entry) {
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    const ratio = window.devicePixelRatio || 1;
    const placed = [];
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    ctx.font = `${11 * ratio}px "DejaVu Sans", Arial, sans-serif`;
    ctx.textBaseline = "alphabetic";
    (spec.markers || []).forEach((mk) => {
      const X = u.valToPos(mk.x, "x", true);
      if (!(X >= left && X <= left + width)) return;
      ctx.strokeStyle = "#374151";
      ctx.lineWidth = ratio;
      ctx.setLineDash([4 * ratio, 3 * ratio]);
      ctx.beginPath();
      ctx.moveTo(X, top);
      ctx.lineTo(X, top + height);
      ctx.stroke();
      ctx.setLineDash([]);
      const label = mk.label;
      const w = ctx.measureText(label).width;
      const h = 13 * ratio;
      const tx = X + 4 * ratio + w > left + width ? X - 4 * ratio - w : X + 4 * ratio;
      let row = 0, box;
      for (;;) {
        box = { x: tx - 2 * ratio, y: top + (3 + 14 * row) * ratio, w: w + 4 * ratio, h };
        const clash = placed.some((p) => box.x < p.x + p.w && p.x < box.x + box.w &&
                                         box.y < p.y + p.h && p.y < box.y + box.h);
        if (!clash || row > 12) break;
        row += 1;
      }
      placed.push(box);
      const baseline = box.y + 10.5 * ratio;
      ctx.lineJoin = "round";
      ctx.strokeStyle = "rgba(255, 255, 255, 0.92)";
      ctx.lineWidth = 4 * ratio;
      ctx.strokeText(label, tx, baseline);
      ctx.fillStyle = "#111827";
      ctx.fillText(label, tx, baseline);
    });
    ctx.restore();
    entry.labels = placed.map((b) => ({ x: b.x / ratio, y: b.y / ratio, w: b.w / ratio,
                                        h: b.h / ratio }));
  }

  // Log axes: grid lines and labels at the decades only (a line at every 2..9 turns into grey
  // bands on a narrow plot); within less than two decades, at 1, 2 and 5 of each decade.
  function logSplits(u, axisIdx, min, max) {
    const out = [];
    if (!(min > 0 && max > min)) return out;
    const lo = Math.floor(Math.log10(min)), hi = Math.ceil(Math.log10(max));
    const within = (v) => v >= min * (1 - 1e-9) && v <= max * (1 + 1e-9);
    for (let e = lo; e <= hi; e++) if (within(Math.pow(10, e))) out.push(Math.pow(10, e));
    if (out.length >= 2) return out;
    const fine = [];
    for (let e = lo; e <= hi; e++) {
      for (const m of [1, 2, 5]) { const v = m * Math.pow(10, e); if (within(v)) fine.push(v); }
    }
    return fine.length >= 2 ? fine : [min, max];
  }

  function chartWidth(figure) {
    return Math.max(280, Math.floor(figure.clientWidth - 12));
  }

  function chartHeight(width) {
    return Math.max(MIN_HEIGHT, Math.min(330, Math.round(width * 0.42)));
  }

  function toolbar(figure, name) {
    const bar = document.createElement("div");
    bar.className = "chart-tools";
    const title = document.createElement("h2");
    title.className = "chart-title";
    title.id = `title-${name}`;
    const model = document.createElement("p");
    model.className = "chart-model";
    model.id = `model-${name}`;
    const buttons = document.createElement("div");
    buttons.className = "chart-buttons";
    for (const [action, text] of [["reset", "Reset zoom"], ["png", "PNG"], ["csv", "CSV"],
                                  ["table", "Table"]]) {
      const b = document.createElement("button");
      b.type = "button";
      b.className = "secondary small";
      b.dataset.action = action;
      b.id = `${action}-${name}`;
      b.textContent = text;
      b.setAttribute("aria-label", `${text} of the ${name} plot`);
      if (action === "table") b.setAttribute("aria-expanded", "false");
      buttons.appendChild(b);
    }
    bar.append(title, buttons);
    figure.append(bar, model);
    const holder = document.createElement("div");
    holder.className = "chart-holder";
    holder.id = `plot-${name}`;
    holder.setAttribute("role", "img");
    holder.tabIndex = 0;
    figure.appendChild(holder);
    const readout = document.createElement("p");
    readout.className = "readout";
    readout.id = `readout-${name}`;
    readout.setAttribute("aria-live", "polite");
    figure.appendChild(readout);
    const table = document.createElement("div");
    table.className = "data-table hidden";
    table.id = `datatable-${name}`;
    table.tabIndex = 0;  // a scrolling region is reachable from the keyboard
    table.setAttribute("role", "region");
    table.setAttribute("aria-label", `data table of the ${name} plot`);
    figure.appendChild(table);
    holder.addEventListener("keydown", (ev) => keyRead(name, ev));
    buttons.addEventListener("click", (ev) => {
      const action = ev.target && ev.target.dataset.action;
      if (action === "reset") resetZoom(name);
      if (action === "png") exportPng(name);
      if (action === "csv") exportCsv(name);
      if (action === "table") toggleTable(name, ev.target);
    });
    return holder;
  }

  // Keyboard read-out: with the plot focused, ← → move along the abscissa (Shift: 10 steps,
  // Home/End: the ends) and the values at that point are read out (aria-live) under the plot.
  function keyRead(name, ev) {
    const c = charts[name];
    if (!c || c.empty) return;
    const n = c.data[0].length;
    let i = c.cursor === undefined ? -1 : c.cursor;
    const step = ev.shiftKey ? 10 : 1;
    if (ev.key === "ArrowRight") i = Math.min(n - 1, i + step);
    else if (ev.key === "ArrowLeft") i = Math.max(0, (i < 0 ? n : i) - step);
    else if (ev.key === "Home") i = 0;
    else if (ev.key === "End") i = n - 1;
    else return;
    ev.preventDefault();
    c.cursor = i;
    const u = c.plot;
    const x = c.data[0][i];
    if (x !== null) {
      const left = u.valToPos(x, "x");
      const y = c.data[1] ? c.data[1][i] : null;
      const top = y !== null && y !== undefined && Number.isFinite(y) ? u.valToPos(y, "y") : 10;
      u.setCursor({ left, top });
    }
    const parts = c.columns.map((col, k) => `${col}: ${valueText(c.data[k][i])}`);
    document.getElementById(`readout-${name}`).textContent = parts.join("; ");
  }

  function toggleTable(name, button) {
    const box = document.getElementById(`datatable-${name}`);
    const open = box.classList.contains("hidden");
    box.classList.toggle("hidden", !open);
    button.setAttribute("aria-expanded", String(open));
    if (open) fillTable(name);
  }

  // The plot's data as a table (at most 60 rows, evenly spaced; the CSV has them all).
  function fillTable(name) {
    const c = charts[name];
    const box = document.getElementById(`datatable-${name}`);
    if (!box || box.classList.contains("hidden")) return;
    box.innerHTML = "";
    if (!c || c.empty) { box.textContent = "no data"; return; }
    const n = c.data[0].length;
    const step = Math.max(1, Math.ceil(n / 60));
    const table = document.createElement("table");
    const caption = document.createElement("caption");
    caption.textContent = `${c.spec.title || name}: every ${step === 1 ? "" : step + "th "}` +
      `point of ${n} (CSV: all of them)`;
    table.appendChild(caption);
    const head = table.createTHead().insertRow();
    for (const col of c.columns) {
      const th = document.createElement("th");
      th.scope = "col";
      th.textContent = col;
      head.appendChild(th);
    }
    const body = table.createTBody();
    for (let i = 0; i < n; i += step) {
      const tr = body.insertRow();
      c.data.forEach((col, k) => {
        const cell = document.createElement(k === 0 ? "th" : "td");
        if (k === 0) cell.scope = "row";
        cell.textContent = valueText(col[i]);
        tr.appendChild(cell);
      });
    }
    box.appendChild(table);
  }

  // A plot with a secondary trace (the dancer displacement) is drawn as two plots sharing the
  // abscissa: the tension, and below it the displacement with the stroke ends on its own axis.
  function companion(name, spec) {
    const sec = spec.secondary;
    return { title: `Dancer displacement ${sec.name} and its stroke ends (±stroke/2)`,
             x: spec.x, xlabel: spec.xlabel, ylabel: sec.name, log_y: false, markers: [],
             series: [{ name: sec.name, values: sec.values, style: "secondary" }],
             limit: sec.limit || null };
  }

  function companionFigure(name) {
    const id = `fig-${name}X`;
    let fig = document.getElementById(id);
    if (!fig) {
      fig = document.createElement("figure");
      fig.className = "chart";
      fig.id = id;
      fig.dataset.plot = `${name}X`;
      const main = document.getElementById(`fig-${name}`);
      main.after(fig);
    }
    fig.classList.toggle("hidden", document.getElementById(`fig-${name}`).classList
      .contains("hidden"));
    return fig;
  }

  function draw(name, spec, options) {
    options = options || {};
    if (spec.secondary) {
      const primary = Object.assign({}, spec, { secondary: null });
      drawOne(name, primary, options);
      companionFigure(name);
      const pinned = options.pinned && options.pinned.secondary ? companion(name, options.pinned)
                                                                : null;
      drawOne(`${name}X`, companion(name, spec), Object.assign({}, options, { pinned }));
      return;
    }
    drawOne(name, spec, options);
  }

  function drawOne(name, spec, options) {
    const figure = document.getElementById(`fig-${name}`);
    if (!figure.querySelector(".chart-holder")) toolbar(figure, name);
    const holder = figure.querySelector(".chart-holder");
    figure.querySelector(".chart-title").textContent = spec.title || "";
    figure.querySelector(".chart-model").textContent = options.model ? `model: ${options.model}` : "";
    holder.setAttribute("aria-label", (spec.title || name) +
      ". Focus and press the arrow keys to read the values; the Table button lists them.");
    const logX = !!options.logX;
    const previous = charts[name];
    const zoom = previous && previous.zoom && previous.logX === logX ? previous.zoom : null;
    if (previous) { previous.plot.destroy(); }
    holder.innerHTML = "";
    if (!(spec.x && spec.x.length)) {
      holder.textContent = "no data";
      charts[name] = { plot: { destroy() {} }, spec, columns: [], data: [], empty: true };
      fillTable(name);
      return;
    }
    const { data, series, columns } = build(spec, logX, options.pinned);
    const width = chartWidth(figure);
    const entry = { spec, columns, data, figure, logX, zoom: null, labels: [] };
    const axisX = { label: spec.xlabel || "", values: (u, vals) => vals.map(tickText),
                    stroke: "#1f2937", grid: { stroke: "#e5e7eb" } };
    const axisY = { label: spec.ylabel || "", scale: "y", values: (u, vals) => vals.map(tickText),
                    stroke: "#1f2937", grid: { stroke: "#e5e7eb" }, size: 60 };
    if (logX) axisX.splits = logSplits;
    if (spec.log_y) axisY.splits = logSplits;
    const opts = {
      width, height: chartHeight(width),
      scales: {
        x: { time: false, distr: logX ? 3 : 1, log: 10 },
        y: { distr: spec.log_y ? 3 : 1, log: 10 },
        sec: { distr: 1 },
      },
      axes: [axisX, axisY],
      series,
      cursor: { drag: { x: true, y: true, uni: 30, setScale: true }, points: { size: 6 } },
      legend: { live: true },
      hooks: {
        drawClear: [(u) => drawBand(u, spec)],
        draw: [(u) => drawMarkers(u, spec, entry)],
        setSelect: [(u) => {
          if (u.select.width < 2 && u.select.height < 2) return;
          const sel = u.select;
          entry.zoom = {
            x: [u.posToVal(sel.left, "x"), u.posToVal(sel.left + sel.width, "x")],
            y: sel.height > 2 ? [u.posToVal(sel.top + sel.height, "y"), u.posToVal(sel.top, "y")]
                              : null,
          };
        }],
      },
    };
    if (spec.secondary) {
      opts.axes.push({ label: spec.secondary.name, scale: "sec", side: 1, stroke: "#1f2937",
                       values: (u, vals) => vals.map(tickText), grid: { show: false },
                       size: 56 });
    }
    const plot = new uPlot(opts, data, holder);
    entry.plot = plot;
    charts[name] = entry;
    plot.over.addEventListener("dblclick", () => { entry.zoom = null; });
    if (zoom) {  // a recompute keeps the user's zoom
      entry.zoom = zoom;
      plot.batch(() => {
        plot.setScale("x", { min: zoom.x[0], max: zoom.x[1] });
        if (zoom.y) plot.setScale("y", { min: zoom.y[0], max: zoom.y[1] });
      });
    }
    fillTable(name);
  }

  function resetZoom(name) {
    const c = charts[name];
    if (!c || c.empty) return;
    c.zoom = null;
    c.plot.setData(c.data);  // re-ranges both axes to the data, as when first drawn
  }

  function download(filename, href) {
    const a = document.createElement("a");
    a.href = href;
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
  }

  function csvText(name) {
    const c = charts[name];
    const quote = (s) => `"${String(s).replace(/"/g, '""')}"`;
    const lines = [c.columns.map(quote).join(",")];
    for (let i = 0; i < c.data[0].length; i++) {
      lines.push(c.data.map((col) => (col[i] === null || col[i] === undefined ? "" : col[i]))
        .join(","));
    }
    return lines.join("\n") + "\n";
  }

  function exportCsv(name) {
    const c = charts[name];
    if (!c || c.empty) return;
    const url = URL.createObjectURL(new Blob([csvText(name)], { type: "text/csv" }));
    download(`${name}.csv`, url);
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  // The plot's canvas with its title and legend drawn above, on white.
  function pngDataUrl(name) {
    const c = charts[name];
    const src = c.plot.ctx.canvas;
    const ratio = window.devicePixelRatio || 1;
    const head = Math.round((22 + 16 * c.columns.length / 2) * ratio);
    const out = document.createElement("canvas");
    out.width = src.width;
    out.height = src.height + head;
    const ctx = out.getContext("2d");
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, out.width, out.height);
    ctx.fillStyle = "#111827";
    ctx.font = `bold ${13 * ratio}px "DejaVu Sans", Arial, sans-serif`;
    ctx.fillText(c.spec.title || name, 8 * ratio, 16 * ratio);
    ctx.font = `${11 * ratio}px "DejaVu Sans", Arial, sans-serif`;
    let y = 32 * ratio, x = 8 * ratio;
    c.plot.series.slice(1).forEach((s) => {
      const text = s.label;
      const w = ctx.measureText(text).width + 36 * ratio;
      if (x + w > out.width) { x = 8 * ratio; y += 15 * ratio; }
      ctx.strokeStyle = typeof s.stroke === "function" ? s.stroke(c.plot, 1) : s.stroke;
      ctx.lineWidth = 2 * ratio;
      ctx.setLineDash((s.dash || []).map((d) => d * ratio));
      ctx.beginPath();
      ctx.moveTo(x, y - 4 * ratio);
      ctx.lineTo(x + 22 * ratio, y - 4 * ratio);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillText(text, x + 26 * ratio, y);
      x += w;
    });
    ctx.drawImage(src, 0, head);
    return out.toDataURL("image/png");
  }

  function exportPng(name) {
    const c = charts[name];
    if (!c || c.empty) return;
    download(`${name}.png`, pngDataUrl(name));
  }

  function resize() {
    for (const c of Object.values(charts)) {
      if (c.empty || !c.figure) continue;
      const width = chartWidth(c.figure);
      c.plot.setSize({ width, height: chartHeight(width) });
    }
  }
  let resizeTimer = null;
  window.addEventListener("resize", () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(resize, 60);
  });

  return { draw, charts, csvText, pngDataUrl, resetZoom, resize };
})();
