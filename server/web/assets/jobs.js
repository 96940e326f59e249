// The jobs page: filters (room, state, label) kept in the address, live progress by polling.
'use strict';

(async () => {
  const { el, call, status } = MN;
  await MN.start('jobs');
  const params = new URLSearchParams(location.search);
  const main = document.getElementById('main');
  const room = el('input', { id: 'f-room', name: 'room', value: params.get('room') || '', placeholder: 'any' });
  const label = el('input', { id: 'f-label', name: 'label', value: params.get('label') || '', placeholder: 'key=value' });
  const state = el('select', { id: 'f-state', name: 'state' },
    ...['', 'receiving', 'queued', 'running', 'succeeded', 'failed', 'cancelled'].map((s) =>
      el('option', { value: s, text: s || 'any', selected: s === (params.get('state') || '').toLowerCase().replace(/^job_state_/, '') })));
  const form = el('form', { class: 'filters', id: 'filters' },
    el('label', {}, 'Room', room), el('label', {}, 'State', state), el('label', {}, 'Label', label),
    el('button', { type: 'submit', text: 'Filter' }));
  const body = el('tbody', { id: 'jobs' });
  const studyLink = el('p', { id: 'study-slot' });
  const pager = el('p', { id: 'pager' });
  main.prepend(el('h1', { text: 'Jobs' }), form, studyLink,
    el('div', { class: 'scroll' }, el('table', { class: 'jobs' },
      el('thead', {}, el('tr', {}, ...['Job', 'Room', 'File', 'Labels', 'State', 'Check', 'Progress', 'Stage', 'Created', ''].map((h) => el('th', { scope: 'col', text: h })))),
      body)), pager);
  form.addEventListener('submit', (ev) => {
    ev.preventDefault();
    const q = new URLSearchParams();
    for (const [k, v] of [['room', room.value], ['state', state.value], ['label', label.value]]) if (v) q.set(k, v);
    history.replaceState(null, '', '/jobs' + (q.toString() ? '?' + q : ''));
    refresh();
  });

  async function refresh() {
    const q = new URLSearchParams(location.search);
    let data;
    try {
      data = await call('/api/jobs?' + q);
    } catch (e) {
      status('Cannot list jobs: ' + e.message, true);
      return;
    }
    MN.keepFocus(body, () => body.replaceChildren(...data.jobs.map((job) => {
      const id = MN.jobId(job);
      return el('tr', { 'data-job': id },
        el('td', {}, el('a', { href: '/jobs/' + id, text: 'jobs/' + id })),
        el('td', { class: 'nowrap', text: MN.shown(job.room) }),
        el('td', { class: 'file', text: MN.shown(job.file_name) }),
        el('td', { class: 'labels', text: MN.labelsText(job) }),
        el('td', { class: 'state-cell' }, MN.stateBadge(job)),
        el('td', { class: 'check-cell' }, MN.checkCell(job)),
        el('td', {}, MN.progress(job)),
        el('td', { class: 'stage', title: job.stage || null, text: job.stage || '' }),
        el('td', { class: 'when', text: MN.when(job.create_time) }),
        el('td', {}, MN.canCancel(job) ? MN.cancelButton(job, refresh) : null));
    })));
    const lf = new URLSearchParams(location.search).get('label');
    studyLink.replaceChildren(lf ? el('a', { href: '/studies?' + new URLSearchParams({ label: lf }), id: 'study-link', text: 'Compare the jobs labelled ' + lf + ' in a study…' }) : '');
    // A page of the newest 50 (or those before=ID), newest first: "jobs 1–50 of 233", and a
    // link to the older ones that carries the place of their first (from=51). A hand-made
    // before= without from= says "33 jobs older than jobs/37 (233 in all)".
    const before = q.get('before');
    const n = data.jobs.length;
    const all = typeof data.total === 'number' ? String(data.total) : (data.more ? 'more' : '');
    const from = before ? Number(q.get('from')) : 1;
    let text = 'No jobs match.';
    if (n && Number.isInteger(from) && from >= 1) text = `jobs ${from}–${from + n - 1}` + (all ? ' of ' + all : '') + ', newest first';
    else if (n) text = `${n} job${n === 1 ? '' : 's'} older than jobs/${before}` + (all ? ` (${all} in all)` : '');
    status(text);
    const older = new URLSearchParams(q), newest = new URLSearchParams(q);
    newest.delete('before');
    newest.delete('from');
    if (n) older.set('before', MN.jobId(data.jobs[n - 1]));
    if (n && Number.isInteger(from) && from >= 1) older.set('from', String(from + n));
    pager.replaceChildren(
      before ? el('a', { href: '/jobs' + (newest.toString() ? '?' + newest : ''), id: 'newest-jobs', text: '← newest jobs' }) : '',
      before && data.more ? ' · ' : '',
      data.more ? el('a', { href: '/jobs?' + older, id: 'older-jobs', text: 'older jobs →' }) : '');
  }
  await refresh();
  MN.every(refresh, 2000);
})();
