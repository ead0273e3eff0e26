// Number formatting for the readouts and the plots: short enough never to
// be truncated, with units that change with magnitude. No physics here.

/** `v.toFixed(digits)` without the sign of a value that rounds to zero
 * ("0.0", not "-0.0"). */
function fixed(v, digits) {
  const text = v.toFixed(digits);
  return Number(text) === 0 ? text.replace('-', '') : text;
}

/** `v` with `digits` decimals, or "—" when it is not a finite number. */
export function formatNumber(v, digits) {
  return Number.isFinite(v) ? fixed(v, digits) : '—';
}

/** A count in at most five characters: 987, 9876, 12.3 k, 1.42 M, 3.26 G. */
export function compactCount(n) {
  if (!Number.isFinite(n)) return '—';
  const a = Math.abs(n);
  if (a < 10000) return `${Math.round(n)}`;
  for (const [limit, unit] of [[1e6, 'k'], [1e9, 'M'], [1e12, 'G']]) {
    if (a < limit) {
      const x = n / (limit / 1000);
      // 3 significant digits, without a rounding that spills over (999.96 k).
      const digits = Math.abs(x) < 9.995 ? 2 : Math.abs(x) < 99.95 ? 1 : 0;
      const text = x.toFixed(digits);
      if (Math.abs(Number(text)) < 1000) return `${text} ${unit}`;
    }
  }
  return n.toExponential(2);
}

/** A simulated time: "12.34 s" below 10 minutes, then "12 min 05 s", then
 * "1 h 02 min". */
export function formatDuration(t) {
  if (!Number.isFinite(t)) return '—';
  if (t < 600) return `${t.toFixed(2)} s`;
  const s = Math.floor(t);
  if (t < 3600) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, '0')} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor(s / 60) % 60).padStart(2, '0')} min`;
}

/** A velocity (m/s) as [value, unit]: cm/s with 2 decimals below 1 m/s. */
export function formatVelocity(v) {
  if (!Number.isFinite(v)) return ['—', ''];
  return Math.abs(v) < 1 ? [fixed(v * 100, 2), 'cm/s'] : [fixed(v, 3), 'm/s'];
}

/** A length (m) as [value, unit]: cm below 1 m, m below 1 km, then km. */
export function formatLength(m) {
  if (!Number.isFinite(m)) return ['—', ''];
  const a = Math.abs(m);
  if (a < 1) return [fixed(m * 100, 1), 'cm'];
  if (a < 1000) return [fixed(m, 2), 'm'];
  return [fixed(m / 1000, 2), 'km'];
}

/** Decimals needed to print multiples of `step` exactly (0.25 → 2, 5 → 0). */
export function stepDecimals(step) {
  for (let d = 0; d <= 8; d++) {
    const scaled = step * Math.pow(10, d);
    if (Math.abs(scaled - Math.round(scaled)) < 1e-6 * Math.max(1, scaled)) return d;
  }
  return 8;
}

/** A tick label for `v`, a multiple of `step`: "−0.25", "0", "0.50". */
export function formatTick(v, step) {
  const d = stepDecimals(step);
  const text = (Math.abs(v) < step * 1e-6 ? 0 : v).toFixed(d);
  return text.startsWith('-') ? `−${text.slice(1)}` : text;
}

/** An angle in degrees wrapped to (−180, 180] (the heading dial's range). */
export function wrapDeg(a) {
  const w = a - 360 * Math.floor((a + 180) / 360);
  return w === -180 ? 180 : w;
}
