// The page's solver: a module Web Worker holding the one stepped
// `Simulation` (WebAssembly), so that the page's thread only draws and
// handles input. Messages from the page (remote.js), handled in order:
//
//   { op: 'load', seq, toml, plotInterval }  a new simulation of a scenario
//   { op: 'set' | 'unset' | 'update' | 'setWaypoints' | 'reset', seq, args }
//                                            the same call on the simulation
//   { op: 'frame', seq, play, speed, budgetMs }
//        play: advance by the real time since the last frame (times speed)
//        within budgetMs of work (at least one solver step); then (also
//        when not playing) post the state to draw: { op: 'state', … }
//   { op: 'advanceTo', seq, t }             at once to t (a script's call)
//   { op: 'pause', seq }                     the next frame starts the clock again
//   { op: 'csv', seq, id }                   `runCsv()`, posted back as bytes
//
// The speed readout is measured here, where the work happens: simulated
// time over wall time across the frames of the last 3 s of playing.

import init, { Simulation } from './pkg/snake_wasm.js';

/** Largest real time step per frame (s); longer gaps are skipped. */
const MAX_FRAME_DT = 0.1;
/** Real time over which the achieved speed is measured (s). */
const SPEED_WINDOW_S = 3;
/** Longest gap between frames counted in full for the achieved speed (s). */
const MAX_GAP_S = 1;

let sim = null;
/** Seq of the last message handled (the state posted is after it). */
let seq = 0;
let plotInterval = 0.02;
/** Real time per solver step (ms), measured; unknown after a restart. */
let msPerStep = Infinity;
/** Most solver steps between two reads of the clock. */
let chunkCap = 1;
/** Wall clock (ms) of the last frame that advanced, or null (paused). */
let lastWall = null;
let speedNow = 1;
/** { wall (s), sim (s) } of the frames of the last SPEED_WINDOW_S. */
let window_ = [];
let achievedSpeed = NaN;
/** The world has pegs or walls (contacts worth computing). */
let hasWorld = false;

function restarted() {
  msPerStep = Infinity;
  chunkCap = 1;
  window_ = [];
  lastWall = null;
}

function worldChanged() {
  hasWorld = sim.obstacles().length > 0 || sim.walls().length > 0;
}

const OPS = {
  load(m) {
    if (sim) sim.free();
    sim = Simulation.fromToml(m.toml, 'the page');
    plotInterval = m.plotInterval;
    sim.setPlotInterval(plotInterval);
    restarted();
    worldChanged();
  },
  set(m) {
    if (sim.set(...m.args)) restarted();
    worldChanged();
  },
  unset(m) {
    if (sim.unset(...m.args)) restarted();
    worldChanged();
  },
  update(m) {
    if (sim.update(...m.args)) restarted();
    worldChanged();
  },
  setWaypoints(m) {
    if (sim.setWaypoints(Float64Array.from(m.args[0]), Float64Array.from(m.args[1]))) restarted();
  },
  reset() {
    sim.reset();
    restarted();
  },
  advanceTo(m) {
    // The page's copy went to t from the same start; a frame may have
    // taken this one past it already.
    if (m.t > sim.time()) sim.advanceTo(m.t);
  },
  csv(m) {
    try {
      const bytes = sim.runCsv();
      self.postMessage({ op: 'csv', id: m.id, bytes }, [bytes.buffer]);
    } catch (e) {
      self.postMessage({ op: 'csv', id: m.id, error: e.message });
    }
  },
  pause() {
    lastWall = null;
    window_ = [];
  },
  frame(m) {
    const work = m.play ? advance(m.speed, m.budgetMs) : { ms: 0, steps: 0, reached: true };
    if (!m.play) {
      lastWall = null;
      window_ = [];
    }
    postState(work);
  },
};

/** Advances by the real time since the last frame (at most MAX_FRAME_DT)
 * times `speed`, in chunks of solver steps with the clock read between
 * them, until the target or `budgetMs` of work (plus at most one step): a
 * slow setting slows the simulation down, and the page's next message
 * (a Pause) waits at most one solver step. */
function advance(speed, budgetMs) {
  const now = performance.now();
  const wallDt = lastWall === null ? 0 : Math.max(0, (now - lastWall) / 1000);
  lastWall = now;
  if (speed !== speedNow) {
    speedNow = speed;
    window_ = [];
  }
  const start = sim.time();
  const target = start + speed * Math.min(MAX_FRAME_DT, wallDt);
  const before = sim.stats().acceptedSteps;
  let reached = wallDt === 0;
  let error = null;
  try {
    while (!reached) {
      const left = budgetMs - (performance.now() - now);
      if (left <= 0) break;
      // As many steps as the estimate says fit in what is left, at least one;
      // a chunk at most doubles the last one that fitted.
      const fits = Number.isFinite(msPerStep) ? Math.floor(left / Math.max(msPerStep, 1e-4)) : 1;
      const chunk = Math.max(1, Math.min(chunkCap, fits));
      const c0 = performance.now();
      const s0 = sim.stats().acceptedSteps;
      reached = sim.advanceToWithin(target, chunk);
      const took = sim.stats().acceptedSteps - s0;
      const ms = performance.now() - c0;
      if (took > 0) {
        const per = ms / took;
        msPerStep = Number.isFinite(msPerStep) ? msPerStep + (per - msPerStep) * 0.3 : per;
      }
      chunkCap = ms < left ? Math.min(1000, chunkCap * 2) : Math.max(1, chunkCap >> 1);
      if (sim.stoppedAt() !== undefined) break;
    }
  } catch (e) {
    error = e.message;
  }
  const end = performance.now();
  recordSpeed(end, sim.time());
  return { ms: end - now, steps: sim.stats().acceptedSteps - before, reached, error };
}

/** The speed achieved over the last SPEED_WINDOW_S of frames: each
 * frame's simulated time at the wall time its work ended (`endMs`), a gap
 * longer than MAX_GAP_S (a hidden tab) counted as MAX_GAP_S. */
function recordSpeed(endMs, simNow) {
  const w = window_;
  const last = w.length ? w[w.length - 1] : null;
  const wall = last ? last.wall + Math.min((endMs - last.endMs) / 1000, MAX_GAP_S) : 0;
  w.push({ wall, endMs, sim: simNow });
  while (w.length > 2 && wall - w[1].wall >= SPEED_WINDOW_S) w.shift();
  // Not measured yet (one frame since a start, a restart or Play): NaN,
  // never the speed asked for.
  achievedSpeed = w.length >= 2 && wall > w[0].wall ? (simNow - w[0].sim) / (wall - w[0].wall) : NaN;
}

/** Posts everything the page draws and reads of the state now. */
function postState(work) {
  const positions = sim.linkPositions();
  const angles = sim.linkAngles();
  const phi = sim.jointAngles();
  const torques = sim.jointTorques();
  const references = sim.jointReferences();
  const velocity = sim.takeVelocitySamples();
  const crossTrack = sim.takeCrossTrackSamples();
  const contacts = hasWorld ? sim.contacts() : new Float64Array(0);
  const limits = sim.jointLimits();
  const failure = sim.failure();
  const state = {
    op: 'state',
    seq,
    time: sim.time(),
    centerOfMass: sim.centerOfMass(),
    centerOfMassVelocity: sim.centerOfMassVelocity(),
    forwardVelocity: sim.forwardVelocity(),
    heading: sim.heading(),
    positions,
    angles,
    phi,
    torques,
    references,
    velocity,
    crossTrack,
    contacts,
    limits,
    stats: sim.stats(),
    energy: sim.energy(),
    meanForwardVelocity: sim.meanForwardVelocity(),
    periodMetrics: sim.periodMetrics(),
    guidance: sim.guidance(),
    failure: failure || (work.error ? { kind: 'other', time: sim.time(), message: work.error } : undefined),
    stoppedAt: sim.stoppedAt(),
    work: { ...work, msPerStep, achievedSpeed },
  };
  self.postMessage(state, [positions.buffer, angles.buffer, phi.buffer, torques.buffer, references.buffer, velocity.buffer, crossTrack.buffer, contacts.buffer, limits.buffer]);
}

/** Handles one message; a refusal here (the page checked the same call
 * on its copy first, so there should be none) is reported, not thrown. */
function handle(m) {
  try {
    OPS[m.op](m);
  } catch (e) {
    self.postMessage({ op: 'error', seq: m.seq, message: `${m.op}: ${e.message}` });
  }
  if (m.seq !== undefined) seq = m.seq;
}

// The page sends the compiled module first ({ op: 'module', module }: one
// compilation for both threads); messages that arrive while it loads wait
// for it, in order. Then { op: 'ready' } tells the page.
const queue = [];
let ready = false;
self.onmessage = (e) => {
  const m = e.data;
  if (ready) handle(m);
  else if (m.op === 'module') start(m.module);
  else queue.push(m);
};
function start(module) {
  init({ module_or_path: module }).then(
    () => {
      ready = true;
      for (const m of queue.splice(0)) handle(m);
      self.postMessage({ op: 'ready' });
    },
    (e) => self.postMessage({ op: 'error', message: `the solver could not start: ${e.message || e}` }),
  );
}
