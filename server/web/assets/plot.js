// The ADEV plot of one channel as SVG, drawn from the result JSON (mocapnoise.analysis/1):
// the estimator's deviations with their bounds at the job's --confidence (68.3 % unless set; the
// legend names the level as the CLI's SVG does), the fitted model and its components on
// log-log axes, and the job's check against the room's baseline as `result --plot` draws it
// (client/plot/plot_baseline.cc): at each checked value's τ the baseline's band (band_low to
// band_high, mm) with its geometric mean, and the value as a diamond in its verdict's colour.
// Built with DOM calls only; the numbers are in the tables beside it.
'use strict';

const Plot = (() => {
  const NS = 'http://www.w3.org/2000/svg';
  // The right margin holds the legend: "totdev ± 68.3 % bounds" fits in it (150 px cut it).
  const W = 690, H = 400, M = { l: 70, r: 200, t: 20, b: 50 };
  // One colour per estimator, the fitted one first (blue as before).
  const EST_COLORS = ['#1f77b4', '#ff7f0e', '#17becf', '#7f7f7f', '#bcbd22', '#e377c2'];
  const COLORS = ['#d62728', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf', '#bcbd22'];

  function node(tag, attrs, text) {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    if (text !== undefined) e.textContent = String(text);
    return e;
  }

  // The estimator the fit used, else the first one computed.
  function estimatorOf(channel) {
    const curves = channel.curves || {};
    if (channel.fit && curves[channel.fit.estimator]) return channel.fit.estimator;
    return Object.keys(curves)[0];
  }

  // Every estimator computed (--estimator oadev,mdev,hdev,totdev), the fitted one first.
  function estimatorsOf(channel) {
    const first = estimatorOf(channel);
    return first === undefined ? [] : [first, ...Object.keys(channel.curves || {}).filter((e) => e !== first)];
  }

  // The points of estimator `est` that a log-log plot can show.
  function pointsOf(channel, est) {
    return ((channel.curves || {})[est] || []).filter((p) => p.dev > 0 && p.tau_s > 0);
  }

  // The channel kind a check's value belongs to, as the CLI's ChannelKind: "distance" for
  // dist(A,B), the axis of M1.x, else the name.
  function channelKind(name) {
    if (name.startsWith('dist(')) return 'distance';
    const dot = name.lastIndexOf('.');
    return dot >= 0 && name.length - dot === 2 ? name.slice(dot + 1) : name;
  }

  // The check's values drawn on this channel's plot (BaselineMarks in plot_baseline.cc): of
  // its kind and estimator, with a τ, a value and a band.
  function baselineMarks(check, channelName, est) {
    if (!check || !['ok', 'warn', 'alert'].includes(check.verdict)) return [];
    const kind = channelKind(channelName);
    return (check.values || []).filter((v) => v.kind === kind && v.estimator === est &&
      v.tau_s > 0 && v.value > 0 && v.band_low > 0 && v.band_high > v.band_low);
  }

  const VERDICT_COLORS = { ok: '#238b45', warn: '#ec7014', alert: '#cb181d' };
  const BAND_COLOR = '#636363';

  function drawBaseline(svg, marks, X, Y) {
    const g = node('g', { class: 'baseline' });
    const half = 6;
    for (const m of marks) {
      const x = X(m.tau_s);
      g.append(node('rect', { class: 'baseline-band', 'data-key': m.key, 'data-tau-s': m.tau_s, 'data-low-mm': m.band_low, 'data-high-mm': m.band_high,
        x: x - half, y: Y(m.band_high), width: 2 * half, height: Y(m.band_low) - Y(m.band_high), fill: BAND_COLOR, 'fill-opacity': 0.3, stroke: BAND_COLOR, 'stroke-width': 0.8 }));
      g.append(node('line', { class: 'baseline-geomean', 'data-key': m.key, 'data-mm': m.baseline_geomean, x1: x - half, x2: x + half, y1: Y(m.baseline_geomean), y2: Y(m.baseline_geomean), stroke: BAND_COLOR, 'stroke-width': 1.5 }));
    }
    for (const m of marks) {  // the values last: on top of the curve
      const x = X(m.tau_s), y = Y(m.value);
      g.append(node('path', { class: 'checked-value', 'data-key': m.key, 'data-verdict': m.verdict, 'data-mm': m.value,
        d: `M${x},${y - 5} L${x + 5},${y} L${x},${y + 5} L${x - 5},${y} Z`, fill: VERDICT_COLORS[m.verdict] || VERDICT_COLORS.ok, stroke: 'white', 'stroke-width': 0.8 }));
    }
    svg.append(g);
  }

  // The job's --confidence as the legends and headers print it ("68.3 %", "95 %"), as the
  // CLI's BoundsLegend (client/plot/plot_level.cc) rounds it; unset is the default 0.683
  // (report::SpecArgs).
  function levelText(job) {
    const c = job && job.spec && typeof job.spec.confidence === 'number' ? job.spec.confidence : 0.683;
    return String(Math.round(c * 1000) / 10) + ' %';
  }

  function draw(channel, index, check, level = '68.3 %') {
    const est = estimatorOf(channel);
    const marks = baselineMarks(check, channel.name || '', est);
    const ests = estimatorsOf(channel);
    const points = pointsOf(channel, est);
    const every = ests.flatMap((e) => pointsOf(channel, e));
    const fit = channel.fit || null;
    const lines = [];
    if (fit && fit.model_curve) lines.push({ name: 'model', color: '#000', dash: '', pts: fit.model_curve });
    if (fit && fit.components && fit.components.dev) {
      let i = 0;
      for (const [name, devs] of Object.entries(fit.components.dev)) {
        lines.push({ name, color: COLORS[i++ % COLORS.length], dash: '5 4', pts: fit.components.tau_s.map((t, k) => ({ tau_s: t, dev: devs[k] })) });
      }
    }
    const svg = node('svg', { class: 'adev', width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-labelledby': 'plot-title-' + index });
    svg.append(node('title', { id: 'plot-title-' + channel.name }, `${ests.join(', ') || 'ADEV'} of ${channel.name}: ${points.length} points` + (fit ? ', fitted model and components' : '')));
    if (!every.length) {
      svg.append(node('text', { x: W / 2, y: H / 2, 'text-anchor': 'middle' }, 'no deviations to plot'));
      return svg;
    }
    const xs = every.map((p) => p.tau_s).concat(marks.map((m) => m.tau_s));
    // The y range is the data's (bounds included), the model's and the baseline's whole band;
    // components far below it (a sinusoid's nulls) are clipped rather than squashing the data
    // into a corner.
    const ys = every.flatMap((p) => [p.dev, p.lo, p.hi]).filter((v) => v > 0);
    if (fit && fit.model_curve) for (const p of fit.model_curve) if (p.dev > 0) ys.push(p.dev);
    for (const m of marks) ys.push(m.band_low, m.band_high, m.value);
    const lx0 = Math.floor(Math.log10(Math.min(...xs))), lx1 = Math.ceil(Math.log10(Math.max(...xs)));
    const ly0 = Math.floor(Math.log10(Math.min(...ys))), ly1 = Math.ceil(Math.log10(Math.max(...ys)));
    const X = (t) => M.l + (Math.log10(t) - lx0) / Math.max(lx1 - lx0, 1) * (W - M.l - M.r);
    const Y = (d) => H - M.b - (Math.log10(d) - ly0) / Math.max(ly1 - ly0, 1) * (H - M.t - M.b);
    const axes = node('g', { class: 'axes', stroke: '#888', 'font-size': 11 });
    for (let e = lx0; e <= lx1; e++) {
      axes.append(node('line', { x1: X(10 ** e), x2: X(10 ** e), y1: M.t, y2: H - M.b, 'stroke-opacity': 0.3 }));
      axes.append(node('text', { x: X(10 ** e), y: H - M.b + 16, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, '1e' + e));
    }
    for (let e = ly0; e <= ly1; e++) {
      axes.append(node('line', { x1: M.l, x2: W - M.r, y1: Y(10 ** e), y2: Y(10 ** e), 'stroke-opacity': 0.3 }));
      axes.append(node('text', { x: M.l - 6, y: Y(10 ** e) + 4, 'text-anchor': 'end', stroke: 'none', fill: '#333' }, '1e' + e));
    }
    axes.append(node('text', { x: (M.l + W - M.r) / 2, y: H - 10, 'text-anchor': 'middle', stroke: 'none', fill: '#333' }, 'τ (s)'));
    axes.append(node('text', { x: 14, y: (M.t + H - M.b) / 2, 'text-anchor': 'middle', stroke: 'none', fill: '#333', transform: `rotate(-90 14 ${(M.t + H - M.b) / 2})` }, `σ (${channel.unit || ''})`));
    svg.append(axes);
    ests.forEach((e, k) => {
      const color = EST_COLORS[k % EST_COLORS.length];
      // The others a little aside in τ, so that equal values and bounds do not hide each other.
      const dx = k * 2.5;
      const bars = node('g', { class: 'bounds', 'data-estimator': e, stroke: color, 'stroke-width': 1 });
      const dots = node('g', { class: 'points', 'data-estimator': e, fill: color });
      for (const p of pointsOf(channel, e)) {
        if (p.lo > 0 && p.hi > 0) bars.append(node('line', { x1: X(p.tau_s) + dx, x2: X(p.tau_s) + dx, y1: Y(p.lo), y2: Y(p.hi) }));
        dots.append(node('circle', { cx: X(p.tau_s) + dx, cy: Y(p.dev), r: 2.6 }));
      }
      svg.append(bars, dots);
    });
    const clip = node('clipPath', { id: 'plot-clip-' + index });
    clip.append(node('rect', { x: M.l, y: M.t, width: W - M.l - M.r, height: H - M.t - M.b }));
    svg.append(clip);
    const legend = node('g', { class: 'legend', 'font-size': 11 });
    let ly = M.t + 10 - 16;
    ests.forEach((e, k) => {
      ly += 16;
      legend.append(node('circle', { cx: W - M.r + 16, cy: ly - 4, r: 3, fill: EST_COLORS[k % EST_COLORS.length] }));
      legend.append(node('text', { class: 'legend-estimator', x: W - M.r + 26, y: ly }, `${e} ± ${level} bounds`));
    });
    for (const l of lines) {
      const pts = l.pts.filter((p) => p.dev > 0 && p.tau_s > 0).map((p) => ({ tau_s: p.tau_s, dev: Math.max(p.dev, 10 ** (ly0 - 1)) })).map((p) => `${X(p.tau_s).toFixed(1)},${Y(p.dev).toFixed(1)}`);
      svg.append(node('polyline', { 'clip-path': `url(#plot-clip-${index})`, class: 'line-' + l.name, points: pts.join(' '), fill: 'none', stroke: l.color, 'stroke-width': l.name === 'model' ? 2 : 1.3, 'stroke-dasharray': l.dash }));
      ly += 16;
      legend.append(node('line', { x1: W - M.r + 8, x2: W - M.r + 22, y1: ly - 4, y2: ly - 4, stroke: l.color, 'stroke-width': 2, 'stroke-dasharray': l.dash }));
      legend.append(node('text', { x: W - M.r + 26, y: ly }, l.name));
    }
    if (marks.length) {
      drawBaseline(svg, marks, X, Y);
      ly += 16;
      legend.append(node('rect', { x: W - M.r + 8, y: ly - 9, width: 14, height: 10, fill: BAND_COLOR, 'fill-opacity': 0.3, stroke: BAND_COLOR }));
      legend.append(node('text', { x: W - M.r + 26, y: ly }, 'baseline band'));
      ly += 16;
      legend.append(node('path', { d: `M${W - M.r + 15},${ly - 9} l5,5 l-5,5 l-5,-5 Z`, fill: VERDICT_COLORS[check.verdict] || VERDICT_COLORS.ok }));
      legend.append(node('text', { x: W - M.r + 26, y: ly }, 'checked: ' + check.verdict));
    }
    svg.append(legend);
    return svg;
  }

  return { draw, estimatorOf, estimatorsOf, pointsOf, channelKind, levelText };
})();
