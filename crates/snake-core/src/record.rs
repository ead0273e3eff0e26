//! The trajectory table: column names and a streaming CSV writer with
//! shortest round-trip number formatting.

use std::io::{self, Write};

use crate::display::Compact;
use crate::dynamics::{Observation, SnakeModel};

/// The guidance columns a table has after `power`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GuidanceColumns {
    /// No guidance: no extra columns.
    #[default]
    None,
    /// Heading control: `phi0, heading_ref` (rad).
    Heading,
    /// Path following: `phi0, heading_ref` (rad), `cross_track_error` (m),
    /// `segment` (from 0).
    Path,
}

impl GuidanceColumns {
    /// The columns for a model's guidance.
    pub fn of(model: &SnakeModel) -> GuidanceColumns {
        match model.guidance() {
            None => GuidanceColumns::None,
            Some(g) if g.is_path() => GuidanceColumns::Path,
            Some(_) => GuidanceColumns::Heading,
        }
    }

    /// The column names, in order.
    pub fn names(self) -> &'static [&'static str] {
        match self {
            GuidanceColumns::None => &[],
            GuidanceColumns::Heading => &["phi0", "heading_ref"],
            GuidanceColumns::Path => &["phi0", "heading_ref", "cross_track_error", "segment"],
        }
    }
}

/// Number of columns for `links` links without guidance:
/// 7 + 2n + 3(n − 1) + 2n + 1.
pub fn column_count(links: usize) -> usize {
    7 + 2 * links + 3 * links.saturating_sub(1) + 2 * links + 1
}

/// Number of columns for `links` links with the guidance columns `guidance`.
pub fn column_count_with(links: usize, guidance: GuidanceColumns) -> usize {
    column_count(links) + guidance.names().len()
}

/// The column names with the guidance columns after `power` (see
/// [`column_names`] and [`GuidanceColumns`]).
pub fn column_names_with(links: usize, guidance: GuidanceColumns) -> Vec<String> {
    let mut names = column_names(links);
    names.extend(guidance.names().iter().map(|s| s.to_string()));
    names
}

/// The column names, in order: `t, px, py, vx, vy, vt, heading,
/// theta_1..theta_n, dtheta_1..dtheta_n, phi_1..phi_{n-1},
/// phi_ref_1..phi_ref_{n-1}, u_1..u_{n-1}, x_1..x_n, y_1..y_n, power`
/// (power = Σ u_i φ̇_i, W), without guidance (see [`column_names_with`]).
///
/// # Panics
/// If the 9n + 5 names do not fit in memory: `links` is a robot's link
/// count (at most [`crate::scenario::MAX_LINKS`] in a scenario); check a
/// count from a user against that first.
pub fn column_names(links: usize) -> Vec<String> {
    let mut names: Vec<String> = ["t", "px", "py", "vx", "vy", "vt", "heading"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let joints = links.saturating_sub(1);
    let mut push = |prefix: &str, count: usize| {
        names.extend((1..=count).map(|i| format!("{prefix}_{i}")));
    };
    push("theta", links);
    push("dtheta", links);
    push("phi", joints);
    push("phi_ref", joints);
    push("u", joints);
    push("x", links);
    push("y", links);
    names.push("power".to_string());
    names
}

/// Writes observations as CSV rows. Numbers use the shortest
/// representation that reads back to the same f64 (zmij, a Schubfach
/// algorithm; byte-for-byte the same text as Ryū, and faster). A non-finite value
/// is refused with an error naming its column and time, so NaN never
/// reaches a file silently.
pub struct CsvWriter<W: Write> {
    out: W,
    names: Vec<String>,
    number: zmij::Buffer,
    /// The row being formatted, long enough for the longest possible row
    /// (every number at its longest, [`MAX_NUMBER_BYTES`], plus a
    /// separator): one write to `out` per row.
    line: Vec<u8>,
}

/// The longest text zmij writes for an f64 (e.g. `-2.2250738585072014e-308`
/// is 24 bytes); its buffer is this long.
const MAX_NUMBER_BYTES: usize = 24;

impl<W: Write> CsvWriter<W> {
    /// Writes the header row for `links` links without guidance. Wrap
    /// files in a `BufWriter`; the writer hands it one whole row at a time.
    pub fn new(out: W, links: usize) -> io::Result<Self> {
        Self::with_guidance(out, links, GuidanceColumns::None)
    }

    /// Writes the header row for `links` links and the guidance columns
    /// `guidance` ([`GuidanceColumns::of`] the model).
    pub fn with_guidance(mut out: W, links: usize, guidance: GuidanceColumns) -> io::Result<Self> {
        let names = column_names_with(links, guidance);
        out.write_all(names.join(",").as_bytes())?;
        out.write_all(b"\n")?;
        Ok(CsvWriter {
            out,
            line: vec![0; names.len() * (MAX_NUMBER_BYTES + 1)],
            names,
            number: zmij::Buffer::new(),
        })
    }

    /// Appends one row.
    pub fn write(&mut self, obs: &Observation) -> io::Result<()> {
        self.write_values(obs.row_values())
    }

    /// Appends one row given as its values in column order (as
    /// [`Observation::append_row`] lays them out); the first is the time.
    ///
    /// # Panics
    /// If `values` does not have one value per column.
    pub fn write_row(&mut self, values: &[f64]) -> io::Result<()> {
        assert_eq!(values.len(), self.names.len(), "one value per column");
        self.write_values(values.iter().copied())
    }

    fn write_values(&mut self, values: impl Iterator<Item = f64>) -> io::Result<()> {
        let mut end = 0;
        let mut written = 0;
        let mut t = 0.0;
        for (column, v) in values.enumerate() {
            if column >= self.names.len() {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "a row of more than the table's {} columns (a guidance run needs CsvWriter::with_guidance)",
                        self.names.len()
                    ),
                ));
            }
            written = column + 1;
            if column == 0 {
                t = v;
            }
            if !v.is_finite() {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "non-finite value {v} in column `{}` at t = {} s",
                        self.names[column],
                        Compact(t)
                    ),
                ));
            }
            if column > 0 {
                self.line[end] = b',';
                end += 1;
            }
            let text = self.number.format_finite(v).as_bytes();
            copy_short(&mut self.line[end..end + MAX_NUMBER_BYTES], text);
            end += text.len();
        }
        if written < self.names.len() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "a row of {written} values for the table's {} columns",
                    self.names.len()
                ),
            ));
        }
        // Each column has room for its number and one separator: the
        // last column's is the newline.
        self.line[end] = b'\n';
        self.out.write_all(&self.line[..=end])
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Copies `text` (at most [`MAX_NUMBER_BYTES`] long) to the start of
/// `to` with a few fixed-size, possibly overlapping moves, instead of a
/// call to `memcpy` per number: a quarter of the CSV writer's time went
/// to those calls.
#[inline(always)]
fn copy_short(to: &mut [u8], text: &[u8]) {
    let n = text.len();
    debug_assert!(n <= MAX_NUMBER_BYTES && to.len() >= MAX_NUMBER_BYTES);
    if n >= 8 {
        to[..8].copy_from_slice(&text[..8]);
        if n > 16 {
            to[8..16].copy_from_slice(&text[8..16]);
        }
        to[n - 8..n].copy_from_slice(&text[n - 8..]);
    } else if n >= 4 {
        to[..4].copy_from_slice(&text[..4]);
        to[n - 4..n].copy_from_slice(&text[n - 4..]);
    } else {
        for (d, s) in to.iter_mut().zip(text) {
            *d = *s;
        }
    }
}

impl Observation {
    /// The row's values in the order of [`column_names`].
    pub fn row_values(&self) -> impl Iterator<Item = f64> + '_ {
        [
            self.t,
            self.px,
            self.py,
            self.vx,
            self.vy,
            self.forward_velocity,
            self.heading,
        ]
        .into_iter()
        .chain(self.theta.iter().copied())
        .chain(self.theta_rate.iter().copied())
        .chain(self.phi.iter().copied())
        .chain(self.phi_ref.iter().copied())
        .chain(self.torques.iter().copied())
        .chain(self.x.iter().copied())
        .chain(self.y.iter().copied())
        .chain(std::iter::once(self.power))
        .chain(self.guidance_values())
    }

    /// The guidance columns' values (see [`GuidanceColumns`]): none
    /// without guidance.
    fn guidance_values(&self) -> impl Iterator<Item = f64> {
        let (values, count) = match self.guidance {
            None => ([0.0; 4], 0),
            Some(g) => (
                [
                    g.offset,
                    g.heading_ref,
                    g.cross_track_error,
                    g.segment as f64,
                ],
                if self.guidance_path { 4 } else { 2 },
            ),
        };
        values.into_iter().take(count)
    }

    /// Appends the row's values (in the order of [`column_names`]) to a
    /// row-major table.
    pub fn append_row(&self, table: &mut Vec<f64>) {
        table.extend(self.row_values());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The short copy equals a plain copy at every length it can be given.
    #[test]
    fn copy_short_copies_every_length() {
        let text: Vec<u8> = (b'a'..).take(MAX_NUMBER_BYTES).collect();
        for n in 0..=MAX_NUMBER_BYTES {
            let mut to = [b'#'; MAX_NUMBER_BYTES + 3];
            copy_short(&mut to, &text[..n]);
            assert_eq!(&to[..n], &text[..n], "length {n}");
            assert!(
                to[n..].iter().all(|&b| b == b'#'),
                "length {n}: wrote past the text"
            );
        }
    }

    /// Rows of numbers of every length (down to one character and up to
    /// the longest zmij writes) read back to the same bits, one row per
    /// line, one field per column.
    #[test]
    fn rows_read_back_exactly() {
        let links = 3;
        let columns = column_count(links);
        let longest = [-2.2250738585072014e-308, -1.7976931348623157e308, -5e-324];
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut rows = Vec::new();
        for r in 0..400 {
            let row: Vec<f64> = (0..columns)
                .map(|c| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    match (r + c) % 5 {
                        // Any bit pattern (any magnitude and sign), if finite.
                        0 => Some(f64::from_bits(state))
                            .filter(|v| v.is_finite())
                            .unwrap_or(1.5),
                        1 => -f64::from_bits(state >> 2), // |v| < 2, often tiny
                        2 => (state % 10) as f64,         // "0.0" … "9.0"
                        3 => longest[(state % 3) as usize],
                        _ => (state >> 11) as f64 / (1u64 << 53) as f64,
                    }
                })
                .collect();
            rows.push(row);
        }
        let mut csv = CsvWriter::new(Vec::new(), links).unwrap();
        for row in &rows {
            csv.write_row(row).unwrap();
        }
        let text = String::from_utf8(csv.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), column_names(links).join(","));
        let mut longest_seen = 0;
        for (row, line) in rows.iter().zip(lines.by_ref()) {
            let fields: Vec<&str> = line.split(',').collect();
            assert_eq!(fields.len(), columns, "{line}");
            for (v, field) in row.iter().zip(&fields) {
                assert_eq!(
                    field.parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{field}"
                );
                longest_seen = longest_seen.max(field.len());
            }
        }
        assert_eq!(lines.next(), None);
        assert_eq!(longest_seen, MAX_NUMBER_BYTES);
    }

    /// Every formatted number reads back to the same f64 (the property the
    /// CSV promises), over a spread of magnitudes and random bit patterns.
    #[test]
    fn numbers_round_trip() {
        let mut buffer = zmij::Buffer::new();
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut checked = 0;
        for i in 0..200_000u64 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = if i % 2 == 0 {
                f64::from_bits(state)
            } else {
                (state >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi((i % 40) as i32 - 20)
            };
            if !v.is_finite() {
                continue;
            }
            let text = buffer.format_finite(v);
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{v:e} -> {text}"
            );
            checked += 1;
        }
        assert!(checked > 150_000);
        for (v, text) in [(0.0, "0.0"), (0.01, "0.01"), (-2.5, "-2.5"), (60.0, "60.0")] {
            assert_eq!(buffer.format_finite(v), text);
        }
    }
}
