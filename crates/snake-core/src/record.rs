//! The trajectory table: column names and a streaming CSV writer with
//! shortest round-trip number formatting.

use std::io::{self, Write};

use crate::dynamics::Observation;

/// Number of columns for `links` links: 7 + 2n + 3(n − 1) + 2n.
pub fn column_count(links: usize) -> usize {
    7 + 2 * links + 3 * (links - 1) + 2 * links
}

/// The column names, in order: `t, px, py, vx, vy, vt, heading,
/// theta_1..theta_n, dtheta_1..dtheta_n, phi_1..phi_{n-1},
/// phi_ref_1..phi_ref_{n-1}, u_1..u_{n-1}, x_1..x_n, y_1..y_n`.
pub fn column_names(links: usize) -> Vec<String> {
    let mut names: Vec<String> = ["t", "px", "py", "vx", "vy", "vt", "heading"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut push = |prefix: &str, count: usize| {
        names.extend((1..=count).map(|i| format!("{prefix}_{i}")));
    };
    push("theta", links);
    push("dtheta", links);
    push("phi", links - 1);
    push("phi_ref", links - 1);
    push("u", links - 1);
    push("x", links);
    push("y", links);
    names
}

/// Writes observations as CSV rows. Numbers use the shortest
/// representation that reads back to the same f64 (Ryū). A non-finite value
/// is refused with an error naming its column and time, so NaN never
/// reaches a file silently.
pub struct CsvWriter<W: Write> {
    out: W,
    names: Vec<String>,
    number: ryu::Buffer,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header row for `links` links. Wrap files in a
    /// `BufWriter`; the writer does no buffering of its own.
    pub fn new(mut out: W, links: usize) -> io::Result<Self> {
        let names = column_names(links);
        out.write_all(names.join(",").as_bytes())?;
        out.write_all(b"\n")?;
        Ok(CsvWriter {
            out,
            names,
            number: ryu::Buffer::new(),
        })
    }

    /// Appends one row.
    pub fn write(&mut self, obs: &Observation) -> io::Result<()> {
        for (column, v) in obs.row_values().enumerate() {
            if !v.is_finite() {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!(
                        "non-finite value {v} in column `{}` at t = {} s",
                        self.names[column], obs.t
                    ),
                ));
            }
            if column > 0 {
                self.out.write_all(b",")?;
            }
            self.out
                .write_all(self.number.format_finite(v).as_bytes())?;
        }
        self.out.write_all(b"\n")
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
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
    }

    /// Appends the row's values (in the order of [`column_names`]) to a
    /// row-major table.
    pub fn append_row(&self, table: &mut Vec<f64>) {
        table.extend(self.row_values());
    }
}
