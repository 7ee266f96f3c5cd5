// The page of `pivotal ... --serve` in headless Chromium (puppeteer-core),
// against a simulated OpenIGTLink tracker (serve_session_server): a live
// calibration, then landmarks and a sweep digitized with its tool file. For
// each phase: the page loads with no request leaving 127.0.0.1, shows the
// phase, ends with the numbers that pivotal wrote into its files, and logs no
// console error. Screenshots go to ARTIFACT_DIR.
// Last, the guidance panel and its 3D marks, from serve_guidance_page.
// Usage: node serve_page.test.js PIVOTAL SERVE_SESSION_SERVER ARTIFACT_DIR CHROMIUM SERVE_GUIDANCE_PAGE
'use strict';
const { spawn } = require('child_process');
const fs = require('fs');
const os = require('os');
const path = require('path');
const http = require('http');
const puppeteer = require('puppeteer-core');

const [pivotal, sessionServer, artifacts, chromium, guidancePage] =
  process.argv.slice(2).map((a, i) => (i === 3 ? a : path.resolve(a)));
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'pivotal-serve-'));
const failures = [];
let checks = 0;
function check(ok, what) {
  ++checks;
  if (!ok) failures.push(what);
  console.log((ok ? 'ok   ' : 'FAIL ') + what);
}
const near = (a, b, tol) => typeof a === 'number' && typeof b === 'number' && Math.abs(a - b) <= tol;

// Resolves with the first match of `re` in the stream's lines (rejects after `ms`).
function waitFor(stream, re, ms, log) {
  return new Promise((resolve, reject) => {
    let text = '';
    const timer = setTimeout(() => reject(new Error('timed out waiting for ' + re + ' in:\n' + text)), ms);
    stream.on('data', (d) => {
      text += d.toString();
      if (log) log.push(d.toString());
      const m = text.match(re);
      if (m) {
        clearTimeout(timer);
        resolve(m);
      }
    });
  });
}
const exited = (child) => new Promise((resolve) => {
  if (child.exitCode !== null) resolve(child.exitCode);
  else child.on('exit', (code) => resolve(code));
});
function status(url) {
  return new Promise((resolve) => {
    http.get(url, (res) => { res.resume(); resolve(res.statusCode); }).on('error', () => resolve(-1));
  });
}
// A wavy surface under the sweep's stroke (x 1000..1900 mm, y 50, z -20), 2 mm
// grid, so that the stroke's points are 0 to 3 mm off it.
function writeSurface(file) {
  const lines = [];
  const nx = 471, ny = 11;
  for (let j = 0; j < ny; ++j)
    for (let i = 0; i < nx; ++i) {
      const x = 980 + 2 * i, y = 40 + 2 * j;
      lines.push(`v ${x} ${y} ${(-20 - 1.5 + 1.5 * Math.cos((x - 1000) / 120)).toFixed(3)}`);
    }
  for (let j = 0; j + 1 < ny; ++j)
    for (let i = 0; i + 1 < nx; ++i) {
      const a = 1 + j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      lines.push(`f ${a} ${b} ${d}`, `f ${a} ${d} ${c}`);
    }
  fs.writeFileSync(file, lines.join('\n') + '\n');
}
const numbers = (text) => text.split(',').map((s) => Number(s.trim()));

async function phase(browser, name, args, verify) {
  console.log('== ' + name);
  // The tracker streams for about 5 s once pivotal connects; the page opens meanwhile.
  const tracker = spawn(sessionServer, [name], { stdio: ['ignore', 'pipe', 'inherit'] });
  const port = (await waitFor(tracker.stdout, /port (\d+)/, 10000))[1];
  const log = [];
  const run = spawn(pivotal, args(`igtl://127.0.0.1:${port}`), { cwd: work, stdio: ['ignore', 'inherit', 'pipe'] });
  let url = (await waitFor(run.stderr, /page at (http:\/\/\S+)/, 20000, log))[1];
  url = url.replace('//0.0.0.0:', '//127.0.0.1:');
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  const errors = [], offsite = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('requestfailed', (r) => { if (!offsite.includes(r.url())) errors.push('failed: ' + r.url()); });
  await page.setRequestInterception(true);
  page.on('request', (r) => {
    if (new URL(r.url()).hostname !== '127.0.0.1') {
      offsite.push(r.url());
      r.abort();
    } else r.continue();
  });
  await page.goto(url, { waitUntil: 'load' });
  try {
    await page.waitForFunction((p) => document.body.dataset.phase === p && Number(document.body.dataset.frames) > 20,
      { timeout: 30000 }, name);
  } catch (e) {
    await page.screenshot({ path: path.join(artifacts, `${name}-failed.png`) });
    throw new Error(`${name}: the phase never showed (console: ${JSON.stringify(errors)}, pivotal: ${log.join('')})`);
  }
  check(true, `${name}: the page shows the phase while capturing`);
  await page.screenshot({ path: path.join(artifacts, `${name}-live.png`) });
  await page.waitForFunction(() => document.body.dataset.finished === 'true', { timeout: 60000 });
  const code = await exited(run);
  await new Promise((r) => setTimeout(r, 300)); // the last frame drawn
  await page.screenshot({ path: path.join(artifacts, `${name}.png`) });
  check(code === 0, `${name}: pivotal exits 0 (got ${code})`);
  const text = (sel) => page.$eval(sel, (e) => e.textContent);
  await verify(page, text, url);
  check(errors.length === 0, `${name}: no console errors ${errors.length ? JSON.stringify(errors) : ''}`);
  check(offsite.length === 0, `${name}: no request leaves 127.0.0.1 ${offsite.join(' ')}`);
  check(await page.$('#view canvas') !== null, `${name}: the 3D view is drawn (WebGL)`);
  await page.close();
  tracker.kill();
  await exited(tracker);
  if (code !== 0) console.log(log.join(''));
}

// Every field of `guidance` on the page (serve_guidance_page serves a sweep
// over a two-patch mesh with all of them).
async function guidance(browser) {
  console.log('== guidance');
  const server = spawn(guidancePage, ['4'], { stdio: ['ignore', 'inherit', 'pipe'] });
  const url = (await waitFor(server.stderr, /page at (http:\/\/\S+)/, 20000))[1];
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => document.body.dataset.mesh === 'loaded' && Number(document.body.dataset.frames) > 100,
    { timeout: 30000 });
  await new Promise((r) => setTimeout(r, 300));
  await page.screenshot({ path: path.join(artifacts, 'guidance.png') });
  const text = (sel) => page.$eval(sel, (e) => e.textContent);
  check((await text('#next-landmark')).includes('touch ASIS-R') &&
    await page.$eval('#next-landmark', (e) => e.offsetParent !== null), 'guidance: the next landmark to touch, shown');
  const tre = await text('#tre');
  check(tre.includes('predicted TRE at centroid: 1.23 mm'), 'guidance: the predicted TRE');
  check(tre.includes('4 landmarks, FRE 0.80 mm') && tre.includes('leave out B: 0.70 mm'), 'guidance: the landmark fit');
  check((await text('#weak')).includes('translation along z'), 'guidance: the weak directions');
  check((await text('#stop')) === 'goal: 1.00 mm', 'guidance: the stop goal');
  check((await text('#tilt')) === 'tilt towards +x', 'guidance: the tilt advice');
  check((await text('#messages')).includes('touch 4 again'), 'guidance: the messages');
  check(!(await page.$eval('#guidance-panel', (e) => e.classList.contains('hidden'))), 'guidance: the panel is shown');
  await page.waitForFunction(() => document.body.dataset.finished === 'true', { timeout: 30000 });
  check(errors.length === 0, `guidance: no console errors ${errors.length ? JSON.stringify(errors) : ''}`);
  check(await exited(server) === 0, 'guidance: the server finishes');
  await page.close();
}

(async () => {
  const browser = await puppeteer.launch({
    executablePath: chromium,
    headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  try {
    await phase(browser, 'calibration', (igtl) => ['calibrate', igtl, '--tool', 'Stylus', '--serve', '0',
      '--connect-timeout', '20', '--idle-timeout', '1', '--target-samples', '100000', '-o', 'tool.json', '--quiet'],
    async (page, text) => {
      const tool = JSON.parse(fs.readFileSync(path.join(work, 'tool.json')));
      const tip = numbers(await text('#calib-tip'));
      check(tip.every((v, i) => near(v, tool.tip_offset_mm[i], 0.0011)),
        `calibration: tip offset on the page ${tip} = tool.json ${tool.tip_offset_mm.map((v) => v.toFixed(3))}`);
      const rms = Number(await text('#calib-rms'));
      check(near(rms, tool.rms_error_mm, 0.0011), `calibration: RMS ${rms} = tool.json ${tool.rms_error_mm.toFixed(3)}`);
      const samples = Number(await text('#calib-samples'));
      check(samples === tool.samples_total, `calibration: samples ${samples} = tool.json ${tool.samples_total}`);
      const cov = await page.$$eval('#coverage .cov', (es) => es.map((e) => Number(e.textContent)));
      check(cov.length === 3 && cov.every((v, i) => near(v, tool.coverage_deg[i], 0.11)),
        `calibration: coverage ${cov} = tool.json ${tool.coverage_deg.map((v) => v.toFixed(1))}`);
      const least = Math.min(...tool.coverage_deg).toFixed(0);
      check((await text('#messages')).includes(`coverage met in every direction (least ${least} deg of 60)`),
        `calibration: the guide says the coverage is met (least ${least} deg)`);
    });
    // The model's landmarks: the session's divots moved by (-1000, -50, 30) mm,
    // so the guide's provisional registration is that translation.
    fs.writeFileSync(path.join(work, 'model.csv'),
      'label,x,y,z\nA,-10,-10,0\nB,40,-5,5\nC,10,40,2\n');
    await phase(browser, 'landmarks', (igtl) => ['digitize', igtl, '--tool', 'Stylus', '--tool-file', 'tool.json',
      '--mode', 'landmarks', '--frame-ranges', '0:59,90:149,180:239', '--labels', 'A,B,C', '--serve', '0',
      '--model-landmarks', 'model.csv', '--guidance', 'guidance.json',
      '--connect-timeout', '20', '--idle-timeout', '1', '-o', 'landmarks.json', '--quiet'],
    async (page, text) => {
      const g = JSON.parse(fs.readFileSync(path.join(work, 'guidance.json')));
      check((await text('#messages')).includes('every landmark is captured'),
        'landmarks: the guide says every landmark is captured');
      const fit = `3 landmarks, FRE ${g.landmark_fit.fre_mm.toFixed(2)} mm`;
      check((await text('#tre')).includes(fit), `landmarks: the provisional fit on the page = guidance.json (${fit})`);
      const file = JSON.parse(fs.readFileSync(path.join(work, 'landmarks.json'))).landmarks;
      const rows = await page.$$eval('#landmarks tbody tr', (trs) => trs.map((tr) =>
        Array.from(tr.children).map((td) => td.textContent)));
      check(rows.length === 3 && file.length === 3, `landmarks: 3 rows on the page (${rows.length}), 3 in the file (${file.length})`);
      for (let i = 0; i < Math.min(rows.length, file.length); ++i) {
        const p = rows[i].slice(1, 4).map(Number);
        check(rows[i][0] === file[i].label && p.every((v, k) => near(v, file[i].position_mm[k], 0.006)),
          `landmarks: ${rows[i].slice(0, 4).join(' ')} = landmarks.json ${file[i].label} ` +
          file[i].position_mm.map((v) => v.toFixed(2)).join(' '));
      }
    });
    // Beyond loopback (0.0.0.0 here, reached through 127.0.0.1): the printed
    // address carries the token, and the page without it is refused.
    writeSurface(path.join(work, 'surface.obj'));
    await phase(browser, 'sweep', (igtl) => ['digitize', igtl, '--tool', 'Stylus', '--tool-file', 'tool.json',
      '--mode', 'sweep', '--serve', '0.0.0.0:0', '--mesh', 'surface.obj', '--connect-timeout', '20', '--idle-timeout', '1',
      '-o', 'sweep.ply', '--report', 'sweep-report.json', '--quiet'],
    async (page, text, url) => {
      check(/\?token=[0-9a-f]{32}$/.test(url), `sweep: the address beyond loopback carries a token (${url})`);
      const report = JSON.parse(fs.readFileSync(path.join(work, 'sweep-report.json')));
      const count = Number(await text('#sweep-count'));
      check(count === report.points && count > 0, `sweep: points on the page ${count} = sweep-report.json ${report.points}`);
      check(await page.evaluate(() => document.body.dataset.mesh) === 'loaded', 'sweep: the mesh (--mesh) is loaded');
    });
    // Without the token: refused (the server is gone by now, so ask a fresh one).
    const tracker = spawn(sessionServer, ['sweep'], { stdio: ['ignore', 'pipe', 'inherit'] });
    const port = (await waitFor(tracker.stdout, /port (\d+)/, 10000))[1];
    const run = spawn(pivotal, ['digitize', `igtl://127.0.0.1:${port}`, '--tool', 'Stylus', '--tool-file', 'tool.json',
      '--mode', 'sweep', '--serve', '0.0.0.0:0', '--connect-timeout', '20', '--idle-timeout', '1', '-o', 'again.ply',
      '--quiet'], { cwd: work, stdio: ['ignore', 'inherit', 'pipe'] });
    const url = (await waitFor(run.stderr, /page at (http:\/\/\S+)/, 20000))[1].replace('//0.0.0.0:', '//127.0.0.1:');
    const bare = url.replace(/\?token=.*$/, '');
    check(await status(bare) === 403, 'sweep: the page without its token is refused (403)');
    check(await status(url) === 200, 'sweep: the page with its token is served (200)');
    check(await status(bare + 'three.min.js?token=' + url.split('token=')[1]) === 200, 'sweep: three.js is served');
    check(await status(bare + '..%2F..%2Fetc%2Fpasswd?token=' + url.split('token=')[1]) === 404, 'sweep: no path outside the assets');
    await exited(run);
    tracker.kill();
    await guidance(browser);
  } catch (e) {
    check(false, 'ran to the end: ' + (e && e.stack ? e.stack : e));
  } finally {
    await browser.close();
    fs.rmSync(work, { recursive: true, force: true });
  }
  console.log(`${checks - failures.length} passed, ${failures.length} failed`);
  process.exit(failures.length === 0 ? 0 : 1);
})();
