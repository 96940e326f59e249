// The job page: state and live progress (polled), cancel, the check against the room's
// baseline, and once it succeeded the result: the analysis' warnings, per channel the ADEV
// plot and its numbers with the bounds at the job's --confidence (labelled with that level), the
// coefficient table with 95 % intervals and detectability, the PSD lines and the
// dynamic-ADEV map when computed (panels.js) and the warnings; the Table-1 pair statistics;
// downloads of the JSON, the CSV and the SVG (written by the server as the CLI writes them).
'use strict';

(async () => {
  const { el, call, status } = MN;
  await MN.start('jobs');
  const id = location.pathname.split('/').pop();
  const main = document.getElementById('main');
  const head = el('section', { id: 'job' });
  const check = el('div', { id: 'check-slot' });
  const result = el('section', { id: 'result' });
  main.prepend(el('h1', { text: 'jobs/' + id }), head, check, result);
  let shown = false;

  function fmt(v) {
    return typeof v === 'number' && Number.isFinite(v) ? v.toPrecision(4) : (v === null || v === undefined ? '—' : String(v));
  }

  function showJob(job) {
    const facts = [
      ['State', MN.stateBadge(job)], ['Progress', MN.progress(job)], ['Stage', job.stage || ''],
      ['Room', MN.shown(job.room)], ['File', MN.shown(job.file_name)], ['Labels', MN.labelsText(job)],
      ['Created', MN.when(job.create_time)], ['Started', MN.when(job.start_time)], ['Ended', MN.when(job.end_time)],
    ];
    if (job.error && job.error.message) facts.push(['Error', el('span', { class: 'error', text: job.error.code + ': ' + job.error.message })]);
    const dl = el('dl', { class: 'facts' });
    for (const [k, v] of facts) dl.append(el('dt', { text: k }), el('dd', { 'data-fact': k.toLowerCase() }, v));
    MN.keepFocus(head, () => head.replaceChildren(dl, MN.canCancel(job) ? MN.cancelButton(job, poll) : ''));
    const band = Panels.checkBand(job.check);
    if (band) check.replaceChildren(band);
  }

  function coefficientTable(channel) {
    const fit = channel.fit;
    if (!fit || !fit.terms) return el('p', { class: 'muted', text: 'No fit for this channel.' });
    const units = fit.units || {};
    const rows = [];
    for (const term of fit.terms) {
      for (const p of term.parameters || []) {
        const ci = Array.isArray(p.ci95) ? p.ci95 : null;
        rows.push(el('tr', { 'data-term': term.name, 'data-param': p.name },
          el('td', { text: term.name }), el('td', { text: p.name }),
          el('td', { class: 'num value', 'data-value': p.value, text: fmt(p.value) }),
          el('td', { class: 'num lo', 'data-value': ci ? ci[0] : '', text: ci ? fmt(ci[0]) : '—' }),
          el('td', { class: 'num hi', 'data-value': ci ? ci[1] : '', text: ci ? fmt(ci[1]) : '—' }),
          el('td', { text: units[p.name] || '' }),
          el('td', { class: 'num', text: fmt(term.detectability) })));
      }
    }
    return el('table', { class: 'coefficients', 'data-channel': channel.name },
      el('caption', { text: `Fitted coefficients of ${channel.name} (${fit.method || ''}, ${fit.weights || ''} weights, ${fit.estimator || ''})` }),
      el('thead', {}, el('tr', {}, ...['Term', 'Parameter', 'Value', '95 % low', '95 % high', 'Unit', 'Detectability'].map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, ...rows));
  }

  // The numbers of every estimator's curve, one table each (the fitted one first).
  function curveTables(channel, level) {
    return Plot.estimatorsOf(channel).map((est) => curveTable(channel, est, level));
  }

  function curveTable(channel, est, level) {
    const pts = (channel.curves || {})[est] || [];
    return el('details', { 'data-estimator': est }, el('summary', { text: `The plotted numbers (${est}, ${pts.length} points)` }),
      el('table', { class: 'curve' },
        el('thead', {}, el('tr', {}, ...['τ (s)', 'σ', level + ' low', level + ' high', 'EDF'].map((h) => el('th', { scope: 'col', text: h })))),
        el('tbody', {}, ...pts.map((p) => el('tr', {}, ...[p.tau_s, p.dev, p.lo, p.hi, p.edf].map((v) => el('td', { class: 'num', text: fmt(v) })))))));
  }

  // One row of names and one of values: the 15 numbers take two lines, not fifteen.
  function pairTable(pair) {
    const keys = Object.keys(pair).filter((k) => typeof pair[k] === 'number');
    return el('section', { id: 'pair' }, el('h2', { text: 'Pair statistics (Table 1): ' + (pair.markers || []).join(' – ') + ' ' + (pair.axis || '') }),
      el('div', { class: 'scroll' }, el('table', {},
        el('thead', {}, el('tr', {}, ...keys.map((k) => el('th', { scope: 'col', text: k })))),
        el('tbody', {}, el('tr', {}, ...keys.map((k) => el('td', { class: 'num', 'data-stat': k, 'data-value': pair[k], text: fmt(pair[k]) })))))));
  }

  // The check that the markers stood still; "not checked" with its reason (IMU data has no
  // marker positions), not a verdict with "—" for the numbers it does not have.
  function staticCheck(sc) {
    if (sc.verdict === 'not_checked') {
      return el('p', { id: 'static-check', class: 'muted', text: 'Static check: not checked' + (sc.reason ? ' — ' + sc.reason : '') + '.' });
    }
    return el('p', { id: 'static-check', class: sc.verdict === 'static' ? 'muted' : 'error', text: `Static check: ${sc.verdict}, largest displacement ${fmt(sc.max_displacement_mm)} mm (limit ${fmt(sc.limit_mm)} mm${sc.worst_marker ? ', marker ' + MN.shown(sc.worst_marker) : ''})` });
  }

  // The result, its plots with the band of the job's check (`job.check`) as `result --plot`.
  async function showResult(job) {
    const analysis = await call('/api/jobs/' + id + '/result');
    const level = Plot.levelText(job);
    const sections = (analysis.channels || []).map((ch, i) => {
      const svg = Plot.draw(ch, i, job.check, level);
      const warnings = (ch.warnings || []).map((w) => el('li', { text: typeof w === 'string' ? w : JSON.stringify(w) }));
      const psd = Panels.psd(ch, i), dyn = Panels.dynamicMap(ch, i);
      // A channel without a single valid sample (a dead marker: every sample NaN) has nothing
      // to plot or tabulate: it says so instead of an empty plot and "0 points".
      const empty = !Plot.estimatorsOf(ch).some((e) => Plot.pointsOf(ch, e).length);
      return el('section', { class: 'channel', 'data-channel': ch.name },
        el('h2', { text: ch.name + (ch.status && ch.status !== 'ok' ? ' (' + ch.status.replaceAll('_', ' ') + ')' : '') }),
        ch.reason ? el('p', { class: 'error', text: ch.reason }) : null,
        empty ?
          el('p', { class: 'muted no-samples', text: ch.status === 'no_valid_samples' || !(ch.valid > 0) ? 'No valid samples: nothing to plot.' : 'No deviations to plot.' }) :
          el('div', { class: 'channel-body' }, svg, el('div', { class: 'scroll' }, coefficientTable(ch), ...curveTables(ch, level))),
        psd, dyn,
        warnings.length ? el('div', { class: 'warnings' }, el('h3', { text: 'Warnings' }), el('ul', {}, ...warnings)) : null);
    });
    // The server writes the CSV and the SVG with the CLI's writers: the files `result --csv`
    // and `result --plot` give (one SVG of every panel, the dynamic ADEV beside them).
    const base = 'job-' + id, api = '/api/jobs/' + id;
    const downloads = el('div', { class: 'downloads' },
      el('a', { href: api + '/result', download: base + '.json', id: 'download-json', text: 'Download JSON' }),
      el('a', { href: api + '/result.csv', download: base + '.csv', id: 'download-csv', text: 'Download CSV' }),
      el('a', { href: api + '/plot.svg', download: base + '.svg', id: 'download-svg', text: 'Download SVG' }));
    const top = (analysis.warnings || []).map((w) => el('li', { text: typeof w === 'string' ? w : JSON.stringify(w) }));
    const sc = analysis.static_check;
    const skipped = (analysis.skipped_channels || []).map((c) => el('li', { text: typeof c === 'string' ? c : (c.name || '') + (c.reason ? ': ' + c.reason : '') }));
    result.replaceChildren(downloads,
      top.length ? el('div', { class: 'warnings', id: 'analysis-warnings' }, el('h2', { text: 'Warnings' }), el('ul', {}, ...top)) : '',
      sc ? staticCheck(sc) : '',
      skipped.length ? el('div', { class: 'warnings' }, el('h2', { text: 'Channels not analysed' }), el('ul', {}, ...skipped)) : '',
      analysis.pair ? pairTable(analysis.pair) : '', ...sections);
  }

  // A failed poll (network error, server restart, 5xx) is retried with a doubling wait (1 s to
  // 15 s) while the page says its numbers are stale; 401 ends the session (common.js says so),
  // 404 ends the polling (the job does not exist for this session).
  let failures = 0, lastOk = new Date();
  function stale(message) {
    head.classList.add('stale');
    let banner = document.getElementById('connection-lost');
    if (!banner) {
      banner = el('div', { id: 'connection-lost', class: 'error banner', role: 'alert' });
      main.prepend(banner);
    }
    banner.textContent = `Connection lost — retrying… (${message}; the numbers below are from ${lastOk.toLocaleTimeString()})`;
  }
  function fresh() {
    failures = 0;
    lastOk = new Date();
    head.classList.remove('stale');
    const banner = document.getElementById('connection-lost');
    if (banner) banner.remove();
  }

  async function poll() {
    let job;
    try {
      job = await call('/api/jobs/' + id);
    } catch (e) {
      if (e.status === 401 || MN.ended()) return;
      if (e.status === 404) {
        status('jobs/' + id + ' does not exist (or belongs to another room).', true);
        return;
      }
      failures += 1;
      stale(e.message);
      setTimeout(poll, Math.min(15000, 1000 * 2 ** Math.min(failures - 1, 4)));
      return;
    }
    fresh();
    MN.recheck();
    showJob(job);
    status('');
    if (MN.stateName(job) === 'SUCCEEDED' && !shown) {
      shown = true;
      try {
        await showResult(job);
      } catch (e) {
        status('Cannot load the result: ' + e.message, true);
      }
    }
    if (!MN.isFinal(job)) setTimeout(poll, 1000);
  }
  await poll();
})();
