// The live page: one snake-rs simulation (WebAssembly), advanced to each
// animation frame's time, drawn, and steered by the controls.
//
// The page never computes physics: positions, velocities and angles come
// from the wasm `Simulation`; parameter changes go through `sim.set`, which
// validates them with the same code as `snake-cli run --set`.

import init, { Simulation } from './pkg/snake_wasm.js';
import { Camera, drawView, drawVelocityPlot, drawPathPlot } from './render.js';

/** Real time the simulation may take per frame before it falls behind (ms). */
const FRAME_BUDGET_MS = 8;
/** Largest real time step per frame (s); longer gaps (hidden tab) are skipped. */
const MAX_FRAME_DT = 0.1;
/** Seconds of simulated time the velocity plot shows. */
const PLOT_SPAN = 30;
/** Most points kept in the CM trail before it is thinned. */
const TRAIL_CAP = 12000;

const $ = (id) => document.getElementById(id);

const app = {
  ready: false,
  sim: null,
  playing: true,
  speed: 1,
  failed: null,
  camera: new Camera(),
  hist: { t: [], vt: [], mean: [] },
  trail: { x: [], y: [] },
  snake: null,
  cost: { frames: 0, last: 0, ema: 0, max: 0, maxWindow: [], steps: 0, stepsEma: 0, drawEma: 0 },
  msPerStep: 0.02,
  behind: false,
  achievedSpeed: 1,
  errors: [],
  restarts: 0,
};
// For the browser test and for the console.
window.snakeApp = app;

/** Mean forward velocity over the last gait period (m/s), by the trapezoid
 * rule over the per-frame samples; NaN until a whole period has passed. */
function meanOverLastPeriod() {
  const { t, vt } = app.hist;
  const T = app.sim.period();
  const n = t.length;
  if (!(T > 0 && Number.isFinite(T)) || n < 2) return NaN;
  const tEnd = t[n - 1];
  const tStart = tEnd - T;
  if (t[0] > tStart + 1e-9) return NaN;
  let integral = 0;
  for (let i = n - 1; i > 0; i--) {
    let a = t[i - 1];
    const b = t[i];
    let va = vt[i - 1];
    const vb = vt[i];
    if (b <= tStart) break;
    if (a < tStart) {
      va = va + ((vb - va) * (tStart - a)) / (b - a);
      a = tStart;
    }
    integral += 0.5 * (va + vb) * (b - a);
  }
  return integral / T;
}
app.meanForwardVelocity = meanOverLastPeriod;

/** Reads the current state from the simulation. */
function readSnake() {
  const sim = app.sim;
  const n = sim.links();
  const pos = sim.linkPositions();
  const com = sim.centerOfMass();
  const vel = sim.centerOfMassVelocity();
  app.snake = {
    n,
    l: sim.halfLength(),
    x: Array.from(pos.subarray(0, n)),
    y: Array.from(pos.subarray(n)),
    theta: Array.from(sim.linkAngles()),
    px: com[0],
    py: com[1],
    vx: vel[0],
    vy: vel[1],
    vt: sim.forwardVelocity(),
    t: sim.time(),
  };
  return app.snake;
}

/** Appends the current sample to the histories. */
function record() {
  const s = app.snake;
  const hist = app.hist;
  const last = hist.t.length - 1;
  if (last >= 0 && s.t <= hist.t[last]) return;
  hist.t.push(s.t);
  hist.vt.push(s.vt);
  hist.mean.push(meanOverLastPeriod());
  // Keep what the plot and the mean need.
  const keep = Math.max(PLOT_SPAN, Number.isFinite(app.sim.period()) ? app.sim.period() : 0) + 2;
  if (hist.t.length > 4096 && hist.t[1024] < s.t - keep) {
    for (const k of ['t', 'vt', 'mean']) hist[k].splice(0, 1024);
  }
  const trail = app.trail;
  const m = trail.x.length;
  if (m === 0 || Math.hypot(s.px - trail.x[m - 1], s.py - trail.y[m - 1]) > 5e-4) {
    trail.x.push(s.px);
    trail.y.push(s.py);
    if (trail.x.length > TRAIL_CAP) {
      // Thin the older half.
      const half = TRAIL_CAP >> 1;
      const thin = (arr) => arr.filter((_, i) => i >= half || i % 2 === 0);
      trail.x = thin(trail.x);
      trail.y = thin(trail.y);
    }
  }
}

function clearHistory() {
  app.hist = { t: [], vt: [], mean: [] };
  app.trail = { x: [], y: [] };
  readSnake();
  record();
  app.camera.jump(app.snake.px, app.snake.py);
  app.camera.follow = true;
  app.failed = null;
  showStatus();
}

function fmt(v, digits) {
  return Number.isFinite(v) ? v.toFixed(digits) : '—';
}

function fmtLength(m) {
  return Math.abs(m) < 1 ? `${fmt(m * 100, 1)} cm` : `${fmt(m, 2)} m`;
}

function updateReadouts() {
  const s = app.snake;
  const stats = app.sim.stats();
  const c = app.cost;
  $('ro-time').textContent = `${s.t.toFixed(2)} s`;
  $('rs-time').textContent = app.playing
    ? `×${app.achievedSpeed.toFixed(2)} real time`
    : 'paused';
  $('ro-vt').innerHTML = `${fmt(s.vt * 100, 2)} <small>cm/s</small>`;
  const dir = Math.round((Math.atan2(s.vy, s.vx) * 180) / Math.PI) || 0;
  $('rs-vt').textContent = `CM moving at ${dir}°`;
  const mean = app.hist.mean[app.hist.mean.length - 1];
  $('ro-mean').innerHTML = Number.isFinite(mean) ? `${fmt(mean * 100, 3)} <small>cm/s</small>` : '—';
  const T = app.sim.period();
  $('rs-mean').textContent = Number.isFinite(T)
    ? Number.isFinite(mean)
      ? `period 2π/ω = ${T.toFixed(2)} s`
      : `after one period (${T.toFixed(2)} s)`
    : 'no period (ω = 0)';
  const dx = s.px - app.trail.x[0];
  const dy = s.py - app.trail.y[0];
  const d = Math.hypot(dx, dy);
  $('ro-dist').innerHTML = d < 1 ? `${fmt(d * 100, 1)} <small>cm</small>` : `${fmt(d, 3)} <small>m</small>`;
  $('rs-dist').textContent = `Δx ${fmtLength(dx)}, Δy ${fmtLength(dy)}`;
  $('ro-steps').textContent = `${stats.acceptedSteps}`;
  $('rs-steps').textContent = `${stats.rejectedSteps} rej. · ${stats.rhsEvaluations} evals`;
  $('ro-cost').innerHTML = `${c.ema.toFixed(2)} <small>ms</small>`;
  $('rs-cost').textContent = `max ${c.max.toFixed(1)} ms · ${c.stepsEma.toFixed(1)} steps`;
  $('rs-cost').title = `simulation: ${c.ema.toFixed(3)} ms average, ${c.max.toFixed(3)} ms max over the last 120 frames, ${c.stepsEma.toFixed(2)} solver steps per frame; drawing ${c.drawEma.toFixed(2)} ms per frame`;
}

function showStatus() {
  const el = $('status');
  el.classList.remove('warn');
  if (app.failed) {
    el.textContent = `stopped: ${app.failed} — change a parameter and press Reset`;
    el.classList.add('warn');
  } else if (!app.playing) {
    el.textContent = 'paused';
  } else if (app.behind) {
    el.textContent = `simulation slower than requested: ×${app.achievedSpeed.toFixed(2)} of real time`;
    el.classList.add('warn');
  } else {
    el.textContent = '';
  }
}

function showError(message) {
  const el = $('error');
  if (message) {
    el.textContent = message;
    el.hidden = false;
  } else {
    el.textContent = '';
    el.hidden = true;
  }
}

/** Advances the simulation by the frame's share of simulated time. */
function simulate(dtReal) {
  if (!app.playing || app.failed) return;
  const sim = app.sim;
  const start = sim.time();
  const target = start + app.speed * dtReal;
  const budget = Math.max(20, Math.floor(FRAME_BUDGET_MS / Math.max(app.msPerStep, 1e-4)));
  const before = sim.stats().acceptedSteps;
  const t0 = performance.now();
  let reached = true;
  try {
    reached = sim.advanceToWithin(target, budget);
  } catch (e) {
    app.failed = e.message;
    app.playing = false;
    syncPlayButton();
  }
  const cost = performance.now() - t0;
  const steps = sim.stats().acceptedSteps - before;
  const c = app.cost;
  c.frames++;
  c.last = cost;
  c.steps = steps;
  const a = c.frames < 10 ? 0.5 : 0.05;
  c.ema += (cost - c.ema) * a;
  c.stepsEma += (steps - c.stepsEma) * a;
  c.maxWindow.push(cost);
  if (c.maxWindow.length > 120) c.maxWindow.shift();
  c.max = Math.max(...c.maxWindow);
  if (steps > 0) app.msPerStep += (cost / steps - app.msPerStep) * 0.2;
  app.behind = !reached;
  const achieved = dtReal > 0 ? (sim.time() - start) / dtReal : app.speed;
  app.achievedSpeed += (achieved - app.achievedSpeed) * 0.25;
  readSnake();
  record();
}

let lastNow = null;
function frame(now) {
  const dt = lastNow === null ? 0 : Math.min(MAX_FRAME_DT, (now - lastNow) / 1000);
  lastNow = now;
  simulate(dt);
  const t0 = performance.now();
  app.camera.track(app.snake.px, app.snake.py, dt);
  drawView($('view'), app.camera, app.snake, app.trail);
  drawVelocityPlot($('plot-v'), app.hist, app.snake.t, PLOT_SPAN);
  drawPathPlot($('plot-path'), app.trail, app.snake);
  app.cost.drawEma += (performance.now() - t0 - app.cost.drawEma) * 0.05;
  updateReadouts();
  showStatus();
  requestAnimationFrame(frame);
}

// ---------------------------------------------------------------- controls

/** Applies a parameter change; shows the core's message on a bad value. */
function apply(key, value, field) {
  try {
    const restarted = app.sim.set(key, value);
    showError(null);
    if (field) field.classList.remove('invalid');
    if (restarted) {
      app.restarts++;
      clearHistory();
    }
    return true;
  } catch (e) {
    showError(e.message);
    if (field) field.classList.add('invalid');
    return false;
  }
}

function syncControls() {
  for (const ctl of document.querySelectorAll('.ctl[data-key]')) {
    const key = ctl.dataset.key;
    const value = app.sim.get(key);
    const range = ctl.querySelector('input[type="range"]');
    const number = ctl.querySelector('input[type="number"]');
    const select = ctl.querySelector('select');
    if (select) select.value = value;
    if (range) range.value = value;
    if (number) {
      number.value = value;
      number.classList.remove('invalid');
    }
  }
}

function bindControls() {
  for (const ctl of document.querySelectorAll('.ctl[data-key]')) {
    const key = ctl.dataset.key;
    const range = ctl.querySelector('input[type="range"]');
    const number = ctl.querySelector('input[type="number"]');
    const select = ctl.querySelector('select');
    if (select) select.addEventListener('change', () => apply(key, select.value, select));
    if (range) {
      range.addEventListener('input', () => {
        if (number) number.value = range.value;
        apply(key, Number(range.value), number);
      });
    }
    if (number) {
      number.addEventListener('change', () => {
        const text = number.value.trim();
        if (text === '') {
          showError(`${key}: enter a number`);
          number.classList.add('invalid');
          return;
        }
        if (apply(key, Number(text), number) && range) range.value = text;
      });
    }
  }

  const speed = $('speed');
  const speedOut = $('speed-out');
  const setSpeed = () => {
    app.speed = Math.pow(10, Number(speed.value));
    speedOut.textContent = `×${app.speed < 1 ? app.speed.toFixed(2) : app.speed.toFixed(1)}`;
  };
  speed.addEventListener('input', setSpeed);
  setSpeed();

  $('play').addEventListener('click', () => {
    if (app.failed) return;
    app.playing = !app.playing;
    syncPlayButton();
  });
  $('reset').addEventListener('click', () => {
    app.sim.reset();
    clearHistory();
    app.playing = true;
    syncPlayButton();
  });
  $('defaults').addEventListener('click', () => {
    app.sim.free();
    app.sim = newSimulation();
    syncControls();
    showError(null);
    clearHistory();
    app.playing = true;
    syncPlayButton();
  });

  // Pan (drag), zoom (wheel), follow again (double-click).
  const view = $('view');
  let drag = null;
  view.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY };
    view.setPointerCapture(e.pointerId);
    view.classList.add('dragging');
  });
  view.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const rect = view.getBoundingClientRect();
    const s = app.camera.scale(rect.width, rect.height, 2 * app.snake.l * app.snake.n);
    app.camera.follow = false;
    app.camera.x -= (e.clientX - drag.x) / s;
    app.camera.y += (e.clientY - drag.y) / s;
    drag = { x: e.clientX, y: e.clientY };
  });
  const endDrag = () => {
    drag = null;
    view.classList.remove('dragging');
  };
  view.addEventListener('pointerup', endDrag);
  view.addEventListener('pointercancel', endDrag);
  view.addEventListener('dblclick', () => {
    app.camera.follow = true;
    app.camera.zoom = 1;
  });
  view.addEventListener(
    'wheel',
    (e) => {
      e.preventDefault();
      app.camera.zoom = Math.min(20, Math.max(0.1, app.camera.zoom * Math.exp(-e.deltaY * 0.0015)));
    },
    { passive: false },
  );
  document.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    if (e.code === 'Space') {
      e.preventDefault();
      $('play').click();
    }
  });
}

/** The paper's scenario for a page that may run for hours: the core's step
 * budget (`solver.max_steps`, 5e6 by default) counts every step since the
 * start, so it is lifted here; the page bounds each frame's work itself. */
function newSimulation() {
  const sim = Simulation.paper();
  sim.set('solver.max_steps', Number.MAX_SAFE_INTEGER);
  return sim;
}

function syncPlayButton() {
  const b = $('play');
  b.textContent = app.playing ? 'Pause' : 'Play';
  b.classList.toggle('paused', !app.playing);
}

async function main() {
  const t0 = performance.now();
  await init();
  app.sim = newSimulation();
  const loadMs = performance.now() - t0;
  $('build-info').textContent = `snake-wasm ${Simulation.version()}, loaded in ${loadMs.toFixed(0)} ms.`;
  bindControls();
  syncControls();
  clearHistory();
  syncPlayButton();
  app.ready = true;
  requestAnimationFrame(frame);
}

main().catch((e) => {
  console.error(e);
  showError(`could not start: ${e.message || e}`);
});
