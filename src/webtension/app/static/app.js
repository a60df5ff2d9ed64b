/* webtension dancer designer: form, debounced fetch to /api/compute, SVG plots.
   No dependencies; everything is served by `webtension app` from the package. */
"use strict";

(function () {
  const DEBOUNCE_MS = 120;
  const THROTTLE_MS = 40;
  const SLIDER_STEPS = 1000;
  const COLORS = ["#1f5fbf", "#d1495b", "#7a869a", "#2a9d8f", "#8e44ad"];
  const SVG_NS = "http://www.w3.org/2000/svg";

  const form = document.getElementById("design");
  const statusEl = document.getElementById("status");
  const formError = document.getElementById("form-error");
  const state = {
    seq: 0,            // id of the latest request
    shown: 0,          // id of the request whose result is on the page
    changedAt: 0,      // performance.now() of the latest user change
    timer: null,
    inflight: false,   // a request is on its way
    dirty: false,      // a change not yet sent
    defaults: {},
  };
  // Exposed for the browser test and for curious users (read-only use).
  const app = window.webtensionApp = {
    renders: 0, errors: 0, lastRedrawMs: null, lastServerMs: null, lastResult: null,
    busy: false,
  };

  // ---------------------------------------------------------------- fields
  function sliderToValue(el, pos) {
    const min = parseFloat(el.dataset.min), max = parseFloat(el.dataset.max);
    const f = pos / SLIDER_STEPS;
    let v = el.dataset.log ? Math.exp(Math.log(min) + f * (Math.log(max) - Math.log(min)))
                           : min + f * (max - min);
    if (el.dataset.step) v = Math.round(v / parseFloat(el.dataset.step)) * parseFloat(el.dataset.step);
    return v;
  }
  function valueToSlider(el, v) {
    const min = parseFloat(el.dataset.min), max = parseFloat(el.dataset.max);
    let f = el.dataset.log ? (Math.log(v) - Math.log(min)) / (Math.log(max) - Math.log(min))
                           : (v - min) / (max - min);
    f = Math.min(1, Math.max(0, f));
    return Math.round(f * SLIDER_STEPS);
  }
  function formatValue(v) {
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a >= 1e4 || a < 1e-3) return v.toExponential(3).replace(/\.?0+e/, "e");
    return String(parseFloat(v.toPrecision(4)));
  }

  function buildFields() {
    form.querySelectorAll(".field").forEach((div) => {
      const name = div.dataset.field;
      const unit = div.dataset.unit ? ` <span class="unit">(${div.dataset.unit})</span>` : "";
      div.innerHTML =
        `<div class="row"><label for="f-${name}">${div.dataset.label}${unit}</label>` +
        `<input type="text" id="f-${name}" name="${name}" spellcheck="false"></div>` +
        (div.dataset.min !== undefined
          ? `<input type="range" id="r-${name}" min="0" max="${SLIDER_STEPS}" step="1" ` +
            `aria-label="${div.dataset.label} slider">` : "") +
        `<div class="field-error" id="err-${name}" role="alert"></div>`;
      const text = div.querySelector("input[type=text]");
      const range = div.querySelector("input[type=range]");
      text.addEventListener("input", () => {
        const v = Number(text.value);
        if (range && text.value.trim() !== "" && Number.isFinite(v)) {
          range.value = valueToSlider(div, v);
        }
        schedule();
      });
      if (range) {
        range.addEventListener("input", () => {
          text.value = formatValue(sliderToValue(div, Number(range.value)));
          schedule(true);
        });
      }
    });
    form.querySelectorAll("input[type=radio]").forEach((r) => {
      r.addEventListener("change", () => { updateVisibility(); schedule(); });
    });
  }

  function setValues(values) {
    for (const [name, value] of Object.entries(values)) {
      const radios = form.querySelectorAll(`input[type=radio][name="${name}"]`);
      if (radios.length) {
        radios.forEach((r) => { r.checked = (r.value === String(value)); });
        continue;
      }
      const text = document.getElementById(`f-${name}`);
      if (!text) continue;
      text.value = String(value);
      const range = document.getElementById(`r-${name}`);
      const v = Number(value);
      if (range && Number.isFinite(v)) range.value = valueToSlider(text.closest(".field"), v);
    }
    updateVisibility();
  }

  function radioValue(name) {
    const r = form.querySelector(`input[type=radio][name="${name}"]:checked`);
    return r ? r.value : null;
  }

  function updateVisibility() {
    document.querySelectorAll("[data-show]").forEach((el) => {
      const [name, value] = el.dataset.show.split("=");
      el.classList.toggle("hidden", radioValue(name) !== value);
    });
  }

  function collect() {
    const values = {};
    form.querySelectorAll("input[type=text]").forEach((t) => { values[t.name] = t.value; });
    form.querySelectorAll("input[type=radio]:checked").forEach((r) => { values[r.name] = r.value; });
    return values;
  }

  function clearErrors() {
    form.querySelectorAll(".field-error").forEach((e) => { e.textContent = ""; });
    form.querySelectorAll("input.invalid").forEach((e) => e.classList.remove("invalid"));
  }

  function showError(error) {
    clearErrors();
    const field = error && error.field;
    const box = field ? document.getElementById(`err-${field}`) : null;
    const visible = box && !box.closest(".hidden");
    if (visible) {
      box.textContent = error.message;
      const input = document.getElementById(`f-${field}`);
      if (input) input.classList.add("invalid");
    } else {
      formError.textContent = (error && error.message) || "unknown error";
    }
    statusEl.textContent = visible ? "input error: the plots show the last valid design"
                                   : `input error: ${(error && error.message) || "unknown"}`;
    statusEl.classList.add("error");
  }

  // ---------------------------------------------------------------- requests
  // Text fields: debounced (compute once typing pauses). Sliders: throttled (compute while
  // the slider moves, one request at a time, always with the latest values).
  function schedule(throttled) {
    state.changedAt = performance.now();
    state.dirty = true;
    app.busy = true;
    if (throttled) {
      if (!state.timer) state.timer = setTimeout(kick, THROTTLE_MS);
      return;
    }
    clearTimeout(state.timer);
    state.timer = setTimeout(kick, DEBOUNCE_MS);
  }

  function kick() {
    state.timer = null;
    if (!state.inflight) compute();  // else: compute() runs again when the answer arrives
  }

  async function post(url, values) {
    const response = await fetch(url, {
      method: "POST", headers: { "Content-Type": "application/json" },
      body: JSON.stringify(values),
    });
    return response;
  }

  function settle() {
    // Another change came in while this request was on its way: send the newest values.
    if (state.dirty && !state.timer) { compute(); return; }
    if (!state.dirty && !state.timer) app.busy = false;
  }

  async function compute() {
    const id = ++state.seq;
    const changedAt = state.changedAt;
    state.inflight = true;
    state.dirty = false;
    statusEl.textContent = "computing…";
    statusEl.classList.remove("error");
    let body;
    try {
      const response = await post("/api/compute", collect());
      body = await response.json();
    } catch (err) {
      body = { ok: false, error: { field: null, message: `server unreachable: ${err}` } };
    }
    state.inflight = false;
    if (!body.ok) {
      app.errors += 1;
      showError(body.error);
      settle();
      return;
    }
    clearErrors();
    render(body);
    requestAnimationFrame(() => {
      const ms = performance.now() - changedAt;
      app.lastRedrawMs = ms;
      app.lastServerMs = body.elapsed_ms;
      app.renders += 1;
      state.shown = id;
      statusEl.textContent =
        `updated ${Math.round(ms)} ms after the change (server ${body.elapsed_ms} ms)`;
      settle();
    });
  }

  async function tune() {
    statusEl.textContent = "tuning…";
    const response = await post("/api/tune", collect());
    const body = await response.json();
    if (!body.ok) {
      app.errors += 1;
      showError(body.error);
      return;
    }
    clearErrors();
    setValues(body.values);
    schedule();
  }

  async function saveToml() {
    const response = await post("/api/toml", collect());
    if (!response.ok) {
      showError((await response.json()).error);
      return;
    }
    const text = await response.text();
    const url = URL.createObjectURL(new Blob([text], { type: "text/plain" }));
    const a = document.createElement("a");
    a.href = url;
    a.download = "design.toml";
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
    statusEl.textContent = "saved design.toml (run: webtension simulate design.toml)";
  }

  // ---------------------------------------------------------------- rendering
  function render(result) {
    app.lastResult = result;
    const warnings = document.getElementById("warnings");
    warnings.innerHTML = "";
    for (const w of result.warnings) {
      const div = document.createElement("div");
      div.className = "warning";
      div.dataset.code = w.code;
      div.textContent = "⚠ " + w.message;
      warnings.appendChild(div);
    }
    renderMetrics(result);
    drawPlot(document.getElementById("plot-frequency"),
      Object.assign({ log_x: true }, result.frequency));
    drawPlot(document.getElementById("plot-time"), result.time);
    drawPlot(document.getElementById("plot-spectrum"), result.spectrum);
  }

  function fmt(v, digits) {
    if (v === null || v === undefined) return "—";
    if (typeof v === "boolean") return v ? "yes" : "no";
    return Number(v).toPrecision(digits || 3);
  }

  function renderMetrics(result) {
    const m = result.metrics;
    const items = [["f0", fmt(m.fundamental_hz) + " Hz"]];
    if (result.kind === "passive") {
      items.push(["resonance", fmt(m.resonance_hz) + " Hz"],
                 ["r(0)", fmt(m.low_frequency_ratio)],
                 ["r(f0)", fmt(m.r_at_fundamental)]);
    } else {
      items.push(["stable", fmt(m.stable)],
                 ["gain margin", fmt(m.gain_margin_db) + " dB"],
                 ["phase margin", fmt(m.phase_margin_deg) + "°"],
                 ["peak |U|", fmt(m.peak_velocity_m_s) + " m/s"]);
    }
    items.push(["reduction at f0", fmt(m.reduction_percent) + " %"],
               ["peak |X|", fmt(1e3 * m.peak_displacement_m) + " mm"],
               ["RHP zero", fmt(m.non_minimum_phase)]);
    document.getElementById("metrics").innerHTML =
      items.map(([k, v]) => `<span>${k}: <b>${v}</b></span>`).join("");
  }

  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG_NS, name);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  function niceTicks(lo, hi, count) {
    const span = hi - lo;
    if (!(span > 0)) return [lo];
    const raw = span / count;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => span / s <= count) || 10 * mag;
    const ticks = [];
    for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * span; t += step) {
      ticks.push(Math.abs(t) < 1e-12 * span ? 0 : t);
    }
    return ticks;
  }

  function tickLabel(v) {
    const a = Math.abs(v);
    if (v === 0) return "0";
    if (a >= 1e4 || a < 1e-2) return v.toExponential(0).replace("e+", "e");
    return String(parseFloat(v.toPrecision(3)));
  }

  function scale(lo, hi, a, b, log) {
    if (log) {
      const l0 = Math.log10(lo), l1 = Math.log10(hi);
      return (v) => a + (Math.log10(v) - l0) / (l1 - l0) * (b - a);
    }
    return (v) => a + (v - lo) / (hi - lo) * (b - a);
  }

  function extent(arrays, log) {
    let lo = Infinity, hi = -Infinity;
    for (const arr of arrays) {
      for (const v of arr) {
        if (v === null || !Number.isFinite(v) || (log && v <= 0)) continue;
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
    if (!Number.isFinite(lo)) return log ? [0.1, 10] : [-1, 1];
    if (log) {
      lo = Math.max(lo, hi * 1e-6);
      return [Math.pow(10, Math.floor(Math.log10(lo))), Math.pow(10, Math.ceil(Math.log10(hi)))];
    }
    if (lo === hi) { lo -= 1; hi += 1; }
    const pad = 0.06 * (hi - lo);
    return [lo - pad, hi + pad];
  }

  function pathOf(xs, ys, sx, sy, logX, logY) {
    let d = "", pen = false;
    for (let i = 0; i < xs.length; i++) {
      const x = xs[i], y = ys[i];
      const bad = x === null || y === null || (logX && x <= 0) || (logY && y <= 0);
      if (bad) { pen = false; continue; }
      d += (pen ? "L" : "M") + sx(x).toFixed(1) + " " + sy(y).toFixed(1);
      pen = true;
    }
    return d;
  }

  function drawPlot(svg, spec) {
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    const W = 760, H = 300;
    const secondary = spec.secondary;
    const m = { l: 62, r: secondary ? 62 : 16, t: 38, b: 36 };
    const x0 = m.l, x1 = W - m.r, y0 = H - m.b, y1 = m.t;
    el("text", { x: m.l, y: 14, class: "title" }, svg).textContent = spec.title || "";
    const xs = spec.x || [];
    if (!xs.length) {
      el("text", { x: W / 2, y: H / 2, "text-anchor": "middle" }, svg).textContent = "no data";
      return;
    }
    const logX = !!spec.log_x, logY = !!spec.log_y;
    let [xlo, xhi] = [Infinity, -Infinity];
    for (const v of xs) {
      if (v === null || (logX && v <= 0)) continue;
      xlo = Math.min(xlo, v); xhi = Math.max(xhi, v);
    }
    const [ylo, yhi] = extent(spec.series.map((s) => s.values), logY);
    const sx = scale(xlo, xhi, x0, x1, logX);
    const sy = scale(ylo, yhi, y0, y1, logY);
    const clip = `clip-${svg.id}`;
    const defs = el("defs", {}, svg);
    el("rect", { x: x0, y: y1, width: x1 - x0, height: y0 - y1 },
       el("clipPath", { id: clip }, defs));

    // grid and ticks
    const xt = logX ? decades(xlo, xhi) : niceTicks(xlo, xhi, 8);
    const yt = logY ? decades(ylo, yhi) : niceTicks(ylo, yhi, 6);
    for (const t of xt) {
      const X = sx(t);
      el("line", { x1: X, x2: X, y1: y0, y2: y1, class: "grid" }, svg);
      el("text", { x: X, y: y0 + 14, "text-anchor": "middle" }, svg).textContent = tickLabel(t);
    }
    for (const t of yt) {
      const Y = sy(t);
      el("line", { x1: x0, x2: x1, y1: Y, y2: Y, class: "grid" }, svg);
      el("text", { x: x0 - 5, y: Y + 4, "text-anchor": "end" }, svg).textContent = tickLabel(t);
    }
    el("rect", { x: x0, y: y1, width: x1 - x0, height: y0 - y1, class: "axis" }, svg);
    el("text", { x: (x0 + x1) / 2, y: H - 6, "text-anchor": "middle" }, svg).textContent =
      spec.xlabel || "";
    el("text", { x: 14, y: (y0 + y1) / 2, "text-anchor": "middle",
                 transform: `rotate(-90 14 ${(y0 + y1) / 2})` }, svg).textContent =
      spec.ylabel || "";

    const plotArea = el("g", { "clip-path": `url(#${clip})` }, svg);
    if (spec.band) {
      const a = Math.max(spec.band[0], xlo), b = Math.min(spec.band[1], xhi);
      if (b > a) {
        el("rect", { x: sx(a), y: y1, width: sx(b) - sx(a), height: y0 - y1, class: "band" },
           plotArea);
      }
    }
    (spec.markers || []).forEach((mk, i) => {
      if (!(mk.x >= xlo && mk.x <= xhi)) return;
      const X = sx(mk.x);
      el("line", { x1: X, x2: X, y1: y0, y2: y1, class: "marker" }, plotArea);
      el("text", { x: X + 3, y: y1 + 12 + 12 * i }, plotArea).textContent = mk.label;
    });
    spec.series.forEach((s, i) => {
      el("path", { d: pathOf(xs, s.values, sx, sy, logX, logY), class: "series",
                   stroke: COLORS[i % COLORS.length], "data-name": s.name }, plotArea);
    });
    const legend = spec.series.map((s) => s.name);
    if (secondary) {
      const lim = secondary.limit || 0;
      const [slo, shi] = extent([secondary.values, [lim * 1.05, -lim * 1.05]], false);
      const sy2 = scale(slo, shi, y0, y1, false);
      for (const t of niceTicks(slo, shi, 6)) {
        el("text", { x: x1 + 5, y: sy2(t) + 4 }, svg).textContent = tickLabel(t);
      }
      el("text", { x: W - 10, y: (y0 + y1) / 2, "text-anchor": "middle",
                   transform: `rotate(90 ${W - 10} ${(y0 + y1) / 2})` }, svg).textContent =
        secondary.name;
      const color = COLORS[spec.series.length % COLORS.length];
      el("path", { d: pathOf(xs, secondary.values, sx, sy2, false, false), class: "series",
                   stroke: color, "stroke-width": 1.1, opacity: 0.8,
                   "data-name": secondary.name }, plotArea);
      if (lim) {
        for (const v of [lim, -lim]) {
          el("line", { x1: x0, x2: x1, y1: sy2(v), y2: sy2(v), class: "limit" }, plotArea);
        }
      }
      legend.push(secondary.name + (lim ? " (dashed: stroke ends)" : ""));
    }
    // legend: one row in the top margin, under the title
    let lx = x0;
    legend.forEach((name, i) => {
      const color = COLORS[i % COLORS.length];
      el("line", { x1: lx, x2: lx + 16, y1: 27, y2: 27, stroke: color, "stroke-width": 2.5 }, svg);
      const label = el("text", { x: lx + 20, y: 31, class: "legend" }, svg);
      label.textContent = name;
      let width = 5.6 * name.length;
      try { width = label.getComputedTextLength() || width; } catch (e) { /* detached */ }
      lx += 30 + width;
    });
  }

  function decades(lo, hi) {
    const out = [];
    for (let k = Math.ceil(Math.log10(lo) - 1e-9); k <= Math.floor(Math.log10(hi) + 1e-9); k++) {
      out.push(Math.pow(10, k));
    }
    return out;
  }

  // ---------------------------------------------------------------- start
  async function start() {
    buildFields();
    const response = await fetch("/api/defaults");
    const initial = await response.json();
    state.defaults = initial.defaults;
    setValues(state.defaults);
    const menu = document.getElementById("preset");
    for (const name of Object.keys(initial.presets || {})) {
      const option = document.createElement("option");
      option.value = option.textContent = name;
      menu.appendChild(option);
    }
    menu.addEventListener("change", () => {
      setValues(initial.presets[menu.value]);
      schedule();
    });
    document.getElementById("save-toml").addEventListener("click", saveToml);
    document.getElementById("tune").addEventListener("click", tune);
    document.getElementById("reset").addEventListener("click", () => {
      setValues(state.defaults);
      schedule();
    });
    schedule();
  }
  start();
})();
