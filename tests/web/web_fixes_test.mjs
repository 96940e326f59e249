// Browser tests of the outside tester's findings on the web interface (issue 14, part 3), run
// by ctest (web_browser) after the other two suites: the CSV and SVG downloads are the CLI's
// own files (one click, one file), label filters written `label=k=v`, the study's coefficient
// axis for equal values, the baseline band's bound labels apart for any warn and alert, the
// check's band on the ADEV plots from the API's band numbers as `result --plot` draws it,
// failed logins logged, counted in /metrics and slowed, the CLI's state names in /api, and an
// HTML 404 page for a browser. Screenshots into SCREENSHOTS.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import crypto from 'node:crypto';
import fs from 'node:fs';
import os from 'node:os';
import http from 'node:http';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { eventually, freePort } from './support.mjs';

const SERVER = process.env.MOCAPNOISED || 'build/server/mocapnoised';
const CLI = process.env.MOCAPNOISE_CLI || 'build/client/mocapnoise';
const SHOTS = process.env.SCREENSHOTS || path.resolve('build/web-screenshots');
const FIXTURE = path.resolve('tests/data/static_two_markers.c3d');
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocapnoise-web3-'));
const token = crypto.randomBytes(16).toString('hex');
const tokenFile = path.join(tmp, 'token');
let server, grpcAddr, web, admin, browser;
let serverLog = '';
const jobs = {};
const pageErrors = [];

function cli(...args) {
  return execFileSync(CLI, [...args, '--server', grpcAddr, '--token-file', tokenFile], { encoding: 'utf8', maxBuffer: 1 << 28 });
}

function submit(file, ...args) {
  return JSON.parse(cli('submit', file, '--json', ...args)).name.replace('jobs/', '');
}

function simulate(name, ...args) {
  const file = path.join(tmp, name);
  execFileSync(CLI, ['simulate', ...args, '-o', file]);
  return file;
}

async function get(p, headers = { Authorization: 'Bearer ' + token }) {
  const r = await fetch(web + p, { headers });
  return { status: r.status, type: r.headers.get('content-type') || '', headers: r.headers, body: await r.text() };
}
const api = async (p) => JSON.parse((await get(p)).body);
const done = (id) => eventually(async () => ['SUCCEEDED', 'FAILED'].includes((await api('/api/jobs/' + id)).state), 'jobs/' + id, 300);

async function loggedIn(options = {}) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, locale: 'en-US', acceptDownloads: true, ...options });
  const page = await context.newPage();
  page.on('pageerror', (e) => pageErrors.push(page.url() + ': ' + e.message));
  page.on('console', (m) => m.type() === 'error' && !/status of 40[1349]/.test(m.text()) && pageErrors.push(page.url() + ': console: ' + m.text()));
  await page.goto(web + '/login');
  await page.fill('#token', token);
  await Promise.all([page.waitForURL(web + '/'), page.click('#login-button')]);
  return { context, page };
}

// The boxes of `selector`'s elements in the page, and every pair of them that overlaps.
async function overlaps(page, selector) {
  return page.evaluate((sel) => {
    const boxes = [...document.querySelectorAll(sel)].map((e) => ({ text: e.textContent, r: e.getBoundingClientRect() }));
    const out = [];
    for (let i = 0; i < boxes.length; i++) {
      for (let j = i + 1; j < boxes.length; j++) {
        const a = boxes[i].r, b = boxes[j].r;
        if (a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom) out.push(boxes[i].text + ' × ' + boxes[j].text);
      }
    }
    return { count: boxes.length, out };
  }, selector);
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  fs.writeFileSync(tokenFile, token);
  grpcAddr = '127.0.0.1:' + await freePort();
  const webPort = await freePort(), adminPort = await freePort();
  web = 'http://127.0.0.1:' + webPort;
  admin = 'http://127.0.0.1:' + adminPort;
  fs.writeFileSync(path.join(tmp, 'tokens.json'), JSON.stringify({ tokens: [
    { name: 'lab', room: 'lab-3', roles: ['read', 'submit'], sha256: crypto.createHash('sha256').update(token).digest('hex') }] }));
  server = spawn(SERVER, ['--listen', grpcAddr, '--web-listen', '127.0.0.1:' + webPort, '--admin-listen', '127.0.0.1:' + adminPort,
    '--data-dir', path.join(tmp, 'data'), '--workers', '2', '--tokens', path.join(tmp, 'tokens.json')], { stdio: ['ignore', 'inherit', 'pipe'] });
  server.stderr.on('data', (d) => {
    serverLog += d;
    process.stderr.write(d);
  });
  await eventually(async () => (await fetch(web + '/api/session').catch(() => ({}))).status === 401, 'the web port');
  // A fitted job with its PSD (CSV of three sections), one with a dynamic ADEV (a second SVG
  // document beside the panels), five reference sessions by camera count and their baseline,
  // and a session checked against it.
  jobs.fit = submit(FIXTURE, '--fit', 'auto', '--psd', '--label', 'kind=fit');
  jobs.conf90 = submit(FIXTURE, '--confidence', '0.9', '--label', 'kind=conf90');
  jobs.dynamic = submit(simulate('dyn.c3d', '--h0', '4e-4', '--duration', '900', '--markers', '1', '--seed', '4'), '--dynamic', '120', '--label', 'kind=dynamic');
  jobs.refs = [];
  for (let k = 0; k < 5; k++) {
    const f = simulate(`ref${k}.c3d`, '--h0', '4e-6', '--duration', '60', '--markers', '1', '--seed', String(20 + k));
    jobs.refs.push(submit(f, '--fit', 'auto', '--label', 'set=ref', '--label', 'cameras=' + (4 + k)));
  }
  for (const id of [jobs.fit, jobs.conf90, jobs.dynamic, ...jobs.refs]) await done(id);
  cli('baseline', 'create', 'ref', '--label', 'set=ref');
  jobs.checked = submit(simulate('checked.c3d', '--h0', '9e-6', '--duration', '60', '--markers', '1', '--seed', '40'), '--label', 'session=checked');
  await done(jobs.checked);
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

test('the CSV download is the file `result --csv` writes, byte for byte', async () => {
  const { context, page } = await loggedIn();
  for (const id of [jobs.fit, jobs.checked]) {
    await page.goto(web + '/jobs/' + id);
    await page.waitForSelector('#download-csv');
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#download-csv')]);
    assert.equal(download.suggestedFilename(), 'job-' + id + '.csv');
    const csv = fs.readFileSync(await download.path(), 'utf8');
    assert.equal(csv, cli('result', id, '--csv'), 'jobs/' + id);
  }
  const csv = cli('result', jobs.fit, '--csv');
  assert.match(csv, /^channel,estimator,m,tau_s,dev,lo,hi,terms,edf,alpha,unit\n/);
  assert.match(csv, /\n# fit\nchannel,parameter,value,unit,ci95_lo,ci95_hi\n/);
  assert.match(csv, /\n# psd\nchannel,kind,f_hz,value,unit\n/);
  await context.close();
});

test('Download SVG is one click, one file: the whole plot, as `result --plot` draws it', async () => {
  const { context, page } = await loggedIn();
  for (const id of [jobs.fit, jobs.checked, jobs.dynamic]) {
    await page.goto(web + '/jobs/' + id);
    await page.waitForSelector('svg.adev');
    const downloads = [];
    page.on('download', (d) => downloads.push(d));
    await page.click('#download-svg');
    await eventually(async () => downloads.length > 0, 'the SVG download', 30);
    await new Promise((r) => setTimeout(r, 1500));  // any further download would have started
    page.removeAllListeners('download');
    assert.equal(downloads.length, 1, 'jobs/' + id);
    assert.equal(downloads[0].suggestedFilename(), 'job-' + id + '.svg');
    const svg = fs.readFileSync(await downloads[0].path(), 'utf8');
    fs.writeFileSync(path.join(SHOTS, `download-${id === jobs.dynamic ? 'dynamic' : id === jobs.checked ? 'checked' : 'fit'}.svg`), svg);
    const mine = path.join(tmp, `plot-${id}.svg`);
    execFileSync(CLI, ['result', id, '--plot', path.join(tmp, 'job-' + id + '.svg'), '--server', grpcAddr, '--token-file', tokenFile, '-o', path.join(tmp, 'out.txt')]);
    fs.renameSync(path.join(tmp, 'job-' + id + '.svg'), mine);
    const cliSvg = fs.readFileSync(mine, 'utf8');
    if (id !== jobs.dynamic) {
      assert.equal(svg, cliSvg, 'one page without a dynamic ADEV: the same bytes as result --plot');
    } else {
      // The CLI's panels and its dynamic-ADEV file, both in the one document.
      const dyn = fs.readFileSync(path.join(tmp, `job-${id}-dynamic.svg`), 'utf8');
      assert.ok(svg.includes(cliSvg.slice(cliSvg.indexOf('>') + 1, cliSvg.lastIndexOf('</svg>'))), 'the panels');
      assert.ok(svg.includes(dyn.slice(dyn.indexOf('>') + 1, dyn.lastIndexOf('</svg>'))), 'the dynamic ADEV');
    }
    // A well-formed document the browser draws.
    const parsed = await page.evaluate((text) => {
      const d = new DOMParser().parseFromString(text, 'image/svg+xml');
      return { error: d.querySelector('parsererror') ? d.querySelector('parsererror').textContent : '', panels: d.querySelectorAll('svg').length };
    }, svg);
    assert.equal(parsed.error, '', 'jobs/' + id);
    assert.equal(parsed.panels, id === jobs.dynamic ? 3 : 1);
  }
  await context.close();
});

test('a label filter may be written label=k=v as well as label=k%3Dv', async () => {
  for (const q of ['label=kind=fit', 'label=kind%3Dfit']) {
    const listed = (await api('/api/jobs?' + q)).jobs.map((j) => String(j.id));
    assert.deepEqual(listed, [jobs.fit], q);
  }
  for (const q of ['label=set=ref&by=cameras', 'label=set%3Dref&by=cameras']) {
    const r = await get('/api/study?' + q);
    assert.equal(r.status, 200, r.body);
    assert.equal(JSON.parse(r.body).study.members.length, jobs.refs.length, q);
  }
  assert.match((await get('/api/jobs?label=kind')).body, /label filter must be key=value/);
});

test("the study's coefficient axis has a padded range for equal values and zero-width intervals", async () => {
  const { context, page } = await loggedIn();
  const real = await api('/api/study?label=set=ref&by=cameras');
  // As the server's, then every member with the same h_0 and an interval of no width, and the
  // other coefficients gone; then two members' h_0 one part in a million apart.
  const variants = {
    real: (s) => s,
    equal: (s) => {
      for (const ch of s.study.channels) {
        const v = ch.coefficients.h_0.value[0];
        ch.coefficients = { units: ch.coefficients.units, h_0: { value: ch.coefficients.h_0.value.map(() => v), ci95: ch.coefficients.h_0.value.map(() => [v, v]) } };
      }
      return s;
    },
    close: (s) => {
      for (const ch of s.study.channels) {
        const v = 3.7e-6;
        ch.coefficients = { h_0: { value: ch.coefficients.h_0.value.map((x, k) => v * (1 + 1e-6 * k)), ci95: [] } };
      }
      return s;
    },
  };
  for (const [name, change] of Object.entries(variants)) {
    await page.unroute('**/api/study*');
    await page.route('**/api/study*', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(change(structuredClone(real))) }));
    await page.goto(web + '/studies?label=set%3Dref&by=cameras');
    await page.waitForSelector('svg.coefficients-plot');
    for (const svg of await page.locator('svg.coefficients-plot').all()) {
      const ticks = await svg.locator('text.y-tick').evaluateAll((ts) => ts.map((t) => ({ text: t.textContent, y: Number(t.getAttribute('y')) - 4 })));
      const dots = await svg.locator('circle').evaluateAll((cs) => cs.map((c) => Number(c.getAttribute('cy'))));
      assert.ok(ticks.length >= 2, `${name}: ${JSON.stringify(ticks)}`);
      assert.equal(new Set(ticks.map((t) => t.text)).size, ticks.length, `${name}: the tick labels differ`);
      for (const y of dots) {
        assert.ok(y > 15 + 5 && y < 270 - 5, `${name}: a dot at ${y} is inside the box, off its edges`);
        if (name !== 'real') {
          assert.ok(ticks.some((t) => t.y < y) && ticks.some((t) => t.y > y), `${name}: a tick above and below ${y}: ${JSON.stringify(ticks)}`);
        }
      }
      assert.deepEqual((await overlaps(page, 'svg.coefficients-plot text.y-tick')).out, [], name);
    }
    await page.locator('section.study-channel').first().screenshot({ path: path.join(SHOTS, `study-axis-${name}.png`) });
  }
  await context.close();
});

test("the band's bound labels never overlap, for any warn and alert bounds", async () => {
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs/' + jobs.checked);
  await page.waitForSelector('#check svg.band');
  const real = await overlaps(page, '#check svg.band text.bound');
  assert.deepEqual(real, { count: 5, out: [] });
  await page.locator('#check').screenshot({ path: path.join(SHOTS, 'check-band.png') });
  // Many bounds, close and far, drawn by the page's own code.
  const check = (await api('/api/jobs/' + jobs.checked)).check;
  let seed = 7;
  const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
  const cases = [[2, 2.2], [2.5, 3], [0.01, 0.02], [0.2, 60], [3, 3], [0, 3]];
  for (let k = 0; k < 200; k++) {
    const warn = 10 ** (rand() * 3 - 1.5);
    cases.push([warn, warn * (1 + rand() * (rand() < 0.5 ? 0.2 : 5))]);
  }
  const bad = await page.evaluate(([c, cs]) => {
    const out = [];
    for (const [warn, alert] of cs) {
      const band = Panels.checkBand({ ...c, warn_t: warn, alert_t: alert });
      document.body.append(band);
      const boxes = [...band.querySelectorAll('text.bound')].map((e) => e.getBBox());
      if (boxes.length !== new Set([-alert, -warn, 0, warn, alert]).size) out.push(['labels', boxes.length, warn, alert]);
      for (let i = 0; i < boxes.length; i++) {
        for (let j = i + 1; j < boxes.length; j++) {
          const a = boxes[i], b = boxes[j];
          if (a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height) out.push([warn, alert]);
        }
        if (boxes[i].y < 0) out.push(['above the picture', warn, alert]);
      }
      band.remove();
    }
    return out;
  }, [check, cases]);
  assert.deepEqual(bad, []);
  // The close case, drawn to look at.
  await page.route('**/api/jobs/' + jobs.checked, async (route) => {
    const r = await route.fetch();
    const j = await r.json();
    j.check.warn_t = 2;
    j.check.alert_t = 2.3;
    await route.fulfill({ response: r, body: JSON.stringify(j) });
  });
  await page.goto(web + '/jobs/' + jobs.checked);
  await page.waitForSelector('#check svg.band');
  assert.deepEqual(await overlaps(page, '#check svg.band text.bound'), { count: 5, out: [] });
  await page.locator('#check').screenshot({ path: path.join(SHOTS, 'check-band-close.png') });
  await context.close();
});

test("the ADEV plots draw the check's band from band_low, band_high and tau_s as `result --plot` does", async () => {
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs/' + jobs.checked);
  await page.waitForSelector('svg.adev rect.baseline-band');
  const check = (await api('/api/jobs/' + jobs.checked)).check;
  assert.ok(['ok', 'warn', 'alert'].includes(check.verdict), JSON.stringify(check));
  const shown = await page.locator('svg.adev rect.baseline-band').evaluateAll((rs) => rs.map((r) => ({
    key: r.dataset.key, tau_s: Number(r.dataset.tauS), low: Number(r.dataset.lowMm), high: Number(r.dataset.highMm), h: Number(r.getAttribute('height')) })));
  assert.ok(shown.length > 0);
  for (const s of shown) {
    const v = check.values.find((x) => x.key === s.key);
    assert.ok(v, s.key);
    assert.deepEqual([s.tau_s, s.low, s.high], [v.tau_s, v.band_low, v.band_high], s.key);
    assert.ok(s.h > 0, s.key);
  }
  // The same values banded on the same channels as the CLI's plot of the job.
  const file = path.join(tmp, 'checked-plot.svg');
  execFileSync(CLI, ['result', jobs.checked, '--plot', file, '--server', grpcAddr, '--token-file', tokenFile, '-o', path.join(tmp, 'out.txt')]);
  const cliBands = [...fs.readFileSync(file, 'utf8').matchAll(/<rect class='baseline-band' data-key='([^']*)'/g)].map((m) => m[1]).sort();
  assert.deepEqual(shown.map((s) => s.key).sort(), cliBands);
  // Each value's diamond sits between its band's edges exactly when it is inside the band.
  for (const sec of await page.locator('section.channel').all()) {
    const marks = await sec.locator('svg.adev').evaluate((svg) => [...svg.querySelectorAll('path.checked-value')].map((p) => {
      const r = svg.querySelector(`rect.baseline-band[data-key="${p.dataset.key}"]`);
      const y = Number(p.getAttribute('d').split(/[ ,ML]+/)[2]) + 5;
      return { mm: Number(p.dataset.mm), low: Number(r.dataset.lowMm), high: Number(r.dataset.highMm), y, top: Number(r.getAttribute('y')), bottom: Number(r.getAttribute('y')) + Number(r.getAttribute('height')) };
    }));
    for (const m of marks) assert.equal(m.y >= m.top && m.y <= m.bottom, m.mm >= m.low && m.mm <= m.high, JSON.stringify(m));
  }
  await page.locator('section.channel').first().screenshot({ path: path.join(SHOTS, 'job-band.png') });
  await context.close();
});

test("/api names states as the CLI does, and a browser gets an HTML 404 page", async () => {
  const job = await api('/api/jobs/' + jobs.fit);
  const cliJob = JSON.parse(cli('status', jobs.fit, '--json'));
  assert.equal(job.state, 'SUCCEEDED');
  assert.equal(job.state, cliJob.state);
  for (const s of ['succeeded', 'SUCCEEDED', 'JOB_STATE_SUCCEEDED']) {
    const listed = (await api('/api/jobs?state=' + s)).jobs;
    assert.ok(listed.length >= 7 && listed.every((j) => j.state === 'SUCCEEDED'), s);
  }
  const rooms = (await api('/api/rooms')).rooms;
  assert.ok(rooms[0].jobs.every((j) => /^[A-Z]+$/.test(j.state)), JSON.stringify(rooms[0].jobs.map((j) => j.state)));
  // JSON for scripts, a page for browsers.
  const missing = await get('/api/jobs/999999');
  assert.equal(missing.status, 404);
  assert.match(missing.type, /application\/json/);
  assert.match(JSON.parse(missing.body).error, /jobs\/999999 does not exist/);
  assert.match((await get('/api/nope')).type, /application\/json/);
  const { context, page } = await loggedIn();
  for (const [p, want] of [['/jobs/999999', /jobs\/999999 does not exist/], ['/no-such-page', /there is no page \/no-such-page/], ['/jobs/12abc', /there is no page/]]) {
    const r = await page.goto(web + p);
    assert.equal(r.status(), 404, p);
    assert.match(r.headers()['content-type'], /text\/html/, p);
    assert.equal(await page.getAttribute('main', 'data-status'), '404', p);
    assert.match(await page.textContent('#error-message'), want, p);
    assert.equal(await page.locator('a[href="/jobs"]').count(), 1, p);
  }
  await page.screenshot({ path: path.join(SHOTS, 'not-found.png') });
  // A script in a label of a missing page's address is text.
  const r = await page.goto(web + '/%3Cimg%20src=x%20onerror=window.__xss=1%3E');
  assert.equal(r.status(), 404);
  assert.equal(await page.evaluate(() => window.__xss), undefined);
  assert.equal(await page.locator('img').count(), 0);
  // Without a session the job's page still sends the browser to the login.
  const anon = await browser.newContext();
  const p2 = await anon.newPage();
  await p2.goto(web + '/jobs/' + jobs.fit);
  await p2.waitForURL(/\/login\?next=/);
  await anon.close();
  await context.close();
});

test('failed logins are logged, counted in /metrics and slowed per address', async () => {
  const metric = async (via, reason) => {
    const text = await (await fetch(admin + '/metrics')).text();
    const m = text.match(new RegExp(`^mocapnoise_web_login_failures_total\\{(?=[^}]*reason="${reason}")(?=[^}]*via="${via}")[^}]*\\} (\\S+)$`, 'm'));
    return m ? Number(m[1]) : NaN;
  };
  assert.equal(await metric('login', 'unknown_token'), 0);
  const login = (t) => fetch(web + '/login', { method: 'POST', headers: { 'Content-Type': 'application/json', Origin: web }, body: JSON.stringify({ token: t }) });
  // The free failures, then the first backoff (1 s): refused unread, even the right token.
  const statuses = [];
  for (let k = 0; k < 4; k++) statuses.push((await login('wrong-' + k)).status);
  assert.deepEqual(statuses, [401, 401, 401, 401]);
  const throttled = await login(token);
  assert.equal(throttled.status, 429);
  assert.equal(throttled.headers.get('retry-after'), '1');
  assert.match(await throttled.text(), /too many unknown tokens/);
  assert.equal((await login('wrong-again')).status, 429);
  assert.equal(await metric('login', 'unknown_token'), 4);
  assert.equal(await metric('login', 'throttled'), 2);
  // After the wait the right token is let in, and the address starts afresh.
  await new Promise((r) => setTimeout(r, 1100));
  assert.equal((await login(token)).status, 200);
  assert.equal((await login('wrong-after')).status, 401);
  // Unknown Bearer tokens count too; a malformed body is counted as such.
  assert.equal((await get('/api/jobs', { Authorization: 'Bearer nope' })).status, 401);
  assert.equal(await metric('bearer', 'unknown_token'), 1);
  assert.equal((await fetch(web + '/login', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: '[]' })).status, 400);
  assert.equal(await metric('login', 'malformed'), 1);
  // Logged with the address and never the token; the throttled tries once a backoff.
  await eventually(async () => /web login refused \(bearer, unknown_token\)/.test(serverLog), 'the log lines', 10);
  const lines = serverLog.split('\n').filter((l) => l.includes('web login refused'));
  assert.equal(lines.filter((l) => l.includes('(login, unknown_token) from 127.0.0.1')).length, 5, lines.join('\n'));
  assert.equal(lines.filter((l) => l.includes('(login, throttled)')).length, 1, lines.join('\n'));
  assert.ok(lines.every((l) => !l.includes('wrong-') && !l.includes(token)), lines.join('\n'));
});

test("the job page labels the curve's bounds with the job's --confidence, not 95 %", async () => {
  const { context, page } = await loggedIn();
  for (const [id, level] of [[jobs.fit, '68.3 %'], [jobs.conf90, '90 %']]) {
    await page.goto(web + '/jobs/' + id);
    await page.waitForSelector('svg.adev g.legend text');
    const legends = await page.locator('svg.adev g.legend text').allTextContents();
    assert.ok(legends.some((t) => t.endsWith(' ± ' + level + ' bounds')), id + ': ' + legends.join(' | '));
    assert.ok(legends.every((t) => !t.includes('95 %')), id + ': ' + legends.join(' | '));
    const heads = await page.locator('table.curve thead th').allTextContents();
    assert.deepEqual(heads.slice(2, 4), [level + ' low', level + ' high'], id);
  }
  await context.close();
});

test('a page whose session ended says so, links to /login and stops polling', async () => {
  for (const where of ['/jobs', '/']) {
    const { context, page } = await loggedIn();
    await page.goto(web + where);
    await page.waitForSelector('#nav a');
    await context.clearCookies(); // as a server restart, a logout elsewhere or expiry would
    const banner = page.locator('#session-ended');
    await banner.waitFor({ timeout: 10000 });
    assert.match(await banner.textContent(), /Session ended — log in again/);
    assert.match(await banner.locator('a').getAttribute('href'), /^\/login\?next=/);
    let calls = 0;
    page.on('request', (r) => r.url().includes('/api/') && calls++);
    await page.waitForTimeout(5000);
    assert.equal(calls, 0, where + ': the page went on polling after the 401');
    await page.click('#session-ended a');
    await page.waitForURL(/\/login\?next=/);
    await context.close();
  }
});

const bearer = { Authorization: 'Bearer ' + token };
async function post(p, body, headers = bearer) {
  const r = await fetch(web + p, { method: 'POST', headers, body });
  return { status: r.status, body: await r.text() };
}

// A POST with a Content-Length but no body sent: the server must answer from the headers.
function postHeadersOnly(p, headers) {
  return new Promise((resolve, reject) => {
    const req = http.request(web + p, { method: 'POST', headers }, (res) => {
      let body = '';
      res.on('data', (d) => (body += d));
      res.on('end', () => resolve({ status: res.statusCode, body }));
    });
    req.on('error', reject);
    req.flushHeaders();
  });
}

test('POST /api/upload names its query parameters, answers the CLI state names and 413 when too large', async () => {
  const file = fs.readFileSync(FIXTURE);
  const missing = await post('/api/upload?file_name=a.c3d', file);
  assert.equal(missing.status, 400, missing.body);
  assert.match(JSON.parse(missing.body).error, /the query parameter request_id is required/);
  assert.doesNotMatch(missing.body, /header\./);
  const noName = await post('/api/upload?request_id=fix14-noname', file);
  assert.equal(noName.status, 400, noName.body);
  assert.match(JSON.parse(noName.body).error, /the query parameter file_name/);
  const ok = await post('/api/upload?file_name=a.c3d&request_id=fix14-state&fit=none', file);
  assert.equal(ok.status, 200, ok.body);
  const state = JSON.parse(ok.body).state;
  assert.ok(['QUEUED', 'RUNNING', 'SUCCEEDED'].includes(state), ok.body);
  // Over --max-upload-mb (2048 MiB by default): 413 from the Content-Length, before any byte.
  const big = await postHeadersOnly('/api/upload?file_name=big.c3d&request_id=fix14-big', { ...bearer, 'Content-Length': String(3 * 2 ** 30) });
  assert.equal(big.status, 413, big.body);
  assert.match(JSON.parse(big.body).error, /accepts at most 2147483648 \(--max-upload-mb\)/);
  assert.equal(JSON.parse((await get('/api/session')).body).max_upload_bytes, 2 ** 31);
});

test('the upload page refuses a file over the server limit before sending it', async () => {
  const { context, page } = await loggedIn();
  await page.route('**/api/session', async (route) => {
    const r = await route.fetch();
    await route.fulfill({ response: r, json: { ...(await r.json()), max_upload_bytes: 1000 } });
  });
  let sent = 0;
  page.on('request', (r) => r.url().includes('/api/upload') && sent++);
  await page.goto(web + '/upload');
  await page.waitForSelector('#upload-form');
  await page.setInputFiles('#file', FIXTURE);
  await page.click('#upload-button');
  await page.waitForFunction(() => /accepts at most 1000/.test(document.getElementById('status').textContent));
  assert.equal(sent, 0);
  await context.close();
});

test('cancel without a body, an overflowing id, and a cross-site form login get their real answers', async () => {
  // No Content-Length at all (curl -X POST): the real 401 / 404, not a bare "HTTP 400".
  const bare = (p, headers = {}) => new Promise((resolve, reject) => {
    const req = http.request(web + p, { method: 'POST', headers }, (res) => {
      let body = '';
      res.on('data', (d) => (body += d));
      res.on('end', () => resolve({ status: res.statusCode, body }));
    });
    req.on('error', reject);
    req.end();
  });
  const anonymous = await bare('/api/jobs/' + jobs.fit + '/cancel');
  assert.equal(anonymous.status, 401, anonymous.body);
  assert.match(anonymous.body, /not logged in/);
  const unknown = await bare('/api/jobs/987654/cancel', bearer);
  assert.equal(unknown.status, 404, unknown.body);
  assert.match(unknown.body, /jobs\/987654 does not exist/);
  const finished = await bare('/api/jobs/' + jobs.fit + '/cancel', bearer);
  assert.equal(finished.status, 200, finished.body);
  assert.equal(JSON.parse(finished.body).state, 'SUCCEEDED');
  for (const p of ['/api/jobs/99999999999999999999999', '/api/jobs/99999999999999999999999/result']) {
    const r = await get(p);
    assert.equal(r.status, 404, p);
    assert.match(JSON.parse(r.body).error, /invalid job id/, p);
    assert.doesNotMatch(r.body, /jobs\/0/, p);
  }
  const metric = async () => Number(/mocapnoise_web_login_failures_total\{reason="cross_origin",via="login"\} (\d+)/.exec(await (await fetch(admin + '/metrics')).text())[1]);
  const before = await metric();
  const form = await post('/login', 'token=x', { Origin: 'http://evil.example', 'Content-Type': 'application/x-www-form-urlencoded' });
  assert.equal(form.status, 403, form.body);
  assert.equal(await metric(), before + 1);
});

test("the jobs list and the rooms page show each job's room-check verdict", async () => {
  const { context, page } = await loggedIn();
  const verdict = (await api('/api/jobs/' + jobs.checked)).check.verdict;
  assert.ok(['ok', 'warn', 'alert'].includes(verdict), verdict);
  for (const where of ['/jobs', '/']) {
    await page.goto(web + where);
    const cell = page.locator(`tr[data-job="${jobs.checked}"] td.check-cell [data-verdict]`).first();
    await cell.waitFor();
    assert.equal(await cell.getAttribute('data-verdict'), verdict, where);
    assert.equal((await cell.textContent()).trim(), verdict, where);
    assert.ok((await page.locator('thead th').allTextContents()).includes('Check'), where);
  }
  await page.goto(web + '/jobs?label=kind=fit');
  const unchecked = page.locator(`tr[data-job="${jobs.fit}"] td.check-cell [data-verdict]`);
  await unchecked.waitFor();
  const fitCheck = (await api('/api/jobs/' + jobs.fit)).check;
  assert.equal(await unchecked.getAttribute('data-verdict'), (fitCheck && fitCheck.verdict) || 'none');
  await context.close();
});

test("the study's coefficient axis is scaled to the values, an undetectable term's interval clipped and marked", async () => {
  const { context, page } = await loggedIn();
  const real = await api('/api/study?label=set=ref&by=cameras');
  const wide = structuredClone(real);
  for (const ch of wide.study.channels) {
    // h_0 as fitted; h_m2 an undetectable term: a value near h_0, its interval 1e-44..1e40.
    const h0 = ch.coefficients.h_0.value;
    ch.coefficients = { units: ch.coefficients.units, h_0: { value: h0, ci95: h0.map((v) => [v * 0.8, v * 1.25]) },
      h_m2: { value: h0.map((v) => v / 3), ci95: h0.map((v, k) => (k % 2 ? [0, 1e40] : [1e-44, 1e40])) } };
  }
  await page.route('**/api/study*', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(wide) }));
  await page.goto(web + '/studies?label=set%3Dref&by=cameras');
  await page.waitForSelector('svg.coefficients-plot');
  for (const [c, ch] of wide.study.channels.entries()) {
    const svg = page.locator('svg.coefficients-plot').nth(c);
    const ticks = (await svg.locator('text.y-tick').evaluateAll((ts) => ts.map((t) => Number(t.dataset.value))));
    const vals = [...ch.coefficients.h_0.value, ...ch.coefficients.h_m2.value];
    const decades = Math.log10(Math.max(...ticks)) - Math.log10(Math.min(...ticks));
    assert.ok(decades <= Math.log10(Math.max(...vals) / Math.min(...vals)) + 2, `${ch.name}: ticks ${ticks}`);
    // Every h_m2 interval is cut and marked, no h_0 one is.
    assert.equal(await svg.locator('line.ci-clipped').count(), ch.coefficients.h_m2.value.length, ch.name);
    assert.ok(await svg.locator('path.ci-cut').count() >= ch.coefficients.h_m2.value.length, ch.name);
    assert.equal(await svg.locator('line.ci').count(), 2 * ch.coefficients.h_0.value.length, ch.name);
  }
  await page.locator('section.study-channel').first().screenshot({ path: path.join(SHOTS, 'study-axis-clipped.png') });
  await context.close();
});

test("an open-ended interval (ci95 [0, null]) is drawn cut and marked, off the axis' range, unjoined", async () => {
  const { context, page } = await loggedIn();
  const real = await api('/api/study?label=set=ref&by=cameras');
  const open = structuredClone(real);
  for (const ch of open.study.channels) {
    // The tester's study: h_m2 fitted in most members, one undetectable (3e-14, [0, null]).
    const h0 = ch.coefficients.h_0.value;
    ch.coefficients = { units: ch.coefficients.units, h_0: { value: h0, ci95: h0.map((v) => [v * 0.9, v * 1.1]) },
      h_m2: { value: h0.map((v, k) => (k === 1 ? 3.03e-14 : v / 20)), ci95: h0.map((v, k) => (k === 1 ? [0, null] : [v / 25, v / 15])) } };
  }
  await page.route('**/api/study*', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(open) }));
  await page.goto(web + '/studies?label=set%3Dref&by=cameras');
  await page.waitForSelector('svg.coefficients-plot');
  for (const [c, ch] of open.study.channels.entries()) {
    const svg = page.locator('svg.coefficients-plot').nth(c);
    const ticks = await svg.locator('text.y-tick').evaluateAll((ts) => ts.map((t) => Number(t.dataset.value)));
    const detectable = [...ch.coefficients.h_0.value, ...ch.coefficients.h_m2.value.filter((v, k) => k !== 1)];
    const span = Math.log10(Math.max(...detectable) / Math.min(...detectable));
    assert.ok(Math.log10(Math.max(...ticks) / Math.min(...ticks)) <= span + 1.5, `${ch.name}: ticks ${ticks}, detectable span ${span}`);
    assert.equal(await svg.locator('circle.undetectable').count(), 1, ch.name);
    assert.equal(await svg.locator('line.ci-clipped').count(), 1, ch.name);
    assert.equal(await svg.locator('line.ci-clipped').getAttribute('stroke-dasharray'), '3 2');
    assert.equal(await svg.locator('path.ci-cut').count(), 2, ch.name + ': arrowheads at both cut ends');
    // The undetectable point is not joined: the h_m2 line has one point fewer than members.
    const lines = await svg.locator('polyline').evaluateAll((ps) => ps.map((p) => p.getAttribute('points').split(' ').filter(Boolean).length));
    assert.ok(lines.includes(ch.coefficients.h_m2.value.length - 1), `${ch.name}: ${lines}`);
    assert.deepEqual(await svg.locator('text.axis-title').allTextContents(), ['cameras', 'coefficient (unit in the legend)']);
  }
  const cells = await page.locator('section.study-channel').first().locator('table.study-coefficients tbody tr').nth(1).locator('td').allTextContents();
  assert.ok(cells.some((t) => /3\.030e-14 \(95 %: 0\.000 – open\)/.test(t)), cells.join(' | '));
  assert.ok(cells.some((t) => /^[\d.e-]+ \(95 %: [\d.e-]+ – [\d.e-]+\)$/.test(t)), cells.join(' | '));
  await page.locator('section.study-channel').first().screenshot({ path: path.join(SHOTS, 'study-open-interval.png') });
  await context.close();
});

test('the jobs page shows "jobs A–B of TOTAL, newest first" and pages to older jobs', async () => {
  const all = (await api('/api/jobs?limit=1000')).jobs.map((j) => String(j.id));
  assert.equal((await api('/api/jobs?limit=2')).total, all.length);
  // Under a label filter too: the total of the jobs carrying that label.
  const fits = (await api('/api/jobs?limit=1000&label=kind=fit')).jobs.length;
  assert.ok(fits >= 1 && fits < all.length, `${fits} of ${all.length}`);
  assert.equal((await api('/api/jobs?limit=1&label=kind=fit')).total, fits);
  assert.equal((await api('/api/jobs?label=kind=no-such-kind')).total, 0);
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs?limit=2');
  const seen = [];
  for (let k = 0; k < all.length; k++) {
    await page.waitForFunction(() => /^jobs \d+–\d+ of \d+/.test(document.getElementById('status').textContent));
    // "jobs 3–4 of 9, newest first": the place of the page's jobs among all.
    const [, first, last] = /^jobs (\d+)–(\d+) of (\d+), newest first$/.exec(await page.textContent('#status')).map(Number);
    assert.equal(first, seen.length + 1);
    assert.match(await page.textContent('#status'), new RegExp(`^jobs ${first}–${last} of ${all.length}, newest first$`));
    seen.push(...await page.locator('#jobs tr').evaluateAll((rs) => rs.map((r) => r.dataset.job)));
    if (!(await page.locator('#older-jobs').count())) break;
    const next = web + await page.getAttribute('#older-jobs', 'href');
    await Promise.all([page.waitForURL(next), page.click('#older-jobs')]);
    await page.waitForSelector('#newest-jobs');
  }
  assert.deepEqual(seen, all);
  await context.close();
});

test("the dynamic-ADEV map's columns are centred on their window's middle, as the CLI's SVG and the change points", async () => {
  const { context, page } = await loggedIn();
  const result = await api('/api/jobs/' + jobs.dynamic + '/result');
  const d = result.channels.find((c) => c.dynamic).dynamic;
  await page.goto(web + '/jobs/' + jobs.dynamic);
  await page.waitForSelector('svg.dynamic g.cells rect');
  const got = await page.locator('svg.dynamic').first().evaluate((svg) => ({
    ticks: [...svg.querySelectorAll('g.axes text[text-anchor="middle"]')].slice(0, 6).map((t) => Number(t.getAttribute('x'))),
    cells: [...svg.querySelectorAll('g.cells rect')].map((r) => ({ mid: Number(r.dataset.tMidS), x: Number(r.getAttribute('x')), w: Number(r.getAttribute('width')) })),
  }));
  const t0 = Math.min(...d.windows.map((w) => w.t_start_s)), t1 = Math.max(...d.windows.map((w) => w.t_end_s));
  const X = (t) => got.ticks[0] + (t - t0) / (t1 - t0) * (got.ticks[5] - got.ticks[0]);
  const mids = d.windows.map((w) => (w.t_start_s + w.t_end_s) / 2);
  let inner = 0;
  for (const c of got.cells) {
    assert.ok(mids.some((m) => Math.abs(m - c.mid) < 1e-6), 'a column at a window middle ' + c.mid);
    if (c.mid - d.step_s / 2 < t0 || c.mid + d.step_s / 2 > t1) continue;  // cut at the ends
    inner += 1;
    assert.ok(Math.abs(c.x + c.w / 2 - X(c.mid)) < 0.2, `column of t=${c.mid} s: centre ${c.x + c.w / 2}, window middle at ${X(c.mid)}`);
  }
  assert.ok(inner > 0);
  await context.close();
});

test('GET /api/jobs/ID/result is the document `result --json` gives, room_check included', async () => {
  for (const id of [jobs.checked, jobs.fit]) {
    const served = JSON.parse((await get('/api/jobs/' + id + '/result')).body);
    const printed = JSON.parse(cli('result', id, '--json'));
    assert.deepEqual(Object.keys(served).sort(), Object.keys(printed).sort(), 'jobs/' + id);
    assert.deepEqual(served, printed, 'jobs/' + id);
  }
  const checked = JSON.parse((await get('/api/jobs/' + jobs.checked + '/result')).body);
  assert.ok(checked.room_check && checked.room_check.verdict, JSON.stringify(checked.room_check));
});

test('no page had a script error or a CSP violation', () => {
  assert.deepEqual(pageErrors, []);
});
