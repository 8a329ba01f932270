// Real-browser test of the phaseswarm viewer page.
//
//   node viewer.test.mjs VIEWER.html [--chromium PATH] [--artifacts DIR] [--expect-downsampled]
//
// Opens the page in headless Chromium (Debian's /usr/bin/chromium by default, driven by
// playwright-core; no browser is downloaded) with a fresh profile, and checks that:
//   1. the page logs no script error and requests nothing from the network;
//   2. the field canvas is not blank;
//   3. moving the timeline (a real mouse click on the slider) changes the picture;
//   4. clicking a robot shows its details (id, role, phase, speed, input, QP outcome);
//   5. clicking a plot seeks, Play advances the time, and the neighbour-link toggle redraws;
//   6. the down-sampling notice is shown exactly when the page was down-sampled
//      (--expect-downsampled: it must be).
// Exits 1 on the first failed check, after printing what failed.

import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const argv = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = argv.indexOf(name);
  if (i < 0) return dflt;
  const v = argv[i + 1];
  argv.splice(i, 2);
  return v;
};
const executablePath = opt('--chromium', process.env.CHROMIUM || '/usr/bin/chromium');
const artifacts = opt('--artifacts', null);
const flag = (name) => { const i = argv.indexOf(name); if (i >= 0) argv.splice(i, 1); return i >= 0; };
const expectDownsampled = flag('--expect-downsampled');
const page_file = argv[0];
if (!page_file || !fs.existsSync(page_file)) {
  console.error('usage: node viewer.test.mjs VIEWER.html [--chromium PATH] [--artifacts DIR] [--expect-downsampled]');
  console.error(page_file ? `no such file: ${page_file}` : 'no viewer page given');
  process.exit(2);
}
if (!fs.existsSync(executablePath)) {
  console.error(`Chromium not found at ${executablePath} (apt-get install chromium, or --chromium PATH)`);
  process.exit(2);
}
if (artifacts) fs.mkdirSync(artifacts, { recursive: true });

let checks = 0;
function ok(cond, what, detail = '') {
  checks++;
  if (!cond) {
    throw new Error(`FAILED: ${what}${detail ? ` — ${detail}` : ''}`);
  }
  console.log(`ok ${checks} - ${what}${detail ? ` (${detail})` : ''}`);
}

function decode(buf) {
  return PNG.sync.read(buf);
}
// Share of pixels that differ between two same-size screenshots (any channel by more than 24).
function difference(a, b) {
  const A = decode(a), B = decode(b);
  if (A.width !== B.width || A.height !== B.height) return 1;
  let diff = 0;
  for (let i = 0; i < A.data.length; i += 4) {
    if (Math.abs(A.data[i] - B.data[i]) > 24 || Math.abs(A.data[i + 1] - B.data[i + 1]) > 24 ||
      Math.abs(A.data[i + 2] - B.data[i + 2]) > 24) diff++;
  }
  return diff / (A.width * A.height);
}
// Distinct colours (quantized to 4 bits per channel) and the share of non-white pixels.
function content(buf) {
  const P = decode(buf);
  const colours = new Set();
  let ink = 0;
  for (let i = 0; i < P.data.length; i += 4) {
    const [r, g, b] = [P.data[i], P.data[i + 1], P.data[i + 2]];
    colours.add(((r >> 4) << 8) | ((g >> 4) << 4) | (b >> 4));
    if (r < 235 || g < 235 || b < 235) ink++;
  }
  return { colours: colours.size, ink: ink / (P.width * P.height) };
}

const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'phaseswarm-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath,
  headless: true,
  viewport: { width: 1400, height: 1000 },
  args: [
    '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
    '--disable-sync', '--no-first-run', '--disable-quic',
  ],
});
const errors = [];
const external = [];
let status = 0;
try {
  const page = context.pages()[0] || await context.newPage();
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  page.on('request', (r) => {
    const u = r.url();
    if (!u.startsWith('file:') && !u.startsWith('data:') && !u.startsWith('blob:')) external.push(u);
  });
  const url = pathToFileURL(path.resolve(page_file)).href;
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.phaseswarmViewer && window.phaseswarmViewer.ready, null, { timeout: 15000 })
    .catch(() => {});
  const ready = await page.evaluate(() => !!(window.phaseswarmViewer && window.phaseswarmViewer.ready));
  ok(ready, 'the viewer started', errors.join('; '));
  ok(await page.locator('#error').isHidden(), 'no error box shown');
  const info = await page.evaluate(() => ({
    frames: window.phaseswarmViewer.frames, robots: window.phaseswarmViewer.robots,
    duration: window.phaseswarmViewer.duration,
  }));
  ok(info.frames > 1 && info.robots > 0, 'the page holds the run', `${info.frames} frames, ${info.robots} robots, t ${info.duration[0]}..${info.duration[1]} s`);

  const notice = await page.locator('#notice').isVisible();
  const noticeText = notice ? await page.locator('#notice').innerText() : '';
  ok(notice === expectDownsampled, expectDownsampled ? 'the page says it was down-sampled' : 'no down-sampling notice',
    noticeText.slice(0, 90));

  const field = page.locator('#field');
  const shot1 = await field.screenshot();
  const c1 = content(shot1);
  ok(c1.colours >= 8 && c1.ink > 0.02, 'the field canvas is not blank', `${c1.colours} colours, ${(100 * c1.ink).toFixed(1)}% ink`);

  // Move the timeline with the mouse: a click at 60% of the slider's width.
  const slider = page.locator('#timeline');
  const box = await slider.boundingBox();
  await page.mouse.click(box.x + 0.6 * box.width, box.y + box.height / 2);
  await page.waitForTimeout(200);
  const t = await page.evaluate(() => window.phaseswarmViewer.time());
  const [ta, tb] = info.duration;
  ok(t > ta + 0.3 * (tb - ta) && t < ta + 0.9 * (tb - ta), 'clicking the timeline seeks', `t = ${t.toFixed(2)} s`);
  ok((await page.locator('#clock').textContent()).includes(t.toFixed(1)), 'the clock shows the new time');
  const shot2 = await field.screenshot();
  const d12 = difference(shot1, shot2);
  ok(d12 > 0.003, 'moving the timeline changes the picture', `${(100 * d12).toFixed(2)}% of pixels differ`);

  // Click a follower robot: its details appear.
  const pick = await page.evaluate(() => {
    const v = window.phaseswarmViewer;
    // A follower near the middle of the id list.
    for (const id of [5, 3, 1, 2, 4, 6]) { const p = v.robotClientPosition(id); if (p) return { id, ...p }; }
    return null;
  });
  ok(pick !== null, 'a robot to click', pick && `robot ${pick.id} at (${pick.x.toFixed(0)}, ${pick.y.toFixed(0)})`);
  await page.mouse.click(pick.x, pick.y);
  await page.waitForTimeout(100);
  const title = await page.locator('#details-title').textContent().catch(() => '');
  ok(title.includes(`Robot ${pick.id}`), 'clicking a robot shows its details', title.trim());
  const details = await page.locator('#details').innerText();
  for (const word of ['follower', 'phase', 'speed', 'input', 'QP']) {
    ok(details.includes(word), `the details show the ${word}`);
  }
  ok(/QP\s+(solved|relaxed|none)/.test(details), 'the details show the QP outcome');
  if (artifacts) fs.writeFileSync(path.join(artifacts, 'selected.png'), await page.screenshot({ fullPage: true }));

  // Clicking the centre-distance plot near its left end seeks there.
  const plot = page.locator('#plot-center');
  const pb = await plot.boundingBox();
  await page.mouse.click(pb.x + 0.2 * pb.width, pb.y + pb.height / 2);
  await page.waitForTimeout(100);
  const t2 = await page.evaluate(() => window.phaseswarmViewer.time());
  ok(t2 < t && t2 > ta, 'clicking a plot seeks', `t = ${t2.toFixed(2)} s`);

  // Play for a moment, then pause.
  await page.locator('#play').click();
  await page.waitForTimeout(700);
  await page.locator('#play').click();
  const t3 = await page.evaluate(() => window.phaseswarmViewer.time());
  ok(t3 > t2, 'Play advances the time', `${t2.toFixed(2)} → ${t3.toFixed(2)} s`);
  ok(!(await page.evaluate(() => window.phaseswarmViewer.playing())), 'Pause stops it');

  // The neighbour-link toggle redraws the field.
  const before = await field.screenshot();
  await page.locator('#show-links').check();
  await page.waitForTimeout(100);
  const after = await field.screenshot();
  ok(difference(before, after) > 0.0005, 'the neighbour-link toggle changes the picture');
  if (artifacts) {
    fs.writeFileSync(path.join(artifacts, 'field-start.png'), shot1);
    fs.writeFileSync(path.join(artifacts, 'field-seek.png'), shot2);
    fs.writeFileSync(path.join(artifacts, 'page.png'), await page.screenshot({ fullPage: true }));
  }

  ok(errors.length === 0, 'no script errors were logged', errors.join('; '));
  ok(external.length === 0, 'nothing was requested from the network', external.join(', '));
  console.log(`all ${checks} checks passed`);
} catch (e) {
  console.error(e.message || e);
  if (errors.length) console.error('script errors:\n  ' + errors.join('\n  '));
  status = 1;
} finally {
  await context.close();
  fs.rmSync(profile, { recursive: true, force: true });
}
process.exit(status);
