// Browser tests of mocapnoised's web interface (issue 14), run by ctest (web_browser): the
// real mocapnoised with a token file and --web-listen, jobs submitted with the real CLI, and
// Debian's Chromium driven by playwright-core. Screenshots of every page go to SCREENSHOTS.
//
// Environment: MOCAPNOISED, MOCAPNOISE_CLI (binaries), SCREENSHOTS (a directory in the build
// tree), CHROMIUM (default /usr/bin/chromium). Run from the repository root.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { eventually, freePort } from './support.mjs';

const SERVER = process.env.MOCAPNOISED || 'build/server/mocapnoised';
const CLI = process.env.MOCAPNOISE_CLI || 'build/client/mocapnoise';
const SHOTS = process.env.SCREENSHOTS || path.resolve('build/web-screenshots');
const FIXTURE = path.resolve('tests/data/static_two_markers.c3d');
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocapnoise-web-'));
// Payloads that run script if any page put them in as HTML.
const XSS_LABEL = '<img src=x onerror="window.__xss=1">';
const XSS_FILE = '"><svg onload="window.__xss=2">.c3d';

const tokens = {
  a: crypto.randomBytes(16).toString('hex'),
  aRead: crypto.randomBytes(16).toString('hex'),
  b: crypto.randomBytes(16).toString('hex'),
};
let server, grpcAddr, web, browser, attacker, attackerUrl, victimStream;
const jobs = {};

function cli(token, ...args) {
  const tf = path.join(tmp, 'token-' + crypto.createHash('sha256').update(token).digest('hex').slice(0, 8));
  fs.writeFileSync(tf, token);
  return execFileSync(CLI, [...args, '--server', grpcAddr, '--token-file', tf], { encoding: 'utf8', maxBuffer: 1 << 28 });
}

function submit(token, file, ...args) {
  return JSON.parse(cli(token, 'submit', file, '--json', ...args)).name.replace('jobs/', '');
}

async function api(p, { token, method = 'GET', headers = {} } = {}) {
  const h = { ...headers };
  if (token) h.Authorization = 'Bearer ' + token;
  const r = await fetch(web + p, { method, headers: h });
  return { status: r.status, headers: r.headers, body: await r.text() };
}

// Script errors of any page fail the test that opened it (see after()).
const pageErrors = [];
function watchErrors(page) {
  page.on('pageerror', (e) => pageErrors.push(page.url() + ': ' + e.message));
  page.on('console', (m) => m.type() === 'error' && !/status of 40[134]/.test(m.text()) && pageErrors.push(page.url() + ': console: ' + m.text()));
  return page;
}

async function loggedIn(token) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = watchErrors(await context.newPage());
  await page.goto(web + '/login');
  await page.fill('#token', token);
  await Promise.all([page.waitForURL(web + '/'), page.click('#login-button')]);
  return { context, page };
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  const grpcPort = await freePort();
  const webPort = await freePort();
  grpcAddr = '127.0.0.1:' + grpcPort;
  web = 'http://127.0.0.1:' + webPort;
  const entry = (t, room, roles) => ({ name: room + ' ' + roles.join('+'), room, roles, sha256: crypto.createHash('sha256').update(t).digest('hex') });
  fs.writeFileSync(path.join(tmp, 'tokens.json'), JSON.stringify({ tokens: [
    entry(tokens.a, 'room-a', ['read', 'submit']), entry(tokens.aRead, 'room-a', ['read']),
    entry(tokens.b, 'room-b', ['read', 'submit'])] }));
  server = spawn(SERVER, ['--listen', grpcAddr, '--web-listen', '127.0.0.1:' + webPort,
    '--data-dir', path.join(tmp, 'data'), '--workers', '2', '--tokens', path.join(tmp, 'tokens.json')],
  { stdio: ['ignore', 'inherit', 'inherit'] });
  await eventually(async () => (await api('/api/session').catch(() => ({}))).status === 401, 'the web port');
  // Room A: a fitted job whose label and file name are XSS payloads; room B: a job of its own.
  const xssFile = path.join(tmp, XSS_FILE);
  fs.copyFileSync(FIXTURE, xssFile);
  jobs.fit = submit(tokens.a, xssFile, '--fit', 'auto', '--label', 'site=' + XSS_LABEL);
  await eventually(async () => JSON.parse((await api('/api/jobs/' + jobs.fit, { token: tokens.a })).body).state === 'SUCCEEDED', 'the fit job', 300);
  jobs.b = submit(tokens.b, FIXTURE, '--label', 'secret=room-b-only');
  // Two long jobs (2 h at 120 Hz of 6 markers, the annealing fit on every channel): progress,
  // cancel, CSRF.
  execFileSync(CLI, ['simulate', '--h0', '4e-4', '--gm', '0.01,5', '--duration', '7200', '--markers', '6', '--seed', '3', '-o', path.join(tmp, 'long.c3d')]);
  const long = ['--fit', 'sa-aco', '--estimator', 'oadev'];
  jobs.long = submit(tokens.a, path.join(tmp, 'long.c3d'), ...long, '--label', 'kind=long');
  // The victim of the cancel tests is a stream paced at the recording's rate: RECEIVING for
  // its 2 h until cancelled, however fast the machine analyses (a queued analysis could finish
  // before those tests run).
  const victimToken = path.join(tmp, 'token-victim');
  fs.writeFileSync(victimToken, tokens.a);
  victimStream = spawn(CLI, ['stream', path.join(tmp, 'long.c3d'), '--realtime', '--label', 'kind=victim',
    '--server', grpcAddr, '--token-file', victimToken], { stdio: 'ignore' });
  jobs.victim = await eventually(async () => {
    const listed = JSON.parse((await api('/api/jobs?label=kind%3Dvictim', { token: tokens.a })).body).jobs || [];
    return listed.length > 0 && String(listed[0].id);
  }, 'the victim stream job', 120);
  jobs.fitResult = JSON.parse(cli(tokens.a, 'result', jobs.fit, '--json'));
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
  // Another site (localhost is not 127.0.0.1) whose page posts a form to the server.
  attacker = http.createServer((req, res) => {
    res.setHeader('Content-Type', 'text/html');
    res.end(`<form id="f" method="POST" action="${web}/api/jobs/${jobs.victim}/cancel"></form>` +
      '<script>document.getElementById("f").submit()</script>');
  }).listen(0, '127.0.0.1');
  await new Promise((r) => attacker.once('listening', r));
  attackerUrl = 'http://localhost:' + attacker.address().port + '/';
});

after(async () => {
  if (browser) await browser.close();
  if (attacker) attacker.close();
  if (victimStream && victimStream.exitCode === null) victimStream.kill('SIGTERM');
  if (server) {
    server.kill('SIGTERM');
    await new Promise((r) => server.once('exit', r));
  }
  fs.rmSync(tmp, { recursive: true, force: true });
});

test('every response carries the CSP, nosniff and frame-ancestors none', async () => {
  for (const p of ['/', '/jobs', '/jobs/1', '/login', '/upload', '/studies', '/assets/common.js', '/assets/panels.js', '/api/jobs', '/nope']) {
    const r = await api(p);
    const csp = r.headers.get('content-security-policy') || '';
    assert.match(csp, /frame-ancestors 'none'/, p);
    assert.match(csp, /script-src 'self'(;|$)/, p);
    assert.doesNotMatch(csp, /unsafe-inline|unsafe-eval/, p);
    assert.equal(r.headers.get('x-content-type-options'), 'nosniff', p);
  }
  // No inline script in any page: the CSP would block it, so none may be needed.
  for (const p of ['/', '/jobs', '/jobs/1', '/login', '/upload', '/studies']) {
    const html = (await api(p)).body;
    for (const m of html.matchAll(/<script([^>]*)>([\s\S]*?)<\/script>/g)) {
      assert.match(m[1], /src="\/assets\/[a-z]+\.js"/, p);
      assert.equal(m[2].trim(), '', p);
    }
  }
});

test('without a token: the API refuses and the pages send you to the login', async () => {
  for (const p of ['/api/jobs', '/api/rooms', '/api/jobs/' + jobs.fit, '/api/jobs/' + jobs.fit + '/result']) {
    assert.equal((await api(p)).status, 401, p);
  }
  assert.equal((await api('/api/jobs/' + jobs.victim + '/cancel', { method: 'POST' })).status, 401);
  assert.equal((await api('/api/jobs', { token: 'not-a-token' })).status, 401);
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  await page.goto(web + '/jobs');
  await page.waitForURL(/\/login\?next=%2Fjobs/);
  await page.fill('#token', 'wrong');
  await page.click('#login-button');
  await page.waitForSelector('#status.error');
  assert.match(await page.textContent('#status'), /unknown token/);
  assert.equal((await context.cookies()).length, 0);
  await page.screenshot({ path: path.join(SHOTS, 'login.png') });
  await context.close();
});

test("room A's token sees room A's jobs and not room B's, in the pages and the API", async () => {
  const { context, page } = await loggedIn(tokens.a);
  const cookie = (await context.cookies()).find((c) => c.name === 'mocapnoise_session');
  assert.ok(cookie.httpOnly && cookie.sameSite === 'Strict', JSON.stringify(cookie));
  assert.equal(await page.evaluate(() => document.cookie), '', 'the session cookie is not readable by script');
  await page.waitForSelector(`section[data-room="room-a"] tr[data-job="${jobs.fit}"]`);
  assert.equal(await page.locator('section[data-room="room-b"]').count(), 0);
  assert.equal(await page.locator(`tr[data-job="${jobs.b}"]`).count(), 0);
  await page.screenshot({ path: path.join(SHOTS, 'rooms.png'), fullPage: true });
  await page.goto(web + '/jobs');
  await page.waitForSelector(`tbody#jobs tr[data-job="${jobs.fit}"]`);
  const listed = await page.$$eval('tbody#jobs tr', (rows) => rows.map((r) => r.dataset.job));
  for (const id of [jobs.fit, jobs.long, jobs.victim]) assert.ok(listed.includes(id), id);
  assert.doesNotMatch(await page.textContent('body'), /room-b-only/);
  await page.screenshot({ path: path.join(SHOTS, 'jobs.png'), fullPage: true });
  // The session cookie cannot reach room B by asking for it.
  for (const p of ['/api/jobs/' + jobs.b, '/api/jobs/' + jobs.b + '/result']) {
    const r = await page.evaluate(async (u) => (await fetch(u)).status, p);
    assert.equal(r, 404, p);
  }
  assert.equal(await page.evaluate(async () => (await fetch('/api/jobs?room=room-b')).status), 403);
  // Room B's job page is the 404 page, as for a job that does not exist.
  const notFound = await page.goto(web + '/jobs/' + jobs.b);
  assert.equal(notFound.status(), 404);
  assert.match(await page.textContent('#error-message'), /does not exist/);
  assert.doesNotMatch(await page.textContent('body'), /room-b-only/);
  // Bearer tokens for scripts: room B's token lists room B only.
  const listB = JSON.parse((await api('/api/jobs', { token: tokens.b })).body).jobs.map((j) => String(j.id));
  assert.deepEqual(listB, [jobs.b]);
  await context.close();
});

test('the job page shows every coefficient with its interval as `result --json` has it', async () => {
  const { context, page } = await loggedIn(tokens.a);
  await page.goto(web + '/jobs/' + jobs.fit);
  await page.waitForSelector('table.coefficients');
  const channels = jobs.fitResult.channels;
  assert.equal(await page.locator('svg.adev').count(), channels.length);
  let checked = 0;
  for (const ch of channels) {
    const section = page.locator(`section.channel[data-channel="${ch.name}"]`);
    assert.equal(await section.count(), 1, ch.name);
    if (!ch.fit) continue;
    assert.equal(await section.locator('svg.adev polyline.line-model').count(), 1, ch.name);
    assert.equal(await section.locator('svg.adev g.points circle').count(), ch.curves[ch.fit.estimator].length, ch.name);
    for (const term of ch.fit.terms) {
      for (const p of term.parameters) {
        const row = section.locator(`tr[data-term="${term.name}"][data-param="${p.name}"]`);
        const cells = { value: p.value, lo: p.ci95 ? p.ci95[0] : null, hi: p.ci95 ? p.ci95[1] : null };
        for (const [cls, want] of Object.entries(cells)) {
          const cell = row.locator('td.' + cls);
          const text = (await cell.textContent()).trim();
          if (want === null) {
            assert.equal(text, '—', `${ch.name} ${p.name} ${cls}`);
            continue;
          }
          assert.equal(Number(await cell.getAttribute('data-value')), want, `${ch.name} ${p.name} ${cls}`);
          assert.equal(text, want.toPrecision(4), `${ch.name} ${p.name} ${cls}`);
          ++checked;
        }
      }
    }
  }
  assert.ok(checked >= channels.length, `checked ${checked} numbers`);
  // XSS payloads in the label and the file name are shown as text and never ran.
  assert.equal(await page.textContent('dd[data-fact="labels"]'), 'site=' + XSS_LABEL);
  assert.equal(await page.textContent('dd[data-fact="file"]'), XSS_FILE);
  await page.screenshot({ path: path.join(SHOTS, 'job.png'), fullPage: true });
  for (const p of ['/', '/jobs']) {
    await page.goto(web + p);
    await page.waitForSelector(`tr[data-job="${jobs.fit}"] td.labels`);
    assert.equal(await page.textContent(`tr[data-job="${jobs.fit}"] td.labels`), 'site=' + XSS_LABEL, p);
    assert.equal(await page.textContent(`tr[data-job="${jobs.fit}"] td.file`), XSS_FILE, p);
  }
  assert.equal(await page.evaluate(() => window.__xss), undefined);
  assert.equal(await page.locator('img[src="x"], svg[onload]').count(), 0);
  // The JSON download is the stored result itself.
  const download = await page.evaluate(async (id) => (await fetch('/api/jobs/' + id + '/result')).json(), jobs.fit);
  assert.deepEqual(download.channels.map((c) => c.fit && c.fit.h_0), channels.map((c) => c.fit && c.fit.h_0));
  await context.close();
});

test("a running job's progress rises on its page, and Cancel cancels it", async () => {
  const { context, page } = await loggedIn(tokens.a);
  await page.goto(web + '/jobs/' + jobs.long);
  await page.waitForSelector('dd[data-fact="state"] .state-running', { timeout: 120000 });
  const value = async () => Number(await page.getAttribute('dd[data-fact="progress"] progress', 'value'));
  const first = await eventually(async () => (await value()) > 0 && (await value()), 'progress above 0', 120);
  await eventually(async () => (await value()) > first, `progress above ${first} %`, 120);
  await page.screenshot({ path: path.join(SHOTS, 'job-running.png'), fullPage: true });
  // Cancel asks first: dismissed, the job runs on; accepted, it is cancelled.
  const asked = [];
  page.once('dialog', (d) => { asked.push(d.message()); d.dismiss(); });
  await page.click('button.cancel');
  await eventually(async () => asked.length === 1, 'the confirmation dialog', 20);
  assert.match(asked[0], new RegExp('Cancel jobs/' + jobs.long + '\\b.*cannot be resumed'));
  assert.equal(JSON.parse((await api('/api/jobs/' + jobs.long, { token: tokens.a })).body).state, 'RUNNING');
  assert.equal(await page.locator('button.cancel').isEnabled(), true);
  page.once('dialog', (d) => d.accept());
  await page.click('button.cancel');
  await page.waitForSelector('dd[data-fact="state"] .state-cancelled', { timeout: 180000 });
  const job = JSON.parse((await api('/api/jobs/' + jobs.long, { token: tokens.a })).body);
  assert.equal(job.state, 'CANCELLED');
  await context.close();
});

test('a read-only token may look but not cancel', async () => {
  const { context, page } = await loggedIn(tokens.aRead);
  await page.goto(web + '/jobs/' + jobs.victim);
  await page.waitForSelector('dd[data-fact="state"] .state');
  assert.equal(await page.locator('button.cancel').count(), 0);
  const r = await page.evaluate(async (id) => {
    const s = await (await fetch('/api/session')).json();
    const res = await fetch('/api/jobs/' + id + '/cancel', { method: 'POST', headers: { 'X-CSRF-Token': s.csrf } });
    return { status: res.status, body: await res.text() };
  }, jobs.victim);
  assert.equal(r.status, 403);
  assert.match(r.body, /lacks the 'submit' role/);
  assert.equal((await api('/api/jobs/' + jobs.victim + '/cancel', { method: 'POST', token: tokens.aRead })).status, 403);
  // Room B's submit token cannot reach room A's job: not found, as over gRPC.
  assert.equal((await api('/api/jobs/' + jobs.victim + '/cancel', { method: 'POST', token: tokens.b })).status, 404);
  await context.close();
});

test('a state change without the CSRF token, or from another site, is refused', async () => {
  const { context, page } = await loggedIn(tokens.a);
  const post = (headers) => page.evaluate(async ([id, h]) => (await fetch('/api/jobs/' + id + '/cancel', { method: 'POST', headers: h })).status, [jobs.victim, headers]);
  assert.equal(await post({}), 403, 'no X-CSRF-Token');
  assert.equal(await post({ 'X-CSRF-Token': 'f'.repeat(64) }), 403, 'a wrong X-CSRF-Token');
  // Another session's CSRF token does not fit this session.
  const other = await loggedIn(tokens.a);
  const otherCsrf = await other.page.evaluate(async () => (await (await fetch('/api/session')).json()).csrf);
  assert.equal(await post({ 'X-CSRF-Token': otherCsrf }), 403, "another session's token");
  await other.context.close();
  // A form on another site posting with this browser's cookie.
  const attackPage = await context.newPage();
  await attackPage.goto(attackerUrl);
  await attackPage.waitForLoadState('load');
  await new Promise((r) => setTimeout(r, 1000));
  // The cookie's session with a correct token but a foreign Origin.
  const cookies = (await context.cookies()).map((c) => c.name + '=' + c.value).join('; ');
  const csrf = await page.evaluate(async () => (await (await fetch('/api/session')).json()).csrf);
  const forged = await api('/api/jobs/' + jobs.victim + '/cancel', { method: 'POST', headers: { Cookie: cookies, 'X-CSRF-Token': csrf, Origin: 'http://evil.example' } });
  assert.equal(forged.status, 403);
  const job = JSON.parse((await api('/api/jobs/' + jobs.victim, { token: tokens.a })).body);
  assert.ok(!job.cancel_requested && job.state !== 'CANCELLED', JSON.stringify(job));
  // The same request from this server's page, with the token, is accepted.
  assert.equal(await post({ 'X-CSRF-Token': csrf }), 200);
  await eventually(async () => JSON.parse((await api('/api/jobs/' + jobs.victim, { token: tokens.a })).body).state === 'CANCELLED', 'the victim cancelled', 180);
  await context.close();
});

test('a file uploaded from the page becomes a job that finishes, one job however often it is sent', async () => {
  const { context, page } = await loggedIn(tokens.a);
  const upload = async () => {
    await page.goto(web + '/upload');
    await page.waitForSelector('#upload-form');
    // The bar's readings, kept across the navigation to the job page.
    await page.evaluate(() => {
      sessionStorage.setItem('pcts', '');
      const pct = document.getElementById('upload-pct');
      new MutationObserver(() => sessionStorage.setItem('pcts', sessionStorage.getItem('pcts') + '|' + pct.textContent))
        .observe(pct, { childList: true, characterData: true, subtree: true });
    });
    await page.setInputFiles('#file', FIXTURE);
    await page.selectOption('#fit', 'none');
    await page.fill('#labels', 'from=page, operator=<b>x</b>');
    await page.screenshot({ path: path.join(SHOTS, 'upload.png') });
    await Promise.all([page.waitForURL(/\/jobs\/\d+$/, { timeout: 120000 }), page.click('#upload-button')]);
    return page.url().split('/').pop();
  };
  const id = await upload();
  assert.match(await page.evaluate(() => sessionStorage.getItem('pcts')), /100 %/);
  await page.waitForSelector('dd[data-fact="state"] .state-succeeded', { timeout: 120000 });
  await page.waitForSelector('svg.adev');
  assert.equal(await page.textContent('dd[data-fact="file"]'), path.basename(FIXTURE));
  assert.equal(await page.textContent('dd[data-fact="labels"]'), 'from=page, operator=<b>x</b>');
  const job = JSON.parse((await api('/api/jobs/' + id, { token: tokens.a })).body);
  assert.equal(job.room, 'room-a');
  assert.equal(job.size_bytes, String(fs.statSync(FIXTURE).size));
  // The stored result is the one the CLI reads.
  const cliResult = JSON.parse(cli(tokens.a, 'result', id, '--json'));
  const webResult = JSON.parse((await api('/api/jobs/' + id + '/result', { token: tokens.a })).body);
  assert.deepEqual(webResult.channels.map((c) => c.curves), cliResult.channels.map((c) => c.curves));
  assert.equal(await upload(), id, 'the same file and options again: the same job');
  // Room B does not see it; a read-only token may not upload.
  assert.equal((await api('/api/jobs/' + id, { token: tokens.b })).status, 404);
  const ro = await loggedIn(tokens.aRead);
  await ro.page.goto(web + '/upload');
  await ro.page.waitForSelector('#no-submit');
  const refused = await ro.page.evaluate(async () => {
    const s = await (await fetch('/api/session')).json();
    const r = await fetch('/api/upload?file_name=x.c3d&request_id=ro', { method: 'POST', headers: { 'X-CSRF-Token': s.csrf }, body: 'x' });
    return { status: r.status, body: await r.text() };
  });
  assert.equal(refused.status, 403);
  assert.match(refused.body, /lacks the 'submit' role/);
  await ro.context.close();
  await context.close();
});

test('no page had a script error or a CSP violation', () => {
  assert.deepEqual(pageErrors, []);
});
