// The study page (/studies?label=k=v&by=LABEL): a study of the room's finished jobs by labels,
// as `mocapnoise compare --label` prints it (GET /api/study, the CompareJobs RPC): the members
// in the label's order, the anomalies (more-is-worse steps, drops, outliers), and per channel
// the family of curves and the fitted coefficients against the label, each with its numbers.
'use strict';

(async () => {
  const { el, call, status } = MN;
  await MN.start('studies');
  const NS = 'http://www.w3.org/2000/svg';
  const COEFFS = ['h_m2', 'h_m1', 'h_0', 'h_1', 'h_2', 'drift'];
  const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#8c564b', '#e377c2'];
  const params = new URLSearchParams(location.search);
  const main = document.getElementById('main');
  const labels = el('input', { id: 's-labels', name: 'label', value: params.getAll('label').join(', '), placeholder: 'type=T40, site=lab1' });
  const by = el('input', { id: 's-by', name: 'by', value: params.get('by') || '', placeholder: 'cameras', required: true });
  const categorical = el('input', { id: 's-categorical', type: 'checkbox', checked: params.get('categorical') === '1' });
  const form = el('form', { class: 'filters', id: 'study-form' },
    el('label', {}, 'Jobs with labels (key=value, …)', labels), el('label', {}, 'Ordered by label', by),
    el('label', { class: 'inline' }, categorical, ' by text (no test)'),
    el('button', { type: 'submit', id: 'study-button', text: 'Compare' }));
  const out = el('div', { id: 'study' });
  main.prepend(el('h1', { text: 'Study' }), form, out);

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
    return el('div', { class: 'scroll' }, el('table', { class: cls },
      el('thead', {}, el('tr', {}, ...headers.map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, ...rows.map((r) => el('tr', {}, ...r.map((v) => (v instanceof Node ? el('td', {}, v) : el('td', { class: typeof v === 'number' ? 'num' : '', text: typeof v === 'number' ? fmt(v) : (v ?? '') }))))))));
  }
  function decades(vals) {
    const pos = vals.filter((v) => v > 0);
    if (!pos.length) return [0, 1];
    return [Math.floor(Math.log10(Math.min(...pos))), Math.ceil(Math.log10(Math.max(...pos)))];
  }
  // A log axis for positive `vals`: {lo, hi} in decades and the ticks between. The data's span
  // padded by 5 % each side and widened to at least one decade about its middle, so that equal
  // values and zero-width intervals sit inside the box with a tick above and below them, not on
  // its edge with one label; ticks at every decade, or at 1, 2 and 5 times one when the range
  // is under three decades.
  function logRange(vals) {
    const logs = vals.filter((v) => v > 0 && Number.isFinite(v)).map(Math.log10);
    if (!logs.length) return { lo: 0, hi: 1, ticks: [1, 10] };
    let lo = Math.min(...logs), hi = Math.max(...logs);
    const pad = Math.max(0.05 * (hi - lo), (1 - (hi - lo)) / 2);
    lo -= pad;
    hi += pad;
    const steps = hi - lo < 3 ? [1, 2, 5] : [1];
    const every = Math.max(1, Math.ceil((hi - lo) / 8));  // at most about 8 decade ticks
    const ticks = [];
    for (let e = Math.floor(lo); e <= Math.ceil(hi); e += every) {
      for (const m of steps) {
        const v = Number((m * 10 ** e).toPrecision(1));
        if (Math.log10(v) >= lo - 1e-9 && Math.log10(v) <= hi + 1e-9) ticks.push(v);
      }
    }
    return { lo, hi, ticks };
  }

  // A coefficient's 95 % interval that does not show it apart from 0: open-ended (null upper
  // bound), down to 0, or absent.
  function undetectable(c) {
    return !(Array.isArray(c) && c[0] > 0 && Number.isFinite(c[1]) && c[1] > 0);
  }
  // "value (95 %: low – high)", "open" for an open-ended bound.
  function withInterval(v, c) {
    if (v === null || v === undefined) return '—';
    if (!Array.isArray(c)) return fmt(v);
    return `${fmt(v)} (95 %: ${fmt(c[0])} – ${Number.isFinite(c[1]) ? fmt(c[1]) : 'open'})`;
  }

  // Dark to light along the label, as the CLI's study plot colours a family.
  function shade(k, n) {
    const f = n > 1 ? k / (n - 1) : 0;
    return `rgb(${Math.round(8 + f * 150)},${Math.round(48 + f * 150)},${Math.round(107 + f * 120)})`;
  }

  // The family of curves on log-log axes; an anomaly's step ringed in red at its τ.
  function familyPlot(ch, members, anomalies, index) {
    const W = 640, H = 380, box = { l: 70, r: 470, t: 15, b: 330 };
    const curves = ch.curves || [];
    const all = curves.flatMap((c) => c.points || []).filter((p) => p.dev > 0 && p.tau_s > 0);
    const svg = node('svg', { class: 'family', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'fam-title-' + index });
    svg.append(node('title', { id: 'fam-title-' + index }, `${ch.estimator} of ${ch.name} for ${curves.length} members`));
    if (!all.length) return svg;
    const lx = decades(all.map((p) => p.tau_s)), ly = decades(all.flatMap((p) => [p.dev, p.lo, p.hi]));
    const X = (t) => box.l + (Math.log10(t) - lx[0]) / Math.max(lx[1] - lx[0], 1) * (box.r - box.l);
    const Y = (d) => box.b - (Math.log10(d) - ly[0]) / Math.max(ly[1] - ly[0], 1) * (box.b - box.t);
    const g = node('g', { stroke: '#888', 'font-size': 11 });
    for (let e = lx[0]; e <= lx[1]; e++) g.append(node('line', { x1: X(10 ** e), x2: X(10 ** e), y1: box.t, y2: box.b, 'stroke-opacity': 0.3 }), node('text', { x: X(10 ** e), y: box.b + 16, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, '1e' + e));
    for (let e = ly[0]; e <= ly[1]; e++) g.append(node('line', { x1: box.l, x2: box.r, y1: Y(10 ** e), y2: Y(10 ** e), 'stroke-opacity': 0.3 }), node('text', { x: box.l - 6, y: Y(10 ** e) + 4, 'text-anchor': 'end', stroke: 'none', fill: '#333' }, '1e' + e));
    g.append(node('text', { x: (box.l + box.r) / 2, y: box.b + 34, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, 'τ (s)'));
    g.append(node('text', { x: 14, y: (box.t + box.b) / 2, 'text-anchor': 'middle', stroke: 'none', fill: '#333', transform: `rotate(-90 14 ${(box.t + box.b) / 2})` }, `σ (${ch.unit || ''})`));
    svg.append(g);
    curves.forEach((c, k) => {
      const pts = (c.points || []).filter((p) => p.dev > 0 && p.tau_s > 0);
      const color = shade(k, curves.length);
      svg.append(node('polyline', { class: 'member', fill: 'none', stroke: color, 'stroke-width': 1.5, points: pts.map((p) => `${X(p.tau_s).toFixed(1)},${Y(p.dev).toFixed(1)}`).join(' ') }));
      const m = members.find((mm) => mm.name === c.member);
      svg.append(node('line', { x1: 485, x2: 500, y1: 24 + k * 15, y2: 24 + k * 15, stroke: color, 'stroke-width': 2 }), node('text', { x: 505, y: 28 + k * 15, 'font-size': 11 }, `${m ? m.value ?? m.labels[ch.by] : ''} ${c.member}`.slice(0, 24)));
    });
    for (const a of anomalies.filter((x) => x.channel === ch.name && x.tau_s > 0)) {
      const c = curves.find((cc) => cc.member === (a.to || a.member));
      const p = c && (c.points || []).reduce((best, q) => (!best || Math.abs(Math.log(q.tau_s / a.tau_s)) < Math.abs(Math.log(best.tau_s / a.tau_s)) ? q : best), null);
      if (p && p.dev > 0) svg.append(node('circle', { class: 'anomaly', cx: X(p.tau_s), cy: Y(p.dev), r: 9, fill: 'none', stroke: '#d62728', 'stroke-width': 2 }));
    }
    return svg;
  }

  // The fitted coefficients against the label's value (numeric) or rank (categorical), with
  // their 95 % intervals, on a log axis scaled to the values and to the intervals that end
  // within kCiDecades of them: an undetectable term's interval (1e-44..1e40, or down to 0) is
  // clipped at the axis and marked (dashed, an arrowhead at each cut end), not the axis' range.
  function coefficientPlot(ch, members, numeric, index) {
    const W = 640, H = 320, box = { l: 70, r: 500, t: 15, b: 270 };
    const co = ch.coefficients || {};
    const series = COEFFS.filter((k) => co[k] && (co[k].value || []).some((v) => v > 0));
    const xs = members.map((m, k) => (numeric ? m.value : k));
    if (!series.length) return el('p', { class: 'muted', text: 'No fitted coefficients (the jobs ran without --fit).' });
    const svg = node('svg', { class: 'coefficients-plot', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'coef-title-' + index });
    svg.append(node('title', { id: 'coef-title-' + index }, `Fitted ${series.join(', ')} of ${ch.name} against the label`));
    // The axis is scaled to the detectable values: an undetectable one (its interval open-ended
    // or down to 0, as ci95 [0, null] of a term with detectability 0.001) is drawn cut at the
    // axis, not the axis' range (a 3e-14 among 1e-6 values stretched it by 4 decades).
    const all = series.flatMap((k) => co[k].value.filter((v) => v > 0 && Number.isFinite(v)));
    const detectable = series.flatMap((k) => co[k].value.filter((v, m) => v > 0 && Number.isFinite(v) && !undetectable((co[k].ci95 || [])[m])));
    const vals = detectable.length ? detectable : all;
    const kCiDecades = 2;
    const vmin = Math.min(...vals) / 10 ** kCiDecades, vmax = Math.max(...vals) * 10 ** kCiDecades;
    const near = (c) => Array.isArray(c) && c[0] > 0 && c[1] > 0 && c[0] >= vmin && c[1] <= vmax;
    const ys = vals.concat(series.flatMap((k) => (co[k].ci95 || []).filter(near).flat()));
    const ly = logRange(ys);
    const axisLo = 10 ** ly.lo, axisHi = 10 ** ly.hi;
    const x0 = Math.min(...xs), x1 = Math.max(...xs);
    // One x (a single member, or all with one label value): in the middle.
    const X = (x) => (x1 > x0 ? box.l + 10 + (x - x0) / (x1 - x0) * (box.r - box.l - 20) : (box.l + box.r) / 2);
    const Y = (v) => box.b - (Math.log10(v) - ly.lo) / (ly.hi - ly.lo) * (box.b - box.t);
    const g = node('g', { stroke: '#888', 'font-size': 11 });
    for (const v of ly.ticks) g.append(node('line', { x1: box.l, x2: box.r, y1: Y(v), y2: Y(v), 'stroke-opacity': 0.3 }), node('text', { class: 'y-tick', 'data-value': v, x: box.l - 6, y: Y(v) + 4, 'text-anchor': 'end', stroke: 'none', fill: '#333' }, v.toExponential(0)));
    members.forEach((m, k) => g.append(node('text', { x: X(xs[k]), y: box.b + 16, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, numeric ? m.value : (m.labels || {})[ch.by] ?? k)));
    g.append(node('text', { class: 'axis-title', x: (box.l + box.r) / 2, y: box.b + 36, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, ch.by + (numeric ? '' : ' (in order)')));
    g.append(node('text', { class: 'axis-title', x: 14, y: (box.t + box.b) / 2, 'text-anchor': 'middle', stroke: 'none', fill: '#333', transform: `rotate(-90 14 ${(box.t + box.b) / 2})` }, 'coefficient (unit in the legend)'));
    svg.append(g);
    series.forEach((key, s) => {
      const color = COLORS[s % COLORS.length];
      const v = co[key].value, ci = co[key].ci95 || [];
      const pts = [];
      v.forEach((y, k) => {
        if (!(y > 0)) return;
        const dx = (s - series.length / 2) * 3;  // side by side, so the bars do not hide each other
        const c = ci[k];
        const hidden = undetectable(c);
        // An undetectable value is not joined to its neighbours.
        const yy = Math.min(Math.max(y, axisLo), axisHi);
        if (!hidden) pts.push(`${(X(xs[k]) + dx).toFixed(1)},${Y(y).toFixed(1)}`);
        if (Array.isArray(c) && c.length === 2 && (c[1] > 0 || c[1] === null)) {
          // A bound of 0, null (open-ended) or beyond the axis is cut at the axis' edge and marked.
          const open = !(Number.isFinite(c[1]) && c[1] > 0);
          const lo = c[0] > axisLo ? Math.min(c[0], axisHi) : axisLo, hi = !open && c[1] < axisHi ? Math.max(c[1], axisLo) : axisHi;
          const cutLo = !(c[0] > axisLo), cutHi = open || !(c[1] < axisHi);
          const x = X(xs[k]) + dx;
          svg.append(node('line', { class: 'ci' + (cutLo || cutHi ? ' ci-clipped' : ''), 'data-lo': c[0], 'data-hi': c[1], x1: x, x2: x, y1: Y(lo), y2: Y(hi), stroke: color, ...(cutLo || cutHi ? { 'stroke-dasharray': '3 2' } : {}) }));
          if (cutLo) svg.append(node('path', { class: 'ci-cut', d: `M${x - 3},${Y(lo) - 5} L${x},${Y(lo)} L${x + 3},${Y(lo) - 5}`, fill: 'none', stroke: color }));
          if (cutHi) svg.append(node('path', { class: 'ci-cut', d: `M${x - 3},${Y(hi) + 5} L${x},${Y(hi)} L${x + 3},${Y(hi) + 5}`, fill: 'none', stroke: color }));
        }
        // One off the axis sits just inside its edge (the edge is the cut intervals' arrowheads).
        const cy = y < axisLo ? box.b - 6 : y > axisHi ? box.t + 6 : Y(yy);
        svg.append(node('circle', hidden ?
          { class: 'coef-' + key + ' undetectable', 'data-value': y, cx: X(xs[k]) + dx, cy, r: 3, fill: '#fff', stroke: color } :
          { class: 'coef-' + key, 'data-value': y, cx: X(xs[k]) + dx, cy: Y(y), r: 3, fill: color }));
      });
      svg.append(node('polyline', { points: pts.join(' '), fill: 'none', stroke: color, 'stroke-opacity': 0.5 }));
      svg.append(node('line', { x1: 515, x2: 530, y1: 24 + s * 16, y2: 24 + s * 16, stroke: color, 'stroke-width': 3 }), node('text', { x: 535, y: 28 + s * 16, 'font-size': 11 }, key + (co.units && co.units[key] ? ` (${co.units[key]})` : '')));
    });
    return svg;
  }

  function show(data) {
    const s = data.study;
    const members = s.members || [];
    const numeric = s.order === 'numeric';
    const anomalies = [...(s.anomalies || []), ...(s.drops || []), ...(s.outliers || [])];
    const memberRows = members.map((m, k) => {
      const id = String(data.jobs[k] || '').replace(/^jobs\//, '');
      return [el('a', { href: '/jobs/' + id, text: 'jobs/' + id }), MN.shown(m.name), (m.labels || {})[s.by] ?? '', MN.labelsText(m), m.rate_hz];
    });
    const parts = [
      el('p', { id: 'study-summary', text: `${members.length} members ordered by ${s.by} (${s.order}); ${anomalies.length} anomal${anomalies.length === 1 ? 'y' : 'ies'}` + (s.test ? ` (more-is-worse: ${s.test.tests} tests, ratio > ${s.test.min_ratio}, false alarm ${s.test.false_alarm})` : '') }),
      el('h2', { text: 'Members' }),
      table('members', ['Job', 'Name', s.by, 'Labels', 'Rate (Hz)'], memberRows),
      el('h2', { text: 'Anomalies' }),
      anomalies.length ?
        table('anomalies', ['Kind', 'Channel', 'τ (s)', 'Step / member', 'Ratio', 'z'], anomalies.map((a) => [a.kind, a.channel, a.tau_s, a.kind === 'more_is_worse' ? `${a.from} → ${a.to}` : a.member, a.ratio ?? a.ratio_next, a.z])) :
        el('p', { class: 'muted', id: 'no-anomaly', text: 'No anomaly.' }),
    ];
    if ((data.excluded || []).length) parts.push(el('h2', { text: 'Jobs with the labels that are not members' }), el('ul', { id: 'excluded' }, ...data.excluded.map((x) => el('li', { text: x }))));
    if ((data.notes || []).length) parts.push(el('h2', { text: 'Notes' }), el('ul', { id: 'notes' }, ...data.notes.map((x) => el('li', { text: x }))));
    (s.channels || []).forEach((ch, i) => {
      ch.by = s.by;
      const co = ch.coefficients || {};
      const coefRows = members.map((m, k) => [m.name, (m.labels || {})[s.by] ?? '', ...COEFFS.map((c) => (co[c] && co[c].value ? withInterval(co[c].value[k], (co[c].ci95 || [])[k]) : '—'))]);
      parts.push(el('section', { class: 'study-channel', 'data-channel': ch.name },
        el('h2', { text: `${ch.name}: ${ch.estimator} of every member` }),
        el('div', { class: 'channel-body' }, familyPlot(ch, members, anomalies, i), coefficientPlot(ch, members, numeric, i)),
        el('details', {}, el('summary', { text: 'The plotted coefficients' }), table('study-coefficients', ['Member', s.by, ...COEFFS], coefRows)),
        el('details', {}, el('summary', { text: 'The plotted curves' }), table('study-curves', ['Member', 'τ (s)', 'σ', '95 % low', '95 % high'],
          (ch.curves || []).flatMap((c) => (c.points || []).map((p) => [c.member, p.tau_s, p.dev, p.lo, p.hi]))))));
    });
    out.replaceChildren(...parts);
  }

  async function run() {
    const q = new URLSearchParams(location.search);
    if (!q.get('by')) {
      status('Choose the labels of the jobs to compare and the label that orders them.');
      return;
    }
    status('Comparing…');
    try {
      show(await call('/api/study?' + q));
      status('');
    } catch (e) {
      out.replaceChildren();
      status('Cannot build the study: ' + e.message, true);
    }
  }

  form.addEventListener('submit', (ev) => {
    ev.preventDefault();
    const q = new URLSearchParams();
    for (const l of labels.value.split(',').map((x) => x.trim()).filter(Boolean)) q.append('label', l);
    q.set('by', by.value.trim());
    if (categorical.checked) q.set('categorical', '1');
    history.replaceState(null, '', '/studies?' + q);
    run();
  });
  await run();
})();
