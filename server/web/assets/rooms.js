// The rooms page: each room the caller may see, its baseline verdict (the newest check of a
// job against the room's baseline, with the deviation that decided it), its job counts and its
// latest jobs.
'use strict';

(async () => {
  const { el, call, status } = MN;
  await MN.start('rooms');
  const main = document.getElementById('main');
  const grid = el('div', { class: 'rooms', id: 'rooms' });
  main.prepend(el('h1', { text: 'Rooms' }), grid);

  function jobRow(job) {
    const id = MN.jobId(job);
    return el('tr', { 'data-job': id },
      el('td', {}, el('a', { href: '/jobs/' + id, text: 'jobs/' + id })),
      el('td', { class: 'file', text: MN.shown(job.file_name) }),
      el('td', { class: 'labels', text: MN.labelsText(job) }),
      el('td', {}, MN.stateBadge(job)),
      el('td', { class: 'check-cell' }, MN.checkCell(job)),
      el('td', {}, MN.progress(job)),
      el('td', { class: 'when', text: MN.when(job.create_time) }));
  }

  // "ok" / "warn" / "alert" (or "not checked") with the reason and the deciding values.
  function verdict(room) {
    const c = room.check && room.check.check;
    if (!c || !c.verdict) return el('p', { class: 'verdict muted', 'data-verdict': 'none', text: 'No baseline check yet.' });
    const worst = (c.values || []).filter((v) => v.verdict === c.verdict && c.verdict !== 'ok')
      .sort((a, b) => Math.abs(b.t) - Math.abs(a.t))[0];
    return el('div', { class: 'verdict verdict-' + c.verdict, 'data-verdict': c.verdict },
      el('span', { class: 'badge', text: c.verdict.replace('_', ' ') }),
      el('span', {}, ' against baseline ', el('b', { text: c.baseline || '' }), ' (',
        el('a', { href: '/jobs/' + room.check.job, text: 'jobs/' + room.check.job }), ', ' + MN.when(c.check_time) + ')'),
      c.reason ? el('span', { class: 'reason', text: ': ' + c.reason }) : null,
      worst ? el('span', { class: 'deviation', text: ` — ${worst.key}: ×${MN.num(worst.ratio)} of the baseline, t = ${MN.num(worst.t)} (warn ${MN.num(c.warn_t)}, alert ${MN.num(c.alert_t)})` }) : null);
  }

  async function refresh() {
    let data;
    try {
      data = await call('/api/rooms');
    } catch (e) {
      status('Cannot load the rooms: ' + e.message, true);
      return;
    }
    MN.keepFocus(grid, () => grid.replaceChildren(...data.rooms.map((room) => {
      const counts = Object.entries(room.counts).map(([k, v]) => k.toLowerCase() + ' ' + v).join(' · ');
      return el('section', { class: 'room', 'data-room': room.room, 'aria-label': 'room ' + room.room },
        el('h2', {}, el('a', { href: '/jobs?room=' + encodeURIComponent(room.room), text: MN.shown(room.room) })),
        verdict(room),
        el('p', { class: 'muted', text: counts || 'no jobs yet' }),
        el('div', { class: 'scroll' }, el('table', {},
          el('thead', {}, el('tr', {}, ...['Job', 'File', 'Labels', 'State', 'Check', 'Progress', 'Created'].map((h) => el('th', { scope: 'col', text: h })))),
          el('tbody', {}, ...room.jobs.map(jobRow)))));
    })));
    status(data.rooms.length ? '' : 'No jobs in any room you may see.');
  }
  await refresh();
  MN.every(refresh, 3000);
})();
