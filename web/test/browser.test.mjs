// Headless Chromium test of the page in web/dist (built by
// scripts/build-web.sh), driven by playwright-core with Debian's chromium:
// serves web/dist on 127.0.0.1, opens the page, checks that there are no
// console errors, that simulated time advances and the CM moves forward,
// that moving the cn slider changes the speed, and saves a screenshot.
//
//   node --test web/test/browser.test.mjs
//
// CHROMIUM=/path/to/chromium to use another browser; output (screenshot)
// in target/web-test/ (WEB_TEST_OUT to change).

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, mkdtempSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { startServer } from './serve.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const dist = join(root, 'web', 'dist');
const out = resolve(process.env.WEB_TEST_OUT || join(root, 'target', 'web-test'));
mkdirSync(out, { recursive: true });

const ARGS = [
  '--headless',
  '--no-sandbox',
  '--disable-gpu',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];

let server;
let context;
let page;
let profile;
const consoleErrors = [];

before(async () => {
  assert.ok(existsSync(join(dist, 'index.html')), 'web/dist is missing: run scripts/build-web.sh');
  server = await startServer(dist);
  profile = mkdtempSync(join(tmpdir(), 'snake-web-test-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ARGS,
    headless: true,
    viewport: { width: 1440, height: 1000 },
  });
  page = context.pages()[0] || (await context.newPage());
  page.on('console', (msg) => {
    if (msg.type() === 'error' || msg.type() === 'warning') consoleErrors.push(`console.${msg.type()}: ${msg.text()}`);
  });
  page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => consoleErrors.push(`request failed: ${r.url()}`));
  await page.goto(server.url);
  await page.waitForFunction(() => window.snakeApp && window.snakeApp.ready, null, { timeout: 20000 });
});

after(async () => {
  if (context) await context.close();
  if (server) await server.close();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

const simTime = () => page.evaluate(() => window.snakeApp.sim.time());
const waitSimTime = (t, timeout = 30000) =>
  page.waitForFunction((t) => window.snakeApp.sim.time() >= t, t, { timeout, polling: 50 });
/** Moves a range input the way a user does: new value, then an input event. */
const slide = (selector, value) =>
  page.$eval(
    selector,
    (el, value) => {
      el.value = String(value);
      el.dispatchEvent(new Event('input', { bubbles: true }));
    },
    value,
  );
const meanVelocity = () => page.evaluate(() => window.snakeApp.meanForwardVelocity());

test('the page loads, simulated time advances and the CM moves forward', async (t) => {
  const t1 = await simTime();
  await page.waitForTimeout(1500);
  const t2 = await simTime();
  assert.ok(t2 > t1 + 0.8, `time went from ${t1} to ${t2} s in 1.5 s at ×1`);
  await waitSimTime(4);
  const state = await page.evaluate(() => ({
    px: window.snakeApp.snake.px,
    py: window.snakeApp.snake.py,
    time: document.getElementById('ro-time').textContent,
    dist: document.getElementById('ro-dist').textContent,
    steps: document.getElementById('ro-steps').textContent,
    cost: window.snakeApp.cost,
  }));
  t.diagnostic(`after ${state.time}: CM (${state.px.toFixed(4)}, ${state.py.toFixed(4)}) m; readouts: ${state.dist}, ${state.steps}`);
  t.diagnostic(`simulation cost per frame: ${state.cost.ema.toFixed(3)} ms average, ${state.cost.max.toFixed(3)} ms max (last 120 frames), ${state.cost.stepsEma.toFixed(2)} steps/frame; drawing ${state.cost.drawEma.toFixed(2)} ms/frame`);
  assert.ok(state.px > 0.05, `CM x = ${state.px} m after ${state.time}`);
  assert.ok(Math.abs(state.py) < state.px, 'mostly along x');
  assert.match(state.time, /^\d+\.\d\d s$/);
  assert.match(state.steps, /^\d+/);
  assert.ok(state.cost.ema < 16, 'the simulation fits in a frame');
});

test('moving the cn slider changes the speed', async (t) => {
  // Faster time so that the test does not wait long.
  await slide('#speed', Math.log10(5));
  const period = await page.evaluate(() => window.snakeApp.sim.period());
  let t0 = await simTime();
  await waitSimTime(t0 + 2 * period);
  const v3 = await meanVelocity();

  await slide('#cn', 12);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('friction.cn')), 12, 'the slider set cn');
  assert.equal(await page.inputValue('.ctl[data-key="friction.cn"] input[type="number"]'), '12');
  t0 = await simTime();
  await waitSimTime(t0 + 4 * period);
  const v12 = await meanVelocity();

  await slide('#cn', 0.5); // = ct: isotropic friction, no net propulsion
  t0 = await simTime();
  await waitSimTime(t0 + 7 * period);
  const v05 = await meanVelocity();
  const shown = await page.textContent('#ro-mean');
  t.diagnostic(`mean forward velocity over the last period: cn = 3: ${(v3 * 100).toFixed(3)} cm/s, cn = 12: ${(v12 * 100).toFixed(3)} cm/s, cn = 0.5 (= ct): ${(v05 * 100).toFixed(3)} cm/s (shown: ${shown})`);
  assert.ok(v3 > 0.02, `cn = 3: ${v3} m/s`);
  assert.ok(v12 > 1.15 * v3, `cn = 12 (${v12}) should be faster than cn = 3 (${v3})`);
  assert.ok(Math.abs(v05) < 0.25 * v3, `cn = ct = 0.5 (${v05}) should be much slower than cn = 3 (${v3})`);
  assert.match(shown, /cm\/s/);

  // Back to the paper's value for the screenshot.
  await slide('#cn', 3);
  await slide('#speed', 0);
});

test('the gait form and γ apply live: joint form with γ = 10° turns the snake', async (t) => {
  await slide('#speed', Math.log10(5));
  await page.selectOption('#form', 'joints');
  await slide('#gamma', 10);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('gait.applied_to')), 'joints');
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('gait.offset_deg')), 10);
  const h0 = await page.evaluate(() => window.snakeApp.sim.heading());
  await waitSimTime((await simTime()) + 6);
  const h1 = await page.evaluate(() => window.snakeApp.sim.heading());
  t.diagnostic(`heading ${h0.toFixed(3)} → ${h1.toFixed(3)} rad over 6 s`);
  assert.ok(Math.abs(h1 - h0) > 0.3, `heading changed by ${h1 - h0} rad only`);
  await page.selectOption('#form', 'links');
  await slide('#gamma', 0);
  await slide('#speed', 0);
});

test('an invalid value shows the reason and changes nothing', async () => {
  const field = '.ctl[data-key="friction.cn"] input[type="number"]';
  await page.fill(field, '-1');
  await page.press(field, 'Enter');
  const error = await page.textContent('#error');
  assert.match(error, /friction\.cn = -1: must be a finite number ≥ 0/);
  assert.equal(await page.isVisible('#error'), true);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('friction.cn')), 3);
  await page.fill(field, '3');
  await page.press(field, 'Enter');
  assert.equal(await page.isVisible('#error'), false);
});

test('changing n restarts with the new robot; pause and play', async () => {
  await slide('#links', 8);
  const s = await page.evaluate(() => ({ n: window.snakeApp.sim.links(), t: window.snakeApp.sim.time() }));
  assert.equal(s.n, 8);
  assert.ok(s.t < 1.0, `restarted (t = ${s.t})`);
  await page.click('#play');
  const a = await simTime();
  await page.waitForTimeout(400);
  assert.equal(await simTime(), a, 'paused');
  assert.equal(await page.textContent('#status'), 'paused');
  await page.click('#play');
  await page.waitForTimeout(400);
  assert.ok((await simTime()) > a, 'playing again');
  await slide('#links', 5);
  await page.click('#reset');
  assert.ok((await simTime()) < 0.5);
});

test('screenshot, and no console errors', async (t) => {
  await slide('#speed', Math.log10(2));
  await waitSimTime(12, 40000);
  await slide('#speed', 0);
  await page.waitForTimeout(800);
  const path = join(out, 'page.png');
  await page.screenshot({ path, fullPage: true });
  t.diagnostic(`screenshot: ${path}`);

  // A second one of a longer snake turning (joint form, γ ≠ 0).
  await slide('#links', 10);
  await page.selectOption('#form', 'joints');
  await slide('#gamma', 8);
  await slide('#speed', Math.log10(8));
  await waitSimTime(30, 40000);
  await slide('#speed', 0);
  await page.waitForTimeout(500);
  const turning = join(out, 'page-turning.png');
  await page.screenshot({ path: turning, fullPage: true });
  t.diagnostic(`screenshot: ${turning}`);
  assert.deepEqual(consoleErrors, []);
});
