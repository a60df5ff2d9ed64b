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
  const MIN_HEIGHT = 260;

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
  function build(spec, logX) {
    const xs = spec.x || [];
    const data = [finiteOrNull(xs, logX)];
    const series = [{ label: spec.xlabel || "x", value: (u, v) => valueText(v) }];
    const columns = [spec.xlabel || "x"];
    spec.series.forEach((s, i) => {
      const style = TRACE_STYLES[i % TRACE_STYLES.length];
      data.push(finiteOrNull(s.values, spec.log_y));
      series.push({ label: s.name, scale: "y", stroke: style.stroke, width: style.width,
                    dash: style.dash || undefined, value: (u, v) => valueText(v),
                    points: { show: false }, spanGaps: false });
      columns.push(s.name);
    });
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

  // Disturbance band and markers (resonance, f0, actuator bandwidth) under the traces.
  function drawDecorations(u, spec) {
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    if (spec.band) {
      const a = u.valToPos(spec.band[0], "x", true), b = u.valToPos(spec.band[1], "x", true);
      ctx.fillStyle = "rgba(230, 159, 0, 0.16)";
      ctx.fillRect(Math.min(a, b), top, Math.abs(b - a), height);
    }
    const ratio = window.devicePixelRatio || 1;
    ctx.font = `${11 * ratio}px "DejaVu Sans", Arial, sans-serif`;
    (spec.markers || []).forEach((mk, i) => {
      const X = u.valToPos(mk.x, "x", true);
      if (!(X >= left && X <= left + width)) return;
      ctx.strokeStyle = "#4b5563";
      ctx.lineWidth = ratio;
      ctx.setLineDash([4 * ratio, 3 * ratio]);
      ctx.beginPath();
      ctx.moveTo(X, top);
      ctx.lineTo(X, top + height);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = "#1f2937";
      const label = mk.label;
      const textWidth = ctx.measureText(label).width;
      const tx = X + 4 * ratio + textWidth > left + width ? X - 4 * ratio - textWidth
                                                          : X + 4 * ratio;
      ctx.fillText(label, tx, top + (14 + 13 * i) * ratio);
    });
    ctx.restore();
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
    for (const [action, text] of [["reset", "Reset zoom"], ["png", "PNG"], ["csv", "CSV"]]) {
      const b = document.createElement("button");
      b.type = "button";
      b.className = "secondary small";
      b.dataset.action = action;
      b.id = `${action}-${name}`;
      b.textContent = text;
      b.setAttribute("aria-label", `${text} of the ${name} plot`);
      buttons.appendChild(b);
    }
    bar.append(title, buttons);
    figure.append(bar, model);
    const holder = document.createElement("div");
    holder.className = "chart-holder";
    holder.id = `plot-${name}`;
    holder.setAttribute("role", "img");
    figure.appendChild(holder);
    buttons.addEventListener("click", (ev) => {
      const action = ev.target && ev.target.dataset.action;
      if (action === "reset") resetZoom(name);
      if (action === "png") exportPng(name);
      if (action === "csv") exportCsv(name);
    });
    return holder;
  }

  function draw(name, spec, options) {
    const figure = document.getElementById(`fig-${name}`);
    if (!figure.querySelector(".chart-holder")) toolbar(figure, name);
    const holder = figure.querySelector(".chart-holder");
    figure.querySelector(".chart-title").textContent = spec.title || "";
    figure.querySelector(".chart-model").textContent = options.model ? `model: ${options.model}` : "";
    holder.setAttribute("aria-label", spec.title || name);
    const logX = !!options.logX;
    const previous = charts[name];
    if (previous) { previous.plot.destroy(); }
    holder.innerHTML = "";
    if (!(spec.x && spec.x.length)) {
      holder.textContent = "no data";
      charts[name] = { plot: { destroy() {} }, spec, columns: [], data: [], empty: true };
      return;
    }
    const { data, series, columns } = build(spec, logX);
    const width = chartWidth(figure);
    const opts = {
      width, height: chartHeight(width),
      scales: {
        x: { time: false, distr: logX ? 3 : 1, log: 10 },
        y: { distr: spec.log_y ? 3 : 1, log: 10 },
        sec: { distr: 1 },
      },
      axes: [
        { label: spec.xlabel || "", values: (u, vals) => vals.map(tickText), stroke: "#1f2937",
          grid: { stroke: "#e5e7eb" } },
        { label: spec.ylabel || "", scale: "y", values: (u, vals) => vals.map(tickText),
          stroke: "#1f2937", grid: { stroke: "#e5e7eb" }, size: 60 },
      ],
      series,
      cursor: { drag: { x: true, y: false, setScale: true }, points: { size: 6 } },
      legend: { live: true },
      hooks: { drawClear: [(u) => drawDecorations(u, spec)] },
    };
    if (spec.secondary) {
      opts.axes.push({ label: spec.secondary.name, scale: "sec", side: 1, stroke: "#1f2937",
                       values: (u, vals) => vals.map(tickText), grid: { show: false },
                       size: 56 });
    }
    const plot = new uPlot(opts, data, holder);
    charts[name] = { plot, spec, columns, data, figure };
  }

  function resetZoom(name) {
    const c = charts[name];
    if (!c || c.empty) return;
    const xs = c.data[0].filter((v) => v !== null);
    c.plot.setScale("x", { min: xs[0], max: xs[xs.length - 1] });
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
