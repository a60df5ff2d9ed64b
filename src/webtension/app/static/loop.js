/* webtension designer: the loop views (POST /api/loop): open-loop Bode with the margins, the
   closed-loop pole–zero map with the slowest mode, the step responses; the speed sweep
   (POST /api/sweep); and "Pin as B", which overlays a pinned design on every plot. */
"use strict";

(function () {
  const SVG_NS = "http://www.w3.org/2000/svg";
  const app = window.webtensionApp;
  const plots = window.webtensionPlots;
  const loop = app.loop = { views: 0, inflight: false, again: false, last: null, sweeps: 0 };
  const $ = (id) => document.getElementById(id);

  async function refresh() {
    if (loop.inflight) { loop.again = true; return; }
    loop.inflight = true;
    loop.again = false;
    try {
      const response = await app.post("/api/loop", app.collect());
      const body = await response.json();
      if (body.ok) show(body);
      else $("model-pz").textContent = `loop views: ${body.error.message}`;
    } catch (e) { /* the server is gone: the status line says so */ }
    loop.inflight = false;
    if (loop.again) refresh();
  }

  function phaseSpec(bode) {
    const markers = (bode.markers || []).filter((m) => m.label.startsWith("PM"));
    return { title: "Phase of the same (degrees)", x: bode.x, xlabel: bode.xlabel,
             ylabel: "phase (°)", log_y: false, series: bode.phase, markers };
  }

  function show(body) {
    loop.last = body;
    const pin = app.pinned || {};
    const model = body.kind === "active" ? "sampled loop (ZOH, actuator lag) of the page's model"
                                         : "full linear model T0 → T2 (no controller)";
    const bode = Object.assign({}, body.bode, {
      markers: (body.bode.markers || []).filter((m) => m.label.startsWith("GM")) });
    plots.draw("bode", bode, { logX: true, model, pinned: pin.bode });
    plots.draw("phase", phaseSpec(body.bode), { logX: true, model, pinned: pin.phase });
    plots.draw("steps", body.steps, { model, pinned: pin.steps });
    drawPz(body.pz, pin.pz);
    loop.views += 1;
  }

  // ---------------------------------------------------------------- pole–zero map (SVG)
  function el(name, attrs, parent) {
    const node = document.createElementNS(SVG_NS, name);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  function drawPz(pz, pinned) {
    const box = $("pz-drawing");
    box.innerHTML = "";
    $("title-pz").textContent = pz.title;
    $("model-pz").textContent = `z-plane at T_s = ${pz.sample_period} s; the unit circle is ` +
      "the stability limit. Zeros outside |z| < 10 are left out.";
    const size = Math.max(240, Math.min(420, box.clientWidth || 360));
    const R = size / 2 - 26;
    const c = size / 2;
    const svg = el("svg", { viewBox: `0 0 ${size} ${size}`, width: size, height: size,
                            role: "img", "aria-label": `${pz.title}. ` +
                            (pz.slowest ? pz.slowest.label : "") }, box);
    const all = pz.poles.concat(pz.zeros);
    const reach = Math.max(1.1, ...all.map(([re, im]) => Math.hypot(re, im) * 1.05));
    const sc = R / reach;
    const X = (re) => c + re * sc, Y = (im) => c - im * sc;
    el("line", { x1: 4, y1: c, x2: size - 4, y2: c, stroke: "#9ca3af" }, svg);
    el("line", { x1: c, y1: 4, x2: c, y2: size - 4, stroke: "#9ca3af" }, svg);
    el("circle", { cx: c, cy: c, r: sc, fill: "none", stroke: "#1f2937",
                   "stroke-dasharray": "4 3" }, svg);
    const label = (x, y, t, anchor) => {
      const n = el("text", { x, y, "text-anchor": anchor || "start", class: "pz-label" }, svg);
      n.textContent = t;
      return n;
    };
    label(size - 6, c - 4, "Re z", "end");
    label(c + 4, 14, "Im z");
    const mark = (re, im, kind, colour) => {
      const x = X(re), y = Y(im), d = 4.5;
      if (kind === "pole") {
        el("path", { d: `M${x - d} ${y - d} L${x + d} ${y + d} M${x - d} ${y + d} L${x + d} ${y - d}`,
                     stroke: colour, "stroke-width": 2, class: "pz-pole" }, svg);
      } else {
        el("circle", { cx: x, cy: y, r: d, fill: "none", stroke: colour, "stroke-width": 1.8,
                       class: "pz-zero" }, svg);
      }
    };
    if (pinned) {
      pinned.poles.forEach(([re, im]) => mark(re, im, "pole", "#9ca3af"));
      pinned.zeros.forEach(([re, im]) => mark(re, im, "zero", "#9ca3af"));
    }
    pz.zeros.forEach(([re, im]) => mark(re, im, "zero", "#0062b8"));
    pz.poles.forEach(([re, im]) => mark(re, im, "pole", "#c2410c"));
    const slow = pz.slowest;
    if (slow) {
      const x = X(slow.re), y = Y(slow.im);
      el("circle", { cx: x, cy: y, r: 9, fill: "none", stroke: "#b45309", "stroke-width": 2 }, svg);
      const t = label(x - 12, y - 14, slow.label, "end");
      t.classList.add("pz-slow");
      const b = t.getBBox();
      if (b.x < 2) { t.setAttribute("x", x + 12); t.setAttribute("text-anchor", "start"); }
      const b2 = t.getBBox();
      if (b2.x + b2.width > size - 2) t.setAttribute("x", x - 12 - (b2.x + b2.width - size + 2));
      const tau = slow.tau_s;
      $("pz-slowest").textContent = `${slow.label} (|z| = ${slow.radius.toPrecision(9)}` +
        (slow.freq_hz > 1e-9 ? `, oscillating at ${slow.freq_hz.toPrecision(3)} Hz` : "") + ")" +
        (tau && tau > 60 ? ": a mode this slow is what makes the loop \"stable: no\" by the " +
         "settling rule" : "");
    } else {
      $("pz-slowest").textContent = "";
    }
    loop.pz = pz;
    fillPzTable();
  }

  function fillPzTable() {
    const box = $("datatable-pz");
    if (box.classList.contains("hidden") || !loop.pz) return;
    const ts = loop.pz.sample_period;
    const rows = [];
    for (const [kind, list] of [["pole", loop.pz.poles], ["zero", loop.pz.zeros]]) {
      for (const [re, im] of list) {
        const r = Math.hypot(re, im);
        const sRe = Math.log(r) / ts, sIm = Math.atan2(im, re) / ts;
        const tau = sRe < 0 ? (-1 / sRe).toPrecision(3) + " s" : "—";
        rows.push(`<tr><th scope="row">${kind}</th><td>${re.toPrecision(6)}</td>` +
                  `<td>${im.toPrecision(4)}</td><td>${r.toPrecision(9)}</td><td>${tau}</td>` +
                  `<td>${(Math.abs(sIm) / (2 * Math.PI)).toPrecision(3)}</td></tr>`);
      }
    }
    box.innerHTML = `<table><caption>Poles and zeros (z-plane), with s = ln(z)/T_s</caption>` +
      `<thead><tr><th scope="col">kind</th><th scope="col">Re z</th><th scope="col">Im z</th>` +
      `<th scope="col">|z|</th><th scope="col">time constant</th><th scope="col">frequency (Hz)` +
      `</th></tr></thead><tbody>${rows.join("")}</tbody></table>`;
  }

  // ---------------------------------------------------------------- A/B and the sweep
  function pin() {
    const r = app.lastResult;
    if (!r || !loop.last) return;
    app.pinned = { frequency: r.frequency, time: r.time, spectrum: r.spectrum,
                   bode: loop.last.bode, phase: phaseSpec(loop.last.bode),
                   steps: loop.last.steps, pz: loop.last.pz,
                   sweep: loop.sweep || null, values: app.collect() };
    $("unpin").disabled = false;
    $("pin-note").textContent = "B pinned: every plot overlays it in grey (dashed, “B (pinned)”).";
    app.schedule();
  }

  function unpin() {
    app.pinned = null;
    $("unpin").disabled = true;
    $("pin-note").textContent = "";
    app.schedule();
  }

  async function sweep() {
    $("sweep-status").textContent = "sweeping the speed…";
    const response = await app.post("/api/sweep", app.collect());
    const body = await response.json();
    if (!body.ok) { $("sweep-status").textContent = body.error.message; return; }
    loop.sweep = body.sweep;
    $("fig-sweep").classList.remove("hidden");
    const unstable = body.sweep.stable.filter((v) => !v).length;
    $("sweep-status").textContent = `${body.sweep.x.length} speeds` +
      (unstable ? `; the loop is unstable at ${unstable} of them (second trace)` : "");
    plots.draw("sweep", body.sweep, { logX: true, model: "linear model, f0 = speed / " +
      "circumference (or the fixed frequency)", pinned: (app.pinned || {}).sweep });
    loop.sweeps += 1;
  }

  // The loop views wait until the plots have settled (LOOP_DELAY_MS after the last redraw,
  // nothing pending): while a slider moves, the server's time goes to the main plots.
  const LOOP_DELAY_MS = 350;
  let timer = null;
  function later() {
    clearTimeout(timer);
    timer = setTimeout(() => {
      if (app.busy) { later(); return; }
      refresh();
    }, LOOP_DELAY_MS);
  }
  app.renderHooks.push(later);
  $("pin").addEventListener("click", pin);
  $("unpin").addEventListener("click", unpin);
  $("sweep-run").addEventListener("click", sweep);
  $("table-pz-button").addEventListener("click", (ev) => {
    const box = $("datatable-pz");
    const open = box.classList.contains("hidden");
    box.classList.toggle("hidden", !open);
    ev.target.setAttribute("aria-expanded", String(open));
    fillPzTable();
  });
  if (app.lastResult) refresh();
})();
