// Headless Chromium checks of the page whose solver runs in a Web Worker
// (web/src/worker.js, web/src/remote.js): at 1,000 links with the stiff
// method a click on Pause is handled within 100 ms and the page says the
// worker is finishing its step, then the time stops; a field typed while
// the worker is in a long step is in force at once; the worker runs the
// scenario the controls show (the largest step, the step controller, the
// dynamics, g); walls placed by dragging (mouse and one finger) with a
// preview, refused through the body; the page served as plain static files
// (python3 -m http.server) runs with no console errors.
//
//   node --test web/test/worker.test.mjs      (after scripts/build-web.sh)
//
// Screenshots in target/web-test/: worker-wall-drag.png (1440×900),
// worker-wall-drag-phone.png (390×844).

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { join } from 'node:path';
import { dist, out, pageHarness, screenOf, type } from './harness.mjs';

const { open, errors } = pageHarness('worker');

/** Records, in the page, the time from the pointer going up on `#play` to
 * its click handler having run (the Event Timing API's input delay). */
const watchPlayClick = (page) =>
  page.evaluate(() => {
    window.clickLatency = null;
    const play = document.getElementById('play');
    let up = null;
    play.addEventListener('pointerup', (e) => (up = e.timeStamp), { once: true });
    play.addEventListener('click', () => (window.clickLatency = performance.now() - up), { once: true });
  });

test('stiff method at 1,000 links: Pause is handled within 100 ms, the worker finishes its step, then time stops', async (t) => {
  const page = await open(1440, 900);
  await page.selectOption('#method', 'stiff');
  await type(page, '#links-n', 1000);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.links()), 1000);
  // Let the worker get into its steps (the first ones are the slowest).
  await page.waitForFunction(() => window.snakeApp.sim.stats().acceptedSteps >= 2, null, { timeout: 120000, polling: 100 });
  for (let round = 0; round < 2; round++) {
    await watchPlayClick(page);
    await page.click('#play');
    await page.waitForFunction(() => window.clickLatency !== null, null, { timeout: 30000 });
    const latency = await page.evaluate(() => window.clickLatency);
    const now = await page.evaluate(() => ({
      playing: window.snakeApp.playing,
      readout: document.getElementById('rs-time').textContent,
      button: document.getElementById('play').textContent,
      msPerStep: window.snakeApp.msPerStep,
    }));
    t.diagnostic(`Pause ${round + 1}: handled ${latency.toFixed(1)} ms after the pointer went up; one solver step ${now.msPerStep.toFixed(0)} ms in the worker; readout "${now.readout}"`);
    assert.ok(latency < 100, `Pause handled ${latency.toFixed(1)} ms after the pointer went up`);
    assert.equal(now.playing, false);
    assert.equal(now.button, 'Play', 'the button changed at once');
    assert.match(now.readout, /^paused/);
    // The worker was (almost surely) in a step of several hundred ms: the
    // page says so while it finishes, and then the time stands still.
    await page.waitForFunction(() => window.snakeApp.sim.busyFor() === 0, null, { timeout: 60000, polling: 50 });
    await page.waitForTimeout(100);
    const t1 = await page.evaluate(() => window.snakeApp.sim.time());
    await page.waitForTimeout(1500);
    assert.equal(await page.evaluate(() => window.snakeApp.sim.time()), t1, 'paused: the time stands still');
    assert.equal(await page.textContent('#rs-time'), 'paused');
    await page.click('#play'); // and on again
    await page.waitForFunction((t1) => window.snakeApp.sim.time() > t1, t1, { timeout: 60000, polling: 100 });
  }
  // While the worker is in a step, a typed value is in force at once.
  const w0 = await page.evaluate(() => performance.now());
  await type(page, '#alpha-n', 40);
  const handled = await page.evaluate(([w0]) => ({ alpha: window.snakeApp.sim.get('gait.amplitude_deg'), ms: performance.now() - w0, busy: window.snakeApp.sim.busyFor() }), [w0]);
  t.diagnostic(`α typed while the worker was busy for ${handled.busy.toFixed(0)} ms: in force after ${handled.ms.toFixed(0)} ms (Playwright's fill and Enter included)`);
  assert.equal(handled.alpha, 40);
  await page.click('#defaults');
});

test('the worker runs what the controls show: largest step, step controller, dynamics, g', async (t) => {
  const page = await open(1440, 900);
  await page.click('#tab-robot').catch(() => {});
  // The largest step: off (none), then 2 ms: the worker's steps obey it.
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('solver.max_step')), undefined);
  assert.equal(await page.$eval('#maxstep-on', (el) => el.checked), false);
  await type(page, '#maxstep-n', 0.002);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('solver.max_step')), 0.002);
  assert.equal(await page.$eval('#maxstep-on', (el) => el.checked), true, 'a typed value ticks the box');
  const s0 = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), n: window.snakeApp.sim.stats().acceptedSteps }));
  await page.waitForFunction((t0) => window.snakeApp.sim.time() > t0 + 1, s0.t, { timeout: 30000, polling: 50 });
  const s1 = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), n: window.snakeApp.sim.stats().acceptedSteps }));
  const mean = (s1.t - s0.t) / (s1.n - s0.n);
  t.diagnostic(`largest step 2 ms: ${s1.n - s0.n} steps over ${(s1.t - s0.t).toFixed(3)} s, ${(mean * 1e3).toFixed(3)} ms a step`);
  assert.ok(mean <= 0.002 + 1e-12, `mean step ${mean} s`);
  // Just outside the range: refused in words, still 2 ms.
  await type(page, '#maxstep-n', 20);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('solver.max_step')), 0.002);
  assert.match(await page.textContent('#msg-maxstep-n'), /^largest step must be a number from 0\.0001 to 10 s: .*Still 0\.002 s\.$/);
  // Untick: no limit again, and the worker's steps grow past it.
  await page.click('#maxstep-on');
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('solver.max_step')), undefined);
  assert.equal(await page.$eval('#maxstep-n', (el) => el.value), '');
  const u0 = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), n: window.snakeApp.sim.stats().acceptedSteps }));
  await page.waitForFunction((t0) => window.snakeApp.sim.time() > t0 + 1, u0.t, { timeout: 30000, polling: 50 });
  const u1 = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), n: window.snakeApp.sim.stats().acceptedSteps }));
  assert.ok((u1.t - u0.t) / (u1.n - u0.n) > 0.004, 'without the limit the steps are longer than 4 ms');
  // The step controller, the dynamics and g: in force, in the scenario.
  for (const [sel, key, value] of [
    ['#stepctl', 'solver.step_controller', 'integral'],
    ['#dynamics', 'solver.dynamics', 'reduced'],
    ['#dynamics', 'solver.dynamics', 'banded'],
  ]) {
    await page.selectOption(sel, value);
    assert.equal(await page.evaluate((k) => window.snakeApp.sim.get(k), key), value, `${key} = ${value}`);
    assert.equal(await page.$eval(sel, (el) => el.value), value);
  }
  await type(page, '#gravity-n', 3.71);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.get('friction.gravity')), 3.71);
  const toml = await page.evaluate(() => window.snakeApp.sim.scenarioToml());
  assert.match(toml, /step_controller = "integral"/);
  assert.match(toml, /dynamics = "banded"/);
  assert.match(toml, /gravity = 3\.71/);
  await type(page, '#gravity-n', 0);
  assert.match(await page.textContent('#msg-gravity-n'), /g must be a number from 0\.1 to 100 m\/s²/);
  // The simulation still runs (the worker took every change).
  const a = await page.evaluate(() => window.snakeApp.sim.time());
  await page.waitForFunction((a) => window.snakeApp.sim.time() > a + 0.3, a, { timeout: 30000, polling: 50 });
  assert.equal(await page.evaluate(() => window.snakeApp.failed), null);
});

test('walls by dragging: press at the point, drag to the free side, a preview meanwhile; none through the body', async (t) => {
  const page = await open(1440, 900);
  await page.click('#play'); // paused: the snake stays where it is
  await page.click('#wall-tool');
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  await page.waitForTimeout(1500); // the camera settles
  const a = await screenOf(page, 0, 0.5);
  const b = await screenOf(page, 0.1, 0.2);
  await page.mouse.move(a.X, a.Y);
  await page.mouse.down();
  await page.mouse.move((a.X + b.X) / 2, (a.Y + b.Y) / 2, { steps: 4 });
  await page.mouse.move(b.X, b.Y, { steps: 4 });
  const preview = await page.evaluate(() => window.snakeApp.wallPreview);
  assert.ok(preview && preview.ok, `a preview while dragging: ${JSON.stringify(preview)}`);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 0, 'nothing placed before the release');
  await page.waitForTimeout(100);
  await page.screenshot({ path: join(out, 'worker-wall-drag.png') });
  await page.mouse.up();
  const w = await page.evaluate(() => Array.from(window.snakeApp.sim.walls()));
  const px = await page.evaluate(() => window.snakeApp.view.s);
  assert.equal(w.length, 4, `one wall: ${w}`);
  assert.ok(Math.abs(w[1] - 0.5) * px < 2 && Math.abs(w[0]) * px < 2, `its point where pressed: ${w}`);
  const len = Math.hypot(0.1, -0.3);
  assert.ok(Math.abs(w[2] - 0.1 / len) < 0.02 && Math.abs(w[3] + 0.3 / len) < 0.02, `normal towards the release: ${w}`);
  assert.equal(await page.evaluate(() => window.snakeApp.wallPreview), null, 'the preview goes with the release');
  assert.equal(await page.evaluate(() => window.snakeApp.camera.follow), true, 'a wall drag does not pan');
  // Through the body: the preview says no (ok false), the release refuses.
  const c = await screenOf(page, 0.2, 0);
  const d = await screenOf(page, 0.2, 0.3);
  await page.mouse.move(c.X, c.Y);
  await page.mouse.down();
  await page.mouse.move(d.X, d.Y, { steps: 5 });
  assert.equal((await page.evaluate(() => window.snakeApp.wallPreview)).ok, false, 'the preview shows the refusal');
  await page.mouse.up();
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 4, 'no wall through the body');
  assert.match(await page.textContent('#world-msg'), /cut through the snake's body/);
  // The two clicks still work, and a click on a wall removes it.
  const e = await screenOf(page, 0.3, 0.5 + 0.3 / 3);
  await page.mouse.click(e.X, e.Y);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 0, 'a click on the wall removes it');
  t.diagnostic(`dragged wall at (${w[0].toFixed(3)}, ${w[1].toFixed(3)}) normal (${w[2].toFixed(3)}, ${w[3].toFixed(3)})`);
});

test('phone (390×844): one finger drags a wall; a tap on a peg still removes it', async (t) => {
  const page = await open(390, 844, true);
  await page.tap('#play');
  await page.tap('#tab-world').catch(() => {});
  const cdp = await page.context().newCDPSession(page);
  const touch = (type, x, y) =>
    cdp.send('Input.dispatchTouchEvent', { type, touchPoints: type === 'touchEnd' ? [] : [{ x, y, id: 1 }] });
  // A peg by tap, removed by a tap.
  await page.tap('#peg-tool');
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  await page.waitForTimeout(1200);
  const p = await screenOf(page, 0, 0.4);
  await page.touchscreen.tap(p.X, p.Y);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.listedObstacles()), 1, 'a tap adds a peg');
  await page.touchscreen.tap(p.X + 1, p.Y);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.listedObstacles()), 0, 'a tap on it removes it');
  // The wall tool: a one-finger drag below the snake, free side up.
  await page.tap('#wall-tool');
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  await page.waitForTimeout(300);
  const scroll0 = await page.evaluate(() => window.scrollY);
  // From near the view's bottom edge up towards the snake (centred by the
  // camera), in the view's own pixels (a phone's view is short).
  const box = await page.$eval('#view', (el) => {
    const r = el.getBoundingClientRect();
    return { x: r.left + r.width / 2, top: r.top, h: r.height };
  });
  const a = { X: box.x, Y: box.top + 0.88 * box.h };
  const b = { X: box.x, Y: box.top + 0.68 * box.h };
  await touch('touchStart', a.X, a.Y);
  for (let k = 1; k <= 6; k++) await touch('touchMove', a.X + ((b.X - a.X) * k) / 6, a.Y + ((b.Y - a.Y) * k) / 6);
  const preview = await page.evaluate(() => window.snakeApp.wallPreview);
  assert.ok(preview && preview.ok, `a preview under the finger: ${JSON.stringify(preview)}`);
  await page.waitForTimeout(100);
  await page.screenshot({ path: join(out, 'worker-wall-drag-phone.png') });
  await touch('touchEnd');
  const w = await page.evaluate(() => Array.from(window.snakeApp.sim.walls()));
  assert.equal(w.length, 4, `one wall: ${w}`);
  assert.ok(w[3] > 0.99, `its free side up, towards the snake: ${w}`);
  assert.equal(await page.evaluate(() => window.scrollY), scroll0, 'the drag did not scroll the page');
  t.diagnostic(`phone wall at (${w[0].toFixed(3)}, ${w[1].toFixed(3)}) normal (${w[2].toFixed(3)}, ${w[3].toFixed(3)})`);
});

test('served as plain static files (python3 -m http.server): the worker runs, no console errors', async (t) => {
  const port = 18000 + (process.pid % 1000);
  const server = spawn('python3', ['-m', 'http.server', '-d', dist, '-b', '127.0.0.1', String(port)], { stdio: 'ignore' });
  try {
    const page = await open(1440, 900);
    const url = `http://127.0.0.1:${port}/`;
    for (let i = 0; i < 50; i++) {
      const ok = await fetch(url).then((r) => r.ok, () => false);
      if (ok) break;
      await new Promise((r) => setTimeout(r, 100));
    }
    await page.goto(url);
    await page.waitForFunction(() => window.snakeApp && window.snakeApp.ready, null, { timeout: 30000 });
    const t0 = await page.evaluate(() => window.snakeApp.sim.time());
    await page.waitForFunction((t0) => window.snakeApp.sim.time() > t0 + 1, t0, { timeout: 30000, polling: 50 });
    const info = await page.textContent('#build-info');
    t.diagnostic(`${url}: ${info}`);
    assert.deepEqual(errors, []);
  } finally {
    server.kill();
  }
});
