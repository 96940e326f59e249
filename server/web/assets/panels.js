// The job page's further panels, drawn from the result JSON (mocapnoise.analysis/1) and the
// job: a channel's PSD with its detected lines (`--psd`), its dynamic-ADEV map with the change
// points (`--dynamic`), and the job's check against the room's baseline. Each comes with its
// numbers in a table one click away (the plots' text alternative). DOM calls only.
'use strict';

const Panels = (() => {
  const { el } = MN;
  const NS = 'http://www.w3.org/2000/svg';
  const W = 640;

  function node(tag, attrs, text) {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (text !== undefined) e.textContent = String(text);
    return e;
  }

  function fmt(v) {
    return typeof v === 'number' && Number.isFinite(v) ? v.toPrecision(4) : '—';
  }

  function table(cls, headers, rows) {
    return el('table', { class: cls },
      el('thead', {}, el('tr', {}, ...headers.map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, ...rows.map((r) => el('tr', {}, ...r.map((v) => el('td', { class: typeof v === 'number' ? 'num' : '', text: typeof v === 'number' ? fmt(v) : v }))))));
  }

  function scroll(e) {
    return el('div', { class: 'scroll' }, e);
  }

  // A <details> whose table is only built when opened (a long session has thousands of cells).
  function lazyDetails(summary, build) {
    const d = el('details', {}, el('summary', { text: summary }));
    d.addEventListener('toggle', () => {
      if (d.open && d.children.length === 1) d.append(build());
    });
    return d;
  }

  function logAxes(svg, box, lx, ly, xLabel, yLabel) {
    const g = node('g', { class: 'axes', stroke: '#888', 'font-size': 11 });
    for (let e = lx[0]; e <= lx[1]; e++) {
      const x = box.X(10 ** e);
      g.append(node('line', { x1: x, x2: x, y1: box.t, y2: box.b, 'stroke-opacity': 0.3 }));
      g.append(node('text', { x, y: box.b + 16, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, '1e' + e));
    }
    for (let e = ly[0]; e <= ly[1]; e++) {
      const y = box.Y(10 ** e);
      g.append(node('line', { x1: box.l, x2: box.r, y1: y, y2: y, 'stroke-opacity': 0.3 }));
      g.append(node('text', { x: box.l - 6, y: y + 4, 'text-anchor': 'end', stroke: 'none', fill: '#333' }, '1e' + e));
    }
    g.append(node('text', { x: (box.l + box.r) / 2, y: box.b + 34, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, xLabel));
    const my = (box.t + box.b) / 2;
    g.append(node('text', { x: 14, y: my, 'text-anchor': 'middle', stroke: 'none', fill: '#333', transform: `rotate(-90 14 ${my})` }, yLabel));
    svg.append(g);
  }

  function decades(values) {
    const pos = values.filter((v) => v > 0);
    return [Math.floor(Math.log10(Math.min(...pos))), Math.ceil(Math.log10(Math.max(...pos)))];
  }

  // The Welch density on log-log axes, each detected line ringed at its frequency; the lines'
  // frequency, amplitude (peak, the channel's unit) and significance in a table.
  function psd(channel, index) {
    const p = channel.psd;
    if (!p) return null;
    const unit = channel.unit || '';
    const spec = p.spectrum || { f_hz: [], density: [] };
    const pts = spec.f_hz.map((f, i) => [f, spec.density[i]]).filter(([f, d]) => f > 0 && d > 0);
    const peaks = p.peaks || [];
    const H = 300;
    const svg = node('svg', { class: 'psd', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'psd-title-' + index });
    svg.append(node('title', { id: 'psd-title-' + index }, `PSD of ${channel.name}: ${pts.length} bands, ${peaks.length} line(s)`));
    if (pts.length) {
      const lx = decades(pts.map((q) => q[0])), ly = decades(pts.map((q) => q[1]));
      const box = { l: 70, r: W - 20, t: 15, b: H - 45 };
      box.X = (f) => box.l + (Math.log10(f) - lx[0]) / Math.max(lx[1] - lx[0], 1) * (box.r - box.l);
      box.Y = (d) => box.b - (Math.log10(d) - ly[0]) / Math.max(ly[1] - ly[0], 1) * (box.b - box.t);
      logAxes(svg, box, lx, ly, 'f (Hz)', `S (${unit}²/Hz)`);
      svg.append(node('polyline', { class: 'spectrum', fill: 'none', stroke: '#1f77b4', 'stroke-width': 1.3, points: pts.map(([f, d]) => `${box.X(f).toFixed(1)},${box.Y(d).toFixed(1)}`).join(' ') }));
      const marks = node('g', { class: 'peaks', stroke: '#d62728', fill: 'none', 'stroke-width': 1.5 });
      for (const pk of peaks) {
        if (!(pk.f_hz > 0)) continue;
        const x = box.X(pk.f_hz);
        marks.append(node('line', { x1: x, x2: x, y1: box.t, y2: box.b, 'stroke-dasharray': '4 3' }));
        marks.append(node('text', { x: x + 4, y: box.t + 12, stroke: 'none', fill: '#d62728', 'font-size': 11 }, `${fmt(pk.f_hz)} Hz`));
      }
      svg.append(marks);
    }
    const lines = peaks.length ?
      table('psd-lines', ['f (Hz)', `Amplitude (${unit}, peak)`, 'Significance (× floor)'], peaks.map((pk) => [pk.f_hz, pk.amplitude, pk.significance])) :
      el('p', { class: 'muted', text: 'No line above the floor (10⁻³ family-wise false-alarm rate).' });
    return el('section', { class: 'psd-panel', 'data-channel': channel.name },
      el('h3', { text: `PSD (Welch, ${p.segments} segment(s), Δf ${fmt(p.df_hz)} Hz) and its lines` }),
      el('div', { class: 'channel-body' }, svg, el('div', {}, lines,
        lazyDetails(`The plotted density (${pts.length} bands)`, () => scroll(table('psd-spectrum', ['f (Hz)', `S (${unit}²/Hz)`], pts))))));
  }

  // Diverging colour of a ratio to the row's median: blue below, white at 1, red above (±2×).
  function ratioColor(r) {
    const x = Math.max(-1, Math.min(1, Math.log2(r)));
    const c = (a, b) => Math.round(a + (b - a) * Math.abs(x));
    return x < 0 ? `rgb(${c(255, 33)},${c(255, 102)},${c(255, 172)})` : `rgb(${c(255, 178)},${c(255, 24)},${c(255, 43)})`;
  }

  // The dynamic ADEV as a map: a column a window (its time span), a row an octave τ, each cell
  // the window's deviation over that τ's median across windows; the change points as dashed
  // lines labelled with their ratio, the gross events as ticks under the time axis.
  function dynamicMap(channel, index) {
    const d = channel.dynamic;
    if (!d) return null;
    const est = (d.change_test && d.change_test.estimator) || Object.keys((d.windows[0] || {}).curves || {})[0];
    const taus = [...new Set(d.windows.flatMap((w) => ((w.curves || {})[est] || []).map((p) => p.tau_s)))].sort((a, b) => a - b);
    const cell = new Map();
    for (const [wi, w] of d.windows.entries()) for (const p of (w.curves || {})[est] || []) if (p.dev > 0) cell.set(wi + ' ' + p.tau_s, p.dev);
    const median = taus.map((t) => {
      const v = d.windows.map((w, wi) => cell.get(wi + ' ' + t)).filter((x) => x > 0).sort((a, b) => a - b);
      return v.length ? v[Math.floor(v.length / 2)] : NaN;
    });
    const t0 = d.windows.length ? Math.min(...d.windows.map((w) => w.t_start_s)) : 0;
    const t1 = d.windows.length ? Math.max(...d.windows.map((w) => w.t_end_s)) : 1;
    const rowH = Math.max(8, Math.min(22, 260 / Math.max(taus.length, 1)));
    const box = { l: 80, r: W - 20, t: 20, b: 20 + rowH * taus.length };
    const H = box.b + 72;
    const X = (t) => box.l + (t - t0) / Math.max(t1 - t0, 1e-9) * (box.r - box.l);
    const svg = node('svg', { class: 'dynamic', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'dyn-title-' + index });
    svg.append(node('title', { id: 'dyn-title-' + index }, `Dynamic ${est} of ${channel.name}: ${d.windows.length} windows of ${d.window_s} s, ${d.change_points.length} change point(s)`));
    const cells = node('g', { class: 'cells' });
    const step = d.step_s || (t1 - t0);
    for (const [wi, w] of d.windows.entries()) {
      // A window's value belongs to its middle, where the change points and the CLI's SVG
      // (client/plot/plot_dynamic.cc) put it: its column spans one step centred there (the
      // windows overlap), cut at the recording's ends.
      const mid = (w.t_start_s + w.t_end_s) / 2;
      const x0 = X(Math.max(t0, mid - step / 2)), x1 = X(Math.min(t1, mid + step / 2));
      for (const [ti, t] of taus.entries()) {
        const dev = cell.get(wi + ' ' + t);
        if (!(dev > 0) || !(median[ti] > 0)) continue;
        cells.append(node('rect', { 'data-t-mid-s': mid, x: x0.toFixed(1), y: (box.b - (ti + 1) * rowH).toFixed(1), width: Math.max(x1 - x0, 1).toFixed(1), height: rowH, fill: ratioColor(dev / median[ti]) }));
      }
    }
    svg.append(cells);
    const g = node('g', { class: 'axes', 'font-size': 11, fill: '#333' });
    for (const [ti, t] of taus.entries()) if (ti % Math.ceil(taus.length / 8) === 0) g.append(node('text', { x: box.l - 6, y: box.b - ti * rowH - rowH / 2 + 4, 'text-anchor': 'end' }, fmt(t).replace(/\.?0+$/, '') + ' s'));
    for (let k = 0; k <= 5; k++) {
      const t = t0 + (t1 - t0) * k / 5;
      g.append(node('text', { x: X(t), y: box.b + 14, 'text-anchor': 'middle' }, Math.round(t) + ' s'));
    }
    g.append(node('text', { x: (box.l + box.r) / 2, y: box.b + 30, 'text-anchor': 'middle' }, 'time in the recording (s, window mid); rows: τ'));
    svg.append(g);
    const events = node('g', { class: 'gross-events', stroke: '#ff7f0e', 'stroke-width': 2 });
    for (const e of d.gross_events || []) events.append(node('line', { x1: X(e.t_start_s), x2: X(e.t_start_s), y1: box.b + 1, y2: box.b + 6 }));
    svg.append(events);
    const cps = node('g', { class: 'change-points', stroke: '#000', 'stroke-width': 1.5 });
    for (const c of d.change_points) {
      cps.append(node('line', { x1: X(c.t_s), x2: X(c.t_s), y1: box.t - 6, y2: box.b, 'stroke-dasharray': '5 3' }));
      cps.append(node('text', { x: X(c.t_s) + 3, y: box.t - 8, stroke: 'none', fill: '#000', 'font-size': 11 }, `×${fmt(c.ratio)} at ${fmt(c.tau_s)} s`));
    }
    svg.append(cps);
    const legend = node('g', { class: 'legend', 'font-size': 11, fill: '#333' });
    [0.5, 0.71, 1, 1.41, 2].forEach((r, k) => {
      legend.append(node('rect', { x: box.l + k * 40, y: H - 20, width: 40, height: 10, fill: ratioColor(r), stroke: '#ccc' }));
      legend.append(node('text', { x: box.l + k * 40 + 20, y: H - 24, 'text-anchor': 'middle' }, '×' + r));
    });
    legend.append(node('text', { x: box.l + 210, y: H - 11 }, 'deviation ÷ the τ row\'s median'));
    svg.append(legend);
    const test = d.change_test || {};
    const changes = d.change_points.length ?
      table('change-points', ['t (s)', 'τ (s)', 'Ratio after/before', 'z', 'Significant at τ (s)'], d.change_points.map((c) => [c.t_s, c.tau_s, c.ratio, c.z, (c.taus_s || []).map(fmt).join(', ')])) :
      el('p', { class: 'muted', text: 'No change point.' });
    return el('section', { class: 'dynamic-panel', 'data-channel': channel.name },
      el('h3', { text: `Dynamic ${est}: ${d.windows.length} windows of ${d.window_s} s every ${d.step_s} s; ${d.change_points.length} change point(s) (${test.tests || 0} tests, |z| > ${fmt(test.z_threshold)}); ${d.gross_events_total || 0} gross event(s)` }),
      el('div', { class: 'channel-body' }, svg, el('div', {}, changes,
        lazyDetails(`The mapped numbers (${d.windows.length} windows × ${taus.length} τ)`, () => scroll(table('dynamic-cells', ['Window start (s)', 'Window end (s)', ...taus.map((t) => 'σ at ' + fmt(t) + ' s')],
          d.windows.map((w, wi) => [w.t_start_s, w.t_end_s, ...taus.map((t) => cell.get(wi + ' ' + t))])))))));
  }

  // Centred labels (x, text) at `fontPx` each given the lowest row (0, 1, ...) where it keeps a
  // gap from every label already there; a label's width is taken generously (0.62 em a
  // character, digits and the minus of a sans-serif face are narrower).
  function placeLabels(labels, fontPx) {
    const gap = 4, rowEnds = [];
    return labels.slice().sort((a, b) => a.x - b.x).map((lab) => {
      const half = (lab.text.length * 0.62 * fontPx) / 2;
      let row = rowEnds.findIndex((end) => lab.x - half >= end + gap);
      if (row < 0) row = rowEnds.push(-Infinity) - 1;
      rowEnds[row] = lab.x + half;
      return { ...lab, row };
    });
  }

  // The job's check against its room's baseline: per checked value its t (this session) and
  // EWMA t on a band whose zones are the warn and alert bounds (RoomCheck.warn_t, alert_t).
  function checkBand(check) {
    if (!check || !check.verdict) return null;
    const values = check.values || [];
    const warn = check.warn_t || 0, alert = check.alert_t || 0;
    // A signed log scale, sign(t)·log10(1 + |t|): the zones near 0 stay readable beside a t
    // of 60 (an alerted session).
    const g10 = (t) => Math.sign(t) * Math.log10(1 + Math.abs(t));
    const span = Math.max(g10(alert * 1.5), ...values.flatMap((v) => [Math.abs(g10(v.t || 0)), Math.abs(g10(v.ewma_t || 0))]).map((x) => x * 1.05), 1);
    const rowH = 20, l = 150, r = W - 90;
    const X = (t) => l + (Math.max(-span, Math.min(span, g10(t))) + span) / (2 * span) * (r - l);
    // The bounds' labels over the band, in as many rows as it takes for none to overlap
    // another: close bounds (warn 2, alert 2.5) stack rather than print over each other.
    const bounds = placeLabels([-alert, -warn, 0, warn, alert].filter((t, k, all) => all.indexOf(t) === k)
      .map((t) => ({ x: X(t), text: String(Number(t.toPrecision(3))) })), 11);
    const rows = Math.max(...bounds.map((b) => b.row)) + 1;
    const top = 12 + 15 * rows;
    const H = top + rowH * values.length + 30;
    const svg = node('svg', { class: 'band', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'band-title' });
    svg.append(node('title', { id: 'band-title' }, `Check against baseline ${check.baseline}: ${check.verdict}; t of ${values.length} value(s) against warn ${fmt(warn)} and alert ${fmt(alert)}`));
    const zones = [[-span, -alert, '#f8d7d7'], [-alert, -warn, '#fbefc5'], [-warn, warn, '#d8f0dd'], [warn, alert, '#fbefc5'], [alert, span, '#f8d7d7']];
    for (const [a, b, fill] of zones) if (b > a) svg.append(node('rect', { class: 'zone', x: X(a), y: top, width: X(b) - X(a), height: rowH * values.length, fill }));
    const g = node('g', { 'font-size': 11, fill: '#333' });
    for (const b of bounds) {
      g.append(node('text', { class: 'bound', x: b.x, y: top - 6 - 15 * b.row, 'text-anchor': 'middle' }, b.text));
      g.append(node('line', { class: 'bound-tick', x1: b.x, x2: b.x, y1: top - 3, y2: top, stroke: '#666', 'stroke-width': 1 }));
    }
    for (const [i, v] of values.entries()) {
      const y = top + i * rowH + rowH / 2;
      g.append(node('text', { x: l - 6, y: y + 4, 'text-anchor': 'end' }, v.key));
      g.append(node('circle', { class: 't verdict-' + v.verdict, cx: X(v.t || 0), cy: y, r: 4.5, fill: '#000' }));
      g.append(node('circle', { class: 'ewma', cx: X(v.ewma_t || 0), cy: y, r: 4.5, fill: 'none', stroke: '#0b5cad', 'stroke-width': 1.5 }));
      g.append(node('text', { x: r + 6, y: y + 4 }, '×' + fmt(v.ratio)));
    }
    g.append(node('text', { x: l, y: H - 8 }, '● t of this session   ○ EWMA t (log scale; bands: warn, alert)   right: value ÷ baseline'));
    svg.append(g);
    return el('section', { id: 'check', 'data-verdict': check.verdict },
      el('h2', {}, 'Baseline check: ', el('span', { class: 'verdict verdict-' + check.verdict }, el('span', { class: 'badge', text: check.verdict.replace('_', ' ') })), ' against ', el('b', { text: check.baseline || '' })),
      check.reason ? el('p', { class: 'reason', text: check.reason }) : null,
      values.length ? el('div', { class: 'channel-body' }, svg,
        el('div', { class: 'scroll' }, table('check-values', ['Value', 'This job', 'Ratio', 't', 'EWMA t', 'Verdict'], values.map((v) => [v.key, v.value, v.ratio, v.t, v.ewma_t, v.verdict])))) : null);
  }

  return { psd, dynamicMap, checkBand };
})();
