// Headless Chromium checks of the page's scenario features (issue 32's
// "every scenario feature the core has", and the page items of issues 26,
// 27 and 31): the friction models, limits, start pose, guidance gains and
// ILOS, the slope and patches, pegs (added and removed by a click, a
// lattice preset) and joints at a limit. Every value is read back through
// the wasm API (`sim.get`, `sim.obstacles()`, `sim.contacts()`, …): the
// page must put in force what it shows.
//
//   node --test web/test/features.test.mjs      (after scripts/build-web.sh)
//
// Screenshots in target/web-test/: features-lattice.png (1440×900),
// features-lattice-phone.png (390×844), features-slope.png,
// features-slope-phone.png, features-limits.png, features-wall.png,
// features-wall-phone.png.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { out, pageHarness, screenOf, type } from './harness.mjs';

const { open, errors } = pageHarness('features');

/** The new controls with a slider and a field: key, field, a value inside. */
const NEW_FIELDS = [
  ['friction.mu_t', '#mut-n', 0.3],
  ['friction.mu_n', '#mun-n', 0.9],
  ['friction.smoothing_velocity', '#eps-n', 0.05],
  ['controller.max_torque', '#maxtau-n', 12.5],
  ['actuator.stall_torque', '#stall-n', 20],
  ['actuator.no_load_speed', '#w0-n', 8],
  ['actuator.max_power', '#pmax-n', 15],
  ['joints.max_angle_deg', '#phimax-n', 50],
  ['guidance.heading_gain', '#kth-n', 2.5],
  ['guidance.lookahead', '#look-n', 1.2],
  ['guidance.integral_gain', '#sigma-n', 0.4],
  ['terrain.slope_deg', '#slope-n', 4],
  ['terrain.downhill_deg', '#down-n', -90],
  ['initial.px', '#px0-n', 1.5],
  ['initial.py', '#py0-n', -0.5],
  ['initial.heading_deg', '#th0-n', 30],
  ['gait.ramp_time', '#ramp-n', 2],
  ['actuator.time_constant', '#lag-n', 0.01],
  ['guidance.max_offset_deg', '#phi0-n', 33],
  ['contact.stiffness', '#kc-n', 20000],
  ['contact.damping', '#cc-n', 2],
  ['contact.friction', '#muo-n', 0.3],
  ['robot.radius', '#rlink-n', 0.02],
  ['joints.stop_stiffness', '#stopk-n', 5000],
  ['joints.stop_damping', '#stopc-n', 1.5],
  ['robot.half_length', '#hl-n', 0.2],
  ['robot.mass', '#mlink-n', 2],
  ['robot.inertia', '#jlink-n', 0.01],
];

const get = (page, key) => page.evaluate((k) => window.snakeApp.sim.get(k), key);

test('every new control puts its value in force, with the slider range of its field', async (t) => {
  const page = await open(1440, 900);
  await page.click('#play');
  for (const [key, field, value] of NEW_FIELDS) {
    const range = await page.evaluate((k) => window.snakeApp.ranges[k] || null, key);
    assert.ok(range, `${key} has a range from Simulation.ranges()`);
    const slider = field.replace(/-n$/, '');
    const [min, max] = await page.$eval(slider, (el) => [Number(el.min), Number(el.max)]);
    assert.deepEqual([min, max], [range.min, range.max], `${key}: slider vs field range`);
    assert.notEqual(await get(page, key), value, `${key} is not ${value} before`);
    await type(page, field, value);
    assert.equal(await get(page, key), value, `${key} in force after typing ${value}`);
    assert.equal(Number(await page.$eval(field, (el) => el.value)), value, `${key}: the field shows it`);
    assert.equal(Number(await page.$eval(slider, (el) => el.value)), value, `${key}: the slider shows it`);
    // Just outside: refused in the page's words, the value kept.
    await type(page, field, range.max + 1);
    assert.equal(await get(page, key), value, `${key}: ${range.max + 1} refused`);
    const msg = await page.$eval(field.replace('#', '#msg-'), (el) => el.textContent);
    assert.match(msg, /must be a number from/, msg);
    assert.doesNotMatch(msg, /\b[a-z]+\.[a-z_]+\b/, `no config keys: ${msg}`);
    t.diagnostic(`${key}: [${range.min}, ${range.max}], ${value} in force; ${msg}`);
  }
  // The start pose restarts from it.
  const com = await page.evaluate(() => Array.from(window.snakeApp.sim.centerOfMass()));
  assert.ok(Math.abs(com[0] - 1.5) < 1e-9 && Math.abs(com[1] + 0.5) < 1e-9, `start at ${com}`);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.time()), 0);
});

test('solver tolerances and step budget: fields within the browser range, in force in the solver', async (t) => {
  const page = await open(1440, 900);
  await page.click('#play'); // paused
  for (const [key, field, value] of [
    ['solver.rtol', '#rtol-n', 1e-6],
    ['solver.atol', '#atol-n', 1e-9],
    ['solver.max_steps', '#maxsteps-n', 200000],
  ]) {
    const range = await page.evaluate((k) => window.snakeApp.ranges[k] || null, key);
    assert.ok(range, `${key} has a range`);
    const [min, max] = await page.$eval(field, (el) => [Number(el.min), Number(el.max)]);
    assert.deepEqual([min, max], [range.min, range.max], `${key}: the field's limits`);
    await type(page, field, value);
    assert.equal(await get(page, key), value, `${key} in force`);
    await type(page, field, range.max * 10);
    assert.equal(await get(page, key), value, `${key}: ${range.max * 10} refused`);
    const msg = await page.$eval(field.replace('#', '#msg-'), (el) => el.textContent);
    assert.match(msg, /must be a (whole )?number from .* Still /, msg);
    assert.doesNotMatch(msg, /\b[a-z]+\.[a-z_]+\b/, `no config keys: ${msg}`);
  }
  // The tolerance reaches the stepper: over the same simulated second a
  // tolerance 1000 times tighter takes more steps.
  const steps = async (rtol) => {
    await type(page, '#rtol-n', rtol);
    await page.click('#reset');
    return page.evaluate(() => {
      const s = window.snakeApp.sim;
      s.advanceTo(1.0);
      return s.stats().acceptedSteps;
    });
  };
  const loose = await steps(1e-3);
  const tight = await steps(1e-6);
  t.diagnostic(`accepted steps over 1 s: rtol 1e-3 ${loose}, rtol 1e-6 ${tight}`);
  assert.ok(tight > 1.5 * loose, `rtol in force: ${loose} vs ${tight} steps`);
  // The budget reaches it too: 1000 steps end the run, and the page says so.
  await type(page, '#maxsteps-n', 1000);
  await page.click('#reset'); // (plays)
  await type(page, '#speed-n', 20);
  await page.waitForFunction(() => window.snakeApp.sim.failure() !== undefined, null, { timeout: 20000 });
  assert.equal(await page.evaluate(() => window.snakeApp.sim.failure().kind), 'budget');
  await page.waitForSelector('#failure:not([hidden])');
  assert.match(await page.textContent('#failure-text'), /budget of solver steps/);
});

test('robot: a link inertia below the floor for its mass and length is refused in words, the value kept', async () => {
  const page = await open(1440, 900);
  await type(page, '#mlink-n', 100);
  await type(page, '#hl-n', 1);
  await type(page, '#jlink-n', 1e-5); // below 1e-6·m·l² = 1e-4 kg·m²
  assert.equal(await get(page, 'robot.inertia'), 0.0065, 'the paper\'s J kept');
  const msg = await page.textContent('#msg-jlink-n');
  assert.match(msg, /the link inertia J/, msg);
  assert.match(msg, /Still 0\.0065 kg·m²/, msg);
  assert.doesNotMatch(msg, /\b[a-z]+\.[a-z_]+\b/, `no config keys: ${msg}`);
  assert.equal(await page.$eval('#jlink', (el) => Number(el.value)), 0.0065, 'the slider snaps back');
});

test('selects and ticks: friction model, ILOS, stop at the end, limits on and off', async () => {
  const page = await open(1440, 900);
  await page.click('#play');
  await page.selectOption('#fmodel', 'viscous_coulomb');
  assert.equal(await get(page, 'friction.model'), 'viscous_coulomb');
  await page.selectOption('#fmodel', 'coulomb');
  assert.equal(await get(page, 'friction.model'), 'coulomb');
  await page.selectOption('#gkind', 'eel_like');
  assert.equal(await get(page, 'gait.kind'), 'eel_like');
  await page.selectOption('#ckind', 'feedback_linearizing');
  assert.equal(await get(page, 'controller.kind'), 'feedback_linearizing');
  assert.equal(await get(page, 'friction.link_torque'), true);
  await page.uncheck('#ltorque');
  assert.equal(await get(page, 'friction.link_torque'), false);

  // A limit's tick: on at the slider's value, off removes it.
  assert.equal(await get(page, 'controller.max_torque'), undefined, 'no torque limit by default');
  assert.equal(await page.$eval('#maxtau-n', (el) => el.value), '', 'the field shows none');
  await page.check('#maxtau-on');
  const on = await get(page, 'controller.max_torque');
  assert.equal(on, Number(await page.$eval('#maxtau', (el) => el.value)), 'the slider value in force');
  await page.uncheck('#maxtau-on');
  assert.equal(await get(page, 'controller.max_torque'), undefined, 'unticked: no limit');
  // Typing a value ticks it; emptying the field removes it.
  await type(page, '#maxtau-n', 3);
  assert.equal(await get(page, 'controller.max_torque'), 3);
  assert.equal(await page.isChecked('#maxtau-on'), true);
  await type(page, '#maxtau-n', '');
  assert.equal(await get(page, 'controller.max_torque'), undefined);
  assert.equal(await page.isChecked('#maxtau-on'), false);
  // The no-load speed needs a stall torque: refused, in words, unticked.
  await page.click('#w0-on'); // (page.check would insist on the tick)
  assert.equal(await get(page, 'actuator.no_load_speed'), undefined);
  assert.equal(await page.isChecked('#w0-on'), false, 'the tick snaps back');
  const msg = await page.textContent('#msg-w0-n');
  assert.match(msg, /needs a stall torque/, msg);
  assert.doesNotMatch(msg, /actuator\./, msg);

  // Guidance: ILOS along two clicked waypoints; stop at the end.
  await page.selectOption('#guide-kind', 'integral_path');
  const box = await page.$eval('#view', (el) => {
    el.scrollIntoView({ block: 'center' });
    const r = el.getBoundingClientRect();
    return { x: r.left, y: r.top, w: r.width, h: r.height };
  });
  await page.mouse.click(box.x + 0.55 * box.w, box.y + 0.5 * box.h);
  await page.mouse.click(box.x + 0.9 * box.w, box.y + 0.5 * box.h);
  assert.equal(await get(page, 'guidance.kind'), 'integral_path');
  assert.equal(await get(page, 'gait.applied_to'), 'joints');
  assert.equal((await page.evaluate(() => window.snakeApp.sim.waypoints())).length > 0, true);
  await page.check('#stopend');
  assert.equal(await get(page, 'guidance.stop_at_end'), true);
  await page.uncheck('#stopend');
  assert.equal(await get(page, 'guidance.stop_at_end'), false);
});

test('stop at the end: the run pauses at the end of the path and says so; Reset starts again', async () => {
  const page = await open(1440, 900);
  await page.evaluate(() => {
    const a = window.snakeApp;
    // A short path ahead of the snake, through the page's own path state.
    a.path = { x: [0, 0.4], y: [0, 0] };
    document.getElementById('guide-kind').value = 'path';
    document.getElementById('guide-kind').dispatchEvent(new Event('change'));
  });
  await page.check('#stopend');
  await type(page, '#speed-n', 20);
  await page.waitForFunction(() => window.snakeApp.sim.stoppedAt() !== undefined, null, { timeout: 30000 });
  await page.waitForTimeout(300);
  assert.equal(await page.evaluate(() => window.snakeApp.playing), false, 'paused at the end');
  assert.match(await page.textContent('#error'), /reached the end of the path at t = [\d.]+ s/);
  // Read the latch in the same task as the click: at ×20 on a 0.4 m path
  // the restarted run reaches the end again within a few frames.
  const afterReset = await page.evaluate(() => {
    document.getElementById('reset').click();
    return [window.snakeApp.sim.stoppedAt(), window.snakeApp.sim.time()];
  });
  assert.deepEqual(afterReset, [undefined, 0]);
  assert.equal(await page.isVisible('#error'), false);
});

test('a scenario loaded whole shows in every control (syncControls, the one path)', async () => {
  const page = await open(1440, 900);
  await page.evaluate(() => {
    window.snakeApp.sim.update('[friction]\nmodel = "coulomb"\nmu_n = 0.7\n[actuator]\nstall_torque = 4.0\n[terrain]\nslope_deg = 2.5\n');
    window.snakeApp.syncControls();
  });
  assert.equal(await page.$eval('#fmodel', (el) => el.value), 'coulomb');
  assert.equal(await page.$eval('#mun-n', (el) => el.value), '0.7');
  assert.equal(await page.$eval('#stall-n', (el) => el.value), '4');
  assert.equal(await page.isChecked('#stall-on'), true);
  assert.equal(await page.$eval('#slope-n', (el) => el.value), '2.5');
  assert.equal(await page.isVisible('#legend-slope'), true, 'the slope in the legend');
});

test('pegs: a click adds one (in the scenario), a click on it removes it, none on the body', async (t) => {
  const page = await open(1440, 900);
  await page.click('#play'); // paused: the snake stays where it is
  await page.click('#peg-tool');
  assert.equal(await page.$eval('#peg-tool', (el) => el.getAttribute('aria-pressed')), 'true');
  const box = await page.$eval('#view', (el) => {
    el.scrollIntoView({ block: 'center' });
    const r = el.getBoundingClientRect();
    return { x: r.left, y: r.top, w: r.width, h: r.height };
  });
  const X = box.x + 0.5 * box.w;
  const Y = box.y + 0.2 * box.h;
  const world = await page.evaluate(([x, y]) => window.snakeApp.toWorld(x, y), [X, Y]);
  await page.mouse.click(X, Y);
  const pegs = await page.evaluate(() => Array.from(window.snakeApp.sim.obstacles()));
  assert.equal(await page.evaluate(() => window.snakeApp.sim.listedObstacles()), 1);
  // Where the click was (within 2 px: the camera may still glide).
  const px = await page.evaluate(() => window.snakeApp.view.s);
  assert.ok(Math.hypot(pegs[0] - world.x, pegs[1] - world.y) * px < 2, `${pegs} vs ${JSON.stringify(world)}`);
  assert.equal(pegs[2], 0.05, 'the chosen radius');
  assert.match(await page.textContent('#world-count'), /^1 peg, no walls\.$/);
  // In the scenario as TOML (what an export writes).
  assert.match(await page.evaluate(() => window.snakeApp.sim.scenarioToml()), /\[\[obstacle\]\]/);
  // On the body: refused, nothing added.
  const body = await page.evaluate(() => {
    const a = window.snakeApp;
    const r = document.getElementById('view').getBoundingClientRect();
    // The middle link's centre on the screen.
    const i = a.snake.n >> 1;
    return {
      X: r.left + r.width / 2 + (a.snake.x[i] - a.view.cx) * a.view.s,
      Y: r.top + r.height / 2 - (a.snake.y[i] - a.view.cy) * a.view.s,
    };
  });
  await page.mouse.click(body.X, body.Y);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.listedObstacles()), 1, 'no peg on the body');
  assert.match(await page.textContent('#world-msg'), /overlap the snake's body/);
  // A click on the peg removes it.
  await page.mouse.click(X + 2, Y + 1);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.obstacles().length), 0);
  t.diagnostic(`peg at (${world.x.toFixed(3)}, ${world.y.toFixed(3)}) m added and removed`);
});

test('walls: two clicks place one (point, then the free side), none through the body, a click on it removes it', async (t) => {
  const page = await open(1440, 900);
  await page.click('#play'); // paused: the snake stays where it is
  await page.click('#wall-tool');
  assert.equal(await page.$eval('#wall-tool', (el) => el.getAttribute('aria-pressed')), 'true');
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  await page.waitForTimeout(1500); // the camera settles on the paused snake
  const click = async (x, y) => {
    const p = await screenOf(page, x, y);
    await page.mouse.click(p.X, p.Y);
  };
  // A wall 0.5 m to the left of the snake (+y), its free side towards it.
  await click(0, 0.5);
  assert.match(await page.textContent('#wall-hint'), /side the snake stays on/);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 0, 'one click places nothing');
  await click(0.1, 0.2);
  const w = await page.evaluate(() => Array.from(window.snakeApp.sim.walls()));
  const px = await page.evaluate(() => window.snakeApp.view.s);
  assert.equal(w.length, 4, `one wall: ${w}`);
  assert.ok(Math.abs(w[1] - 0.5) * px < 2 && Math.abs(w[0]) * px < 2, `its point where clicked: ${w}`);
  const len = Math.hypot(0.1, -0.3);
  assert.ok(Math.abs(w[2] - 0.1 / len) < 0.02 && Math.abs(w[3] + 0.3 / len) < 0.02, `normal towards the second click: ${w}`);
  assert.match(await page.textContent('#world-count'), /^No pegs, 1 wall\.$/);
  assert.match(await page.evaluate(() => window.snakeApp.sim.scenarioToml()), /\[\[wall\]\]/);
  // Through the body: refused, in words, nothing added.
  await click(0.2, 0);
  await click(0.2, 0.3);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 4, 'no wall through the body');
  assert.match(await page.textContent('#world-msg'), /cut through the snake's body/);
  // Below the body: the check is the links' capsules' reach (the lowest
  // point of the body now), not their centres.
  const low = await page.evaluate(() => {
    const { n, l, y, theta } = window.snakeApp.snake;
    const r = window.snakeApp.sim.get('robot.radius');
    let m = Infinity;
    for (let i = 0; i < n; i++) m = Math.min(m, y[i] - l * Math.abs(Math.sin(theta[i])) - r);
    return m;
  });
  await click(0, low + 0.02);
  await click(0, low + 0.3);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 4, '2 cm into the lowest capsule: refused');
  await click(0, low - 0.04);
  await click(0, low + 0.3);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 8, `4 cm below the lowest capsule, facing the body: placed (${await page.textContent('#world-msg')})`);
  // A click on the first wall's line removes it.
  await click(0.3, 0.5 + 0.3 / 3); // along the boundary, perpendicular to (0.1, -0.3)
  const left = await page.evaluate(() => Array.from(window.snakeApp.sim.walls()));
  assert.equal(left.length, 4, `one wall left: ${left}`);
  assert.ok(left[3] > 0.99, 'the one below is kept');
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(out, 'features-wall.png') });
  await page.click('#wall-clear');
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 0);
  t.diagnostic(`wall at (${w[0].toFixed(3)}, ${w[1].toFixed(3)}) normal (${w[2].toFixed(3)}, ${w[3].toFixed(3)})`);
});

test('lattice preset: pegs drawn, the snake pushes on them (contact force > 0), a lattice peg removed by a click', async (t) => {
  const page = await open(1440, 900);
  await page.click('#preset-lattice');
  const setup = await page.evaluate(() => ({
    pegs: window.snakeApp.sim.obstacles().length / 3,
    ct: window.snakeApp.sim.get('friction.ct'),
    cn: window.snakeApp.sim.get('friction.cn'),
    t: window.snakeApp.sim.time(),
  }));
  assert.ok(setup.pegs > 100, `${setup.pegs} pegs`);
  assert.equal(setup.ct, setup.cn, 'isotropic ground');
  assert.match(await page.textContent('#world-count'), /pegs \(.* in a lattice\)/);
  await type(page, '#speed-n', 5);
  // Contact forces at some time: from the core's contact law.
  let most = 0;
  for (let i = 0; i < 60 && most === 0; i++) {
    await page.waitForTimeout(100);
    most = await page.evaluate(() => {
      const c = window.snakeApp.sim.contacts();
      let m = 0;
      for (let k = 0; k + 10 < c.length; k += 11) m = Math.max(m, c[k + 7]);
      return m;
    });
  }
  assert.ok(most > 0, 'the snake touched a peg');
  await page.waitForTimeout(2500);
  const s = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), px: window.snakeApp.snake.px }));
  t.diagnostic(`largest f_n seen ${most.toFixed(3)} N; after ${s.t.toFixed(1)} s px = ${s.px.toFixed(3)} m`);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(out, 'features-lattice.png') });
  // A lattice peg, clicked with the tool: gone, the rest single pegs.
  await page.click('#play');
  await page.click('#peg-tool');
  await page.waitForTimeout(1500); // the camera settles on the paused snake
  const before = await page.evaluate(() => window.snakeApp.sim.obstacles().length / 3);
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  await page.waitForTimeout(100);
  const target = await page.evaluate(() => {
    const a = window.snakeApp;
    const p = a.sim.obstacles();
    const r = document.getElementById('view').getBoundingClientRect();
    // A peg in view, away from the body.
    for (let k = 0; k < p.length; k += 3) {
      const X = r.left + r.width / 2 + (p[k] - a.view.cx) * a.view.s;
      const Y = r.top + r.height / 2 - (p[k + 1] - a.view.cy) * a.view.s;
      if (X > r.left + 40 && X < r.right - 40 && Y > r.top + 40 && Y < r.bottom - 60 && a.sim.bodyClearance(p[k], p[k + 1]) > 0.3) return { X, Y, x: p[k], y: p[k + 1] };
    }
    return null;
  });
  assert.ok(target, 'a peg in view');
  await page.mouse.click(target.X, target.Y);
  const after = await page.evaluate(() => ({
    n: window.snakeApp.sim.obstacles().length / 3,
    listed: window.snakeApp.sim.listedObstacles(),
    p: Array.from(window.snakeApp.sim.obstacles()),
  }));
  assert.equal(after.n, before - 1);
  assert.equal(after.listed, after.n, 'the lattice became single pegs');
  for (let k = 0; k < after.p.length; k += 3) {
    assert.ok(Math.hypot(after.p[k] - target.x, after.p[k + 1] - target.y) > 1e-9, 'the clicked peg is gone');
  }
});

test('slope: a passive straight snake drifts downhill, the slope drawn as an arrow; patches in the legend', async (t) => {
  const page = await open(1440, 900);
  await type(page, '#alpha-n', 0); // no gait: the PD holds the body straight
  await type(page, '#slope-n', 10);
  await type(page, '#down-n', -90);
  await page.click('#reset');
  await type(page, '#speed-n', 4);
  await page.waitForTimeout(1500);
  const s = await page.evaluate(() => ({ t: window.snakeApp.sim.time(), c: Array.from(window.snakeApp.sim.centerOfMass()) }));
  const dir = (Math.atan2(s.c[1], s.c[0]) * 180) / Math.PI;
  t.diagnostic(`after ${s.t.toFixed(2)} s the CM is at (${s.c[0].toFixed(4)}, ${s.c[1].toFixed(4)}) m, direction ${dir.toFixed(1)}°`);
  assert.ok(s.t > 1, 'time advanced');
  assert.ok(s.c[1] < -0.1, `drifted downhill (−y): ${s.c}`);
  assert.ok(Math.abs(dir + 90) < 5, `along the downhill direction: ${dir}°`);
  // Level ground: no drift.
  await type(page, '#slope-n', 0);
  await page.click('#reset');
  await page.waitForTimeout(800);
  const flat = await page.evaluate(() => Array.from(window.snakeApp.sim.centerOfMass()));
  assert.ok(Math.hypot(flat[0], flat[1]) < 1e-6, `no drift on level ground: ${flat}`);

  // The slope-and-patches preset: tinted regions with a legend.
  await type(page, '#alpha-n', 30);
  await page.click('#preset-slope');
  const legend = await page.textContent('#patch-legend');
  // The friction in force on each patch: its own keys, the ground's for the rest.
  assert.match(legend, /patch 1: viscous, cₜ 0\.5 N·s\/m, cₙ 3 N·s\/m/, legend);
  assert.match(legend, /patch 2: viscous \+ Coulomb, cₜ 0\.5 N·s\/m, cₙ 3 N·s\/m, μₜ 0\.2, μₙ 1(?!\d)/, legend);
  assert.equal(await get(page, 'terrain.slope_deg'), 3);
  await type(page, '#speed-n', 8);
  await page.waitForTimeout(2000);
  // The arrow: slope-yellow pixels in the view's bottom-right corner.
  const yellow = await page.evaluate(() => {
    const c = document.getElementById('view');
    const ctx = c.getContext('2d');
    const w = c.width;
    const h = c.height;
    const d = ctx.getImageData(Math.round(w * 0.85), Math.round(h * 0.7), Math.round(w * 0.15), Math.round(h * 0.3)).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 230 && d[i + 1] > 190 && d[i + 1] < 225 && d[i + 2] < 130) n++;
    return n;
  });
  assert.ok(yellow > 30, `the slope arrow is drawn (${yellow} px)`);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(out, 'features-slope.png') });
});

test('joints at a limit: drawn in the warning colour and said in words', async () => {
  const page = await open(1440, 900);
  await type(page, '#maxtau-n', 0.3);
  await type(page, '#phimax-n', 15);
  await page.waitForTimeout(1500);
  const text = await page.textContent('#limit-now');
  assert.match(text, /at the torque limit|against the stop/, text);
  assert.equal(await page.isVisible('#legend-limit'), true);
  const red = await page.evaluate(() => {
    const c = document.getElementById('view');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] === 255 && d[i + 1] === 107 && d[i + 2] === 94) n++;
    return n;
  });
  assert.ok(red > 20, `links in the warning colour (${red} px)`);
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: join(out, 'features-limits.png') });
  // No limit: no warning colour, the text says so.
  await type(page, '#maxtau-n', '');
  await type(page, '#phimax-n', '');
  assert.match(await page.textContent('#limit-now'), /No limit set/);
});

test('phone (390×844): no horizontal overflow on any tab; the presets and the peg tool work by tap', async (t) => {
  const page = await open(390, 844, true);
  const overflow = await page.evaluate(() => {
    const bad = [];
    for (const tab of document.querySelectorAll('[role="tab"]')) {
      tab.click();
      const doc = document.documentElement;
      if (doc.scrollWidth > window.innerWidth) bad.push(`${tab.id}: page ${doc.scrollWidth} > ${window.innerWidth}`);
      for (const el of document.querySelectorAll('.panel *')) {
        if (el.closest('[hidden]') || getComputedStyle(el).display === 'none') continue;
        const r = el.getBoundingClientRect();
        if (r.width > 0 && (r.right > window.innerWidth + 0.5 || r.left < -0.5)) bad.push(`${tab.id}: ${el.id || el.tagName} at ${r.left.toFixed(0)}–${r.right.toFixed(0)}`);
      }
    }
    document.getElementById('tab-gait').click();
    return [...new Set(bad)];
  });
  assert.deepEqual(overflow, [], overflow.join('; '));
  await page.tap('#tab-world');
  await page.tap('#preset-lattice');
  await page.waitForTimeout(2500);
  await page.screenshot({ path: join(out, 'features-lattice-phone.png') });
  await page.tap('#preset-slope');
  await page.waitForTimeout(2500);
  await page.screenshot({ path: join(out, 'features-slope-phone.png') });
  await page.screenshot({ path: join(out, 'features-slope-phone-full.png'), fullPage: true });
  // The peg tool by tap.
  await page.tap('#peg-tool');
  await page.tap('#play');
  const box = await page.$eval('#view', (el) => {
    el.scrollIntoView({ block: 'center' });
    const r = el.getBoundingClientRect();
    return { x: r.left, y: r.top, w: r.width, h: r.height };
  });
  await page.touchscreen.tap(box.x + 0.5 * box.w, box.y + 0.15 * box.h);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.listedObstacles()), 1, 'a tap adds a peg');
  // The wall tool by two taps (it turns the peg tool off).
  await page.tap('#wall-tool');
  assert.equal(await page.$eval('#peg-tool', (el) => el.getAttribute('aria-pressed')), 'false');
  await page.$eval('#view', (el) => el.scrollIntoView({ block: 'center' }));
  const v = await page.$eval('#view', (el) => {
    const r = el.getBoundingClientRect();
    return { x: r.left, y: r.top, w: r.width, h: r.height };
  });
  const a = { X: v.x + 0.3 * v.w, Y: v.y + 0.1 * v.h };
  const b = { X: v.x + 0.3 * v.w, Y: v.y + 0.3 * v.h };
  await page.touchscreen.tap(a.X, a.Y);
  await page.touchscreen.tap(b.X, b.Y);
  assert.equal(await page.evaluate(() => window.snakeApp.sim.walls().length), 4, `two taps add a wall: ${await page.textContent('#world-msg')} ${JSON.stringify([a, b])}`);
  await page.screenshot({ path: join(out, 'features-wall-phone.png') });
  t.diagnostic('screenshots features-lattice-phone.png, features-slope-phone.png');
  assert.deepEqual(errors, []);
});
