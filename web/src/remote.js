// The page's handle on a simulation that steps in a Web Worker
// (worker.js), with the synchronous API of the wasm `Simulation` that the
// page (and its tests, as `snakeApp.sim`) call.
//
// Two simulations of one scenario:
// - the worker's, the only one stepped: its state (positions, readouts,
//   plot samples, contacts, failures) comes back at most once per frame,
//   and the page draws that state;
// - a copy here, never stepped: every change of the scenario (`set`,
//   `unset`, `update`, `setWaypoints`, `reset`, a load) is made on it first,
//   so that the core validates it at once and a refusal throws here with
//   the core's message and changes nothing anywhere; only an accepted
//   change goes on to the worker, in order. The copy answers every
//   question about the scenario (`get`, `scenarioToml`, `warnings`, the
//   world, `links`, …) and, right after a restart, the state at rest (both
//   simulations are then at t = 0 in the same state) until the worker's
//   first state of the new run arrives.
//
// Messages carry a sequence number; the worker's state says the last one
// it handled, so a state from before a restart is never drawn.

/** Whether a scenario change `op(args)` may change the guidance (and so
 * what a cross-track sample means): its keys, the waypoints, a whole text. */
function changesGuidance(op, args) {
  if (op === 'set' || op === 'unset') return String(args[0]).startsWith('guidance.');
  return op === 'setWaypoints' || op === 'update';
}

/** State readers answered from the worker's last state (the copy's own
 * while there is none since the last restart). */
const STATE = {
  time: 'time',
  centerOfMass: 'centerOfMass',
  centerOfMassVelocity: 'centerOfMassVelocity',
  forwardVelocity: 'forwardVelocity',
  heading: 'heading',
  linkPositions: 'positions',
  linkAngles: 'angles',
  jointAngles: 'phi',
  jointTorques: 'torques',
  jointReferences: 'references',
  contacts: 'contacts',
  jointLimits: 'limits',
  stats: 'stats',
  energy: 'energy',
  meanForwardVelocity: 'meanForwardVelocity',
  periodMetrics: 'periodMetrics',
  guidance: 'guidance',
  failure: 'failure',
  stoppedAt: 'stoppedAt',
};

/** Scenario readers answered by the copy. */
const SCENARIO = [
  'get',
  'scenarioToml',
  'warnings',
  'obstacles',
  'listedObstacles',
  'walls',
  'patches',
  'waypoints',
  'links',
  'halfLength',
  'period',
  'columnNames',
  // A fresh run from t = 0 (the live run untouched), on this thread; the
  // page's download uses runCsvAsync (in the worker).
  'runCsv',
];

export class RemoteSimulation {
  /** `copy`: a wasm `Simulation` of the scenario to run (prepared: step
   * budget, plot interval); `worker`: the module worker, already sent the
   * compiled module (`{ op: 'module', module }`); `plotInterval` (s): the
   * plot samples' spacing. */
  constructor(copy, worker, plotInterval) {
    this.copy = copy;
    this.worker = worker;
    this.plotInterval = plotInterval;
    this.seq = 0;
    /** Cross-track samples from states before this message are dropped
     * (a guidance change posted as it). */
    this.crossTrackFrom = 0;
    /** Seq of the last restart: states from before it are stale. */
    this.restartSeq = 0;
    /** The worker's last state of the run in force, or null. */
    this.state = null;
    /** Plot samples received and not yet taken. */
    this.velocity = [];
    this.crossTrack = [];
    /** A frame request is out; when it went (ms). */
    this.pending = false;
    this.pendingSince = 0;
    /** A change was posted since the last state. */
    this.dirty = true;
    /** Changes with every state received and every restart. */
    this.version = 0;
    /** Called with each new state (the page's loop reacts to failures). */
    this.onState = null;
    /** Called with a problem the worker reported. */
    this.onError = null;
    this.csvRequests = new Map();
    this.csvId = 0;
    /** Resolves once the worker has loaded the module and the scenario. */
    this.ready = new Promise((resolve) => {
      this.resolveReady = resolve;
    });
    worker.onmessage = (e) => this.receive(e.data);
    worker.onerror = (e) => this.onError && this.onError(`the solver stopped: ${e.message || 'worker error'}`);
    this.load();
  }

  post(message) {
    this.seq += 1;
    this.dirty = true;
    this.worker.postMessage({ ...message, seq: this.seq });
    return this.seq;
  }

  /** The worker starts the copy's scenario from rest. */
  load() {
    this.restart(this.post({ op: 'load', toml: this.copy.scenarioToml(), plotInterval: this.plotInterval }));
  }

  /** After a restart (or an `advanceTo`) posted as `seq`: the state is the
   * copy's (at rest, or where `advanceTo` took it) until the worker's. */
  restart(seq) {
    this.version += 1;
    this.restartSeq = seq;
    this.state = null;
    this.velocity = [];
    this.crossTrack = [];
  }

  receive(m) {
    if (m.op === 'state') {
      this.pending = false;
      if (m.seq >= this.seq) this.dirty = false;
      if (m.seq < this.restartSeq) return; // the run before a restart
      this.state = m;
      this.version += 1;
      if (m.velocity.length) this.velocity.push(m.velocity);
      if (m.crossTrack.length && m.seq >= this.crossTrackFrom) this.crossTrack.push(m.crossTrack);
      if (this.onState) this.onState(m);
    } else if (m.op === 'csv') {
      const request = this.csvRequests.get(m.id);
      this.csvRequests.delete(m.id);
      if (request) (m.error ? request.reject(new Error(m.error)) : request.resolve(m.bytes));
    } else if (m.op === 'ready') {
      this.resolveReady();
    } else if (m.op === 'error') {
      if (this.onError) this.onError(m.message);
    }
  }

  /** Asks the worker for the next frame (advance when `play`, within
   * `budgetMs` of work) unless one is out; returns whether it asked. */
  frame(play, speed, budgetMs) {
    if (this.pending || (!play && !this.dirty)) return false;
    this.pending = true;
    this.pendingSince = performance.now();
    this.post({ op: 'frame', play, speed, budgetMs });
    // A frame request changes nothing the copy must know.
    this.dirty = false;
    return true;
  }

  /** How long the worker has been busy with the frame asked for (ms), 0
   * when none is out. */
  busyFor() {
    return this.pending ? performance.now() - this.pendingSince : 0;
  }

  // ------------------------------------------------------ scenario changes

  /** A change made on the copy (which throws on a refusal, changing
   * nothing), then in the worker. Returns the copy's answer (restarted?). */
  change(op, args, apply) {
    const restarted = apply();
    const seq = this.post({ op, args });
    if (restarted) this.restart(seq);
    else if (changesGuidance(op, args)) {
      // The cross-track samples of the old guidance (in flight from the
      // worker, or not yet taken) are not the new one's: drop them.
      this.crossTrackFrom = seq;
      this.crossTrack = [];
    }
    return restarted;
  }

  set(key, value) {
    return this.change('set', [key, value], () => this.copy.set(key, value));
  }

  unset(key) {
    return this.change('unset', [key], () => this.copy.unset(key));
  }

  update(text, source) {
    return this.change('update', [text, source], () => this.copy.update(text, source));
  }

  setWaypoints(xs, ys) {
    return this.change('setWaypoints', [Array.from(xs), Array.from(ys)], () => this.copy.setWaypoints(xs, ys));
  }

  reset() {
    this.copy.reset();
    this.restart(this.post({ op: 'reset' }));
  }

  /** Advances to `t` (s) at once, for a script or a test (the page never
   * calls it): the copy steps to `t` on this thread (blocking it, as a
   * wasm `advanceTo` does) and answers for the state until the worker,
   * told to advance to `t` too, posts its state there. */
  advanceTo(t) {
    this.copy.advanceTo(t);
    this.restart(this.post({ op: 'advanceTo', t }));
  }

  /** Pause: the worker stops after the step in progress, and then posts
   * the state it stopped at. */
  pause() {
    this.post({ op: 'pause' });
  }

  setPlotInterval(dt) {
    this.plotInterval = dt;
    this.copy.setPlotInterval(dt);
  }

  /** Replaces the scenario by that of `copy` (a wasm `Simulation` just
   * made: the paper's, a loaded file's), from rest. */
  adopt(copy) {
    const old = this.copy;
    this.copy = copy;
    old.free();
    this.load();
  }

  free() {}

  // --------------------------------------------------------------- reads

  /** The plot samples since the last call (`[t, v_t, mean, …]`). */
  takeVelocitySamples() {
    if (!this.state) return this.copy.takeVelocitySamples();
    return this.take('velocity');
  }

  /** The cross-track samples since the last call (`[t, e, …]`). */
  takeCrossTrackSamples() {
    if (!this.state) return this.copy.takeCrossTrackSamples();
    return this.take('crossTrack');
  }

  take(name) {
    const parts = this[name];
    this[name] = [];
    if (parts.length === 1) return parts[0];
    const out = new Float64Array(parts.reduce((n, p) => n + p.length, 0));
    let at = 0;
    for (const p of parts) {
      out.set(p, at);
      at += p.length;
    }
    return out;
  }

  /** `bodyClearance` of the body drawn (the worker's state). */
  bodyClearance(x, y) {
    if (!this.state) return this.copy.bodyClearance(x, y);
    return this.copy.bodyClearanceAt(this.state.positions, this.state.angles, x, y);
  }

  /** `wallClearance` of the body drawn (the worker's state). */
  wallClearance(px, py, nx, ny) {
    if (!this.state) return this.copy.wallClearance(px, py, nx, ny);
    return this.copy.wallClearanceAt(this.state.positions, this.state.angles, px, py, nx, ny);
  }

  /** The CSV of `snake-cli run` of the scenario in force, run in the
   * worker (the page stays responsive): a Promise of the bytes. */
  runCsvAsync() {
    const id = ++this.csvId;
    return new Promise((resolve, reject) => {
      this.csvRequests.set(id, { resolve, reject });
      this.post({ op: 'csv', id });
    });
  }
}

for (const [method, field] of Object.entries(STATE)) {
  RemoteSimulation.prototype[method] = function () {
    return this.state ? this.state[field] : this.copy[method]();
  };
}
for (const method of SCENARIO) {
  RemoteSimulation.prototype[method] = function (...args) {
    return this.copy[method](...args);
  };
}
