// The page's handle on the worker's simulation (web/src/remote.js), in
// Node with a stand-in worker that records what the page posts and hands
// back the states a worker would: a change is checked on the copy first
// (a refusal throws and posts nothing), then posted in order; states from
// before a restart are never read; the copy answers for the state at rest
// until the worker's first state of the new run; plot samples of several
// states are taken once each, in order; one frame request at a time, none
// while paused with nothing changed; the clearances are those of the state
// drawn (the worker's), not of the copy at rest.
//
//   node --test web/test/remote.test.mjs      (after scripts/build-web.sh)

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';
import { join } from 'node:path';
import { dist } from './harness.mjs';
import { RemoteSimulation } from '../src/remote.js';

const { Simulation } = createRequire(import.meta.url)(join(dist, 'node', 'snake_wasm.js'));

/** A stand-in for the module worker: records the messages. */
function fakeWorker() {
  return { sent: [], postMessage(m) { this.sent.push(m); }, onmessage: null };
}

/** A worker's state message for `seq` from a simulation `sim` stepped to
 * its time (the fields the page reads). */
function stateOf(sim, seq, extra = {}) {
  return {
    op: 'state',
    seq,
    time: sim.time(),
    centerOfMass: sim.centerOfMass(),
    positions: sim.linkPositions(),
    angles: sim.linkAngles(),
    velocity: sim.takeVelocitySamples(),
    crossTrack: new Float64Array(0),
    stats: sim.stats(),
    failure: undefined,
    stoppedAt: undefined,
    work: { ms: 1, steps: 1, reached: true, msPerStep: 0.1, achievedSpeed: 1 },
    ...extra,
  };
}

const deliver = (worker, m) => worker.onmessage({ data: m });

test('changes: checked on the copy, posted in order; a refusal posts nothing', () => {
  const w = fakeWorker();
  const sim = new RemoteSimulation(Simulation.paper(), w, 0.02);
  assert.equal(w.sent.length, 1);
  assert.equal(w.sent[0].op, 'load');
  assert.match(w.sent[0].toml, /\[robot\]/);
  assert.equal(sim.set('friction.cn', 5), false);
  assert.deepEqual(w.sent[1], { op: 'set', args: ['friction.cn', 5], seq: 2 });
  assert.equal(sim.get('friction.cn'), 5);
  assert.throws(() => sim.set('friction.cn', -1), /friction\.cn = -1/);
  assert.equal(w.sent.length, 2, 'a refused value is not posted');
  assert.equal(sim.get('friction.cn'), 5, 'and changes nothing');
  assert.throws(() => sim.update('[terrain]\nslope_deg = 80.0\n', 'the page'));
  assert.equal(w.sent.length, 2);
  assert.equal(sim.update('[terrain]\nslope_deg = 2.0\n', 'the page'), false);
  assert.equal(w.sent[2].op, 'update');
  assert.ok(w.sent.every((m, i) => m.seq === i + 1), 'sequence numbers in order');
});

test('a restart: stale states are dropped, the copy answers at rest until the new run\'s state', () => {
  const w = fakeWorker();
  const sim = new RemoteSimulation(Simulation.paper(), w, 0.02);
  const live = Simulation.paper();
  live.setPlotInterval(0.02);
  live.advanceTo(2.5);
  deliver(w, stateOf(live, 1));
  assert.equal(sim.time(), 2.5, 'the worker\'s state');
  assert.equal(sim.stats().acceptedSteps, live.stats().acceptedSteps);
  // n changes: a restart (the copy says so), the state is the copy's, at rest.
  assert.equal(sim.set('robot.links', 8), true);
  assert.equal(sim.time(), 0);
  assert.equal(sim.links(), 8);
  assert.equal(sim.linkPositions().length, 16);
  assert.equal(sim.stats().acceptedSteps, 0);
  // A state the worker posted before it took the restart: not read.
  live.advanceTo(3.0);
  sim.pending = true;
  deliver(w, stateOf(live, 1));
  assert.equal(sim.time(), 0, 'a state from before the restart is dropped');
  assert.equal(sim.pending, false, 'but it answered the frame request');
  // The new run's first state.
  const run = Simulation.paper();
  run.set('robot.links', 8);
  run.advanceTo(0.1);
  deliver(w, stateOf(run, 2));
  assert.equal(sim.time(), 0.1);
  assert.equal(sim.linkPositions().length, 16);
  // A live change (no restart) keeps the worker's state.
  sim.set('gait.amplitude_deg', 40);
  assert.equal(sim.time(), 0.1);
  // reset: the copy at rest again.
  sim.reset();
  assert.equal(sim.time(), 0);
  assert.equal(w.sent[w.sent.length - 1].op, 'reset');
});

test('plot samples of several states are taken once each, in order', () => {
  const w = fakeWorker();
  const sim = new RemoteSimulation(Simulation.paper(), w, 0.02);
  const live = Simulation.paper();
  live.setPlotInterval(0.02);
  live.advanceTo(0.5);
  const a = stateOf(live, 1);
  live.advanceTo(1.0);
  const b = stateOf(live, 1);
  const expected = [...a.velocity, ...b.velocity];
  deliver(w, a);
  deliver(w, b);
  const got = Array.from(sim.takeVelocitySamples());
  assert.ok(expected.length > 30);
  assert.deepEqual(got, expected);
  assert.equal(sim.takeVelocitySamples().length, 0, 'taken once');
  for (let i = 3; i < got.length; i += 3) assert.ok(got[i] > got[i - 3], 'times increase');
});

test('frame requests: one at a time, none while paused with nothing changed', () => {
  const w = fakeWorker();
  const sim = new RemoteSimulation(Simulation.paper(), w, 0.02);
  const frames = () => w.sent.filter((m) => m.op === 'frame');
  assert.equal(sim.frame(true, 1, 12), true);
  assert.equal(sim.frame(true, 1, 12), false, 'one out already');
  assert.deepEqual(frames().map((m) => [m.play, m.speed, m.budgetMs]), [[true, 1, 12]]);
  assert.ok(sim.busyFor() >= 0);
  const live = Simulation.paper();
  deliver(w, stateOf(live, w.sent.length));
  assert.equal(sim.busyFor(), 0);
  // Paused, nothing changed: nothing to ask.
  assert.equal(sim.frame(false, 1, 12), false);
  // Paused after a change: one frame for the new state, then none.
  sim.set('friction.cn', 4);
  assert.equal(sim.frame(false, 1, 12), true);
  deliver(w, stateOf(live, w.sent.length));
  assert.equal(sim.frame(false, 1, 12), false);
  // A change posted while a frame is out: asked again after it.
  sim.pause();
  assert.equal(sim.frame(false, 1, 12), true);
  sim.set('friction.cn', 3);
  deliver(w, stateOf(live, w.sent.length - 1));
  assert.equal(sim.frame(false, 1, 12), true, 'the change came after the frame asked');
});

test('clearances are those of the body drawn (the worker\'s state)', () => {
  const w = fakeWorker();
  const sim = new RemoteSimulation(Simulation.paper(), w, 0.02);
  const live = Simulation.paper();
  live.advanceTo(2.0);
  const rest = Simulation.paper();
  // Before any state: the copy's own (at rest).
  assert.equal(sim.bodyClearance(0.3, -0.02), rest.bodyClearance(0.3, -0.02));
  deliver(w, stateOf(live, 1));
  for (const [x, y] of [[0.3, -0.02], [0.1, 0.4], [-0.5, 0.1]]) {
    assert.ok(Math.abs(sim.bodyClearance(x, y) - live.bodyClearance(x, y)) < 1e-15);
  }
  assert.ok(Math.abs(sim.bodyClearance(0.3, -0.02) - rest.bodyClearance(0.3, -0.02)) > 1e-6, 'the state moved');
  assert.ok(Math.abs(sim.wallClearance(0, -0.3, 0.2, 1) - live.wallClearance(0, -0.3, 0.2, 1)) < 1e-15);
});
