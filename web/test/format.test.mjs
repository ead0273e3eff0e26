// Unit tests of web/src/format.js (the readouts' and plots' number
// formatting), run by scripts/test-web.sh with node --test.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { compactCount, formatDuration, formatLength, formatTick, formatVelocity, stepDecimals, wrapDeg } from '../src/format.js';

test('counts stay within five characters plus a unit', () => {
  const cases = [[0, '0'], [987, '987'], [9999, '9999'], [10000, '10.0 k'], [12345, '12.3 k'], [999499, '999 k']];
  for (const [n, text] of cases) assert.equal(compactCount(n), text, `${n}`);
  assert.equal(compactCount(999960), '1.00 M');
  assert.equal(compactCount(1421036), '1.42 M');
  assert.equal(compactCount(3258135), '3.26 M');
  assert.equal(compactCount(2.5e9), '2.50 G');
  for (let k = 0; k < 2000; k++) {
    const n = Math.floor(Math.pow(10, 4 + (8 * k) / 2000));
    const text = compactCount(n);
    const [value, unit] = text.split(' ');
    assert.ok(value.length <= 5 && ['k', 'M', 'G'].includes(unit), `${n} → ${text}`);
    const scale = { k: 1e3, M: 1e6, G: 1e9 }[unit];
    // Three significant digits: within half a unit of the last digit.
    assert.ok(Math.abs(Number(value) * scale - n) <= 0.005 * n + 1e-9 * n, `${n} → ${text}`);
  }
  assert.equal(compactCount(NaN), '—');
});

test('tick labels print a 0.25 step with two decimals and a true minus', () => {
  assert.equal(stepDecimals(0.25), 2);
  assert.equal(stepDecimals(0.5), 1);
  assert.equal(stepDecimals(5), 0);
  assert.equal(stepDecimals(2e-4), 4);
  const ticks = [-0.25, 0, 0.25, 0.5, 0.75].map((v) => formatTick(v, 0.25));
  assert.deepEqual(ticks, ['−0.25', '0.00', '0.25', '0.50', '0.75']);
  // Distinct multiples always get distinct labels (no 0.3 twice).
  const labels = new Set();
  for (let i = -40; i <= 40; i++) labels.add(formatTick(i * 0.25 + 1e-13, 0.25));
  assert.equal(labels.size, 81);
  assert.equal(formatTick(-1e-17, 0.1), '0.0', 'no "−0.0"');
});

test('durations, velocities and lengths', () => {
  assert.equal(formatDuration(5.383000000000007), '5.38 s');
  assert.equal(formatDuration(599.994), '599.99 s');
  assert.equal(formatDuration(1805.2), '30 min 05 s');
  assert.equal(formatDuration(3725), '1 h 02 min');
  assert.deepEqual(formatVelocity(0.13299), ['13.30', 'cm/s']);
  assert.deepEqual(formatVelocity(1.5), ['1.500', 'm/s']);
  assert.deepEqual(formatVelocity(NaN), ['—', '']);
  assert.deepEqual(formatLength(0.5), ['50.0', 'cm']);
  assert.deepEqual(formatLength(12.345), ['12.35', 'm']);
  assert.deepEqual(formatLength(2500), ['2.50', 'km']);
  assert.deepEqual(formatLength(-1e-5), ['0.0', 'cm'], 'no "-0.0"');
  assert.deepEqual(formatVelocity(-1e-7), ['0.00', 'cm/s']);
  assert.deepEqual(formatLength(-0.25), ['-25.0', 'cm']);
});

test('dial angles wrap to (−180°, 180°]', () => {
  const cases = [[0, 0], [90, 90], [180, 180], [-180, 180], [181, -179], [-181, 179], [359, -1], [540, 180], [-190, 170], [725, 5], [-0.5, -0.5]];
  for (const [a, w] of cases) assert.equal(wrapDeg(a), w, `${a}°`);
  // Same direction: the cosine and sine agree, for any input.
  for (let k = 0; k < 500; k++) {
    const a = -2000 + 8 * k + 0.37;
    const w = wrapDeg(a);
    assert.ok(w > -180 && w <= 180, `${a} → ${w}`);
    const r = (x) => (x * Math.PI) / 180;
    assert.ok(Math.abs(Math.cos(r(a)) - Math.cos(r(w))) < 1e-9 && Math.abs(Math.sin(r(a)) - Math.sin(r(w))) < 1e-9, `${a} → ${w}`);
  }
});
