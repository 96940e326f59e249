// Shared by every page: the session, JSON calls with the CSRF token, and DOM builders.
// Data is only ever put into the page as text (textContent, attributes), never as HTML.
'use strict';

const MN = (() => {
  let session = null;
  // Set when a call gets 401 after the page started: the session ended (server restart, logout
  // elsewhere, expiry). The page then says so and stops polling instead of showing stale data.
  let ended = false;

  class ApiError extends Error {
    constructor(status, message) {
      super(message);
      this.status = status;
    }
  }

  // The banner of an ended session, with the link back to the login page (and to here after).
  function sessionEnded() {
    if (ended) return;
    ended = true;
    const next = '/login?next=' + encodeURIComponent(location.pathname + location.search);
    const banner = el('div', { id: 'session-ended', class: 'error banner', role: 'alert' },
      'Session ended — ', el('a', { href: next, text: 'log in again' }), '. This page no longer updates.');
    document.getElementById('main').prepend(banner);
    status('');
  }

  async function call(path, options = {}) {
    if (ended) throw new ApiError(401, 'session ended — log in again');
    const headers = Object.assign({ Accept: 'application/json' }, options.headers || {});
    const method = options.method || 'GET';
    if (method !== 'GET' && session) headers['X-CSRF-Token'] = session.csrf;
    const response = await fetch(path, {
      method, headers, body: options.body, credentials: 'same-origin', cache: 'no-store',
    });
    const text = await response.text();
    let body;
    try {
      body = JSON.parse(text);
    } catch (e) {
      body = { error: text };
    }
    if (response.status === 401 && session) {
      sessionEnded();
      throw new ApiError(401, 'session ended — log in again');
    }
    if (!response.ok) throw new ApiError(response.status, body.error || ('HTTP ' + response.status));
    return body;
  }

  // Resolves with the session; on 401 goes to the login page and back here afterwards.
  async function start(active) {
    try {
      session = await call('/api/session');
    } catch (e) {
      if (e.status === 401) {
        location.assign('/login?next=' + encodeURIComponent(location.pathname + location.search));
      }
      throw e;
    }
    nav(active);
    return session;
  }

  // Runs `f` every `ms` until the session ended (the polling of the rooms and jobs pages).
  function every(f, ms) {
    const timer = setInterval(() => {
      if (ended) {
        clearInterval(timer);
        return;
      }
      f();
      recheck();
    }, ms);
    return timer;
  }

  // Another tab may log in with another token: the cookie (shared by the tabs) then names
  // another room or identity, and this page's room label and data are another session's. The
  // session is asked again at most every 5 s while the page polls; another identity ends this
  // page (a banner with a reload link), the same one with a new login only renews the CSRF token.
  let lastCheck = Date.now();
  async function recheck() {
    if (ended || !session || !session.authenticated || Date.now() - lastCheck < 5000) return;
    lastCheck = Date.now();
    let now;
    try {
      const r = await fetch('/api/session', { headers: { Accept: 'application/json' }, credentials: 'same-origin', cache: 'no-store' });
      if (r.status === 401) {
        sessionEnded();
        return;
      }
      if (!r.ok) return;
      now = await r.json();
    } catch (e) {
      return;  // the page's own calls say when the server cannot be reached
    }
    if (now.room === session.room && now.name === session.name) {
      session.csrf = now.csrf;
      return;
    }
    ended = true;
    const banner = el('div', { id: 'session-changed', class: 'error banner', role: 'alert' },
      `Logged in as room ${shown(now.room)} in another tab — this page showed room ${shown(session.room)}. `,
      el('a', { href: location.pathname + location.search, text: 'Reload' }), ' to see room ' + shown(now.room) + '. This page no longer updates.');
    document.getElementById('main').prepend(banner);
    const who = document.getElementById('who');
    if (who) who.replaceChildren(el('span', { class: 'error', text: 'room changed in another tab' }));
  }

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === undefined || v === null || v === false) continue;
      if (k === 'text') e.textContent = String(v);
      else if (k === 'class') e.className = v;
      else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
      else e.setAttribute(k, v === true ? '' : String(v));
    }
    for (const c of children) {
      if (c === undefined || c === null) continue;
      e.append(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return e;
  }

  function nav(active) {
    const n = document.getElementById('nav');
    n.replaceChildren(
      el('a', { href: '/', 'aria-current': active === 'rooms' ? 'page' : null, text: 'Rooms' }),
      el('a', { href: '/jobs', 'aria-current': active === 'jobs' ? 'page' : null, text: 'Jobs' }),
      el('a', { href: '/studies', 'aria-current': active === 'studies' ? 'page' : null, text: 'Studies' }),
      session.roles.submit ? el('a', { href: '/upload', 'aria-current': active === 'upload' ? 'page' : null, text: 'Upload' }) : '');
    const who = document.getElementById('who');
    if (!session.authenticated) {
      who.replaceChildren(el('span', { class: 'muted', text: 'development mode (no tokens)' }));
      return;
    }
    const roles = Object.entries(session.roles).filter(([, v]) => v).map(([k]) => k).join(', ');
    who.replaceChildren(
      el('span', { text: 'room ' + shown(session.room) + ' (' + roles + ')' }),
      el('button', {
        type: 'button', class: 'link', text: 'Log out',
        onclick: async () => {
          await call('/logout', { method: 'POST' });
          location.assign('/login');
        },
      }));
  }

  // The state as the API and the CLI name it: "RUNNING".
  function stateName(job) {
    return String(job.state || '');
  }

  function isFinal(job) {
    return ['SUCCEEDED', 'FAILED', 'CANCELLED'].includes(stateName(job));
  }

  // The state as the pages show it: a word ("running").
  function stateWord(job) {
    return stateName(job).toLowerCase();
  }

  function stateBadge(job) {
    const s = stateName(job);
    return el('span', { class: 'state state-' + s.toLowerCase(), 'data-state': s, text: stateWord(job) });
  }

  // A timestamp in the browser's zone, with the zone shown.
  function when(iso) {
    if (!iso || iso.startsWith('1970-01-01')) return '';
    return new Date(iso).toLocaleString(undefined, { dateStyle: 'medium', timeStyle: 'long' });
  }

  // A number with 3 significant digits ("—" when absent).
  function num(v) {
    return typeof v === 'number' && Number.isFinite(v) ? String(Number(v.toPrecision(3))) : '—';
  }

  function jobId(job) {
    return String(job.name || '').replace(/^jobs\//, '');
  }

  // A user-supplied string (file name, label, room) as the CLI prints it (report::Escaped,
  // core/report/escape.cc): control characters as \x1b (\n, \r, \t), the C1 controls, line
  // and paragraph separators and the bidi controls (U+202E turns the text around) as \u{202e},
  // and "\" as "\\", so that what is shown is what the name holds.
  function shown(text) {
    return String(text ?? '').replace(/[\u0000-\u001f\u007f\\]|[\u0080-\u009f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069]/g, (c) => {
      const cp = c.codePointAt(0);
      if (c === '\\') return '\\\\';
      if (c === '\n') return '\\n';
      if (c === '\r') return '\\r';
      if (c === '\t') return '\\t';
      if (cp < 0x20 || cp === 0x7f) return '\\x' + cp.toString(16).padStart(2, '0');
      return '\\u{' + cp.toString(16).padStart(4, '0') + '}';
    });
  }

  function labelsText(job) {
    // By key: the JSON object's order is the server's map order, which means nothing.
    return Object.entries(job.labels || {}).sort(([a], [b]) => (a < b ? -1 : a > b ? 1 : 0)).map(([k, v]) => shown(k) + '=' + shown(v)).join(', ');
  }

  function progress(job) {
    // A stream has no known length while it is received: the frames so far (GetJob's count).
    if (stateName(job) === 'RECEIVING') {
      const frames = Number(job.frames_received || 0);
      return el('span', { class: 'progress-cell receiving', 'data-frames': frames }, el('span', { class: 'pct', text: frames.toLocaleString('en-US') + ' frames received' }));
    }
    const pct = Math.round((job.progress_fraction || 0) * 100);
    return el('span', { class: 'progress-cell' },
      el('progress', { max: 100, value: pct, 'aria-label': 'progress of job ' + jobId(job) }),
      el('span', { class: 'pct', text: pct + ' %' }));
  }

  // The job's room-check verdict (ok / warn / alert, or not checked) as a badge: the lists show
  // it per job, so an alert stays visible after later ok jobs.
  function checkCell(job) {
    const v = job.check && job.check.verdict;
    if (!v) return el('span', { class: 'muted', 'data-verdict': 'none', text: '—' });
    return el('span', { class: 'job-verdict verdict-' + v, 'data-verdict': v }, el('span', { class: 'badge', text: v.replace('_', ' ') }));
  }

  function status(text, isError) {
    const s = document.getElementById('status');
    s.textContent = text;
    s.className = isError ? 'error' : '';
  }

  function canCancel(job) {
    return session && session.roles.submit && !isFinal(job);
  }

  function cancelButton(job, after) {
    return el('button', {
      type: 'button', class: 'cancel', text: 'Cancel',
      'aria-label': 'cancel job ' + jobId(job),
      onclick: async (ev) => {
        // A cancelled analysis cannot be resumed: the job has to be submitted again.
        if (!window.confirm('Cancel jobs/' + jobId(job) + (job.file_name ? ' (' + shown(job.file_name) + ')' : '') +
          '? A cancelled job cannot be resumed; it has to be submitted again.')) return;
        ev.target.disabled = true;
        try {
          await call('/api/jobs/' + jobId(job) + '/cancel', { method: 'POST' });
        } catch (e) {
          status('Cancel failed: ' + e.message, true);
        }
        after();
      },
    });
  }

  // Runs `render` (which replaces children of `container`) and gives the focus back to the
  // control that had it, found again by its aria-label or id: a poll must not throw a keyboard
  // user back to the top of the page.
  function keepFocus(container, render) {
    const a = document.activeElement;
    const key = a && container.contains(a) ? (a.getAttribute('aria-label') ? ['aria-label', a.getAttribute('aria-label')] : (a.id ? ['id', a.id] : null)) : null;
    render();
    if (!key) return;
    const again = [...container.querySelectorAll('[' + key[0] + ']')].find((e) => e.getAttribute(key[0]) === key[1]);
    if (again && again !== document.activeElement) again.focus();
  }

  return {
    call, start, el, shown, stateName, stateWord, isFinal, stateBadge, when, num, jobId, labelsText, progress, checkCell, status,
    canCancel, cancelButton, keepFocus, every, recheck, session: () => session, ended: () => ended,
  };
})();
