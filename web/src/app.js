// The live page: one snake-rs simulation (WebAssembly) stepping in a Web
// Worker (worker.js), drawn at each animation frame from the state it
// posts, and steered by the controls; this thread only draws and handles
// input, so a slow solver step never delays a click.
//
// The page never computes physics: positions, velocities, the mean forward
// velocity and the v_t samples come from the wasm `Simulation`; parameter
// changes go through `sim.set` (remote.js: checked at once on a copy of the
// scenario here, then made in the worker), which validates them with the
// same code as `snake-cli run --set`, within the ranges of
// `Simulation.ranges()`.

import init, { Simulation } from './pkg/snake_wasm.js';
import { RemoteSimulation } from './remote.js';
import { COLORS, Camera, drawView, drawVelocityPlot, drawPathPlot, drawErrorPlot, patchColor } from './render.js';
import { compactCount, formatDuration, formatLength, formatNumber, formatVelocity, wrapDeg } from './format.js';
import { initResults } from './export.js';

/** Real time the worker may work per frame before it falls behind (ms):
 * most of a 60 Hz frame, the rest for posting the state. */
const FRAME_BUDGET_MS = 12;
/** Largest real time step per frame (s); longer gaps (hidden tab) are skipped. */
const MAX_FRAME_DT = 0.1;
/** A Pause while the worker is still in its step for longer than this (ms)
 * says that it is finishing that step. */
const FINISHING_MS = 150;
/** Seconds of simulated time the velocity plot shows. */
const PLOT_SPAN = 30;
/** Simulated time between two points of the velocity plot (s): about 1,500
 * points across the plot, taken at the solver's steps. */
const PLOT_INTERVAL = PLOT_SPAN / 1500;
/** Slowest and fastest time speed (simulated seconds per real second). */
const SPEED_MIN = 0.1;
const SPEED_MAX = 20;
/** Most points kept in the CM trail before it is thinned. */
const TRAIL_CAP = 12000;
/** Least real time between two changes of the live region (ms). */
const LIVE_REGION_MS = 1000;

/** Ranges the page adds for keys the browser build leaves to the core. The
 * core takes any finite heading and wraps the heading error into
 * (−180°, 180°] (`wrap_angle` in snake-core's guidance), so every heading
 * has a value in [−180°, 180°]: the page bounds the field there (1e9 is
 * refused, not wrapped), like the dial, which wraps. */
const PAGE_RANGES = [
  {
    key: 'guidance.heading_deg',
    min: -180,
    max: 180,
    integer: false,
    unit: '°',
    why: 'a heading repeats every 360° (the guidance wraps it into that interval)',
  },
];

const $ = (id) => document.getElementById(id);
const reducedMotion = window.matchMedia('(prefers-reduced-motion: reduce)');

const app = {
  ready: false,
  sim: null,
  playing: true,
  speed: 1,
  /** Why the simulation stopped: { kind, time, message }, or null. */
  failed: null,
  camera: new Camera(),
  hist: { t: [], vt: [], mean: [] },
  /** Cross-track error at the solver's steps while following a path: t (s),
   * e (m); NaN entries break the line. */
  ehist: { t: [], e: [] },
  trail: { x: [], y: [] },
  snake: null,
  /** The last view transform (for the tests): { s, w, h, cx, cy }. */
  view: null,
  cost: { frames: 0, last: 0, ema: 0, max: 0, maxWindow: [], steps: 0, stepsEma: 0, drawEma: 0 },
  /** Real time per solver step (ms), measured in the worker; unknown
   * after a restart. */
  msPerStep: Infinity,
  behind: false,
  /** Simulated over wall time of the last 3 s of playing, measured in the
   * worker, where the steps are taken; NaN until measured. */
  achievedSpeed: NaN,
  restarts: 0,
  /** Ranges of the fields, by key (from `Simulation.ranges()`). */
  ranges: {},
  live: { text: '', warn: false, at: -Infinity, changes: 0 },
  /** Guidance chosen on the page: 'none', 'heading' or 'path'. */
  guideKind: 'none',
  /** Waypoints placed on the view (m); in force once there are two. */
  path: { x: [], y: [] },
  /** The waypoint selected by a click or tap (to delete), or -1. */
  selectedWaypoint: -1,
  /** The world in force, read from the simulation after every change
   * (`refreshWorld`): pegs [x, y, r, …], how many of them are the listed
   * `[[obstacle]]`s, walls, patches (with their legend text). */
  world: { pegs: new Float64Array(0), listed: 0, walls: new Float64Array(0), patches: [] },
  /** Whether a click (tap) on the view adds or removes a peg. */
  pegTool: false,
  /** The wall tool is on: two clicks place a wall, a click on one removes it. */
  wallTool: false,
  /** The wall tool's first click (its boundary point, m), or null. */
  wallStart: null,
  /** The wall being dragged (its point, normal, whether allowed), or null. */
  wallPreview: null,
  /** Radius of the pegs the tool adds (m). */
  pegRadius: 0.05,
};

/** Whether the guidance chosen follows a path (LOS or ILOS). */
const followsPath = () => app.guideKind === 'path' || app.guideKind === 'integral_path';
app.followsPath = followsPath;
// For the browser test and for the console.
window.snakeApp = app;
app.colors = COLORS;

/** Mean forward velocity over the last gait period (m/s), NaN before one. */
app.meanForwardVelocity = () => {
  const m = app.sim.meanForwardVelocity();
  return m === undefined ? NaN : m;
};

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
    x: pos.subarray(0, n),
    y: pos.subarray(n),
    theta: sim.linkAngles(),
    px: com[0],
    py: com[1],
    vx: vel[0],
    vy: vel[1],
    vt: sim.forwardVelocity(),
    t: sim.time(),
  };
  return app.snake;
}

/** Appends the solver-step samples of v_t and the CM position to the histories. */
function record() {
  const hist = app.hist;
  const samples = app.sim.takeVelocitySamples();
  for (let i = 0; i + 2 < samples.length; i += 3) {
    const last = hist.t.length - 1;
    if (last >= 0 && samples[i] <= hist.t[last]) continue;
    hist.t.push(samples[i]);
    hist.vt.push(samples[i + 1]);
    hist.mean.push(samples[i + 2]);
  }
  const now = app.snake.t;
  if (hist.t.length > 6000 && hist.t[2000] < now - PLOT_SPAN - 1) {
    for (const k of ['t', 'vt', 'mean']) hist[k].splice(0, 2000);
  }
  recordCrossTrack(now);
  const s = app.snake;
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

/** Appends the solver-step samples of the cross-track error; a gap without
 * path following leaves a break (NaN) in the line. */
function recordCrossTrack(now) {
  const eh = app.ehist;
  const samples = app.sim.takeCrossTrackSamples();
  if (samples.length === 0) {
    if (!app.sim.guidance() || !followsPath()) eh.broken = true;
  }
  for (let i = 0; i + 1 < samples.length; i += 2) {
    const last = eh.t.length - 1;
    if (last >= 0 && samples[i] <= eh.t[last]) continue;
    if (!Number.isFinite(samples[i + 1])) continue;
    if (eh.broken && last >= 0) {
      eh.t.push(samples[i]);
      eh.e.push(NaN);
    }
    eh.broken = false;
    eh.t.push(samples[i]);
    eh.e.push(samples[i + 1]);
  }
  if (eh.t.length > 6000 && eh.t[2000] < now - PLOT_SPAN - 1) {
    for (const k of ['t', 'e']) eh[k].splice(0, 2000);
  }
}

function clearHistory() {
  app.msPerStep = Infinity;
  app.achievedSpeed = NaN;
  app.hist = { t: [], vt: [], mean: [] };
  app.ehist = { t: [], e: [], broken: false };
  app.trail = { x: [], y: [] };
  readSnake();
  record();
  app.camera.jump(app.snake.px, app.snake.py);
  app.camera.follow = true;
  setFailure(null);
}

// ---------------------------------------------------------------- readouts

/** Writes `text` (or HTML) into an element only when it changed. */
function put(id, text, html = false) {
  const el = $(id);
  if (html) {
    if (el.innerHTML !== text) el.innerHTML = text;
  } else if (el.textContent !== text) {
    el.textContent = text;
  }
}

/** A value with its unit in smaller type: "13.30 <small>cm/s</small>". */
function withUnit([value, unit]) {
  return unit ? `${value} <small>${unit}</small>` : value;
}

/** "1 switch", "2 switches", "1.42 M switches". */
function plural(count, one, many) {
  return `${compactCount(count)} ${count === 1 ? one : many}`;
}

/** The achieved speed: two decimals from ×1, three significant digits
 * below (×0.0312: a slow setting still reads as its speed, not ×0.00). */
function speedText(v) {
  if (!Number.isFinite(v)) return '—';
  return v >= 0.995 || v <= 0 ? formatNumber(v, 2) : `${Number(v.toPrecision(3))}`;
}

/** Method names as the readout shows them. */
const METHOD_NAMES = { dopri5: 'Dormand–Prince', rodas5p: 'Rodas5P (stiff)', auto: 'auto' };

function updateReadouts() {
  const s = app.snake;
  const stats = app.sim.stats();
  const running = METHOD_NAMES[stats.activeMethod] || stats.activeMethod;
  put('ro-method', running);
  $('ro-method').dataset.method = stats.activeMethod;
  put(
    'rs-method',
    stats.method === 'auto'
      ? `auto · ${plural(stats.methodSwitches, 'switch', 'switches')} · ${formatNumber(stats.stiffTime, 2)} s stiff`
      : 'chosen for the whole run',
  );
  const energy = app.sim.energy();
  if (energy) {
    put('ro-power', withUnit([formatNumber(energy.meanPower, 3), 'W']), true);
    put('rs-power', `|P| ${formatNumber(energy.meanAbsolutePower, 3)} W`);
    put('ro-cot', energy.costOfTransport === null ? '—' : formatNumber(energy.costOfTransport, 3));
    put('rs-cot', 'Σ|u φ̇| energy / (n m g · distance)');
  } else {
    put('ro-power', '—');
    put('rs-power', 'after one period');
    put('ro-cot', '—');
    put('rs-cot', 'after one period');
  }
  const guide = app.sim.guidance();
  const ro = $('ro-guide');
  if (!guide) {
    put('ro-guide', followsPath() ? 'no path' : 'off');
    put('rs-guide', followsPath() ? 'click two points on the view' : '');
    ro.dataset.crossTrack = '';
  } else if (followsPath()) {
    put('ro-guide', withUnit(formatLength(guide.crossTrackError)), true);
    put('rs-guide', `cross-track error · segment ${guide.segment + 1} · φ₀ ${formatNumber(guide.offsetDeg, 1)}°`);
    ro.dataset.crossTrack = String(guide.crossTrackError);
  } else {
    put('ro-guide', `${formatNumber(guide.headingRefDeg, 1)}°`);
    put('rs-guide', `heading reference · φ₀ ${formatNumber(guide.offsetDeg, 1)}°`);
    ro.dataset.crossTrack = '';
  }
  updateLimitText();
  const c = app.cost;
  put('ro-time', formatDuration(s.t));
  put(
    'rs-time',
    app.failed
      ? 'stopped'
      : app.playing
        ? Number.isFinite(app.achievedSpeed)
          ? `×${speedText(app.achievedSpeed)} real time`
          : 'measuring the speed…'
        : app.sim.busyFor() > FINISHING_MS
          ? 'paused · finishing a solver step…'
          : 'paused',
  );
  put('ro-vt', withUnit(formatVelocity(s.vt)), true);
  const dir = Math.round((Math.atan2(s.vy, s.vx) * 180) / Math.PI) || 0;
  put('rs-vt', `CM heading ${dir}°`);
  const mean = app.sim.meanForwardVelocity();
  put('ro-mean', mean === undefined ? '—' : withUnit(formatVelocity(mean)), true);
  const T = app.sim.period();
  put(
    'rs-mean',
    Number.isFinite(T)
      ? mean === undefined
        ? `after one period (${formatNumber(T, 2)} s)`
        : `period T = ${formatNumber(T, 2)} s`
      : 'no period (ω = 0)',
  );
  const dx = s.px - app.trail.x[0];
  const dy = s.py - app.trail.y[0];
  put('ro-dist', withUnit(formatLength(Math.hypot(dx, dy))), true);
  put('rs-dist', `Δx ${formatLength(dx).join(' ')}, Δy ${formatLength(dy).join(' ')}`);
  put('ro-steps', compactCount(stats.acceptedSteps));
  put('rs-steps', `${compactCount(stats.rejectedSteps)} rejected · ${compactCount(stats.rhsEvaluations)} evaluations`);
  put('ro-cost', withUnit([formatNumber(c.ema, 2), 'ms']), true);
  put('rs-cost', `max ${formatNumber(c.max, 1)} ms · ${formatNumber(c.stepsEma, 1)} steps`);
  $('rs-cost').title = `simulation: ${c.ema.toFixed(3)} ms average, ${c.max.toFixed(3)} ms max over the last 120 frames, ${c.stepsEma.toFixed(2)} solver steps per frame; drawing ${c.drawEma.toFixed(2)} ms per frame`;
}

/** The live region (role=status): written only when its text changes, and
 * at most once per LIVE_REGION_MS, so a screen reader is not flooded. */
function updateStatus(now) {
  let text = '';
  let warn = false;
  if (app.failed) {
    text = 'stopped';
    warn = true;
  } else if (!app.playing) {
    text = 'paused';
  } else if (app.behind && app.achievedSpeed < 0.9 * app.speed) {
    // Behind for a while (the achieved speed is smoothed), not one frame.
    text = `simulation slower than requested: ×${formatNumber(app.achievedSpeed, 1)} of real time`;
    warn = true;
  }
  const live = app.live;
  if (text === live.text) return;
  // What the user did (pause, play, a stop) shows at once; the rest (the
  // speed note coming and going) at most once per LIVE_REGION_MS.
  const urgent = !app.playing || app.failed || live.text === 'paused' || live.text === 'stopped';
  if (!urgent && now - live.at < LIVE_REGION_MS) return;
  live.text = text;
  live.at = now;
  live.changes++;
  const el = $('status');
  el.textContent = text;
  el.classList.toggle('warn', warn);
}

function showError(message) {
  const el = $('error');
  el.textContent = message || '';
  el.hidden = !message;
}

/** Shows or hides why the simulation stopped, with Reset beside it. */
function setFailure(failure) {
  app.failed = failure;
  const box = $('failure');
  const play = $('play');
  play.classList.toggle('stopped', !!failure);
  if (!failure) {
    box.hidden = true;
    return;
  }
  const at = `t = ${formatNumber(failure.time, 2)} s`;
  const what = {
    diverged: `The simulation diverged at ${at}: the motion grew without bound.`,
    too_stiff: `The simulation stopped at ${at}: the motion became too stiff for the solver.`,
    budget: `The simulation stopped at ${at}: it used up its budget of solver steps.`,
  }[failure.kind] || `The simulation stopped at ${at}: ${failure.message}.`;
  $('failure-text').textContent = `${what} Change the last parameter back and press Reset, or start again from the paper's values.`;
  box.hidden = false;
}

// -------------------------------------------------------------- simulation

/** Asks the worker for the next frame (unless it is still working on
 * the last one): when playing, it advances by the real time since its
 * last frame times the time speed, in chunks of solver steps with the
 * clock read between them, within FRAME_BUDGET_MS of work (plus at most
 * one step: no minimum number of steps, so a slow (stiff, many-link)
 * setting slows the simulation down, never the page); it posts its state
 * back (`receiveState`). Then draws from the last state received. */
function simulate() {
  app.sim.frame(app.playing && !app.failed, app.speed, FRAME_BUDGET_MS);
  readSnake();
  record();
}

/** A state from the worker: its cost, a failure, the end of the path. */
function receiveState(m) {
  const w = m.work;
  app.msPerStep = w.msPerStep;
  if (w.ms > 0 || w.steps > 0) {
    const c = app.cost;
    c.frames++;
    c.last = w.ms;
    c.steps = w.steps;
    const a = c.frames < 10 ? 0.5 : 0.05;
    c.ema += (w.ms - c.ema) * a;
    c.stepsEma += (w.steps - c.stepsEma) * a;
    c.maxWindow.push(w.ms);
    if (c.maxWindow.length > 120) c.maxWindow.shift();
    c.max = Math.max(...c.maxWindow);
    app.behind = !w.reached;
    app.achievedSpeed = w.achievedSpeed;
  }
  if (m.failure && !app.failed) {
    app.playing = false;
    setFailure(m.failure);
    syncPlayButton();
  }
  if (m.stoppedAt !== undefined && app.playing) {
    // The run ended at the end of its path (stop at the end): paused, said
    // in the message box, Reset starts again.
    app.playing = false;
    app.behind = false;
    syncPlayButton();
    showError(`The snake reached the end of the path at t = ${formatNumber(m.stoppedAt, 2)} s and stopped (stop at the end is on). Reset starts again.`);
  }
}

let lastNow = null;
function frame(now) {
  const wallDt = lastNow === null ? 0 : Math.max(0, (now - lastNow) / 1000);
  const dt = Math.min(MAX_FRAME_DT, wallDt);
  lastNow = now;
  simulate();
  const t0 = performance.now();
  const cam = app.camera;
  cam.smooth = !reducedMotion.matches;
  cam.track(app.snake.px, app.snake.py, dt);
  // Drawn again only when something drawn changed (a new state, the
  // camera, the view's size, an input), so that a slow solver leaves the
  // machine's cores to the worker.
  const canvas = $('view');
  const look = `${app.sim.version} ${cam.x} ${cam.y} ${cam.zoom} ${canvas.clientWidth}×${canvas.clientHeight} ${app.inputs}`;
  const fresh = look !== app.drawnLook;
  app.drawnLook = look;
  if (fresh) draw();
  app.cost.drawEma += (performance.now() - t0 - app.cost.drawEma) * 0.05;
  if (app.results) app.results.frame(fresh); // Results (export.js): joint plots, recording
  updateReadouts();
  updateStatus(now);
  $('follow').hidden = app.camera.follow;
  requestAnimationFrame(frame);
}

/** Draws the view and the plots from the state received last. */
function draw() {
  const path = pathToDraw();
  app.view = drawView($('view'), app.camera, app.snake, app.trail, path, worldToDraw());
  drawVelocityPlot($('plot-v'), app.hist, app.snake.t, PLOT_SPAN);
  drawPathPlot($('plot-path'), app.trail, app.snake, path);
  const following = followsPath();
  $('fig-e').hidden = !following;
  if (following) app.errorRange = drawErrorPlot($('plot-e'), app.ehist, app.snake.t, PLOT_SPAN);
  if (app.guideKind === 'heading') updateDial();
}

// ---------------------------------------------------------------- controls

/** "30°", "3 N·s/m", "5". */
function withRangeUnit(v, unit) {
  if (!unit) return `${v}`;
  return unit === '°' ? `${v}°` : `${v} ${unit}`;
}

/** Shows (or, with null, clears) the message beside a field. */
function fieldMessage(ctl, message) {
  const msg = ctl.querySelector('.msg');
  const number =
    ctl.querySelector('input[type="number"]') || ctl.querySelector('select') || ctl.querySelector('input[type="checkbox"]');
  if (message) {
    msg.textContent = message;
    msg.hidden = false;
    number.setAttribute('aria-invalid', 'true');
  } else {
    msg.textContent = '';
    msg.hidden = true;
    number.removeAttribute('aria-invalid');
  }
}

/** The plain reason a value is refused, or null when it is in range. */
function rangeProblem(ctl, v) {
  const r = app.ranges[ctl.dataset.key];
  if (!r) return null;
  const ok = Number.isFinite(v) && v >= r.min && v <= r.max && (!r.integer || Number.isInteger(v));
  if (ok) return null;
  const label = ctl.dataset.label || ctl.dataset.key;
  const kind = r.integer ? 'a whole number' : 'a number';
  // Only a value beyond an end is explained by why the range ends there.
  const inside = Number.isFinite(v) && v >= r.min && v <= r.max;
  const explains = !inside && (!(v < r.min) || r.min === -r.max);
  const why = explains ? `: ${r.why}` : '';
  // "from 0° to 90°", "from 0 to 100 N·s/m".
  const from = r.unit === '°' ? withRangeUnit(r.min, r.unit) : `${r.min}`;
  return `${label} must be ${kind} from ${from} to ${withRangeUnit(r.max, r.unit)}${why}.`;
}

// ------------------------------------------------------------------ words

/** What the page calls a scenario key (the core's messages name keys). */
const KEY_WORDS = {
  'robot.links': 'n',
  'gait.applied_to': 'the gait form',
  'gait.amplitude_deg': 'α',
  'gait.angular_frequency': 'ω',
  'gait.phase_shift_deg': 'β',
  'gait.offset_deg': 'γ',
  'friction.ct': 'cₜ',
  'friction.cn': 'cₙ',
  'friction.model': 'the friction model',
  'controller.kind': 'the controller',
  'controller.kp': 'kₚ',
  'controller.kd': 'k_d',
  'guidance.kind': 'guidance',
  'guidance.heading_deg': 'θ̄ref',
  'guidance.waypoints': 'the waypoints',
  'solver.method': 'the solver method',
  'friction.mu_t': 'μₜ',
  'friction.mu_n': 'μₙ',
  'friction.smoothing_velocity': 'ε',
  'controller.max_torque': 'the torque limit',
  'actuator.stall_torque': 'the stall torque',
  'actuator.no_load_speed': 'the no-load speed',
  'actuator.max_power': 'the power limit',
  'joints.max_angle_deg': 'the joint stop φmax',
  'guidance.lookahead': 'the lookahead Δ',
  'guidance.heading_gain': 'the gain k_θ',
  'guidance.integral_gain': 'the ILOS gain σ',
  'guidance.stop_at_end': 'stop at the end',
  'initial.px': 'the start x',
  'initial.py': 'the start y',
  'initial.heading_deg': 'the start heading',
  'terrain.slope_deg': 'the slope σ',
  'terrain.downhill_deg': 'the downhill direction ψ',
  'robot.radius': 'the link radius',
  'gait.kind': 'the envelope',
  'gait.ramp_time': 'the ramp-in time',
  'actuator.time_constant': 'the torque lag',
  'guidance.max_offset_deg': 'the largest φ₀',
  'contact.stiffness': 'the contact stiffness k',
  'contact.damping': 'the contact damping c',
  'contact.friction': 'the peg friction μₒ',
  'friction.link_torque': 'the link friction torque',
  'robot.half_length': 'the half length l',
  'robot.mass': 'the link mass m',
  'robot.inertia': 'the link inertia J',
  'joints.stop_stiffness': 'the stop stiffness',
  'joints.stop_damping': 'the stop damping',
  'solver.rtol': 'the relative tolerance',
  'solver.atol': 'the absolute tolerance',
  'solver.max_steps': 'the step budget',
  'solver.max_step': 'the largest step',
  'solver.step_controller': 'the step controller',
  'solver.dynamics': 'the dynamics',
  'friction.gravity': 'g',
};

/** A select's value as its option reads ("link angles"), or null when
 * the key has no select on the page. */
function valueWords(key, value) {
  const select = key === 'guidance.kind' ? $('guide-kind') : document.querySelector(`.ctl[data-key="${key}"] select`);
  if (!select) return null;
  const option = [...select.options].find((o) => o.value === String(value));
  return option ? option.textContent.replace(/\s*\(.*\)\s*$/, '') : String(value);
}

/** A number with the unit of its key: "20°", "3 N·s/m". */
function numberWords(key, text) {
  const r = app.ranges[key];
  return r ? withRangeUnit(text, r.unit) : text;
}

/** Rewrites a message of the core's in the page's terms: `gait.offset_deg
 * = 20` → `γ = 20°`, `gait.applied_to = "links"` → `link angles`, any other
 * key by its name on the page. */
function pageWords(message) {
  return message
    .replace(/\b([a-z_]+\.[a-z_]+) = "([^"]*)"/g, (m, key, v) => {
      const w = valueWords(key, v);
      return w === null ? `${KEY_WORDS[key] || key} ${v}` : w;
    })
    .replace(/\b([a-z_]+\.[a-z_]+) = (-?[\d.]+(?:e[-+]?\d+)?)/g, (m, key, v) =>
      KEY_WORDS[key] ? `${KEY_WORDS[key]} = ${numberWords(key, v)}` : m,
    )
    .replace(/\(guidance\.kind is not "none"\)/g, '')
    .replace(/\b([a-z_]+\.[a-z_]+)\b/g, (m, key) => KEY_WORDS[key] || m)
    .replace(/\s+([:,.])/g, '$1')
    .replace(/\s{2,}/g, ' ');
}

/** Notes of the core's that the page says in its own sentence. */
function noteWords(w) {
  const v = app.sim.get(w.key);
  if (w.key === 'gait.offset_deg' && /cancels in the link form/.test(w.message)) {
    return `γ = ${numberWords(w.key, v)} does nothing with link angles: γ cancels in the link form, so the run is the same as with γ = 0°. Choose joint angles as the gait form to steer with γ`;
  }
  if (w.key === 'gait.offset_deg' && /guidance/.test(w.message)) {
    return `γ = ${numberWords(w.key, v)} does nothing while guidance is on: the guidance's offset φ₀ replaces it`;
  }
  return pageWords(w.message);
}

/** A refusal of the core's in the page's words. */
function refusalWords(message) {
  if (/no_load_speed/.test(message) && /stall_torque/.test(message)) {
    return 'The no-load speed needs a stall torque (the motor\'s torque falls from the stall torque at rest to 0 at the no-load speed): set the stall torque first, or remove the no-load speed';
  }
  if (/penetrat|overlap|inside (an|the) (obstacle|wall)/i.test(message) && /obstacle|wall|peg/i.test(message)) {
    return 'The snake\'s start pose would overlap a peg or a wall: move the start (Robot tab) or the obstacle';
  }
  if (/^guidance needs gait\.applied_to/.test(message)) {
    return 'Guidance steers through the joint angles, so the gait form stays joint angles while guidance is on (set guidance to none first)';
  }
  return pageWords(message);
}

/** The value in force, as the field shows it. */
function currentText(ctl) {
  const r = app.ranges[ctl.dataset.key];
  const v = app.sim.get(ctl.dataset.key);
  if (v === undefined) {
    if (ctl.classList.contains('opt')) return 'none';
    const d = defaultValue(ctl);
    if (d !== undefined) return `${r ? withRangeUnit(Number(d.toPrecision(4)), r.unit) : d} (the default)`;
  }
  if (typeof v === 'boolean') return v ? 'on' : 'off';
  const words = valueWords(ctl.dataset.key, v);
  if (words !== null) return words;
  return r ? withRangeUnit(v, r.unit) : `${v}`;
}

/** Applies a parameter change; on a refusal shows the reason beside the
 * field and keeps the value in force. */
function apply(ctl, value) {
  const key = ctl.dataset.key;
  try {
    let restarted = app.sim.set(key, value);
    fieldMessage(ctl, null);
    if ('restart' in ctl.dataset && !restarted) {
      // The start pose: only a start from it shows it.
      app.sim.reset();
      restarted = true;
    }
    if (restarted) {
      app.restarts++;
      clearHistory();
    }
    if (ctl.classList.contains('opt') || ctl.classList.contains('check')) syncField(ctl);
    // A default that follows the robot (the lookahead: its length 2nl)
    // shows the new robot's.
    if (key.startsWith('robot.')) {
      for (const c of document.querySelectorAll('.ctl[data-default="length"]')) if (c !== ctl) syncField(c);
    }
    afterChange();
    return true;
  } catch (e) {
    // The core's message without its source prefix ("sim.set: "), in the
    // page's words; a select goes back to the value in force.
    const reason = refusalWords(e.message.replace(/^sim\.set: /, ''));
    const select = ctl.querySelector('select');
    if (select) select.value = app.sim.get(key);
    const box = ctl.querySelector('input[type="checkbox"]');
    if (box) box.checked = app.sim.get(key) !== undefined && app.sim.get(key) !== false;
    fieldMessage(ctl, `${reason}. Still ${currentText(ctl)}.`);
    return false;
  }
}

/** Sets a control's inputs to the value in force. */
function syncField(ctl) {
  const value = app.sim.get(ctl.dataset.key);
  const range = ctl.querySelector('input[type="range"]');
  const number = ctl.querySelector('input[type="number"]');
  const select = ctl.querySelector('select');
  const box = ctl.querySelector('input[type="checkbox"]');
  if (select) select.value = value;
  if (box) box.checked = value !== undefined && value !== false;
  if (value === undefined && (range || number)) {
    // An optional key left out: a limit that is off ("none"), or a key
    // whose default follows from others (the lookahead: the robot's length).
    const d = ctl.classList.contains('opt') ? undefined : defaultValue(ctl);
    if (number) {
      number.value = '';
      number.placeholder = d === undefined ? 'none' : `${Number(d.toPrecision(4))}`;
    }
    if (range) {
      range.value = d === undefined ? range.max : d;
      range.setAttribute('aria-valuetext', d === undefined ? 'none' : `${Number(d.toPrecision(4))} (the default)`);
    }
    ctl.classList.toggle('off', ctl.classList.contains('opt'));
  } else {
    if (range) {
      range.value = value;
      range.removeAttribute('aria-valuetext');
    }
    if (number) number.value = value;
    ctl.classList.remove('off');
  }
  fieldMessage(ctl, null);
}

/** The value a key left out takes (shown, not set): the lookahead Δ is
 * the robot's length 2nl, the ILOS gain 0.2 (`data-default`). */
function defaultValue(ctl) {
  const d = ctl.dataset.default;
  if (d === undefined) return undefined;
  if (d === 'length') return 2 * app.sim.links() * app.sim.halfLength();
  return Number(d);
}

/** Makes every control show the value in force in the simulation's
 * scenario: the one path for that, also after a scenario is loaded whole
 * (a TOML file, a link): fields, sliders, selects, ticks, the guidance
 * and its waypoints, the world drawn and its legend, the notes. */
function syncControls() {
  for (const ctl of document.querySelectorAll('.ctl[data-key]')) syncField(ctl);
  const kind = app.sim.get('guidance.kind');
  if (kind !== 'none') {
    // Guidance in force: its kind and its path.
    app.guideKind = kind;
    const wp = app.sim.waypoints();
    app.path = { x: [], y: [] };
    for (let i = 0; i + 1 < wp.length; i += 2) {
      app.path.x.push(wp[i]);
      app.path.y.push(wp[i + 1]);
    }
  } else if (!followsPath() || app.path.x.length >= 2) {
    // (A path being placed, fewer than two points, is the page's.)
    app.guideKind = 'none';
  }
  $('guide-kind').value = app.guideKind;
  showGuidance();
  refreshWorld();
  updateWarnings();
}
app.syncControls = syncControls;

/** After any change of the scenario: the defaults shown by keys left out
 * that follow from others (the lookahead: the robot's length, so a change
 * of n or l moves it), the world drawn and the notes. */
function afterChange() {
  for (const ctl of document.querySelectorAll('.ctl[data-key][data-default]')) {
    if (app.sim.get(ctl.dataset.key) === undefined) syncField(ctl);
  }
  refreshWorld();
  updateWarnings();
}

/** Keys the page keeps for itself: the placed waypoints stay in the
 * scenario while fewer than two make no path (guidance then "none"), which
 * the guidance readout already says ("no path"); a note on them would be
 * about the page's bookkeeping, not about a setting of the user's. */
const PAGE_KEPT = new Set(['guidance.waypoints']);

/** "Note: <the core's message>." */
const noteText = (m) => `Note: ${m}${/[.!?]$/.test(m) ? '' : '.'}`;

/** Shows the core's notes on the scenario in force (`sim.warnings()`:
 * settings that do nothing, e.g. γ with the link form): each beside the
 * field of its key (so it shows and hides with it), the others in the box
 * under the buttons; rewritten only when they change. */
function updateWarnings() {
  const list = app.sim.warnings();
  const text = JSON.stringify(list);
  if (app.warningsText === text) return;
  app.warningsText = text;
  app.warnings = list;
  const byHome = new Map();
  const general = [];
  for (const w of list) {
    if (PAGE_KEPT.has(w.key)) continue;
    const ctl = document.querySelector(`.ctl[data-key="${w.key}"]`);
    const home = ctl && ctl.querySelector('.warn');
    const words = noteWords(w);
    if (home) byHome.set(home, [...(byHome.get(home) || []), words]);
    else general.push(words);
  }
  for (const el of document.querySelectorAll('.warn')) {
    const messages = byHome.get(el) || [];
    el.textContent = messages.map(noteText).join(' ');
    el.hidden = messages.length === 0;
  }
  const box = $('warnings');
  box.replaceChildren(
    ...general.map((m) => {
      const p = document.createElement('p');
      p.textContent = noteText(m);
      return p;
    }),
  );
  box.hidden = general.length === 0;
}

/** Adds to every field its range (min/max, tooltip) and a message slot tied
 * to it with aria-describedby. */
function prepareFields() {
  for (const ctl of document.querySelectorAll('.ctl[data-key]')) {
    const input =
      ctl.querySelector('input[type="number"]') || ctl.querySelector('select') || ctl.querySelector('input[type="checkbox"]');
    const msg = document.createElement('p');
    msg.className = 'msg';
    msg.id = `msg-${input.id}`;
    msg.hidden = true;
    ctl.append(msg);
    // A slot for the core's note about this key (see updateWarnings).
    const warn = document.createElement('p');
    warn.className = 'warn';
    warn.id = `warn-${input.id}`;
    warn.hidden = true;
    ctl.append(warn);
    const described = [input.getAttribute('aria-describedby'), msg.id, warn.id].filter(Boolean).join(' ');
    input.setAttribute('aria-describedby', described);
    const r = app.ranges[ctl.dataset.key];
    // The slider covers exactly the field's range, so that it never shows
    // (or, nudged, sets) a value other than the one in force.
    const slider = ctl.querySelector('input[type="range"]');
    if (r && slider) {
      slider.min = r.min;
      slider.max = r.max;
      if (r.integer) slider.step = 1;
    }
    if (r && input.type === 'number') {
      input.min = r.min;
      input.max = r.max;
      const label = ctl.querySelector('label');
      const hint = ctl.dataset.hint ? `${ctl.dataset.hint}; ` : '';
      input.title = `${ctl.dataset.label}: ${hint}${withRangeUnit(r.min, r.unit)} to ${withRangeUnit(r.max, r.unit)}`;
      if (label && !label.title) label.title = input.title;
    }
  }
}

function bindControls() {
  for (const ctl of document.querySelectorAll('.ctl[data-key]')) {
    const range = ctl.querySelector('input[type="range"]');
    const number = ctl.querySelector('input[type="number"]');
    const select = ctl.querySelector('select');
    if (select) select.addEventListener('change', () => apply(ctl, select.value));
    const box = ctl.querySelector('input[type="checkbox"]');
    if (box && ctl.classList.contains('check')) box.addEventListener('change', () => apply(ctl, box.checked));
    if (box && ctl.classList.contains('opt')) {
      // A tick turns the limit on at the slider's value, no tick off.
      box.addEventListener('change', () => {
        // A field-only limit turns on at its field's value, or its
        // `data-on` value when the field is empty.
        const on = range ? Number(range.value) : Number(number.value.trim() || ctl.dataset.on);
        if (box.checked) apply(ctl, on);
        else unsetKey(ctl);
      });
    }
    if (range) {
      range.addEventListener('input', () => {
        if (number) number.value = range.value;
        apply(ctl, Number(range.value));
      });
    }
    if (number) {
      number.addEventListener('change', () => {
        const text = number.value.trim();
        if (number.validity.badInput) {
          fieldMessage(ctl, `Enter a number. Still ${currentText(ctl)}.`);
          return;
        }
        if (text === '') {
          // An emptied limit field removes the limit; any other emptied
          // field goes back to the value in force.
          if (ctl.classList.contains('opt')) unsetKey(ctl);
          else syncField(ctl);
          return;
        }
        const v = Number(text);
        const problem = rangeProblem(ctl, v);
        if (problem) {
          fieldMessage(ctl, `${problem} Still ${currentText(ctl)}.`);
          return;
        }
        if (apply(ctl, v) && range) range.value = text;
      });
    }
  }

  // The time speed: a slider over its logarithm and an exact field, from
  // SPEED_MIN to SPEED_MAX times real time.
  const speed = $('speed');
  const speedN = $('speed-n');
  const speedCtl = document.querySelector('[data-ctl="speed"]');
  const speedMsg = $('msg-speed-n');
  const speedWords = (v) => `×${Number(v.toPrecision(4))}`;
  const showSpeed = (message) => {
    speedMsg.textContent = message || '';
    speedMsg.hidden = !message;
    if (message) speedN.setAttribute('aria-invalid', 'true');
    else speedN.removeAttribute('aria-invalid');
  };
  const useSpeed = (v) => {
    app.speed = v;
    // The slider's value is the speed's logarithm: say the speed itself.
    speed.setAttribute('aria-valuetext', `${speedWords(v)} real time`);
    showSpeed(null);
  };
  speed.addEventListener('input', () => {
    const v = Math.min(SPEED_MAX, Math.max(SPEED_MIN, Math.pow(10, Number(speed.value))));
    useSpeed(Number(v.toPrecision(3)));
    speedN.value = String(app.speed);
  });
  speedN.addEventListener('change', () => {
    const text = speedN.value.trim();
    if (text === '' && !speedN.validity.badInput) {
      speedN.value = String(app.speed);
      showSpeed(null);
      return;
    }
    const v = Number(text);
    if (speedN.validity.badInput || !Number.isFinite(v) || v < SPEED_MIN || v > SPEED_MAX) {
      showSpeed(`The time speed must be a number from ${SPEED_MIN} to ${SPEED_MAX} (times real time). Still ${speedWords(app.speed)}.`);
      return;
    }
    useSpeed(v);
    speed.value = String(Math.log10(v));
  });
  speedCtl.dataset.min = String(SPEED_MIN);
  useSpeed(1);

  $('play').addEventListener('click', togglePlay);
  $('reset').addEventListener('click', reset);
  $('failure-reset').addEventListener('click', reset);
  $('defaults').addEventListener('click', paperValues);
  $('failure-defaults').addEventListener('click', paperValues);
  $('follow').addEventListener('click', () => {
    app.camera.follow = true;
    $('follow').hidden = true;
    $('view').focus();
  });

  bindTabs();
  bindView();
  bindGuidance();
  bindWorld();

  // Space plays or pauses, but only when no control has focus: on a
  // button, a field or a link it does what it does there.
  document.addEventListener('keydown', (e) => {
    if (e.code !== 'Space' || e.repeat) return;
    const el = e.target;
    const free = el === document.body || el === document.documentElement || el === $('view');
    if (!free) return;
    e.preventDefault();
    togglePlay();
  });
}

function togglePlay() {
  if (app.failed) {
    // Nothing to play: point at the way out.
    $('failure-reset').focus();
    return;
  }
  app.playing = !app.playing;
  // The worker stops after the step in progress; the next frame after Play
  // starts its clock again.
  if (!app.playing) app.sim.pause();
  syncPlayButton();
  // The readout says "paused" now, not at the next frame (which a busy
  // main thread may not reach for a while).
  updateReadouts();
}

function reset() {
  app.sim.reset();
  showError(null);
  clearHistory();
  app.camera.zoom = 1;
  app.playing = true;
  syncPlayButton();
}

function paperValues() {
  app.sim.adopt(newSimulation());
  syncControls();
  app.guideKind = 'none';
  app.path = { x: [], y: [] };
  $('guide-kind').value = 'none';
  applyGuidance();
  showError(null);
  clearHistory();
  app.camera.zoom = 1;
  app.playing = true;
  syncPlayButton();
}

// ---------------------------------------------------------------- guidance

/** The path for the view: the placed waypoints, with the active segment
 * while the snake follows them. */
function pathToDraw() {
  if (!followsPath() || app.path.x.length === 0) return null;
  const g = app.path.x.length >= 2 ? app.sim.guidance() : undefined;
  return { x: app.path.x, y: app.path.y, active: g ? g.segment : -1, selected: app.selectedWaypoint };
}

/** Puts the page's guidance choice into the simulation (the core validates
 * it); guidance needs the joint gait form, so that is set first. */
function applyGuidance() {
  const ctl = document.querySelector('[data-ctl="guide"]');
  const sim = app.sim;
  const kind = app.guideKind;
  try {
    if (kind !== 'none' && sim.get('gait.applied_to') !== 'joints') {
      sim.set('gait.applied_to', 'joints');
      syncField(document.querySelector('[data-key="gait.applied_to"]'));
    }
    if (kind === 'path' || kind === 'integral_path') {
      if (app.path.x.length >= 2) {
        sim.setWaypoints(Float64Array.from(app.path.x), Float64Array.from(app.path.y));
        sim.set('guidance.kind', kind);
      } else {
        sim.set('guidance.kind', 'none');
      }
    } else {
      sim.set('guidance.kind', kind);
    }
    fieldMessage(ctl, null);
  } catch (e) {
    fieldMessage(ctl, refusalWords(e.message.replace(/^sim\.set: /, '')));
  }
  updateWarnings();
  showGuidance();
}

/** Shows the guidance controls of the kind chosen. */
function showGuidance() {
  const kind = app.guideKind;
  $('guide-heading').hidden = kind !== 'heading';
  $('dial-wrap').hidden = kind !== 'heading';
  if (kind === 'heading') updateDial();
  $('guide-path').hidden = !followsPath();
  $('legend-path').hidden = !followsPath();
  $('view').parentElement.classList.toggle('placing', followsPath() || app.pegTool || app.wallTool);
  const m = app.path.x.length;
  if (app.selectedWaypoint >= m) app.selectedWaypoint = -1;
  const sel = app.selectedWaypoint;
  $('path-count').textContent = `${m} waypoint${m === 1 ? '' : 's'}${sel >= 0 ? ` · number ${sel + 1} selected` : ''}`;
  $('path-undo').disabled = m === 0;
  $('path-delete').disabled = sel < 0;
  $('path-clear').disabled = m === 0;
}

/** Removes the last waypoint placed. */
function undoWaypoint() {
  if (app.path.x.length === 0) return;
  app.path.x.pop();
  app.path.y.pop();
  applyGuidance();
}

/** Removes the selected waypoint. */
function deleteSelectedWaypoint() {
  const i = app.selectedWaypoint;
  if (i < 0 || i >= app.path.x.length) return;
  app.path.x.splice(i, 1);
  app.path.y.splice(i, 1);
  app.selectedWaypoint = -1;
  applyGuidance();
}

function bindGuidance() {
  const select = $('guide-kind');
  const msg = document.createElement('p');
  msg.className = 'msg';
  msg.id = 'msg-guide-kind';
  msg.hidden = true;
  document.querySelector('[data-ctl="guide"]').append(msg);
  select.setAttribute('aria-describedby', `guide-note ${msg.id}`);
  select.addEventListener('change', () => {
    app.guideKind = select.value;
    applyGuidance();
  });
  $('path-clear').addEventListener('click', () => {
    app.path = { x: [], y: [] };
    app.selectedWaypoint = -1;
    applyGuidance();
  });
  $('path-undo').addEventListener('click', undoWaypoint);
  $('path-delete').addEventListener('click', deleteSelectedWaypoint);
  bindDial();
  applyGuidance();
}

// ------------------------------------------------------------ heading dial

/** Points the dial's arrows at the heading reference θ̄_ref (the value of
 * `guidance.heading_deg` in force, the core's reference in heading mode)
 * and the mean heading θ̄ now, and keeps its slider semantics in step
 * (written only on change). */
function updateDial() {
  const value = Number(app.sim.get('guidance.heading_deg'));
  const refDeg = wrapDeg(value);
  const nowDeg = wrapDeg((app.sim.heading() * 180) / Math.PI);
  const dial = $('dial');
  // SVG y points down: a counter-clockwise angle is a negative rotation.
  const rot = (el, deg) => {
    const v = `rotate(${(-deg).toFixed(2)})`;
    if (el.getAttribute('transform') !== v) el.setAttribute('transform', v);
  };
  rot($('dial-ref'), refDeg);
  rot($('dial-now'), nowDeg);
  dial.dataset.refDeg = String(refDeg);
  dial.dataset.headingDeg = String(nowDeg);
  const valueText = `${formatNumber(value, 0)}°`;
  if (dial.getAttribute('aria-valuenow') !== String(value)) dial.setAttribute('aria-valuenow', String(value));
  if (dial.getAttribute('aria-valuetext') !== valueText) dial.setAttribute('aria-valuetext', valueText);
  put('dial-ref-out', `${formatNumber(refDeg, 0)}°`);
  put('dial-now-out', `${formatNumber(nowDeg, 0)}°`);
}

/** Sets the heading reference from the dial (°, wrapped to (−180, 180]),
 * through the same path as the field, and keeps the field in sync. */
function setHeadingFromDial(deg) {
  const ctl = $('guide-heading');
  const v = wrapDeg(Math.round(deg));
  if (apply(ctl, v)) syncField(ctl);
  updateDial();
}

function bindDial() {
  const dial = $('dial');
  const angleAt = (e) => {
    const r = dial.getBoundingClientRect();
    const dx = e.clientX - (r.left + r.width / 2);
    const dy = e.clientY - (r.top + r.height / 2);
    return (Math.atan2(-dy, dx) * 180) / Math.PI;
  };
  let dragging = false;
  dial.addEventListener('pointerdown', (e) => {
    dragging = true;
    dial.setPointerCapture(e.pointerId);
    dial.focus();
    setHeadingFromDial(angleAt(e));
    e.preventDefault();
  });
  dial.addEventListener('pointermove', (e) => {
    if (dragging) setHeadingFromDial(angleAt(e));
  });
  const end = () => {
    dragging = false;
  };
  dial.addEventListener('pointerup', end);
  dial.addEventListener('pointercancel', end);
  dial.addEventListener('keydown', (e) => {
    const value = Number(app.sim.get('guidance.heading_deg'));
    const step = { ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1, PageUp: 15, PageDown: -15 }[e.key];
    if (step !== undefined) setHeadingFromDial(value + step);
    else if (e.key === 'Home') setHeadingFromDial(0);
    else return;
    e.preventDefault();
  });
}

/** Tabs of the control groups (shown on narrow screens only). */
function bindTabs() {
  const panel = document.querySelector('.panel');
  const tabs = [...panel.querySelectorAll('[role="tab"]')];
  panel.dataset.tabs = '';
  const select = (tab, focus) => {
    for (const t of tabs) {
      const on = t === tab;
      t.setAttribute('aria-selected', String(on));
      t.tabIndex = on ? 0 : -1;
      $(t.getAttribute('aria-controls')).classList.toggle('active', on);
    }
    if (focus) tab.focus();
  };
  tabs.forEach((tab, i) => {
    tab.addEventListener('click', () => select(tab, false));
    tab.addEventListener('keydown', (e) => {
      const to = { ArrowRight: i + 1, ArrowLeft: i - 1, Home: 0, End: tabs.length - 1 }[e.key];
      if (to === undefined) return;
      e.preventDefault();
      select(tabs[(to + tabs.length) % tabs.length], true);
    });
  });
  select(tabs[0], false);
}

/** Pan, zoom and follow on the top view: mouse (drag, wheel, double-click),
 * touch (one finger scrolls the page, two pan, pinch zooms), keys. */
function bindView() {
  const view = $('view');
  const cam = app.camera;
  const scale = () => {
    const rect = view.getBoundingClientRect();
    return { s: cam.scale(rect.width, rect.height, 2 * app.snake.l * app.snake.n), rect };
  };
  const panBy = (dxPx, dyPx) => {
    const { s } = scale();
    cam.follow = false;
    cam.x -= dxPx / s;
    cam.y += dyPx / s;
  };
  /** Zooms by `factor`; about the screen point (clientX, clientY) when the
   * camera is not following, about the view's centre when it is. */
  const zoomBy = (factor, clientX, clientY) => {
    const { s, rect } = scale();
    const zoom = Math.min(20, Math.max(0.05, cam.zoom * factor));
    if (!cam.follow && clientX !== undefined) {
      const ox = clientX - rect.left - rect.width / 2;
      const oy = clientY - rect.top - rect.height / 2;
      const s2 = (s * zoom) / cam.zoom;
      const wx = cam.x + ox / s;
      const wy = cam.y - oy / s;
      cam.x = wx - ox / s2;
      cam.y = wy + oy / s2;
    }
    cam.zoom = zoom;
  };
  app.zoomBy = zoomBy;

  /** World point (m) under a screen point. */
  const toWorld = (clientX, clientY) => {
    const { s, rect } = scale();
    return {
      x: cam.x + (clientX - rect.left - rect.width / 2) / s,
      y: cam.y - (clientY - rect.top - rect.height / 2) / s,
    };
  };
  /** The waypoint nearest a screen point within `reach` px, or -1. */
  const waypointAt = (clientX, clientY, reach = 10) => {
    const { s } = scale();
    const p = toWorld(clientX, clientY);
    let best = -1;
    let bestD = reach;
    for (let i = app.path.x.length - 1; i >= 0; i--) {
      const d = Math.hypot(app.path.x[i] - p.x, app.path.y[i] - p.y) * s;
      if (d <= bestD) {
        best = i;
        bestD = d;
      }
    }
    return best;
  };
  app.toWorld = toWorld;
  /** The peg tool at a screen point: removes the peg under it (within 8 px
   * of its edge), or adds one of the chosen radius there. */
  const pegAt = (clientX, clientY) => {
    const { s } = scale();
    const p = toWorld(clientX, clientY);
    const pegs = app.world.pegs;
    let hit = -1;
    let best = Infinity;
    for (let k = 0; k + 2 < pegs.length; k += 3) {
      const d = Math.hypot(pegs[k] - p.x, pegs[k + 1] - p.y) - pegs[k + 2];
      if (d * s <= 8 && d < best) {
        best = d;
        hit = k / 3;
      }
    }
    if (hit >= 0) removePeg(hit);
    else addPeg(p.x, p.y);
  };
  app.pegAt = pegAt;

  // A drag pans; with path guidance, a click (no motion) adds a waypoint
  // and a drag that starts on a waypoint moves it.
  let drag = null;
  // The wall tool: a press at the wall's point and a drag towards its
  // free side places it (a preview follows the pointer), by mouse or one
  // finger (the view does not scroll while the wall tool is on); a second
  // finger (a pinch) cancels it.
  let wallDrag = null;
  const wallDragTo = (e) => {
    const { s } = scale();
    const p = toWorld(e.clientX, e.clientY);
    const reach = e.pointerType === 'touch' ? 10 : 4;
    if (!wallDrag.moved && Math.hypot(e.clientX - wallDrag.x0, e.clientY - wallDrag.y0) > reach) wallDrag.moved = true;
    app.wallPreview = wallDrag.moved ? wallFrom(wallDrag.start, p, s) : null;
    return { p, s };
  };
  view.addEventListener('pointerdown', (e) => {
    if (app.wallTool) {
      if (!e.isPrimary) {
        wallDrag = null;
        app.wallPreview = null;
      } else {
        wallDrag = { id: e.pointerId, x0: e.clientX, y0: e.clientY, start: toWorld(e.clientX, e.clientY), moved: false };
      }
    }
    if (e.pointerType === 'touch') return;
    const placing = followsPath() && !app.pegTool && !app.wallTool;
    const point = placing ? waypointAt(e.clientX, e.clientY) : -1;
    drag = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, moved: false, point, placing };
    view.setPointerCapture(e.pointerId);
    view.classList.add('dragging');
  });
  view.addEventListener('pointermove', (e) => {
    if (wallDrag && e.pointerId === wallDrag.id) {
      wallDragTo(e);
      return;
    }
    if (!drag || e.pointerType === 'touch') return;
    if (!drag.moved && Math.hypot(e.clientX - drag.x0, e.clientY - drag.y0) > 4) drag.moved = true;
    if (!drag.moved) return;
    if (drag.point >= 0) {
      const p = toWorld(e.clientX, e.clientY);
      app.path.x[drag.point] = p.x;
      app.path.y[drag.point] = p.y;
      applyGuidance();
    } else {
      panBy(e.clientX - drag.x, e.clientY - drag.y);
    }
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  const endDrag = () => {
    drag = null;
    view.classList.remove('dragging');
  };
  view.addEventListener('pointerup', (e) => {
    if (wallDrag && e.pointerId === wallDrag.id) {
      const { p, s } = wallDragTo(e);
      const moved = wallDrag.moved;
      const start = wallDrag.start;
      wallDrag = null;
      app.wallPreview = null;
      if (moved) {
        // A drag: the wall from its press to its release (a first click
        // waiting for its side is forgotten).
        app.wallStart = null;
        $('wall-hint').textContent = WALL_HINT;
        app.wallDragged = performance.now();
        placeWall(start, p, s);
        return;
      }
    }
    if (drag && app.pegTool && !drag.moved && e.pointerType !== 'touch') {
      pegAt(e.clientX, e.clientY);
      return;
    }
    if (drag && app.wallTool && !drag.moved && e.pointerType !== 'touch') {
      wallAt(toWorld(e.clientX, e.clientY), scale().s);
      return;
    }
    if (drag && drag.placing && !drag.moved && e.pointerType !== 'touch') {
      if (drag.point >= 0) {
        // A click on a waypoint selects it (again: unselects).
        app.selectedWaypoint = app.selectedWaypoint === drag.point ? -1 : drag.point;
        applyGuidance();
        return;
      }
      const p = toWorld(e.clientX, e.clientY);
      app.path.x.push(p.x);
      app.path.y.push(p.y);
      applyGuidance();
    }
  });
  // On a touch screen a tap adds a waypoint, or on one (within 22 px, a
  // finger's reach) selects it; one finger still scrolls.
  view.addEventListener('click', (e) => {
    if (e.pointerType !== 'touch') return;
    // The click that may end a finger's wall drag is not a tap.
    if (app.wallDragged && performance.now() - app.wallDragged < 400) return;
    if (app.pegTool) {
      pegAt(e.clientX, e.clientY);
      return;
    }
    if (app.wallTool) {
      wallAt(toWorld(e.clientX, e.clientY), scale().s);
      return;
    }
    if (!followsPath()) return;
    const hit = waypointAt(e.clientX, e.clientY, 22);
    if (hit >= 0) {
      app.selectedWaypoint = app.selectedWaypoint === hit ? -1 : hit;
      applyGuidance();
      return;
    }
    const p = toWorld(e.clientX, e.clientY);
    app.path.x.push(p.x);
    app.path.y.push(p.y);
    applyGuidance();
  });
  view.addEventListener('pointerup', endDrag);
  view.addEventListener('pointercancel', (e) => {
    if (wallDrag && e.pointerId === wallDrag.id) {
      wallDrag = null;
      app.wallPreview = null;
    }
    endDrag();
  });
  view.addEventListener('dblclick', () => {
    cam.follow = true;
  });
  view.addEventListener(
    'wheel',
    (e) => {
      e.preventDefault();
      zoomBy(Math.exp(-e.deltaY * 0.0015), e.clientX, e.clientY);
    },
    { passive: false },
  );

  // Two fingers: pan by the midpoint's motion, zoom by the spread. One
  // finger is left to the browser (touch-action: pan-x pan-y): it scrolls.
  let pinch = null;
  const two = (e) => {
    const [a, b] = [e.touches[0], e.touches[1]];
    return {
      x: (a.clientX + b.clientX) / 2,
      y: (a.clientY + b.clientY) / 2,
      d: Math.hypot(a.clientX - b.clientX, a.clientY - b.clientY),
    };
  };
  view.addEventListener(
    'touchstart',
    (e) => {
      if (e.touches.length < 2) return;
      e.preventDefault();
      pinch = { ...two(e), moved: false };
    },
    { passive: false },
  );
  view.addEventListener(
    'touchmove',
    (e) => {
      if (!pinch || e.touches.length < 2) return;
      e.preventDefault();
      const now = two(e);
      if (!pinch.moved && Math.hypot(now.x - pinch.x, now.y - pinch.y) > 8) pinch.moved = true;
      if (pinch.moved) panBy(now.x - pinch.x, now.y - pinch.y);
      if (pinch.d > 0 && now.d > 0) zoomBy(now.d / pinch.d, now.x, now.y);
      pinch = { ...now, moved: pinch.moved };
    },
    { passive: false },
  );
  const endPinch = (e) => {
    if (e.touches.length < 2) pinch = null;
  };
  view.addEventListener('touchend', endPinch);
  view.addEventListener('touchcancel', endPinch);

  view.addEventListener('keydown', (e) => {
    const { rect } = scale();
    const stepPx = 0.1 * Math.min(rect.width, rect.height);
    const actions = {
      ArrowLeft: () => panBy(stepPx, 0),
      ArrowRight: () => panBy(-stepPx, 0),
      ArrowUp: () => panBy(0, stepPx),
      ArrowDown: () => panBy(0, -stepPx),
      '+': () => zoomBy(1.25),
      '=': () => zoomBy(1.25),
      '-': () => zoomBy(0.8),
      f: () => {
        cam.follow = true;
      },
      F: () => {
        cam.follow = true;
      },
      0: () => {
        cam.follow = true;
        cam.zoom = 1;
      },
      Home: () => {
        cam.follow = true;
        cam.zoom = 1;
      },
      // Path following: Delete removes the selected waypoint, Backspace
      // the last one.
      Delete: () => deleteSelectedWaypoint(),
      Backspace: () => undoWaypoint(),
    };
    const action = actions[e.key];
    if (!action) return;
    e.preventDefault();
    action();
  });
}

// ------------------------------------------------------------------ world

/** Removes an optional key (a limit): "none" again. */
function unsetKey(ctl) {
  try {
    const restarted = app.sim.unset(ctl.dataset.key);
    if (restarted) {
      app.restarts++;
      clearHistory();
    }
    syncField(ctl);
    afterChange();
  } catch (e) {
    syncField(ctl);
    fieldMessage(ctl, `${refusalWords(e.message.replace(/^sim\.set: /, ''))}. Still ${currentText(ctl)}.`);
  }
}

/** A number as TOML takes it (always with a decimal point or exponent). */
function tomlNumber(v) {
  const t = String(v);
  return /[.eE]/.test(t) ? t : `${t}.0`;
}

/** What the legend says of a patch's friction: its model and the
 * coefficients of that model in force there (the patch's, or the ground's
 * where the patch does not set one): "Coulomb, μₜ 0.02, μₙ 0.1". */
function patchWords(p) {
  const sim = app.sim;
  const model = p.model || sim.get('friction.model');
  const names = { viscous: 'viscous', coulomb: 'Coulomb', viscous_coulomb: 'viscous + Coulomb' };
  const value = (own, key) => (own !== null && own !== undefined ? own : Number(sim.get(key)));
  const fmt = (v) => `${Number(v.toPrecision(4))}`;
  const parts = [names[model] || model];
  if (model !== 'coulomb') {
    parts.push(`cₜ ${fmt(value(p.ct, 'friction.ct'))} N·s/m`, `cₙ ${fmt(value(p.cn, 'friction.cn'))} N·s/m`);
  }
  if (model !== 'viscous') {
    parts.push(`μₜ ${fmt(value(p.muT, 'friction.mu_t'))}`, `μₙ ${fmt(value(p.muN, 'friction.mu_n'))}`);
    if (p.smoothingVelocity !== null) parts.push(`ε ${fmt(p.smoothingVelocity)} m/s`);
  }
  return parts.join(', ');
}

/** Reads the world in force from the simulation (after every change) and
 * updates its legend, the patch list and the counts. */
function refreshWorld() {
  const sim = app.sim;
  const w = app.world;
  w.pegs = sim.obstacles();
  w.listed = sim.listedObstacles();
  w.walls = sim.walls();
  w.patches = sim.patches().map((p, i) => ({ ...p, label: `patch ${i + 1}: ${patchWords(p)}` }));
  const pegs = w.pegs.length / 3;
  const walls = w.walls.length / 4;
  const limits = ['controller.max_torque', 'actuator.stall_torque', 'actuator.max_power', 'joints.max_angle_deg'].some(
    (k) => sim.get(k) !== undefined,
  );
  w.hasLimits = limits;
  $('legend-pegs').hidden = pegs === 0 && walls === 0;
  $('legend-force').hidden = pegs === 0 && walls === 0;
  $('legend-limit').hidden = !limits;
  $('legend-slope').hidden = !(Number(sim.get('terrain.slope_deg')) > 0);
  const lattice = pegs - w.listed;
  const count = [
    pegs === 0 ? 'No pegs' : `${compactCount(pegs)} peg${pegs === 1 ? '' : 's'}${lattice > 0 ? ` (${compactCount(lattice)} in a lattice)` : ''}`,
    walls === 0 ? 'no walls' : `${walls} wall${walls === 1 ? '' : 's'}`,
  ].join(', ');
  put('world-count', `${count}.`);
  $('peg-clear').disabled = pegs === 0;
  const legend = $('patch-legend');
  const items = w.patches.map((p, i) => {
    const li = document.createElement('li');
    const sw = document.createElement('i');
    sw.className = 'sw patch';
    sw.style.background = patchColor(i)[1];
    li.append(sw, document.createTextNode(p.label));
    return li;
  });
  if (items.length === 0) {
    const li = document.createElement('li');
    li.className = 'hint';
    li.textContent = 'No patches: the same ground everywhere.';
    items.push(li);
  }
  const text = items.map((li) => li.textContent).join('|');
  if (legend.dataset.text !== text) {
    legend.dataset.text = text;
    legend.replaceChildren(...items);
  }
}
app.refreshWorld = refreshWorld;

/** The world for the view: what refreshWorld read, and the contact forces
 * and joints at a limit now (from the simulation, this frame). */
function worldToDraw() {
  const w = app.world;
  const sim = app.sim;
  return {
    pegs: w.pegs,
    walls: w.walls,
    wallStart: app.wallTool ? app.wallStart : null,
    wallPreview: app.wallTool ? app.wallPreview : null,
    patches: w.patches,
    contacts: w.pegs.length || w.walls.length ? sim.contacts() : null,
    limits: w.hasLimits ? sim.jointLimits() : null,
    slopeDeg: Number(sim.get('terrain.slope_deg')),
    downhillDeg: Number(sim.get('terrain.downhill_deg')),
  };
}

/** The text alternative of the limit colour: which joints are at their
 * torque or angle limit now. */
function updateLimitText() {
  if (!app.world.hasLimits) {
    put('limit-now', 'No limit set.');
    return;
  }
  const lim = app.sim.jointLimits();
  const torque = [];
  const angle = [];
  lim.forEach((b, i) => {
    if (b & 1) torque.push(i + 1);
    if (b & 2) angle.push(i + 1);
  });
  const list = (a) => (a.length === 1 ? `joint ${a[0]}` : `joints ${a.join(', ')}`);
  const parts = [];
  if (torque.length) parts.push(`${list(torque)} at the torque limit`);
  if (angle.length) parts.push(`${list(angle)} against the stop`);
  put('limit-now', parts.length ? `Now: ${parts.join('; ')}.` : 'Now: no joint at a limit.');
}

/** Shows (or clears) the world's message. */
function worldMessage(text) {
  const el = $('world-msg');
  el.textContent = text || '';
  el.hidden = !text;
}

/** Applies a partial TOML scenario (`sim.update`); on a refusal says why
 * in the World tab and changes nothing. `restart`: start again from rest
 * (a preset). */
function updateWorld(text, restart = false) {
  try {
    let restarted = app.sim.update(text, 'the page');
    if (restart && !restarted) {
      app.sim.reset();
      restarted = true;
    }
    if (restarted) {
      app.restarts++;
      clearHistory();
    }
    worldMessage(null);
    syncControls();
    return true;
  } catch (e) {
    worldMessage(`${refusalWords(e.message.replace(/^the page(:\d+)?: /, ''))}. Nothing changed.`);
    return false;
  }
}

/** The listed pegs (and, with `lattice`, the lattice's too) as
 * `[[obstacle]]` entries in TOML. */
function pegList(pegs, count) {
  const items = [];
  for (let k = 0; k < count; k++) {
    items.push(`{ center = [${tomlNumber(pegs[3 * k])}, ${tomlNumber(pegs[3 * k + 1])}], radius = ${tomlNumber(pegs[3 * k + 2])} }`);
  }
  return `obstacle = [${items.join(', ')}]\n`;
}

/** Most lattice pegs the tool turns into single pegs to remove one. */
const MAX_MATERIALISED = 5000;

/** Adds a peg of the chosen radius at (x, y) m, unless it would overlap
 * the body now (the core refuses one overlapping the start pose). */
function addPeg(x, y) {
  const r = app.pegRadius;
  if (app.sim.bodyClearance(x, y) < r) {
    worldMessage('A peg there would overlap the snake\'s body: place it clear of the body.');
    return;
  }
  const w = app.world;
  const pegs = Array.from(w.pegs.subarray(0, 3 * w.listed));
  pegs.push(x, y, r);
  updateWorld(pegList(pegs, w.listed + 1));
}

/** Removes peg `index` of `sim.obstacles()`; a lattice peg turns the
 * lattice into single pegs first (up to MAX_MATERIALISED). */
function removePeg(index) {
  const w = app.world;
  const all = Array.from(w.pegs);
  if (index < w.listed) {
    all.splice(3 * index, 3);
    updateWorld(pegList(all, w.listed - 1));
    return;
  }
  const total = all.length / 3;
  if (total > MAX_MATERIALISED) {
    worldMessage(`This lattice has ${compactCount(total)} pegs, too many to remove one by one: use Remove pegs, or a smaller lattice.`);
    return;
  }
  all.splice(3 * index, 3);
  updateWorld(`${pegList(all, total - 1)}obstacles = {}\n`);
}

/** The walls in force as `[[wall]]` entries in TOML. */
function wallList(walls) {
  const items = [];
  for (let k = 0; k + 3 < walls.length; k += 4) {
    items.push(`{ point = [${tomlNumber(walls[k])}, ${tomlNumber(walls[k + 1])}], normal = [${tomlNumber(walls[k + 2])}, ${tomlNumber(walls[k + 3])}] }`);
  }
  return `wall = [${items.join(', ')}]\n`;
}

/** The wall tool at the world point p (m), `s` px per m: a click within
 * 8 px of a wall's boundary removes it; otherwise a first click sets the
 * boundary point and a second one the side the snake stays on (the
 * normal points from the first click to it). A wall that would cut the
 * body now is refused. */
function wallAt(p, s) {
  const walls = Array.from(app.world.walls);
  if (!app.wallStart) {
    for (let k = 0; k + 3 < walls.length; k += 4) {
      const d = Math.abs(walls[k + 2] * (p.x - walls[k]) + walls[k + 3] * (p.y - walls[k + 1]));
      if (d * s <= 8) {
        walls.splice(k, 4);
        updateWorld(wallList(walls));
        return;
      }
    }
    app.wallStart = { x: p.x, y: p.y };
    worldMessage(null);
    $('wall-hint').textContent = 'Now click on the side the snake stays on (the free side).';
    return;
  }
  const a = app.wallStart;
  app.wallStart = null;
  $('wall-hint').textContent = WALL_HINT;
  placeWall(a, p, s);
}
app.wallAt = wallAt;

/** The wall through `a` (m) whose free side is towards `p` (m), `s` px
 * per m: its unit normal and whether the body now is on its free side,
 * or null when the two points are within 4 px (no direction). */
function wallFrom(a, p, s) {
  const len = Math.hypot(p.x - a.x, p.y - a.y);
  if (!(len * s >= 4)) return null;
  const nx = (p.x - a.x) / len;
  const ny = (p.y - a.y) / len;
  return { x: a.x, y: a.y, nx, ny, ok: app.sim.wallClearance(a.x, a.y, nx, ny) >= 0 };
}

/** Places the wall through `a` with its free side towards `p` (a second
 * click, or the end of a drag); one that would cut the body now is
 * refused, in words. */
function placeWall(a, p, s) {
  const w = wallFrom(a, p, s);
  if (!w) return; // the same spot twice: start again
  if (!w.ok) {
    worldMessage('A wall there would cut through the snake\'s body: place it clear of the body, with the snake on its free side.');
    return;
  }
  updateWorld(wallList([...app.world.walls, w.x, w.y, w.nx, w.ny]));
}

/** What the wall tool's hint says between walls. */
const WALL_HINT = 'Press where the wall goes and drag towards the side the snake stays on (or click there, then on that side); click on a wall to remove it.';

/** Presets of the World tab (partial scenarios applied over the one in
 * force, from rest). */
const PRESETS = {
  // Isotropic ground: on flat ground the gait goes nowhere; the staggered
  // lattice (rows at ±0.15 m beside the start) gives it something to push on.
  lattice: `obstacle = []
wall = []
[friction]
model = "viscous"
ct = 1.0
cn = 1.0
[initial]
px = 0.0
py = 0.0
heading_deg = 0.0
[terrain]
slope_deg = 0.0
patch = []
[contact]
stiffness = 1e4
damping = 5.0
friction = 0.0
[obstacles.lattice]
spacing = 0.3
radius = 0.05
x = [-3.0, 15.0]
y = [-3.15, 3.15]
stagger = true
`,
  // Issue 27's hill ground (viscous + Coulomb, μₜ 0.1, μₙ 0.5: static
  // friction holds the snake on the slope) on a 3° slope falling towards
  // −y; a strip of the paper's viscous ground, which has no static
  // friction, where the snake slides downhill; a circle of grippier ground.
  slope: `obstacle = []
wall = []
obstacles = {}
[friction]
model = "viscous_coulomb"
ct = 0.5
cn = 3.0
mu_t = 0.1
mu_n = 0.5
[initial]
px = 0.0
py = 0.0
heading_deg = 0.0
[terrain]
slope_deg = 3.0
downhill_deg = -90.0
patch = [
  { shape = "rectangle", x = [0.6, 1.4], y = [-10.0, 10.0], model = "viscous" },
  { shape = "circle", center = [2.4, 0.0], radius = 0.5, mu_t = 0.2, mu_n = 1.0 },
]
`,
  flat: `obstacle = []
wall = []
obstacles = {}
[terrain]
slope_deg = 0.0
patch = []
`,
};

function bindWorld() {
  $('preset-lattice').addEventListener('click', () => updateWorld(PRESETS.lattice, true));
  $('preset-slope').addEventListener('click', () => updateWorld(PRESETS.slope, true));
  $('preset-flat').addEventListener('click', () => updateWorld(PRESETS.flat));
  $('peg-clear').addEventListener('click', () => updateWorld('obstacle = []\nobstacles = {}\n'));
  $('wall-clear').addEventListener('click', () => updateWorld('wall = []\n'));
  const tool = $('peg-tool');
  const wallTool = $('wall-tool');
  const hint = $('wall-hint');
  hint.textContent = WALL_HINT;
  wallTool.addEventListener('click', () => {
    app.wallTool = !app.wallTool;
    app.wallStart = null;
    hint.hidden = !app.wallTool;
    hint.textContent = WALL_HINT;
    wallTool.setAttribute('aria-pressed', String(app.wallTool));
    wallTool.classList.toggle('on', app.wallTool);
    if (app.wallTool && app.pegTool) tool.click();
    app.wallPreview = null;
    $('view').parentElement.classList.toggle('walling', app.wallTool);
    $('view').parentElement.classList.toggle('placing', followsPath() || app.pegTool || app.wallTool);
    worldMessage(null);
  });
  tool.addEventListener('click', () => {
    app.pegTool = !app.pegTool;
    if (app.pegTool && app.wallTool) wallTool.click();
    tool.setAttribute('aria-pressed', String(app.pegTool));
    tool.classList.toggle('on', app.pegTool);
    $('view').parentElement.classList.toggle('placing', followsPath() || app.pegTool || app.wallTool);
    worldMessage(null);
  });
  // The radius of new pegs: a page setting, from 0.01 to 0.5 m.
  const r = $('pegr');
  const rn = $('pegr-n');
  const msg = $('msg-pegr-n');
  r.addEventListener('input', () => {
    app.pegRadius = Number(r.value);
    rn.value = r.value;
    msg.hidden = true;
    rn.removeAttribute('aria-invalid');
  });
  rn.addEventListener('change', () => {
    const v = Number(rn.value);
    if (rn.value.trim() === '' || !Number.isFinite(v) || v < 0.01 || v > 0.5) {
      msg.textContent = `The radius of new pegs must be a number from 0.01 to 0.5 m. Still ${app.pegRadius} m.`;
      msg.hidden = false;
      rn.setAttribute('aria-invalid', 'true');
      return;
    }
    app.pegRadius = v;
    r.value = String(v);
    msg.hidden = true;
    rn.removeAttribute('aria-invalid');
  });
}

/** The paper's scenario for a page that may run for hours: the core's step
 * budget (`solver.max_steps`, 5e6 by default) counts every step since the
 * start, so it is lifted here; the page bounds each frame's work itself.
 * (The copy of the scenario: `RemoteSimulation` runs it in the worker.) */
function newSimulation() {
  const sim = Simulation.paper();
  sim.set('solver.max_steps', Number.MAX_SAFE_INTEGER);
  sim.setPlotInterval(PLOT_INTERVAL);
  return sim;
}

function syncPlayButton() {
  const b = $('play');
  b.textContent = app.playing ? 'Pause' : 'Play';
  b.classList.toggle('paused', !app.playing);
}

async function main() {
  const t0 = performance.now();
  // One compilation of the module, for this thread and the worker's.
  const wasmUrl = new URL('./pkg/snake_wasm_bg.wasm', import.meta.url);
  const module = await WebAssembly.compileStreaming(fetch(wasmUrl)).catch(async () =>
    WebAssembly.compile(await (await fetch(wasmUrl)).arrayBuffer()),
  );
  await init({ module_or_path: module });
  app.ranges = Object.fromEntries([...PAGE_RANGES, ...Simulation.ranges()].map((r) => [r.key, r]));
  const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
  worker.postMessage({ op: 'module', module });
  app.sim = new RemoteSimulation(newSimulation(), worker, PLOT_INTERVAL);
  app.sim.onState = receiveState;
  app.sim.onError = (message) => {
    console.error(message);
    showError(`The solver reported a problem: ${message}`);
  };
  const loadMs = performance.now() - t0;
  $('build-info').textContent = `snake-wasm ${Simulation.version()}, loaded in ${loadMs.toFixed(0)} ms.`;
  prepareFields();
  bindControls();
  syncControls();
  clearHistory();
  // Reduced motion: start paused, and let the camera jump instead of glide.
  if (reducedMotion.matches) app.playing = false;
  syncPlayButton();
  // Results (export.js): downloads, loading, the link (restored here), recording, shortcuts.
  app.results = initResults({
    app,
    Simulation,
    prepare: (sim) => {
      sim.set('solver.max_steps', Number.MAX_SAFE_INTEGER);
      sim.setPlotInterval(PLOT_INTERVAL);
    },
    syncControls,
    clearHistory,
    applyGuidance,
    syncPlayButton,
    showError,
  });
  // Any input may change what is drawn (a tool's preview, a selection).
  app.inputs = 0;
  for (const type of ['pointerdown', 'pointermove', 'pointerup', 'wheel', 'keydown', 'input', 'change', 'click', 'touchmove']) {
    document.addEventListener(type, () => app.inputs++, { capture: true, passive: true });
  }
  await app.sim.ready;
  app.ready = true;
  requestAnimationFrame(frame);
}

main().catch((e) => {
  console.error(e);
  showError(`The page could not start: ${e.message || e}`);
});
