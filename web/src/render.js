// Drawing: the top view of the snake (follow camera, grid, CM trail, scale
// bar) and the two live plots. Pure canvas 2D; no physics here.

import { formatTick } from './format.js';

export const COLORS = {
  ground: '#0f151c',
  gridMinor: '#18212b',
  gridMajor: '#243242',
  // 6.5:1 on the ground colour (grid labels are text).
  gridLabel: '#95a1ad',
  tail: [38, 120, 92],
  head: [182, 227, 107],
  headCss: '#b6e36b',
  outline: '#071009',
  joint: '#e6edf3',
  trail: '#f0a04b',
  vel: '#58c4f5',
  text: '#e6edf3',
  muted: '#9aa6b2',
  axis: '#3a4653',
  plotGrid: '#222b35',
  mean: '#f0a04b',
  path: '#d68cf5',
  peg: '#8b98a6',
  pegEdge: '#cfd8e1',
  wall: '#6b7785',
  force: '#ff5fa2',
  limit: '#ff6b5e',
  slope: '#ffd166',
  /** Tints of the friction patches, in order (with their label colour). */
  patches: [
    ['rgba(88,196,245,0.16)', '#8fd6f8'],
    ['rgba(240,160,75,0.18)', '#f5bd80'],
    ['rgba(182,227,107,0.15)', '#c9eb94'],
    ['rgba(214,140,245,0.17)', '#e2b1f8'],
  ],
};

/** The tint and label colour of patch `i`. */
export function patchColor(i) {
  return COLORS.patches[i % COLORS.patches.length];
}

/** Sizes a canvas's backing store to its CSS size × devicePixelRatio and
 * returns a context scaled to CSS pixels, with the CSS width and height. */
export function fitCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const rect = canvas.getBoundingClientRect();
  const w = Math.max(1, Math.round(rect.width));
  const h = Math.max(1, Math.round(rect.height));
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w, h };
}

/** A "nice" step (1, 2, 2.5, 5 × 10^k) so that `range` has about `count` steps. */
export function niceStep(range, count) {
  if (!(range > 0)) return 1;
  const raw = range / Math.max(1, count);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 2.5, 5, 10]) {
    if (m * mag >= raw) return m * mag;
  }
  return 10 * mag;
}

function formatLength(m) {
  if (m >= 1) return `${+m.toFixed(2)} m`;
  if (m >= 0.01) return `${+(m * 100).toFixed(1)} cm`;
  return `${+(m * 1000).toFixed(1)} mm`;
}

function mix(a, b, s) {
  return `rgb(${Math.round(a[0] + (b[0] - a[0]) * s)},${Math.round(a[1] + (b[1] - a[1]) * s)},${Math.round(a[2] + (b[2] - a[2]) * s)})`;
}

/** Camera of the top view: centre (m), zoom, whether it follows the CM,
 * and whether it glides (false under prefers-reduced-motion: it jumps). */
export class Camera {
  constructor() {
    this.x = 0;
    this.y = 0;
    this.zoom = 1;
    this.follow = true;
    this.smooth = true;
  }

  /** Pixels per metre so that a snake of `length` metres fills about half the view. */
  scale(w, h, length) {
    const base = Math.min(w * 0.6, h * 0.9) / Math.max(length, 0.2);
    return base * this.zoom;
  }

  /** Eases the centre towards the CM (time constant 0.35 s of real time). */
  track(px, py, dt) {
    if (!this.follow) return;
    const a = this.smooth && dt > 0 ? 1 - Math.exp(-dt / 0.35) : 1;
    this.x += (px - this.x) * a;
    this.y += (py - this.y) * a;
  }

  jump(px, py) {
    this.x = px;
    this.y = py;
  }
}

/** Below this many pixels per link the body is one polyline without joint
 * markers (they would cover it). */
const JOINT_MARKER_MIN_PX = 14;

/**
 * Draws the top view; returns the transform { s, w, h, cx, cy } (pixels per
 * metre, CSS size, camera centre in m).
 * snake: { n, l, x: [], y: [], theta: [], px, py, vx, vy }
 * trail: { x: [], y: [] } CM positions (m)
 * path: { x: [], y: [], active, selected } waypoints (m), the active segment
 * and the selected waypoint (-1 for none) (or
 *   -1), drawn under the trail; optional.
 * world: { pegs: Float64Array [x, y, r, …], walls: [px, py, nx, ny, …],
 *   patches: [{ shape, x, y, center, radius, point, normal, label }],
 *   contacts: Float64Array of records [link, kind, index, x, y, nx, ny,
 *   fN, fT, fx, fy], limits: per joint bits (1 torque, 2 angle),
 *   slopeDeg, downhillDeg, linkRadius } (all from the simulation); optional.
 */
export function drawView(canvas, camera, snake, trail, path, world) {
  const { ctx, w, h } = fitCanvas(canvas);
  const length = 2 * snake.l * snake.n;
  const s = camera.scale(w, h, length);
  const sx = (x) => w / 2 + (x - camera.x) * s;
  const sy = (y) => h / 2 - (y - camera.y) * s;

  ctx.fillStyle = COLORS.ground;
  ctx.fillRect(0, 0, w, h);

  // Grid in world coordinates, so the ground visibly slides under a followed snake.
  // Minor lines 1, 2 or 5 × 10^k m apart (at least ~40 px), major every 10^k or 5 × 10^k.
  const raw = 40 / s;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const mant = [1, 2, 5, 10].find((m) => m * mag >= raw);
  const minor = mant * mag;
  const major = minor * (mant === 5 ? 2 : 5);
  const x0 = camera.x - w / 2 / s;
  const x1 = camera.x + w / 2 / s;
  const y0 = camera.y - h / 2 / s;
  const y1 = camera.y + h / 2 / s;
  ctx.lineWidth = 1;
  for (const [step, color] of [[minor, COLORS.gridMinor], [major, COLORS.gridMajor]]) {
    ctx.strokeStyle = color;
    ctx.beginPath();
    for (let gx = Math.ceil(x0 / step) * step; gx <= x1; gx += step) {
      const X = Math.round(sx(gx)) + 0.5;
      ctx.moveTo(X, 0);
      ctx.lineTo(X, h);
    }
    for (let gy = Math.ceil(y0 / step) * step; gy <= y1; gy += step) {
      const Y = Math.round(sy(gy)) + 0.5;
      ctx.moveTo(0, Y);
      ctx.lineTo(w, Y);
    }
    ctx.stroke();
  }
  // Labels of the major lines, left out where the edge would cut them or
  // where they would run into the legend (top) or the scale bar (bottom
  // left, above the x labels).
  ctx.fillStyle = COLORS.gridLabel;
  ctx.font = '11px system-ui, "DejaVu Sans", sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'bottom';
  for (let gx = Math.ceil(x0 / major) * major; gx <= x1; gx += major) {
    const label = `x = ${formatTick(gx, major)} m`;
    const half = ctx.measureText(label).width / 2;
    const X = sx(gx);
    if (X - half < 4 || X + half > w - 4) continue;
    ctx.fillText(label, X, h - 2);
  }
  ctx.textAlign = 'left';
  ctx.textBaseline = 'middle';
  for (let gy = Math.ceil(y0 / major) * major; gy <= y1; gy += major) {
    const Y = sy(gy) - 8;
    if (Y < 40 || Y > h - 56) continue;
    ctx.fillText(`y = ${formatTick(gy, major)} m`, 6, Y);
  }

  if (world) drawGround(ctx, world, { sx, sy, s, w, h, x0, x1, y0, y1 });

  // The guidance path, under the trail: segments, the active one brighter,
  // and a ring at every waypoint.
  if (path && path.x.length > 0) {
    ctx.strokeStyle = COLORS.path;
    ctx.lineJoin = 'round';
    for (let i = 0; i + 1 < path.x.length; i++) {
      const active = i === path.active;
      ctx.lineWidth = active ? 3 : 2;
      ctx.setLineDash(active ? [] : [8, 5]);
      ctx.beginPath();
      ctx.moveTo(sx(path.x[i]), sy(path.y[i]));
      ctx.lineTo(sx(path.x[i + 1]), sy(path.y[i + 1]));
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.lineWidth = 2;
    for (let i = 0; i < path.x.length; i++) {
      const selected = i === path.selected;
      ctx.beginPath();
      ctx.arc(sx(path.x[i]), sy(path.y[i]), selected ? 9 : 6, 0, 2 * Math.PI);
      // The selected waypoint (to delete or move) is filled.
      ctx.fillStyle = selected ? COLORS.path : COLORS.ground;
      ctx.fill();
      ctx.stroke();
    }
  }

  // CM trail.
  if (trail.x.length > 1) {
    ctx.strokeStyle = COLORS.trail;
    ctx.globalAlpha = 0.85;
    ctx.lineWidth = 2;
    ctx.lineJoin = 'round';
    ctx.beginPath();
    ctx.moveTo(sx(trail.x[0]), sy(trail.y[0]));
    for (let i = 1; i < trail.x.length; i++) ctx.lineTo(sx(trail.x[i]), sy(trail.y[i]));
    ctx.lineTo(sx(snake.px), sy(snake.py));
    ctx.stroke();
    ctx.globalAlpha = 1;
    // Start marker.
    ctx.strokeStyle = COLORS.trail;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(sx(trail.x[0]), sy(trail.y[0]), 4, 0, 2 * Math.PI);
    ctx.stroke();
  }

  // The body. Its width follows the zoom (6 cm wide), but never below 4 px
  // so that a long snake stays visible.
  const n = snake.n;
  const l = snake.l;
  const linkPx = 2 * l * s;
  const width = Math.max(4, Math.min(0.06 * s, 26));
  ctx.lineCap = 'round';
  ctx.lineJoin = 'round';
  const ends = [];
  for (let i = 0; i < n; i++) {
    const c = Math.cos(snake.theta[i]);
    const sn = Math.sin(snake.theta[i]);
    ends.push([snake.x[i] - l * c, snake.y[i] - l * sn, snake.x[i] + l * c, snake.y[i] + l * sn]);
  }
  // One polyline through the joints: tail end, joints, head end.
  const body = () => {
    ctx.beginPath();
    ctx.moveTo(sx(ends[0][0]), sy(ends[0][1]));
    for (let i = 0; i < n; i++) ctx.lineTo(sx(ends[i][2]), sy(ends[i][3]));
  };
  ctx.strokeStyle = COLORS.outline;
  ctx.lineWidth = width + (linkPx >= JOINT_MARKER_MIN_PX ? 3 : 2);
  body();
  ctx.stroke();
  if (linkPx >= JOINT_MARKER_MIN_PX) {
    // Links large enough to tell apart: one bar each, tail (link 1) dark to
    // head (link n) bright, and the joints between them.
    for (let i = 0; i < n; i++) {
      const [ax, ay, bx, by] = ends[i];
      ctx.strokeStyle = limitedLink(world, i) ? COLORS.limit : mix(COLORS.tail, COLORS.head, n > 1 ? i / (n - 1) : 1);
      ctx.lineWidth = width;
      ctx.beginPath();
      ctx.moveTo(sx(ax), sy(ay));
      ctx.lineTo(sx(bx), sy(by));
      ctx.stroke();
    }
    const jr = Math.max(2.5, width * 0.28);
    ctx.fillStyle = COLORS.joint;
    ctx.strokeStyle = COLORS.outline;
    ctx.lineWidth = 1.5;
    for (let i = 0; i < n - 1; i++) {
      const [, , bx, by] = ends[i];
      const at = world && world.limits ? world.limits[i] : 0;
      ctx.fillStyle = at ? COLORS.limit : COLORS.joint;
      ctx.beginPath();
      ctx.arc(sx(bx), sy(by), at ? jr * 1.5 : jr, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
  } else {
    // Links of a few pixels: the body as one stroke, shaded tail to head.
    const gradient = ctx.createLinearGradient(sx(ends[0][0]), sy(ends[0][1]), sx(ends[n - 1][2]), sy(ends[n - 1][3]));
    gradient.addColorStop(0, mix(COLORS.tail, COLORS.head, 0));
    gradient.addColorStop(1, mix(COLORS.tail, COLORS.head, 1));
    ctx.strokeStyle = gradient;
    ctx.lineWidth = width;
    body();
    ctx.stroke();
    // Links beside a joint at a limit, over the body.
    if (world && world.limits) {
      ctx.strokeStyle = COLORS.limit;
      for (let i = 0; i < n; i++) {
        if (!limitedLink(world, i)) continue;
        const [ax, ay, bx, by] = ends[i];
        ctx.beginPath();
        ctx.moveTo(sx(ax), sy(ay));
        ctx.lineTo(sx(bx), sy(by));
        ctx.stroke();
      }
    }
  }
  if (world && world.contacts && world.contacts.length) drawContacts(ctx, world.contacts, sx, sy);
  // Eyes on the head.
  {
    const th = snake.theta[n - 1];
    const [, , hx, hy] = ends[n - 1];
    const c = Math.cos(th);
    const sn = Math.sin(th);
    const back = (width * 0.35) / s;
    const side = (width * 0.25) / s;
    ctx.fillStyle = '#0b1a0e';
    for (const sign of [-1, 1]) {
      const ex = hx - back * c - sign * side * sn;
      const ey = hy - back * sn + sign * side * c;
      ctx.beginPath();
      ctx.arc(sx(ex), sy(ey), Math.max(1.3, width * 0.11), 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  // CM and its velocity: an arrow along the CM's velocity, 4 s of travel
  // long, kept between 28 px (visible however long the snake) and a third
  // of the view.
  const cx = sx(snake.px);
  const cy = sy(snake.py);
  const speed = Math.hypot(snake.vx, snake.vy);
  const arrowPx = speed > 1e-9 ? Math.min(Math.max(4 * speed * s, 28), Math.min(w, h) / 3) : 0;
  const ax = speed > 1e-9 ? cx + (snake.vx / speed) * arrowPx : cx;
  const ay = speed > 1e-9 ? cy - (snake.vy / speed) * arrowPx : cy;

  ctx.strokeStyle = COLORS.vel;
  ctx.fillStyle = COLORS.vel;
  ctx.lineWidth = 2.5;
  ctx.beginPath();
  ctx.moveTo(cx, cy);
  ctx.lineTo(ax, ay);
  ctx.stroke();
  const alen = Math.hypot(ax - cx, ay - cy);
  if (alen > 6) {
    const ux = (ax - cx) / alen;
    const uy = (ay - cy) / alen;
    ctx.beginPath();
    ctx.moveTo(ax, ay);
    ctx.lineTo(ax - 8 * ux - 4 * uy, ay - 8 * uy + 4 * ux);
    ctx.lineTo(ax - 8 * ux + 4 * uy, ay - 8 * uy - 4 * ux);
    ctx.closePath();
    ctx.fill();
  }
  ctx.beginPath();
  ctx.arc(cx, cy, 4, 0, 2 * Math.PI);
  ctx.fillStyle = COLORS.ground;
  ctx.fill();
  ctx.stroke();

  // Scale bar, bottom left.
  const target = 130 / s;
  let bar = niceStep(target, 1);
  if (bar * s > 180) bar /= 2;
  const bx = 16;
  const by = h - 26;
  const bw = bar * s;
  ctx.fillStyle = 'rgba(13,17,23,0.7)';
  ctx.fillRect(bx - 8, by - 18, bw + 16, 30);
  ctx.strokeStyle = COLORS.text;
  ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(bx, by - 4);
  ctx.lineTo(bx, by + 4);
  ctx.moveTo(bx, by);
  ctx.lineTo(bx + bw, by);
  ctx.moveTo(bx + bw, by - 4);
  ctx.lineTo(bx + bw, by + 4);
  ctx.stroke();
  ctx.fillStyle = COLORS.text;
  ctx.font = '12px system-ui, "DejaVu Sans", sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'bottom';
  ctx.fillText(formatLength(bar), bx + bw / 2, by - 5);
  if (world && world.slopeDeg > 0) drawSlopeArrow(ctx, world.slopeDeg, world.downhillDeg, w, h);
  return { s, w, h, cx: camera.x, cy: camera.y };
}

/** Whether link `i` is beside a joint at a limit. */
function limitedLink(world, i) {
  const lim = world && world.limits;
  if (!lim || lim.length === 0) return false;
  return (i > 0 && lim[i - 1] > 0) || (i < lim.length && lim[i] > 0);
}

/** Ground features under the snake: friction patches (tinted, labelled),
 * walls (the solid side shaded), pegs to scale. */
function drawGround(ctx, world, v) {
  const { sx, sy, s, w, h, x0, x1, y0, y1 } = v;
  // Patches, first listed at the bottom (the last listed wins where they
  // overlap); each labelled where it is in view, labels kept apart.
  const labels = [];
  (world.patches || []).forEach((p, i) => {
    const [tint, ink] = patchColor(i);
    ctx.fillStyle = tint;
    ctx.strokeStyle = ink;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([6, 4]);
    let lx;
    let ly;
    ctx.beginPath();
    if (p.shape === 'rectangle' && p.x && p.y) {
      const X0 = sx(p.x[0]);
      const Y0 = sy(p.y[1]);
      ctx.rect(X0, Y0, sx(p.x[1]) - X0, sy(p.y[0]) - Y0);
      const visible = p.x[1] >= x0 && p.x[0] <= x1 && p.y[1] >= y0 && p.y[0] <= y1;
      if (visible) {
        lx = sx(Math.min(Math.max((p.x[0] + p.x[1]) / 2, x0), x1));
        ly = sy(Math.min(Math.max(p.y[1], y0), y1)) + 16;
      }
    } else if (p.shape === 'circle' && p.center) {
      ctx.arc(sx(p.center[0]), sy(p.center[1]), p.radius * s, 0, 2 * Math.PI);
      const [cx, cy, r] = [p.center[0], p.center[1], p.radius];
      if (cx + r >= x0 && cx - r <= x1 && cy + r >= y0 && cy - r <= y1) {
        lx = sx(cx);
        ly = sy(Math.min(cy + r, y1)) + 16;
      }
    } else if (p.shape === 'half_plane' && p.point && p.normal) {
      // The inside (where the normal points) clipped to the view.
      const len = Math.hypot(p.normal[0], p.normal[1]) || 1;
      const nx = p.normal[0] / len;
      const ny = p.normal[1] / len;
      const far = 2 * Math.hypot(x1 - x0, y1 - y0) + Math.hypot(p.point[0] - (x0 + x1) / 2, p.point[1] - (y0 + y1) / 2);
      const [px, py] = p.point;
      const corners = [
        [px - ny * far, py + nx * far],
        [px + ny * far, py - nx * far],
        [px + ny * far + nx * far, py - nx * far + ny * far],
        [px - ny * far + nx * far, py + nx * far + ny * far],
      ];
      ctx.moveTo(sx(corners[0][0]), sy(corners[0][1]));
      for (const c of corners.slice(1)) ctx.lineTo(sx(c[0]), sy(c[1]));
      ctx.closePath();
      lx = sx(px + nx * 0.3);
      ly = sy(py + ny * 0.3);
    }
    ctx.fill();
    ctx.stroke();
    ctx.setLineDash([]);
    if (p.label && lx !== undefined) {
      ctx.font = '12px system-ui, "DejaVu Sans", sans-serif';
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
      const tw = ctx.measureText(p.label).width;
      const X = Math.min(Math.max(lx, tw / 2 + 6), w - tw / 2 - 6);
      let Y = Math.min(Math.max(ly, 48), h - 48);
      // Below any label it would cover.
      for (let moved = true; moved; ) {
        moved = false;
        for (const b of labels) {
          if (Math.abs(b.X - X) < (b.tw + tw) / 2 + 8 && Math.abs(b.Y - Y) < 20) {
            Y = b.Y + 20;
            moved = true;
          }
        }
      }
      labels.push({ X, Y, tw });
      ctx.fillStyle = 'rgba(13,17,23,0.75)';
      ctx.fillRect(X - tw / 2 - 4, Y - 9, tw + 8, 18);
      ctx.fillStyle = ink;
      ctx.fillText(p.label, X, Y);
    }
  });
  // One wall: its solid side shaded in `fill`, its boundary in `line`
  // (dashed for a preview); the boundary's ends far outside the view.
  const wall = (px, py, nx, ny, fill, line, dash) => {
    const far = 2 * Math.hypot(x1 - x0, y1 - y0) + Math.hypot(px - (x0 + x1) / 2, py - (y0 + y1) / 2);
    const a = [px - ny * far, py + nx * far];
    const b = [px + ny * far, py - nx * far];
    ctx.fillStyle = fill;
    ctx.beginPath();
    ctx.moveTo(sx(a[0]), sy(a[1]));
    ctx.lineTo(sx(b[0]), sy(b[1]));
    ctx.lineTo(sx(b[0] - nx * far), sy(b[1] - ny * far));
    ctx.lineTo(sx(a[0] - nx * far), sy(a[1] - ny * far));
    ctx.closePath();
    ctx.fill();
    ctx.strokeStyle = line;
    ctx.lineWidth = 2;
    ctx.setLineDash(dash);
    ctx.beginPath();
    ctx.moveTo(sx(a[0]), sy(a[1]));
    ctx.lineTo(sx(b[0]), sy(b[1]));
    ctx.stroke();
    ctx.setLineDash([]);
  };
  // Walls: the boundary line, the solid side hatched.
  const walls = world.walls || [];
  for (let k = 0; k + 3 < walls.length; k += 4) {
    wall(walls[k], walls[k + 1], walls[k + 2], walls[k + 3], 'rgba(107,119,133,0.35)', COLORS.pegEdge, []);
  }
  // The wall tool's first click: the boundary point, waiting for the side.
  if (world.wallStart) {
    ctx.strokeStyle = COLORS.pegEdge;
    ctx.lineWidth = 2;
    ctx.setLineDash([4, 3]);
    ctx.beginPath();
    ctx.arc(sx(world.wallStart.x), sy(world.wallStart.y), 8, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.setLineDash([]);
  }
  // A wall being dragged: its boundary dashed, the solid side lightly
  // shaded, an arrow from the point towards the free side (in the limit
  // colour when the wall would cut the body and will be refused).
  if (world.wallPreview) {
    const { x: px, y: py, nx, ny, ok } = world.wallPreview;
    const line = ok ? COLORS.pegEdge : COLORS.limit;
    wall(px, py, nx, ny, ok ? 'rgba(107,119,133,0.22)' : 'rgba(255,107,94,0.18)', line, [6, 4]);
    // The arrow: 40 px along the normal (screen y points down).
    const X = sx(px);
    const Y = sy(py);
    const ux = nx;
    const uy = -ny;
    const L = 40;
    ctx.strokeStyle = line;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(X, Y);
    ctx.lineTo(X + ux * L, Y + uy * L);
    ctx.moveTo(X + ux * L, Y + uy * L);
    ctx.lineTo(X + ux * (L - 9) - uy * 6, Y + uy * (L - 9) + ux * 6);
    ctx.moveTo(X + ux * L, Y + uy * L);
    ctx.lineTo(X + ux * (L - 9) + uy * 6, Y + uy * (L - 9) - ux * 6);
    ctx.stroke();
  }
  // Pegs to scale (at least 2 px), only those in view.
  const pegs = world.pegs || [];
  ctx.fillStyle = COLORS.peg;
  ctx.strokeStyle = COLORS.pegEdge;
  ctx.lineWidth = 1;
  for (let k = 0; k + 2 < pegs.length; k += 3) {
    const [x, y, r] = [pegs[k], pegs[k + 1], pegs[k + 2]];
    if (x + r < x0 || x - r > x1 || y + r < y0 || y - r > y1) continue;
    ctx.beginPath();
    ctx.arc(sx(x), sy(y), Math.max(2, r * s), 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }
}

/** Contact forces: an arrow from each contact point along the force on
 * the link, 4 px per newton (at least 10 px, at most 90 px). */
function drawContacts(ctx, c, sx, sy) {
  ctx.strokeStyle = COLORS.force;
  ctx.fillStyle = COLORS.force;
  ctx.lineWidth = 2.5;
  for (let k = 0; k + 10 < c.length; k += 11) {
    const fx = c[k + 9];
    const fy = c[k + 10];
    const f = Math.hypot(fx, fy);
    if (!(f > 0)) continue;
    const len = Math.min(90, Math.max(10, 4 * f));
    const X = sx(c[k + 3]);
    const Y = sy(c[k + 4]);
    const ux = fx / f;
    const uy = -fy / f;
    const ex = X + ux * len;
    const ey = Y + uy * len;
    ctx.beginPath();
    ctx.moveTo(X, Y);
    ctx.lineTo(ex, ey);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(ex + ux * 3, ey + uy * 3);
    ctx.lineTo(ex - 6 * ux - 4 * uy, ey - 6 * uy + 4 * ux);
    ctx.lineTo(ex - 6 * ux + 4 * uy, ey - 6 * uy - 4 * ux);
    ctx.closePath();
    ctx.fill();
  }
}

/** The slope: an arrow pointing downhill in the view's bottom-right
 * corner, with its inclination. */
function drawSlopeArrow(ctx, slopeDeg, downhillDeg, w, h) {
  const r = 26;
  const cx = w - r - 16;
  const cy = h - r - 34;
  ctx.fillStyle = 'rgba(13,17,23,0.75)';
  ctx.fillRect(cx - r - 10, cy - r - 8, 2 * r + 20, 2 * r + 34);
  const a = (downhillDeg * Math.PI) / 180;
  const ux = Math.cos(a);
  const uy = -Math.sin(a);
  ctx.strokeStyle = COLORS.slope;
  ctx.fillStyle = COLORS.slope;
  ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.moveTo(cx - ux * r, cy - uy * r);
  ctx.lineTo(cx + ux * (r - 6), cy + uy * (r - 6));
  ctx.stroke();
  ctx.beginPath();
  ctx.moveTo(cx + ux * r, cy + uy * r);
  ctx.lineTo(cx + ux * (r - 10) - uy * 6, cy + uy * (r - 10) + ux * 6);
  ctx.lineTo(cx + ux * (r - 10) + uy * 6, cy + uy * (r - 10) - ux * 6);
  ctx.closePath();
  ctx.fill();
  ctx.font = '12px system-ui, "DejaVu Sans", sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  ctx.fillText(`downhill ${+slopeDeg.toFixed(1)}°`, cx, cy + r + 6);
}

/** Axes with nice ticks; returns the data→pixel maps. */
export function axes(ctx, w, h, xr, yr, opts = {}) {
  const left = 44;
  const right = 8;
  const top = 6;
  const bottom = 20;
  const pw = w - left - right;
  const ph = h - top - bottom;
  const X = (x) => left + ((x - xr[0]) / (xr[1] - xr[0])) * pw;
  const Y = (y) => top + ph - ((y - yr[0]) / (yr[1] - yr[0])) * ph;
  ctx.font = '11px system-ui, "DejaVu Sans", sans-serif';
  ctx.lineWidth = 1;
  // As many ticks as fit: at least ~56 px between x labels, 28 px between y.
  const xCount = Math.max(2, Math.min(opts.xTicks || 6, Math.floor(pw / 56)));
  const yCount = Math.max(2, Math.min(opts.yTicks || 4, Math.floor(ph / 28)));
  const xs = niceStep(xr[1] - xr[0], xCount);
  const ys = niceStep(yr[1] - yr[0], yCount);
  ctx.strokeStyle = COLORS.plotGrid;
  ctx.fillStyle = COLORS.muted;
  ctx.beginPath();
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  for (let x = Math.ceil(xr[0] / xs) * xs; x <= xr[1] + 1e-12; x += xs) {
    const px = Math.round(X(x)) + 0.5;
    ctx.moveTo(px, top);
    ctx.lineTo(px, top + ph);
    ctx.fillText(formatTick(x, xs), px, top + ph + 4);
  }
  ctx.textAlign = 'right';
  ctx.textBaseline = 'middle';
  for (let y = Math.ceil(yr[0] / ys) * ys; y <= yr[1] + 1e-12; y += ys) {
    const py = Math.round(Y(y)) + 0.5;
    ctx.moveTo(left, py);
    ctx.lineTo(left + pw, py);
    ctx.fillText(formatTick(y, ys), left - 5, py);
  }
  ctx.stroke();
  ctx.strokeStyle = COLORS.axis;
  ctx.strokeRect(left + 0.5, top + 0.5, pw, ph);
  return { X, Y, left, top, pw, ph };
}

/** Index of the first sample of the sorted times `t` to draw from for a
 * window starting at `t0`: the last one before `t0` (so the line enters
 * the plot from its left edge), or 0. */
export function firstVisible(t, t0) {
  let lo = 0;
  let hi = t.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (t[mid] < t0) lo = mid + 1;
    else hi = mid;
  }
  return Math.max(0, lo - 1);
}

/** Forward velocity (cm/s) against time over the last `span` seconds. */
export function drawVelocityPlot(canvas, hist, now, span) {
  const { ctx, w, h } = fitCanvas(canvas);
  ctx.clearRect(0, 0, w, h);
  const t1 = Math.max(now, span);
  const t0 = t1 - span;
  const from = firstVisible(hist.t, t0);
  let ymin = 0;
  let ymax = 0;
  for (let i = from; i < hist.t.length; i++) {
    const v = hist.vt[i] * 100;
    if (v < ymin) ymin = v;
    if (v > ymax) ymax = v;
  }
  const pad = Math.max(0.1, (ymax - ymin) * 0.08);
  ymin -= pad;
  ymax += pad;
  const { X, Y, left, top, pw, ph } = axes(ctx, w, h, [t0, t1], [ymin, ymax], { xTicks: 8 });
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, pw, ph);
  ctx.clip();
  ctx.strokeStyle = COLORS.axis;
  ctx.beginPath();
  ctx.moveTo(left, Y(0));
  ctx.lineTo(left + pw, Y(0));
  ctx.stroke();
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = COLORS.vel;
  ctx.beginPath();
  let started = false;
  for (let i = from; i < hist.t.length; i++) {
    const x = X(hist.t[i]);
    const y = Y(hist.vt[i] * 100);
    if (started) ctx.lineTo(x, y);
    else ctx.moveTo(x, y);
    started = true;
  }
  ctx.stroke();
  ctx.strokeStyle = COLORS.mean;
  ctx.lineWidth = 2;
  ctx.beginPath();
  started = false;
  for (let i = from; i < hist.t.length; i++) {
    const m = hist.mean[i];
    if (!Number.isFinite(m)) {
      started = false;
      continue;
    }
    const x = X(hist.t[i]);
    const y = Y(m * 100);
    if (started) ctx.lineTo(x, y);
    else ctx.moveTo(x, y);
    started = true;
  }
  ctx.stroke();
  ctx.restore();
}

/** The CM path with equal axes, and the snake's current link centres. */
export function drawPathPlot(canvas, trail, snake, path) {
  const { ctx, w, h } = fitCanvas(canvas);
  ctx.clearRect(0, 0, w, h);
  let xmin = Math.min(0, snake.px);
  let xmax = Math.max(0, snake.px);
  let ymin = Math.min(0, snake.py);
  let ymax = Math.max(0, snake.py);
  for (let i = 0; i < trail.x.length; i++) {
    const x = trail.x[i];
    const y = trail.y[i];
    if (x < xmin) xmin = x;
    if (x > xmax) xmax = x;
    if (y < ymin) ymin = y;
    if (y > ymax) ymax = y;
  }
  // The guidance path (optional) is in view too.
  const wp = path ? path.x.length : 0;
  for (let i = 0; i < wp; i++) {
    xmin = Math.min(xmin, path.x[i]);
    xmax = Math.max(xmax, path.x[i]);
    ymin = Math.min(ymin, path.y[i]);
    ymax = Math.max(ymax, path.y[i]);
  }
  for (let i = 0; i < snake.n; i++) {
    xmin = Math.min(xmin, snake.x[i]);
    xmax = Math.max(xmax, snake.x[i]);
    ymin = Math.min(ymin, snake.y[i]);
    ymax = Math.max(ymax, snake.y[i]);
  }
  // Equal axes: widen the smaller span to the plot's aspect ratio.
  const left = 44;
  const pw = w - left - 8;
  const ph = h - 26;
  let spanX = Math.max(xmax - xmin, 0.05) * 1.15;
  let spanY = Math.max(ymax - ymin, 0.05) * 1.15;
  const aspect = pw / ph;
  if (spanX / spanY < aspect) spanX = spanY * aspect;
  else spanY = spanX / aspect;
  const cx = (xmin + xmax) / 2;
  const cy = (ymin + ymax) / 2;
  const xr = [cx - spanX / 2, cx + spanX / 2];
  const yr = [cy - spanY / 2, cy + spanY / 2];
  const { X, Y } = axes(ctx, w, h, xr, yr, { xTicks: 5, yTicks: 4 });
  if (wp > 1) {
    ctx.strokeStyle = COLORS.path;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([5, 4]);
    ctx.beginPath();
    ctx.moveTo(X(path.x[0]), Y(path.y[0]));
    for (let i = 1; i < wp; i++) ctx.lineTo(X(path.x[i]), Y(path.y[i]));
    ctx.stroke();
    ctx.setLineDash([]);
  }
  ctx.strokeStyle = COLORS.trail;
  ctx.lineWidth = 1.8;
  if (trail.x.length > 1) {
    ctx.beginPath();
    ctx.moveTo(X(trail.x[0]), Y(trail.y[0]));
    for (let i = 1; i < trail.x.length; i++) ctx.lineTo(X(trail.x[i]), Y(trail.y[i]));
    ctx.lineTo(X(snake.px), Y(snake.py));
    ctx.stroke();
  }
  // The body: link centres joined, head dot.
  ctx.strokeStyle = COLORS.headCss;
  ctx.globalAlpha = 0.8;
  ctx.lineWidth = 2;
  ctx.beginPath();
  for (let i = 0; i < snake.n; i++) {
    if (i === 0) ctx.moveTo(X(snake.x[i]), Y(snake.y[i]));
    else ctx.lineTo(X(snake.x[i]), Y(snake.y[i]));
  }
  ctx.stroke();
  ctx.globalAlpha = 1;
  ctx.fillStyle = COLORS.headCss;
  ctx.beginPath();
  ctx.arc(X(snake.x[snake.n - 1]), Y(snake.y[snake.n - 1]), 2.5, 0, 2 * Math.PI);
  ctx.fill();
  ctx.fillStyle = COLORS.vel;
  ctx.beginPath();
  ctx.arc(X(snake.px), Y(snake.py), 3.5, 0, 2 * Math.PI);
  ctx.fill();
}

/** Cross-track error e (m) against time over the last `span` seconds, from
 * `hist` = { t, e } (s, m; a non-finite e breaks the line: guidance was
 * off, or a new path was started). Returns the y range drawn (m). */
export function drawErrorPlot(canvas, hist, now, span) {
  const { ctx, w, h } = fitCanvas(canvas);
  ctx.clearRect(0, 0, w, h);
  const t1 = Math.max(now, span);
  const t0 = t1 - span;
  const from = firstVisible(hist.t, t0);
  // Zero is always in view: the line the error should settle on.
  let ymin = 0;
  let ymax = 0;
  for (let i = from; i < hist.t.length; i++) {
    const e = hist.e[i];
    if (!Number.isFinite(e)) continue;
    if (e < ymin) ymin = e;
    if (e > ymax) ymax = e;
  }
  const pad = Math.max(0.005, (ymax - ymin) * 0.08);
  ymin -= pad;
  ymax += pad;
  const { X, Y, left, top, pw, ph } = axes(ctx, w, h, [t0, t1], [ymin, ymax], { xTicks: 10, yTicks: 4 });
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, pw, ph);
  ctx.clip();
  ctx.strokeStyle = COLORS.muted;
  ctx.setLineDash([4, 4]);
  ctx.beginPath();
  ctx.moveTo(left, Math.round(Y(0)) + 0.5);
  ctx.lineTo(left + pw, Math.round(Y(0)) + 0.5);
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.lineWidth = 1.8;
  ctx.strokeStyle = COLORS.path;
  ctx.beginPath();
  let started = false;
  for (let i = from; i < hist.t.length; i++) {
    const e = hist.e[i];
    if (!Number.isFinite(e) || !Number.isFinite(hist.t[i])) {
      started = false;
      continue;
    }
    const x = X(hist.t[i]);
    const y = Y(e);
    if (started) ctx.lineTo(x, y);
    else ctx.moveTo(x, y);
    started = true;
  }
  ctx.stroke();
  ctx.restore();
  // Axis names with units, inside the frame's corners.
  ctx.font = '11px system-ui, "DejaVu Sans", sans-serif';
  ctx.fillStyle = COLORS.muted;
  ctx.textBaseline = 'top';
  ctx.textAlign = 'left';
  ctx.fillText('e (m)', left + 5, top + 4);
  ctx.textBaseline = 'bottom';
  ctx.textAlign = 'right';
  ctx.fillText('t (s)', left + pw - 5, top + ph - 3);
  return [ymin, ymax];
}
