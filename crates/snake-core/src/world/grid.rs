//! The broad phase: a uniform grid of the circular obstacles, built once.
//!
//! Cost model: the grid is built in O(N) for N obstacles (a counting sort
//! into cells, compressed-row storage, no per-cell allocation). Its cell
//! size h is at least the diameter 2(l + r + R_max) of the region in which
//! a link can touch a peg, so the box of one link, widened by r + R_max,
//! covers at most 2 × 2 cells; a query visits those cells and tests the
//! pegs in them exactly. Per right-hand side the contact cost is then
//! O(n · (1 + pegs per cell)), independent of the pegs far from the snake.
//! The cell count is capped at 4N + 16 (h grows for a sparse field), so
//! memory is O(N).

/// A uniform grid over the obstacles' centres.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Compressed rows: the obstacles of cell (i, j) (index j·nx + i) are
    /// `items[start[k]..start[k + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
    /// The widening of a link's box: r + the largest obstacle radius (m).
    reach: f64,
}

impl Grid {
    /// The grid of obstacles with `centers` and `radii`, for links of half
    /// length `l` and radius `r`.
    pub fn new(centers: &[[f64; 2]], radii: &[f64], l: f64, r: f64) -> Grid {
        let n = centers.len();
        if n == 0 {
            return Grid::default();
        }
        let r_max = radii.iter().copied().fold(0.0, f64::max);
        let reach = r + r_max;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in centers {
            for d in 0..2 {
                lo[d] = lo[d].min(c[d]);
                hi[d] = hi[d].max(c[d]);
            }
        }
        let mut cell = (2.0 * (l + reach)).max(1e-9);
        let cap = 4 * n + 16;
        let dims = |cell: f64| {
            let nx = ((hi[0] - lo[0]) / cell).floor() + 1.0;
            let ny = ((hi[1] - lo[1]) / cell).floor() + 1.0;
            (nx, ny)
        };
        loop {
            let (nx, ny) = dims(cell);
            if nx * ny <= cap as f64 {
                break;
            }
            cell *= 2.0;
        }
        let (nx, ny) = dims(cell);
        let (nx, ny) = (nx as usize, ny as usize);
        let index = |c: &[f64; 2]| {
            let i = (((c[0] - lo[0]) / cell) as usize).min(nx - 1);
            let j = (((c[1] - lo[1]) / cell) as usize).min(ny - 1);
            j * nx + i
        };
        let mut start = vec![0u32; nx * ny + 1];
        for c in centers {
            start[index(c) + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; n];
        for (o, c) in centers.iter().enumerate() {
            let k = index(c);
            items[fill[k] as usize] = o as u32;
            fill[k] += 1;
        }
        Grid {
            origin: lo,
            cell,
            nx,
            ny,
            start,
            items,
            reach,
        }
    }

    /// Calls `visit` with the index of every obstacle that may touch the
    /// segment from `a` to `b` (each once): those in the cells that the
    /// segment's box, widened by r + R_max, overlaps. No allocation.
    #[inline]
    pub fn for_each_near(&self, a: [f64; 2], b: [f64; 2], visit: impl FnMut(usize)) {
        self.visit_box(a, b, self.reach, visit);
    }

    /// [`for_each_near`](Self::for_each_near) with the box widened by
    /// `extra` (m, ≥ 0) more: every obstacle whose distance from the
    /// segment is below r + R_max + `extra`, and others, each once, in the
    /// same global order as [`for_each_near`](Self::for_each_near) (row by
    /// row of cells, cell by cell, then the cell's order).
    #[inline]
    pub fn for_each_near_within(
        &self,
        a: [f64; 2],
        b: [f64; 2],
        extra: f64,
        visit: impl FnMut(usize),
    ) {
        self.visit_box(a, b, self.reach + extra, visit);
    }

    #[inline]
    fn visit_box(&self, a: [f64; 2], b: [f64; 2], widen: f64, mut visit: impl FnMut(usize)) {
        if self.items.is_empty() {
            return;
        }
        // Cell coordinates, clamped to the grid: for a non-negative
        // coordinate the truncating cast is the floor, so no `floor` call
        // (a library call on the baseline x86-64 target) in the query.
        let cell_range = |lo: f64, hi: f64, origin: f64, count: usize| {
            let lo = (lo - widen - origin) / self.cell;
            let hi = (hi + widen - origin) / self.cell;
            if !(hi >= 0.0 && lo < count as f64) {
                // Beside the grid, or NaN.
                return None;
            }
            Some(((lo.max(0.0)) as usize, (hi as usize).min(count - 1)))
        };
        let Some((i0, i1)) = cell_range(a[0].min(b[0]), a[0].max(b[0]), self.origin[0], self.nx)
        else {
            return;
        };
        let Some((j0, j1)) = cell_range(a[1].min(b[1]), a[1].max(b[1]), self.origin[1], self.ny)
        else {
            return;
        };
        for j in j0..=j1 {
            let row = j * self.nx;
            let (s, e) = (
                self.start[row + i0] as usize,
                self.start[row + i1 + 1] as usize,
            );
            for &o in &self.items[s..e] {
                visit(o as usize);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every obstacle that a brute-force distance test finds within
    /// reach of a segment is visited, on random fields and segments.
    #[test]
    fn the_grid_finds_every_obstacle_within_reach() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..50 {
            let count = 1 + (rnd() * 300.0) as usize;
            let span = 0.5 + 20.0 * rnd();
            let centers: Vec<[f64; 2]> = (0..count)
                .map(|_| [span * (rnd() - 0.5), span * (rnd() - 0.5)])
                .collect();
            let radii: Vec<f64> = (0..count).map(|_| 0.01 + 0.1 * rnd()).collect();
            let (l, r) = (0.14, 0.03);
            let grid = Grid::new(&centers, &radii, l, r);
            for _ in 0..40 {
                let c = [span * (rnd() - 0.5), span * (rnd() - 0.5)];
                let th = 7.0 * rnd();
                let a = [c[0] - l * th.cos(), c[1] - l * th.sin()];
                let b = [c[0] + l * th.cos(), c[1] + l * th.sin()];
                let mut seen = vec![0; count];
                grid.for_each_near(a, b, |o| seen[o] += 1);
                for o in 0..count {
                    // Distance from the segment.
                    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                    let s = (((centers[o][0] - a[0]) * dx + (centers[o][1] - a[1]) * dy)
                        / (dx * dx + dy * dy))
                        .clamp(0.0, 1.0);
                    let d = (a[0] + s * dx - centers[o][0]).hypot(a[1] + s * dy - centers[o][1]);
                    assert!(seen[o] <= 1, "trial {trial}: visited twice");
                    if d < r + radii[o] {
                        assert_eq!(seen[o], 1, "trial {trial}: obstacle {o} at {d} missed");
                    }
                }
            }
        }
    }
}
