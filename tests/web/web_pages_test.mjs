// Browser tests of the web interface's fuller pages (issue 14, part 2), run by ctest
// (web_browser) after web_test.mjs: the room's baseline verdict, the job page's PSD lines,
// dynamic-ADEV map, change points, pair statistics and baseline band against the stored result
// and the check, the study page against `mocapnoise compare --label`, a tablet viewport where
// nothing overflows, keyboard navigation to Cancel, and times in the browser's zone.
// Screenshots into SCREENSHOTS (README's docs/web-*.png are copies of rooms-verdict.png and
// job-channel.png).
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
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocapnoise-web2-'));
const token = crypto.randomBytes(16).toString('hex');
const tokenFile = path.join(tmp, 'token');
let server, grpcAddr, web, browser;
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

async function api(p) {
  const r = await fetch(web + p, { headers: { Authorization: 'Bearer ' + token } });
  return JSON.parse(await r.text());
}

const done = (id) => eventually(async () => ['SUCCEEDED', 'FAILED'].includes((await api('/api/jobs/' + id)).state), 'jobs/' + id, 300);

async function loggedIn(options = {}) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, locale: 'en-US', ...options });
  const page = await context.newPage();
  page.on('pageerror', (e) => pageErrors.push(page.url() + ': ' + e.message));
  page.on('console', (m) => m.type() === 'error' && !/status of 40[134]/.test(m.text()) && pageErrors.push(page.url() + ': console: ' + m.text()));
  await page.goto(web + '/login');
  await page.fill('#token', token);
  await Promise.all([page.waitForURL(web + '/'), page.click('#login-button')]);
  return { context, page };
}

// Every element wider than the viewport, or reaching past its right edge.
function overflowing(page) {
  return page.evaluate(() => {
    const w = document.documentElement.clientWidth;
    const out = [];
    if (document.documentElement.scrollWidth > w) out.push('document ' + document.documentElement.scrollWidth + ' > ' + w);
    for (const e of document.querySelectorAll('body *')) {
      const r = e.getBoundingClientRect();
      if (r.width === 0 || getComputedStyle(e).position === 'fixed') continue;
      // Inside a horizontally scrolling box the content may be wider: the box is what counts.
      let p = e.parentElement, scrolls = false;
      for (; p && p !== document.body; p = p.parentElement) if (['auto', 'scroll'].includes(getComputedStyle(p).overflowX)) scrolls = true;
      if (!scrolls && r.right > w + 1) out.push(e.tagName.toLowerCase() + (e.className ? '.' + String(e.className.baseVal ?? e.className).replace(/ /g, '.') : '') + ' right ' + Math.round(r.right));
    }
    return out.slice(0, 10);
  });
}

before(async () => {
  fs.mkdirSync(SHOTS, { recursive: true });
  fs.writeFileSync(tokenFile, token);
  grpcAddr = '127.0.0.1:' + await freePort();
  const webPort = await freePort();
  web = 'http://127.0.0.1:' + webPort;
  fs.writeFileSync(path.join(tmp, 'tokens.json'), JSON.stringify({ tokens: [
    { name: 'lab', room: 'lab-1', roles: ['read', 'submit'], sha256: crypto.createHash('sha256').update(token).digest('hex') }] }));
  server = spawn(SERVER, ['--listen', grpcAddr, '--web-listen', '127.0.0.1:' + webPort, '--data-dir', path.join(tmp, 'data'),
    '--workers', '1', '--tokens', path.join(tmp, 'tokens.json')], { stdio: ['ignore', 'inherit', 'inherit'] });
  await eventually(async () => (await fetch(web + '/api/session').catch(() => ({}))).status === 401, 'the web port');
  // A 30 min session of two markers (7 channels) with a 2.5 Hz line, analysed with the PSD, a
  // dynamic ADEV and a fit; M1's x noise grows by half after 15 min: a change point there.
  const heavy = simulate('heavy.csv', '--h0', '4e-4', '--gm', '0.01,5', '--sin', '0.05,2.5', '--duration', '1800', '--markers', '2', '--seed', '3');
  const rows = fs.readFileSync(heavy, 'utf8').split('\n');
  const x = rows.slice(5).filter(Boolean).map((r) => Number(r.split(',')[2]));
  const mean = x.reduce((a, b) => a + b, 0) / x.length;
  for (let i = 5; i < rows.length; i++) {
    const f = rows[i].split(',');
    if (f.length > 2 && Number(f[0]) > 108000) f[2] = (mean + 1.5 * (Number(f[2]) - mean)).toFixed(6), rows[i] = f.join(',');
  }
  fs.writeFileSync(heavy, rows.join('\n'));
  jobs.heavy = submit(heavy, '--psd', '--dynamic', '300', '--fit', 'auto', '--label', 'kind=heavy');
  // Five reference sessions, labelled by a camera count for the study, and the baseline of them.
  jobs.refs = [];
  for (let k = 0; k < 5; k++) {
    const f = simulate(`ref${k}.c3d`, '--h0', '4e-6', '--duration', '60', '--markers', '1', '--seed', String(10 + k));
    jobs.refs.push(submit(f, '--fit', 'auto', '--label', 'baseline=ref', '--label', 'cameras=' + (4 + k)));
  }
  for (const id of [jobs.heavy, ...jobs.refs]) await done(id);
  cli('baseline', 'create', 'ref', '--label', 'baseline=ref');
  // A session with twice the white noise: an alert against the baseline.
  jobs.bad = submit(simulate('bad.c3d', '--h0', '1.6e-5', '--duration', '60', '--markers', '1', '--seed', '30'), '--label', 'session=bad');
  await done(jobs.bad);
  jobs.heavyResult = JSON.parse(cli('result', jobs.heavy, '--json'));
  jobs.badJob = await api('/api/jobs/' + jobs.bad);
  jobs.longFile = simulate('long.c3d', '--h0', '4e-4', '--duration', '7200', '--markers', '6', '--seed', '5');
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) {
    for (const id of [jobs.long, jobs.queued, jobs.queued2].filter(Boolean)) {
      await fetch(web + '/api/jobs/' + id + '/cancel', { method: 'POST', headers: { Authorization: 'Bearer ' + token } }).catch(() => {});
    }
    server.kill('SIGTERM');
    await new Promise((r) => server.once('exit', r));
  }
  fs.rmSync(tmp, { recursive: true, force: true });
});

test("the rooms page shows the room's verdict with the value that decided it", async () => {
  const check = jobs.badJob.check;
  assert.equal(check.verdict, 'alert', JSON.stringify(check));
  const { context, page } = await loggedIn();
  const v = page.locator('section[data-room="lab-1"] .verdict');
  await v.waitFor();
  assert.equal(await v.getAttribute('data-verdict'), 'alert');
  const text = await v.textContent();
  assert.ok(text.includes(check.reason), text);
  assert.ok(text.includes('jobs/' + jobs.bad) && text.includes(check.baseline), text);
  // The deciding value: the alerted value with the largest |t|, its ratio and t as the API has them.
  const worst = check.values.filter((x) => x.verdict === 'alert').sort((a, b) => Math.abs(b.t) - Math.abs(a.t))[0];
  assert.ok(text.includes(worst.key + ': ×' + Number(worst.ratio.toPrecision(3))), text);
  await page.screenshot({ path: path.join(SHOTS, 'rooms-verdict.png') });
  await context.close();
});

test("the job page's baseline band has every checked value as the check has it", async () => {
  const check = jobs.badJob.check;
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs/' + jobs.bad);
  const section = page.locator('#check');
  await section.waitFor();
  assert.equal(await section.getAttribute('data-verdict'), 'alert');
  assert.equal(await section.locator('svg.band circle.t').count(), check.values.length);
  const rows = await section.locator('table.check-values tbody tr').allTextContents();
  assert.equal(rows.length, check.values.length);
  check.values.forEach((x, k) => {
    assert.ok(rows[k].startsWith(x.key) && rows[k].includes(x.t.toPrecision(4)) && rows[k].includes(x.ratio.toPrecision(4)) && rows[k].endsWith(x.verdict), rows[k]);
  });
  // A dot's place on the band is its t: left of centre below 0, right above, the order kept.
  const cx = await section.locator('svg.band circle.t').evaluateAll((cs) => cs.map((c) => Number(c.getAttribute('cx'))));
  const order = (xs) => xs.map((x, i) => i).sort((a, b) => xs[a] - xs[b]).join();
  assert.equal(order(cx), order(check.values.map((x) => Math.max(-1e9, x.t))));
  await page.screenshot({ path: path.join(SHOTS, 'job-check.png'), fullPage: true });
  await context.close();
});

test('the job page shows every PSD line, the dynamic map, change points and pair statistics of the result', async () => {
  const r = jobs.heavyResult;
  assert.equal(r.channels.length, 7);
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs/' + jobs.heavy);
  await page.waitForSelector('section.dynamic-panel');
  await page.screenshot({ path: path.join(SHOTS, 'job-dynamic.png') });
  await page.locator('section.channel[data-channel="M1.x"]').screenshot({ path: path.join(SHOTS, 'job-channel.png') });
  await page.screenshot({ path: path.join(SHOTS, 'job-dynamic-full.png'), fullPage: true });
  let lines = 0, changes = 0;
  for (const ch of r.channels) {
    const s = page.locator(`section.channel[data-channel="${ch.name}"]`);
    const peaks = ch.psd.peaks;
    lines += peaks.length;
    assert.equal(await s.locator('svg.psd g.peaks line').count(), peaks.length, ch.name);
    const rows = await s.locator('table.psd-lines tbody tr').allTextContents();
    assert.equal(rows.length, peaks.length, ch.name);
    peaks.forEach((pk, k) => assert.ok(rows[k].includes(pk.f_hz.toPrecision(4)) && rows[k].includes(pk.amplitude.toPrecision(4)), rows[k]));
    const d = ch.dynamic;
    changes += d.change_points.length;
    const est = d.change_test.estimator;
    const cells = d.windows.reduce((n, w) => n + (w.curves[est] || []).filter((p) => p.dev > 0).length, 0);
    assert.equal(await s.locator('svg.dynamic g.cells rect').count(), cells, ch.name);
    assert.equal(await s.locator('svg.dynamic g.change-points line').count(), d.change_points.length, ch.name);
    const cps = await s.locator('table.change-points tbody tr').allTextContents();
    assert.equal(cps.length, d.change_points.length, ch.name);
    d.change_points.forEach((c, k) => assert.ok(cps[k].includes(c.t_s.toPrecision(4)) && cps[k].includes(c.ratio.toPrecision(4)), cps[k]));
    // The map's numbers one click away: the table opens with a row a window.
    // The table is built on the details' toggle event, a task after the click: wait for it.
    await s.locator('section.dynamic-panel summary').click();
    if (d.windows.length > 0) await s.locator('table.dynamic-cells tbody tr').first().waitFor({ timeout: 10000 });
    assert.equal(await s.locator('table.dynamic-cells tbody tr').count(), d.windows.length, ch.name);
  }
  assert.ok(lines >= 6, `the 2.5 Hz sinusoid is a line in the position channels (${lines} lines)`);
  assert.ok(r.channels.find((c) => c.name === 'M1.x').dynamic.change_points.length >= 1, 'M1.x grew by half at 900 s');
  for (const [k, v] of Object.entries(r.pair).filter(([, x]) => typeof x === 'number')) {
    assert.equal(Number(await page.getAttribute(`#pair td[data-stat="${k}"]`, 'data-value')), v, k);
  }
  // The CSV download has the fit and PSD sections as `analyze --csv` lays them out.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#download-csv')]);
  const csv = fs.readFileSync(await download.path(), 'utf8');
  assert.match(csv, /\n# fit\nchannel,parameter,value,unit,ci95_lo,ci95_hi\n/);
  assert.equal(csv.split('\n').filter((l) => /,line,/.test(l)).length, lines);
  await context.close();
  console.log(`# ${lines} PSD lines and ${changes} change points checked`);
});

test('the study page lists the members, the anomalies and the coefficients as `compare --label` does', async () => {
  const want = JSON.parse(cli('compare', '--label', 'baseline=ref', '--by', 'cameras', '--json'));
  const { context, page } = await loggedIn();
  await page.goto(web + '/jobs?label=baseline%3Dref');
  await page.click('#study-link');
  await page.waitForURL(/\/studies\?label=baseline%3Dref/);
  await page.fill('#s-by', 'cameras');
  await page.click('#study-button');
  await page.waitForSelector('table.members');
  const members = await page.locator('table.members tbody tr').allTextContents();
  assert.equal(members.length, want.members.length);
  want.members.forEach((m, k) => assert.ok(members[k].includes(m.name) && members[k].includes(m.labels.cameras), members[k]));
  const anomalies = [...want.anomalies, ...(want.drops || []), ...(want.outliers || [])];
  assert.equal(await page.locator('table.anomalies tbody tr').count(), anomalies.length);
  for (const ch of want.channels) {
    const s = page.locator(`section.study-channel[data-channel="${ch.name}"]`);
    assert.equal(await s.locator('svg.family polyline.member').count(), ch.curves.length, ch.name);
    // Every fitted coefficient of every member is a dot, at the place its value gives.
    for (const key of ['h_m2', 'h_m1', 'h_0', 'h_1', 'h_2', 'drift']) {
      const values = ((ch.coefficients[key] || {}).value || []).filter((v) => v > 0);
      assert.equal(await s.locator('svg.coefficients-plot circle.coef-' + key).count(), values.length, ch.name + ' ' + key);
    }
    const h0 = ch.coefficients.h_0.value;
    assert.ok(h0.every((v) => v > 0), 'every member has a fitted h_0');
    const cy = await s.locator('svg.coefficients-plot circle.coef-h_0').evaluateAll((cs) => cs.map((c) => Number(c.getAttribute('cy'))));
    const order = (xs) => xs.map((x, i) => i).sort((a, b) => xs[a] - xs[b]).join();
    assert.equal(order(cy.map((y) => -y)), order(h0), ch.name + ': higher h_0, higher dot');
  }
  await page.screenshot({ path: path.join(SHOTS, 'study.png'), fullPage: true });
  await context.close();
});

test('on a tablet (768×1024) no page overflows horizontally', async () => {
  const { context, page } = await loggedIn({ viewport: { width: 768, height: 1024 } });
  for (const [name, p] of [['rooms', '/'], ['jobs', '/jobs'], ['job', '/jobs/' + jobs.heavy], ['job-check', '/jobs/' + jobs.bad],
    ['study', '/studies?label=baseline%3Dref&by=cameras'], ['upload', '/upload']]) {
    await page.goto(web + p);
    await page.waitForFunction(() => document.getElementById('status').textContent !== 'Loading…');
    if (name === 'job') await page.waitForSelector('section.dynamic-panel');
    if (name === 'study') await page.waitForSelector('table.members');
    assert.deepEqual(await overflowing(page), [], name);
    await page.screenshot({ path: path.join(SHOTS, 'tablet-' + name + '.png'), fullPage: name !== 'job' });
  }
  await context.close();
});

test('the keyboard reaches every control with a visible focus, and Enter on Cancel cancels', async () => {
  // One long job (about a minute) keeps the one worker busy, so the next two wait QUEUED.
  const long = ['--fit', 'sa-aco', '--estimator', 'oadev'];
  jobs.long = submit(jobs.longFile, ...long, '--label', 'kind=long');
  jobs.queued = submit(jobs.longFile, ...long, '--label', 'kind=queued');
  jobs.queued2 = submit(jobs.longFile, ...long, '--label', 'kind=queued2');
  const { context, page } = await loggedIn();
  // On a tablet the jobs table scrolls sideways, but each row's Cancel stays in view.
  await page.setViewportSize({ width: 768, height: 1024 });
  await page.goto(web + '/jobs');
  const rowCancel = page.locator(`tr[data-job="${jobs.queued2}"] button.cancel`);
  await rowCancel.waitFor();
  const box = await rowCancel.boundingBox();
  assert.ok(box.x >= 0 && box.x + box.width <= 768, `Cancel at x ${box.x}..${box.x + box.width} of 768`);
  await page.screenshot({ path: path.join(SHOTS, 'tablet-jobs-cancel.png') });
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.goto(web + '/jobs/' + jobs.queued);
  await page.waitForSelector('button.cancel');
  // Tab through the page: every link, button and input is reached, each with a focus outline.
  const controls = await page.locator('a[href], button, input, select, summary').count();
  const reached = new Set();
  let cancel = false;
  for (let k = 0; k < 60 && !cancel; k++) {
    await page.keyboard.press('Tab');
    const f = await page.evaluate(() => {
      const e = document.activeElement;
      const s = getComputedStyle(e);
      return { tag: e.tagName, key: e.outerHTML.slice(0, 80), outline: s.outlineStyle !== 'none' && parseFloat(s.outlineWidth) >= 2, cancel: e.matches('button.cancel') };
    });
    assert.ok(f.outline, 'no visible focus on ' + f.key);
    reached.add(f.key);
    cancel = f.cancel;
  }
  assert.ok(cancel, 'Tab never reached Cancel');
  assert.equal(reached.size, controls, [...reached].join('\n'));
  await page.screenshot({ path: path.join(SHOTS, 'keyboard-cancel.png') });
  page.once('dialog', (d) => d.accept());  // Cancel asks first (web_test checks the dismissal)
  await page.keyboard.press('Enter');
  await page.waitForSelector('dd[data-fact="state"] .state-cancelled', { timeout: 60000 });
  assert.equal((await api('/api/jobs/' + jobs.queued)).state, 'CANCELLED');
  // Cancel keeps the focus across the page's polls (each second).
  await page.goto(web + '/jobs/' + jobs.queued2);
  await page.waitForSelector('button.cancel');
  await page.focus('button.cancel');
  await new Promise((r) => setTimeout(r, 2500));
  assert.ok(await page.evaluate(() => document.activeElement.matches('button.cancel')), 'the poll took the focus away');
  await context.close();
});

test("times are shown in the browser's zone", async () => {
  const job = await api('/api/jobs/' + jobs.bad);
  for (const timezoneId of ['Asia/Kolkata', 'America/Los_Angeles']) {
    const { context, page } = await loggedIn({ timezoneId });
    await page.goto(web + '/jobs/' + jobs.bad);
    await page.waitForSelector('dd[data-fact="created"]');
    const shown = await page.textContent('dd[data-fact="created"]');
    // h:mm:ss of the creation in that zone (Node's ICU, independent of the page's code).
    const want = new Date(job.create_time).toLocaleTimeString('en-US', { timeZone: timezoneId, hour12: true }).split(/\s/)[0];
    assert.ok(shown.includes(want), `${timezoneId}: '${shown}' lacks '${want}'`);
    assert.match(shown, timezoneId === 'Asia/Kolkata' ? /GMT\+5:30/ : /P[SD]T|GMT-[78]/, timezoneId);
    await context.close();
  }
});

test('no page had a script error or a CSP violation', () => {
  assert.deepEqual(pageErrors, []);
});
