//! Per-link candidate lists of pegs kept across evaluations (Verlet lists
//! with a skin), so that most evaluations test only the one or two pegs
//! near each link instead of every peg in the grid cells around it.
//!
//! The list of link i holds, in the grid's visiting order, every peg o
//! whose distance from the link's axis segment was below R_o + r + s (the
//! skin s) when the list was built, and the segment's ends (a₀, b₀) then.
//! At a later evaluation with ends (a, b) the list is reused while both
//! ends moved less than 0.9 s: every point of the segment is the same
//! affine combination of its ends, so it moved at most max(|a − a₀|,
//! |b − b₀|) < 0.9 s, and the distance of a peg from the segment, a
//! 1-Lipschitz function of the segment's points, changed by less than
//! that. A peg left out was farther than R_o + r + s, so it is still
//! farther than R_o + r + 0.1 s: out of reach, as the full query would
//! find it. The 0.1 s left over is many orders of magnitude above the
//! rounding of these distances (≈ 1e-16 m).
//!
//! The pegs found are then exactly those the grid query gives within
//! reach, in the same order (the grid visits pegs in one global order:
//! row by row of cells, then cell by cell, then in the cell's order, and a
//! list is a subsequence of it), so the sums of their forces are the same
//! bit for bit. A link with more than [`CAPACITY`] candidates uses the
//! grid query itself until its next rebuild. No allocation after
//! [`Neighbours::new`].
//!
//! Cost model: a rebuild is one grid query widened by s, O(pegs in the
//! cells); an evaluation with a valid list is O(1 + candidates). A link
//! moving at speed v rebuilds about every 0.9 s / v seconds.

use super::contact::{self, LinkState};
use super::grid::Grid;

/// The most candidates one link keeps; a link with more uses the grid.
pub const CAPACITY: usize = 16;

/// The per-link candidate lists.
#[derive(Debug, Clone)]
pub(crate) struct Neighbours {
    /// Skin s (m).
    skin: f64,
    /// (0.9 s)²: the largest squared end displacement a list survives.
    reuse_limit_sq: f64,
    /// CAPACITY slots per link.
    items: Vec<u32>,
    /// Candidates of each link; `OVERFLOW`: too many, use the grid.
    len: Vec<u32>,
    /// The segment's ends when each list was built: a_x, a_y, b_x, b_y
    /// (NaN: never built).
    anchor: Vec<[f64; 4]>,
    /// Whether lists are used at all (off: every evaluation queries the
    /// grid, the reference the lists are tested against).
    enabled: bool,
    /// How many lists were built (for the cost model).
    rebuilds: u64,
}

const OVERFLOW: u32 = u32::MAX;

impl Neighbours {
    /// Lists for `links` links with skin `skin` (m, > 0).
    pub(crate) fn new(links: usize, skin: f64) -> Neighbours {
        Neighbours {
            skin,
            reuse_limit_sq: (0.9 * skin) * (0.9 * skin),
            items: vec![0; links * CAPACITY],
            len: vec![0; links],
            anchor: vec![[f64::NAN; 4]; links],
            enabled: true,
            rebuilds: 0,
        }
    }

    /// Turns the lists on or off (off: the grid query at every evaluation).
    #[cfg(test)]
    pub(crate) fn set_enabled(&mut self, on: bool) {
        self.enabled = on;
        self.anchor.fill([f64::NAN; 4]);
    }

    /// How many lists have been built.
    pub(crate) fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Calls `visit` with every peg that may touch link `i` (axis from `a`
    /// to `b`, state `link`, radius `r`), each once, in the grid's order:
    /// from the link's list, rebuilt first if the link has moved too far,
    /// or from the grid query itself.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn for_each_candidate(
        &mut self,
        i: usize,
        link: &LinkState,
        l: f64,
        r: f64,
        a: [f64; 2],
        b: [f64; 2],
        grid: &Grid,
        centers: &[[f64; 2]],
        radii: &[f64],
        mut visit: impl FnMut(usize),
    ) {
        if !self.enabled || i >= self.len.len() {
            grid.for_each_near(a, b, visit);
            return;
        }
        let [ax, ay, bx, by] = self.anchor[i];
        let moved_a = (a[0] - ax) * (a[0] - ax) + (a[1] - ay) * (a[1] - ay);
        let moved_b = (b[0] - bx) * (b[0] - bx) + (b[1] - by) * (b[1] - by);
        // NaN (never built, or a NaN state) rebuilds: `max` would drop a
        // NaN, so each end is compared by itself.
        let holds = moved_a < self.reuse_limit_sq && moved_b < self.reuse_limit_sq;
        if !holds {
            self.rebuild(i, link, l, r, a, b, grid, centers, radii);
        }
        let len = self.len[i];
        if len == OVERFLOW {
            grid.for_each_near(a, b, visit);
            return;
        }
        let start = i * CAPACITY;
        for &o in &self.items[start..start + len as usize] {
            visit(o as usize);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn rebuild(
        &mut self,
        i: usize,
        link: &LinkState,
        l: f64,
        r: f64,
        a: [f64; 2],
        b: [f64; 2],
        grid: &Grid,
        centers: &[[f64; 2]],
        radii: &[f64],
    ) {
        self.rebuilds += 1;
        let start = i * CAPACITY;
        let slots = &mut self.items[start..start + CAPACITY];
        let mut len = 0usize;
        let skin = self.skin;
        grid.for_each_near_within(a, b, skin, |o| {
            let reach = radii[o] + r + skin;
            if contact::axis_distance_sq(link, l, centers[o]) < reach * reach {
                if len < CAPACITY {
                    slots[len] = o as u32;
                }
                len += 1;
            }
        });
        self.len[i] = if len > CAPACITY { OVERFLOW } else { len as u32 };
        self.anchor[i] = [a[0], a[1], b[0], b[1]];
    }
}
