// The login page: a token of the token file for a session cookie (HttpOnly: no script,
// this one included, can read it).
'use strict';

// `next` when it is a path of this server, else "/": a crafted ?next= cannot send the user
// elsewhere. One leading "/" and not "//" (a scheme-relative URL), no "\" anywhere (browsers
// read "/\host" as "//host"), no control characters (a tab or newline inside "/\t/host" is
// dropped by the URL parser), and the parsed URL must keep this page's origin.
function sameOriginPath(next) {
  if (typeof next !== 'string' || !/^\/(?![\/\\])/.test(next)) return '/';
  if (/[\\\u0000-\u001f\u007f]/.test(next)) return '/';
  try {
    if (new URL(next, location.origin).origin !== location.origin) return '/';
  } catch (e) {
    return '/';
  }
  return next;
}

(() => {
  const { el, call, status } = MN;
  const next = new URLSearchParams(location.search).get('next') || '/';
  const target = sameOriginPath(next);
  const token = el('input', { id: 'token', type: 'password', autocomplete: 'current-password', required: true });
  const form = el('form', { class: 'login', id: 'login-form' },
    el('h1', { text: 'Log in' }),
    el('p', { text: 'Paste the token your lab administrator gave you (the same one the mocapnoise command uses).' }),
    el('label', { for: 'token', text: 'Token' }), token,
    el('p', {}, el('button', { type: 'submit', id: 'login-button', text: 'Log in' })));
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    try {
      await call('/login', {
        method: 'POST', headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({ token: token.value }),
      });
      location.assign(target);
    } catch (e) {
      status('Login refused: ' + e.message, true);
    }
  });
  document.getElementById('main').prepend(form);
  status('');
  token.focus();
})();
