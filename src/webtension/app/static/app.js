/* webtension dancer designer: form, debounced fetch to /api/compute, plots (plots.js, uPlot).
   Everything is served by `webtension app` from the package; nothing comes from the internet. */
"use strict";

(function () {
  const DEBOUNCE_MS = 120;
  const THROTTLE_MS = 40;
  const SLIDER_STEPS = 1000;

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
    busy: false, collect: () => collect(), renderComparison: (box, c) => renderComparison(c, box),
    setValues: (v) => setValues(v), schedule: () => schedule(), renderHooks: [],
    post: (url, v) => post(url, v),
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

  // What a screen reader says for a slider: the field's value and unit, not the 0–1000 position.
  function valueText(div, text) {
    const unit = div.dataset.unit ? ` ${div.dataset.unit}` : "";
    const value = text.value.trim();
    if (value.toLowerCase() === "auto") return "auto: the disturbance frequency f0";
    return `${value || "empty"}${unit}`;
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
        if (range) range.setAttribute("aria-valuetext", valueText(div, text));
        schedule();
      });
      if (range) {
        range.addEventListener("input", () => {
          text.value = formatValue(sliderToValue(div, Number(range.value)));
          range.setAttribute("aria-valuetext", valueText(div, text));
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
      if (range) range.setAttribute("aria-valuetext", valueText(text.closest(".field"), text));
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
    syncPreset();
    remember();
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

  // The tuner's verdict goes under its button: a relaxed bound is said, and a design no gains
  // can stabilise is a verdict about the design, not an input error.
  async function tune() {
    statusEl.textContent = "tuning… (a few seconds)";
    const note = document.getElementById("tune-note");
    note.textContent = "tuning…";
    const response = await post("/api/tune", collect());
    const body = await response.json();
    app.lastTune = body;
    if (!body.ok) {
      note.textContent = "";
      app.errors += 1;
      showError(body.error);
      return;
    }
    clearErrors();
    const tuned = Object.entries(body.values).map(([k, v]) => `${k} = ${v}`).join(", ");
    note.textContent = Object.keys(body.values).length === 0
      ? `Not tuned: ${body.note}`
      : (body.met ? `Tuned for max|S| ≤ ${body.max_sensitivity}: ${tuned}.`
                  : `Tuned to the best reachable bound: ${tuned}. ${body.note}`);
    note.classList.toggle("relaxed", !body.met);
    statusEl.textContent = Object.keys(body.values).length ? "tuned" : "not tuned (see the note)";
    if (!Object.keys(body.values).length) return;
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
      div.setAttribute("role", "status");
      div.dataset.code = w.code;
      div.textContent = "⚠ " + w.message;
      warnings.appendChild(div);
    }
    document.getElementById("model-name").textContent =
      `Model: ${result.model_name}; ${result.kind} dancer.`;
    renderMetrics(result);
    renderComparison(result.comparison);
    for (const hook of app.renderHooks) hook(result);
    const models = result.models || {};
    const plots = window.webtensionPlots;
    const pin = app.pinned || {};  // design B, pinned in the loop views (loop.js)
    plots.draw("frequency", result.frequency, { logX: true, model: models.frequency,
                                                pinned: pin.frequency });
    plots.draw("time", result.time, { model: models.time, pinned: pin.time });
    plots.draw("spectrum", result.spectrum, { model: models.spectrum, pinned: pin.spectrum });
  }

  function fmt(v, digits) {
    if (v === null || v === undefined) return "—";
    if (typeof v === "boolean") return v ? "yes" : "no";
    return Number(v).toPrecision(digits || 3);
  }

  function renderMetrics(result) {
    const m = result.metrics;
    const models = result.models || {};
    const items = [["f0", fmt(m.fundamental_hz) + " Hz", "speed / circumference"]];
    if (result.kind === "passive") {
      items.push(["resonance", fmt(m.resonance_hz) + " Hz", models.resonance_hz],
                 ["r(0)", fmt(m.low_frequency_ratio), models.low_frequency_ratio],
                 ["r(f0)", fmt(m.r_at_fundamental), models.r_at_fundamental]);
    } else {
      items.push(["stable", fmt(m.stable), models.stable]);
      if (m.gain_margin_db !== null && m.gain_margin_db !== undefined) {
        // Stable, or inside the unit circle but not settling: the margins are true numbers.
        items.push(["gain margin", fmt(m.gain_margin_db) + " dB", models.stable],
                   ["phase margin", fmt(m.phase_margin_deg) + "°", models.stable]);
      } else {
        items.push(["margins", "meaningless (unstable loop)", models.stable]);
      }
      if (!m.stable && m.stability_note) {
        items.push(["why", m.stability_note, "the settling rule"]);
      }
      items.push(["peak |U|", fmt(m.peak_velocity_m_s) + " m/s", models.reduction_percent]);
    }
    items.push(["reduction at f0", fmt(m.reduction_percent) + " %", models.reduction_percent],
               ["peak |X|", fmt(1e3 * m.peak_displacement_m) + " mm", models.reduction_percent],
               ["RHP zero", fmt(m.non_minimum_phase), "U→T2 of " + result.model_name]);
    const box = document.getElementById("metrics");
    box.innerHTML = "";
    for (const [k, v, model] of items) {
      const span = document.createElement("span");
      span.className = "metric";
      span.dataset.metric = k;
      span.title = model ? `model: ${model}` : "";
      span.innerHTML = `${k}: <b></b>`;
      span.querySelector("b").textContent = v;
      if (v.startsWith("meaningless")) span.classList.add("muted");
      box.appendChild(span);
    }
  }

  function renderComparison(comparison, target) {
    const box = target || document.getElementById("comparison");
    box.classList.toggle("hidden", !comparison);
    if (!comparison) { box.innerHTML = ""; return; }
    const rows = comparison.rows.map((r) =>
      `<tr><th scope="row"></th><td></td><td></td></tr>`).join("");
    box.innerHTML = `<h2>${comparison.title || "Two models, two numbers"}</h2><table><thead><tr><th scope="col">model` +
      `</th><th scope="col">quantity</th><th scope="col">value</th></tr></thead>` +
      `<tbody>${rows}</tbody></table><p class="why"></p>`;
    box.querySelectorAll("tbody tr").forEach((tr, i) => {
      const r = comparison.rows[i];
      tr.children[0].textContent = r.model;
      tr.children[1].textContent = r.quantity;
      tr.children[2].textContent = r.reading;
    });
    box.querySelector(".why").textContent = comparison.sentence;
  }

  // The "Start from" menu shows the preset the form equals, or "custom design".
  function syncPreset() {
    const menu = document.getElementById("preset");
    const values = collect();
    let match = "";
    for (const [name, preset] of Object.entries(state.presets || {})) {
      const same = Object.entries(preset).every(([k, v]) => {
        if (!(k in values)) return true;
        const a = Number(values[k]), b = Number(v);
        return String(values[k]).trim() === String(v) ||
          (Number.isFinite(a) && Number.isFinite(b) && Math.abs(a - b) <= 1e-9 * Math.abs(b));
      });
      if (same) { match = name; break; }
    }
    menu.value = match;
    renderExperiment(match);
  }

  // The paper's experiment a calibrated preset reproduces: the report's number simulated on
  // the line is the headline; the ensemble's median and range and the linear model's number
  // stand beside it, each labelled (webtension.experiments.presets.preset_reading).
  function renderExperiment(title) {
    const box = document.getElementById("experiment");
    const e = (state.experiments || {})[title];
    box.classList.toggle("hidden", !e);
    if (!e) { box.textContent = ""; return; }
    const pct = (v) => (v === null || v === undefined ? "—" : `${fmt(v)} %`);
    const row = `${e.comparison.experiment} · ${e.comparison.quantity} (${e.comparison.model})`;
    const from = e.source === "report" ? `the report (${state.report})`
      : "computed by the report's code path (no report read)";
    const add = (tag, text) => {
      const el = document.createElement(tag);
      el.textContent = text;
      box.appendChild(el);
      return el;
    };
    box.textContent = "";
    add("h2", "The paper's experiment — the paper: " +
      (typeof e.paper === "number" ? `${e.paper} %` : e.paper));
    const head = add("p", "Simulated on the line: ");
    const b = document.createElement("b");
    b.dataset.headline = "1";
    b.textContent = e.working ? pct(e.reduction_percent) : "not a working loop";
    head.appendChild(b);
    head.appendChild(document.createTextNode(` — the report's row ${row}, ${from}.`));
    add("p", e.ensemble
      ? `Across the unknowns (study engine, ${e.ensemble.n_samples} kept samples` +
        `${e.ensemble.indicative ? ", indicative" : ""}): median ${pct(e.ensemble.median)}, ` +
        `90 % of samples ${pct(e.ensemble.interval[0])} to ${pct(e.ensemble.interval[1])} — ` +
        `${e.ensemble.label}.`
      : `Across the unknowns: no number (${e.ensemble_note}).`);
    add("p", `Linear model (${e.linear.model}): ${pct(e.linear.percent)} — a linear model's ` +
      "number, not the line's. The numbers below are the designer's linear section model's.");
  }

  // The paper's experiments with the calibrated parameters (webtension.experiments.presets):
  // computed once by the server in the background; added to the menu when ready.
  async function loadExperiments(menu, attempt) {
    let answer;
    try {
      answer = await (await fetch("/api/experiments")).json();
    } catch (e) { return; }
    const note = document.getElementById("preset-note");
    if (answer.state === "calibrating") {
      if (!note.textContent) note.textContent = "calibrating the paper's experiments…";
      if (attempt < 200) setTimeout(() => loadExperiments(menu, attempt + 1), 2000);
      return;
    }
    if (note.textContent.startsWith("calibrating")) note.textContent = "";
    if (answer.state === "disabled") return;
    if (answer.state !== "ready") {
      note.textContent = `calibrated presets unavailable: ${answer.error}`;
      return;
    }
    const group = document.createElement("optgroup");
    group.label = "The paper's experiments (calibrated)";
    for (const [name, values] of Object.entries(answer.presets)) {
      const option = document.createElement("option");
      option.value = option.textContent = name;
      group.appendChild(option);
      state.presets[name] = values;
    }
    state.notes = answer.notes;
    state.report = answer.report;
    state.experiments = {};
    for (const e of answer.experiments || []) state.experiments[e.title] = e;
    menu.appendChild(group);
    app.experimentsReady = true;
    syncPreset();
  }

  // ---------------------------------------------------------------- designs that last
  // The last design is kept in the browser (localStorage) and in the address (the hash holds
  // the fields that differ from the defaults), so a reload or a shared link reopens it.
  const STORAGE_KEY = "webtension.designer.v1";

  function changedFields() {
    const values = collect();
    const out = {};
    for (const [k, v] of Object.entries(values)) {
      if (String(state.defaults[k]) !== String(v)) out[k] = v;
    }
    return out;
  }

  function encodeHash(fields) {
    const bytes = new TextEncoder().encode(JSON.stringify(fields));
    let bin = "";
    bytes.forEach((b) => { bin += String.fromCharCode(b); });
    return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
  }

  function decodeHash(hash) {
    const m = /(?:^#|&)design=([A-Za-z0-9_-]+)/.exec(hash || "");
    if (!m) return null;
    try {
      const b64 = m[1].replace(/-/g, "+").replace(/_/g, "/");
      const bin = atob(b64 + "===".slice((b64.length + 3) % 4));
      const fields = JSON.parse(new TextDecoder().decode(
        Uint8Array.from(bin, (c) => c.charCodeAt(0))));
      if (!fields || typeof fields !== "object" || Array.isArray(fields)) return null;
      // Only known fields, as strings: the server validates every one of them anyway.
      const known = {};
      for (const [k, v] of Object.entries(fields)) {
        if (k in state.defaults && (typeof v === "string" || typeof v === "number")) {
          known[k] = String(v);
        }
      }
      return known;
    } catch (e) { return null; }
  }

  function shareUrl() {
    const url = new URL(window.location.href);
    url.hash = `design=${encodeHash(changedFields())}`;
    return url.toString();
  }

  function remember() {
    const fields = changedFields();
    try { localStorage.setItem(STORAGE_KEY, JSON.stringify({ fields })); } catch (e) { /* off */ }
    const hash = Object.keys(fields).length ? `#design=${encodeHash(fields)}` : "";
    if (window.location.hash !== hash) {
      history.replaceState(null, "", window.location.pathname + window.location.search + hash);
    }
  }

  function restored() {
    const fromHash = decodeHash(window.location.hash);
    if (fromHash) return [fromHash, "the link"];
    try {
      const kept = JSON.parse(localStorage.getItem(STORAGE_KEY) || "null");
      if (kept && kept.fields && typeof kept.fields === "object") {
        const known = {};
        for (const [k, v] of Object.entries(kept.fields)) {
          if (k in state.defaults) known[k] = String(v);
        }
        return [known, "this browser's last design"];
      }
    } catch (e) { /* storage off or corrupt: the defaults */ }
    return [null, ""];
  }
  app.shareUrl = shareUrl;
  app.storageKey = STORAGE_KEY;

  async function copyLink() {
    const url = shareUrl();
    const out = document.getElementById("share-url");
    out.value = url;
    out.classList.remove("hidden");
    out.select();
    try { await navigator.clipboard.writeText(url); statusEl.textContent = "link copied"; }
    catch (e) { statusEl.textContent = "link selected: copy it (Ctrl+C)"; }
  }

  // ---------------------------------------------------------------- start
  async function start() {
    buildFields();
    const response = await fetch("/api/defaults");
    const initial = await response.json();
    state.defaults = initial.defaults;
    setValues(state.defaults);
    const [kept, from] = restored();
    if (kept && Object.keys(kept).length) {
      setValues(kept);
      document.getElementById("preset-note").textContent = `reopened from ${from}`;
    }
    state.presets = initial.presets || {};
    const menu = document.getElementById("preset");
    const custom = document.createElement("option");
    custom.value = "";
    custom.textContent = "custom design";
    menu.appendChild(custom);
    for (const name of Object.keys(initial.presets || {})) {
      const option = document.createElement("option");
      option.value = option.textContent = name;
      menu.appendChild(option);
    }
    menu.addEventListener("change", () => {
      if (!menu.value) return;
      setValues(initial.presets[menu.value]);
      schedule();
    });
    menu.addEventListener("change", () => {
      const note = (state.notes || {})[menu.value];
      document.getElementById("preset-note").textContent = note || "";
    });
    loadExperiments(menu, 0);
    document.getElementById("save-toml").addEventListener("click", saveToml);
    document.getElementById("tune").addEventListener("click", tune);
    document.getElementById("share").addEventListener("click", copyLink);
    document.getElementById("reset").addEventListener("click", () => {
      setValues(state.defaults);
      schedule();
    });
    schedule();
  }
  start();
})();
