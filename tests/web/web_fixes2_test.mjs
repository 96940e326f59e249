// Browser tests of the second outside tester's findings on the web interface (issue 14, part
// 4), run by ctest (web_browser) after the other suites: ?next= after the login stays on this
// server, the job page keeps polling through a lost connection and says so, a login in another
// tab as another room is noticed, every estimator of a job is drawn and tabulated, a channel
// without valid samples says so, control and bidi characters in names are shown escaped as the
// CLI prints them, the plot legend fits. Screenshots into SCREENSHOTS.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { eventually, freePort } from './support.mjs';

const SERVER = process.env.MOCAPNOISED || 'build/server/mocapnoised';
const CLI = process.env.MOCAPNOISE_CLI || 'build/client/mocapnoise';
const SHOTS = process.env.SCREENSHOTS || path.resolve('build/web-screenshots');
const FIXTURE = path.resolve('tests/data/static_two_markers.c3d');
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocapnoise-web4-'));
const token = crypto.randomBytes(16).toString('hex');
const other = crypto.randomBytes(16).toString('hex');  // room lab-4
const tokenFile = path.join(tmp, 'token');
let server, grpcAddr, web, browser;
const jobs = {};
const pageErrors = [];
// A file name with ESC, an SGR sequence and U+202E (right-to-left override).
const HOSTILE = 'ctl\x1b[31m\u202eevil.c3d';
const HOSTILE_SHOWN = 'ctl\\x1b[31m\\u{202e}evil.c3d';

function cli(...args) {
  return execFileSync(CLI, [...args, '--server', grpcAddr, '--token-file', tokenFile], { encoding: 'utf8', maxBuffer: 1 << 28 });
}

function submit(file, ...args) {
  return JSON.parse(cli('submit', file, '--json', ...args)).name.replace('jobs/', '');
}

async function api(p) {
  const r = await fetch(web + p, { headers: { Authorization: 'Bearer ' + token } });
  return JSON.parse(await r.text());
}
const done = (id) => eventually(async () => ['SUCCEEDED', 'FAILED'].includes((await api('/api/jobs/' + id)).state), 'jobs/' + id, 300);

async function login(page, t = token) {
  await page.goto(web + '/login');
  await page.fill('#token', t);
  await Promise.all([page.waitForURL(web + '/'), page.click('#login-button')]);
}

async function loggedIn(options = {}) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, locale: 'en-US', ...options });
  const page = await context.newPage();
  page.on('pageerror', (e) => pageErrors.push(page.url() + ': ' + e.message));
  page.on('console', (m) => m.type() === 'error' && !/status of 40[1349]|Failed to load resource|ERR_FAILED/.test(m.text()) && pageErrors.push(page.url() + ': console: ' + m.text()));
  await login(page);
  return { context, page };
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  fs.writeFileSync(tokenFile, token);
  grpcAddr = '127.0.0.1:' + await freePort();
  const webPort = await freePort();
  web = 'http://127.0.0.1:' + webPort;
  const sha = (t) => crypto.createHash('sha256').update(t).digest('hex');
  fs.writeFileSync(path.join(tmp, 'tokens.json'), JSON.stringify({ tokens: [
    { name: 'lab', room: 'lab-3', roles: ['read', 'submit'], sha256: sha(token) },
    { name: 'other', room: 'lab-4', roles: ['read'], sha256: sha(other) }] }));
  server = spawn(SERVER, ['--listen', grpcAddr, '--web-listen', '127.0.0.1:' + webPort,
    '--data-dir', path.join(tmp, 'data'), '--workers', '2', '--tokens', path.join(tmp, 'tokens.json')], { stdio: ['ignore', 'inherit', 'inherit'] });
  await eventually(async () => (await fetch(web + '/api/session').catch(() => ({}))).status === 401, 'the web port');
  jobs.estimators = submit(FIXTURE, '--estimator', 'oadev,mdev,hdev,totdev', '--label', 'kind=estimators');
  const hostile = path.join(tmp, HOSTILE);
  fs.copyFileSync(FIXTURE, hostile);
  jobs.hostile = submit(hostile, '--label', 'who=\u202eevil\x1b', '--fit', 'none');
  for (const id of Object.values(jobs)) await done(id);
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) {
    server.kill('SIGTERM');
    await new Promise((r) => server.once('exit', r));
  }
  fs.rmSync(tmp, { recursive: true, force: true });
});

test('after the login, ?next= goes only to a path of this server', async () => {
  const context = await browser.newContext();
  const page = await context.newPage();
  const evil = [];
  page.on('request', (r) => /(^|\.)evil\.example$/.test(new URL(r.url()).hostname) && evil.push(r.url()));
  // Chromium reads "/\host" as "//host"; a tab or newline inside the slashes is dropped.
  for (const next of ['/\\evil.example', '//evil.example/x', '/\t/evil.example', '/%5Cevil.example', '\\/evil.example',
    'https://evil.example/', 'javascript:alert(1)', '/\\\\evil.example', ' //evil.example', '/\n/evil.example']) {
    await page.goto(web + '/login?next=' + encodeURIComponent(next));
    await page.fill('#token', token);
    await Promise.all([page.waitForURL((u) => u.pathname !== '/login'), page.click('#login-button')]);
    const url = new URL(page.url());
    assert.equal(url.origin, web, JSON.stringify(next) + ' went to ' + page.url());
    if (!next.startsWith('/%5C')) assert.equal(url.pathname, '/', JSON.stringify(next) + ' went to ' + page.url());
  }
  assert.deepEqual(evil, []);
  // A path of this server is kept, with its query.
  await page.goto(web + '/login?next=' + encodeURIComponent('/jobs?state=succeeded'));
  await page.fill('#token', token);
  await Promise.all([page.waitForURL(web + '/jobs?state=succeeded'), page.click('#login-button')]);
  await context.close();
});

test('the job page keeps polling through a lost connection, says its numbers are stale, and says a 401', async () => {
  const { context, page } = await loggedIn();
  const real = await api('/api/jobs/' + jobs.estimators);
  let mode = 'running';
  const fake = (state, extra = {}) => JSON.stringify({ ...real, state, end_time: undefined, progress_fraction: 0.4, ...extra });
  await page.route('**/api/jobs/' + jobs.estimators, (route) => {
    if (mode === 'running') return route.fulfill({ status: 200, contentType: 'application/json', body: fake('RUNNING', { stage: 'computing oadev' }) });
    if (mode === 'down') return route.abort('connectionrefused');
    if (mode === 'restarting') return route.fulfill({ status: 503, contentType: 'application/json', body: '{"error":"the server is restarting"}' });
    if (mode === 'cancelled') return route.fulfill({ status: 200, contentType: 'application/json', body: fake('CANCELLED', { stage: '' }) });
    return route.fulfill({ status: 401, contentType: 'application/json', body: '{"error":"not logged in"}' });
  });
  await page.goto(web + '/jobs/' + jobs.estimators);
  await page.waitForSelector('[data-fact="state"] [data-state="RUNNING"]');
  mode = 'down';
  await page.waitForSelector('#connection-lost');
  assert.match(await page.textContent('#connection-lost'), /^Connection lost — retrying…/);
  assert.ok(await page.locator('#job.stale').count(), 'the live numbers are marked stale');
  mode = 'restarting';
  await page.waitForFunction(() => /restarting/.test(document.getElementById('connection-lost').textContent));
  await page.screenshot({ path: path.join(SHOTS, 'job-connection-lost.png') });
  mode = 'cancelled';
  // The retries back off (1, 2, 4 s ...) but do not give up.
  await page.waitForSelector('[data-fact="state"] [data-state="CANCELLED"]', { timeout: 20000 });
  assert.equal(await page.locator('#connection-lost').count(), 0);
  assert.equal(await page.locator('#job.stale').count(), 0);
  await context.close();

  const second = await loggedIn();
  mode = 'running';
  await second.page.route('**/api/jobs/' + jobs.estimators, (route) => (mode === 'running' ?
    route.fulfill({ status: 200, contentType: 'application/json', body: fake('RUNNING') }) :
    route.fulfill({ status: 401, contentType: 'application/json', body: '{"error":"not logged in"}' })));
  await second.page.goto(web + '/jobs/' + jobs.estimators);
  await second.page.waitForSelector('[data-fact="state"] [data-state="RUNNING"]');
  mode = '401';
  await second.page.waitForSelector('#session-ended');
  assert.match(await second.page.textContent('#session-ended'), /Session ended/);
  await second.context.close();
});

test('a login in another tab as another room is noticed by the open pages', async () => {
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs');
  await page.waitForSelector('#jobs tr');
  assert.match(await page.textContent('#who'), /room lab-3/);
  const tab = await context.newPage();
  await login(tab, other);
  await page.waitForSelector('#session-changed', { timeout: 15000 });
  assert.match(await page.textContent('#session-changed'), /room lab-4 in another tab — this page showed room lab-3/);
  assert.doesNotMatch(await page.textContent('#who'), /room lab-3/);
  await page.screenshot({ path: path.join(SHOTS, 'jobs-session-changed.png') });
  await context.close();
});

test("the job page draws and tabulates every estimator's curve, the legend inside the plot", async () => {
  const result = await api('/api/jobs/' + jobs.estimators + '/result');
  for (const width of [1280, 768]) {
    const { context, page } = await loggedIn({ viewport: { width, height: 1000 } });
    await page.goto(web + '/jobs/' + jobs.estimators);
    await page.waitForSelector('svg.adev');
    for (const ch of result.channels) {
      const s = page.locator(`section.channel[data-channel="${ch.name}"]`);
      const ests = Object.keys(ch.curves);
      assert.deepEqual([...ests].sort(), ['hdev', 'mdev', 'oadev', 'totdev']);
      for (const e of ests) {
        const n = ch.curves[e].filter((p) => p.dev > 0 && p.tau_s > 0).length;
        assert.equal(await s.locator(`svg.adev g.points[data-estimator="${e}"] circle`).count(), n, ch.name + ' ' + e);
        assert.match(await s.locator(`details[data-estimator="${e}"] summary`).textContent(), new RegExp(`\\(${e}, ${ch.curves[e].length} points\\)`));
      }
      // Every legend line ends inside the plot's box (it was cut: "oadev ± 68.3 % bounc").
      const cut = await s.locator('svg.adev').evaluate((svg) => {
        const w = svg.viewBox.baseVal.width;
        return [...svg.querySelectorAll('g.legend text')].filter((t) => t.getBBox().x + t.getBBox().width > w).map((t) => t.textContent);
      });
      assert.deepEqual(cut, [], ch.name + ' at ' + width);
    }
    await page.locator('section.channel').first().screenshot({ path: path.join(SHOTS, `job-estimators-${width}.png`) });
    await context.close();
  }
});

test('a channel without valid samples says so instead of an empty plot and "undefined, 0 points"', async () => {
  const { context, page } = await loggedIn();
  const result = await api('/api/jobs/' + jobs.estimators + '/result');
  // As a dead marker of MACsample.c3d: every sample NaN.
  result.channels.push({ name: 'RKNE.x', status: 'no_valid_samples', reason: 'no valid samples: only gaps (every sample is NaN)',
    curves: {}, samples: 180, valid: 0, unit: 'mm', warnings: [], fit: null });
  await page.route('**/api/jobs/' + jobs.estimators + '/result', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(result) }));
  await page.goto(web + '/jobs/' + jobs.estimators);
  const dead = page.locator('section.channel[data-channel="RKNE.x"]');
  await dead.waitFor();
  assert.equal(await dead.locator('p.no-samples').textContent(), 'No valid samples: nothing to plot.');
  assert.equal(await dead.locator('svg').count(), 0);
  assert.equal(await dead.locator('details').count(), 0);
  assert.doesNotMatch(await dead.textContent(), /undefined|0 points/);
  assert.match(await dead.locator('h2').textContent(), /RKNE\.x \(no valid samples\)/);
  await context.close();
});

test('file names, labels and rooms with control or bidi characters are shown escaped as the CLI prints them', async () => {
  const { context, page } = await loggedIn();
  const printed = cli('status', 'jobs/' + jobs.hostile);
  assert.ok(printed.includes(HOSTILE_SHOWN), printed);
  await page.goto(web + '/jobs');
  const row = page.locator(`#jobs tr[data-job="${jobs.hostile}"]`);
  await row.waitFor();
  assert.equal(await row.locator('td.file').textContent(), HOSTILE_SHOWN);
  assert.equal(await row.locator('td.labels').textContent(), 'who=\\u{202e}evil\\x1b');
  await page.goto(web + '/');
  await page.waitForSelector('section.room td.file');
  assert.ok((await page.locator('section.room td.file').allTextContents()).includes(HOSTILE_SHOWN));
  await page.goto(web + '/jobs/' + jobs.hostile);
  await page.waitForSelector('[data-fact="file"]');
  assert.equal(await page.textContent('[data-fact="file"]'), HOSTILE_SHOWN);
  const html = await page.content();
  assert.ok(!html.includes('\u202e') && !html.includes('\x1b'), 'no raw control or bidi character in the page');
  await context.close();
});

test("at 768 px a cancelled job's long stage keeps its row one line; an IMU static check says why it was not checked", async () => {
  const { context, page } = await loggedIn({ viewport: { width: 768, height: 1024 } });
  const long = 'cancelled: requested from the web page by lab while computing the dynamic ADEV of 7 channels, window 41 of 60 (the job has to be submitted again)';
  await page.route('**/api/jobs?*', async (route) => {
    const data = await (await route.fetch()).json();
    data.jobs[0] = { ...data.jobs[0], state: 'CANCELLED', stage: long, error: { code: 'CANCELLED', message: long } };
    return route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(data) });
  });
  await page.goto(web + '/jobs');
  await page.waitForSelector('#jobs tr [data-state="CANCELLED"]');
  const heights = await page.locator('#jobs tr').evaluateAll((rs) => rs.map((r) => r.getBoundingClientRect().height));
  assert.ok(heights[0] <= 1.5 * Math.min(...heights.slice(1)), `row heights ${heights}`);
  assert.equal(await page.getAttribute('#jobs tr:first-child td.stage', 'title'), long);
  const result = await api('/api/jobs/' + jobs.estimators + '/result');
  result.static_check = { allow_motion: false, reason: 'no marker positions in a length unit and no body poses with two valid 0.1 s blocks', verdict: 'not_checked' };
  await page.route('**/api/jobs/' + jobs.estimators + '/result', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(result) }));
  await page.goto(web + '/jobs/' + jobs.estimators);
  await page.waitForSelector('#static-check');
  assert.equal(await page.textContent('#static-check'), 'Static check: not checked — no marker positions in a length unit and no body poses with two valid 0.1 s blocks.');
  await context.close();
});

test('no page had a script error or a CSP violation', () => {
  assert.deepEqual(pageErrors, []);
});
