//! The trajectory table: column names, a selection of columns
//! ([`ColumnSelection`]), a streaming CSV writer with shortest round-trip
//! number formatting, and the size estimate of a table
//! ([`estimated_csv_bytes`]).

use std::io::{self, Write};

use snake_core::display::Compact;
use snake_core::dynamics::{Observation, SnakeModel};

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
    /// Integral LOS path following: the path columns, then
    /// `integral_state` (y_int, m).
    IntegralPath,
}

impl GuidanceColumns {
    /// The columns for a model's guidance.
    pub fn of(model: &SnakeModel) -> GuidanceColumns {
        match model.guidance() {
            None => GuidanceColumns::None,
            Some(g) if g.is_integral() => GuidanceColumns::IntegralPath,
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
            GuidanceColumns::IntegralPath => &[
                "phi0",
                "heading_ref",
                "cross_track_error",
                "segment",
                "integral_state",
            ],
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
/// count (at most `snake_scenario::MAX_LINKS` in a scenario); check a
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

/// The per-link and per-joint column groups of the CSV (`theta_1` …), in
/// table order, with whether each has one column per link (else one per
/// joint).
pub const COLUMN_GROUPS: [(&str, bool); 7] = [
    ("theta", true),
    ("dtheta", true),
    ("phi", false),
    ("phi_ref", false),
    ("u", false),
    ("x", true),
    ("y", true),
];

/// The columns before the groups.
const LEADING: [&str; 7] = ["t", "px", "py", "vx", "vy", "vt", "heading"];

/// A choice of the table's columns, in the order they are written: the
/// whole table ([`ColumnSelection::all`]) or a list such as
/// `t,px,py,vt` ([`ColumnSelection::parse`]). The values a
/// [`CsvWriter`] writes for a selected column are the very bytes the full
/// table has in that column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColumnSelection {
    /// The selected columns' names, in output order.
    names: Vec<String>,
    /// Their positions in the full row ([`column_names_with`] order).
    indices: Vec<usize>,
    /// Columns of the full table.
    width: usize,
}

/// Why a column list was refused; the message names the column and the
/// valid ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ColumnError {
    /// The list names no column (empty, or an empty item as in `t,,px`).
    #[error("an empty column name in `{list}`; give names separated by commas, e.g. `t,px,py,vt`")]
    Empty {
        /// The list as given.
        list: String,
    },
    /// A name that is not a column of this table.
    #[error("unknown column `{name}`; the columns are {valid}")]
    Unknown {
        /// The name as given.
        name: String,
        /// The valid names, with groups as `theta_1 … theta_5` (`theta_*`).
        valid: String,
    },
    /// A column named twice (directly or through a group such as `theta_*`).
    #[error("column `{name}` is selected twice")]
    Duplicate {
        /// The column's name.
        name: String,
    },
}

impl ColumnSelection {
    /// Every column of the table for `links` links with the guidance
    /// columns `guidance`, in table order.
    pub fn all(links: usize, guidance: GuidanceColumns) -> ColumnSelection {
        let names = column_names_with(links, guidance);
        ColumnSelection {
            indices: (0..names.len()).collect(),
            width: names.len(),
            names,
        }
    }

    /// The columns named in `list`, comma-separated, in the order given
    /// (spaces around names are ignored). A name is a column of
    /// [`column_names_with`]`(links, guidance)`, or a group `NAME_*` for
    /// all the columns `NAME_1, NAME_2, …` of one per-link or per-joint
    /// group (`theta`, `dtheta`, `phi`, `phi_ref`, `u`, `x`, `y`; `phi_*`
    /// is the joint angles only, not `phi_ref_*`). A column may be named
    /// once.
    pub fn parse(
        list: &str,
        links: usize,
        guidance: GuidanceColumns,
    ) -> Result<ColumnSelection, ColumnError> {
        let width = column_count_with(links, guidance);
        let joints = links.saturating_sub(1);
        let mut names = Vec::new();
        let mut indices = Vec::new();
        let mut taken = vec![false; width];
        let mut take = |index: usize, names: &mut Vec<String>| -> Result<(), ColumnError> {
            let name = column_name(index, links, guidance);
            if std::mem::replace(&mut taken[index], true) {
                return Err(ColumnError::Duplicate { name });
            }
            names.push(name);
            indices.push(index);
            Ok(())
        };
        for item in list.split(',').map(str::trim) {
            if item.is_empty() {
                return Err(ColumnError::Empty {
                    list: list.to_string(),
                });
            }
            let unknown = || ColumnError::Unknown {
                name: item.to_string(),
                valid: describe_columns(links, guidance),
            };
            if let Some(i) = LEADING.iter().position(|&c| c == item) {
                take(i, &mut names)?;
                continue;
            }
            let mut trailing = std::iter::once("power").chain(guidance.names().iter().copied());
            if let Some(i) = trailing.position(|c| c == item) {
                take(column_count(links) - 1 + i, &mut names)?;
                continue;
            }
            let (prefix, suffix) = item.rsplit_once('_').ok_or_else(unknown)?;
            let mut start = LEADING.len();
            let mut found = None;
            for (group, per_link) in COLUMN_GROUPS {
                let count = if per_link { links } else { joints };
                if group == prefix {
                    found = Some((start, count));
                    break;
                }
                start += count;
            }
            let (start, count) = found.ok_or_else(unknown)?;
            if suffix == "*" {
                for k in 0..count {
                    take(start + k, &mut names)?;
                }
                continue;
            }
            // Only the name as the table spells it: `theta_1`, not `theta_01`.
            match suffix.parse::<usize>() {
                Ok(k) if (1..=count).contains(&k) && suffix == k.to_string() => {
                    take(start + k - 1, &mut names)?;
                }
                _ => return Err(unknown()),
            }
        }
        Ok(ColumnSelection {
            names,
            indices,
            width,
        })
    }

    /// The selection for the table with the `contact_fn_1 … contact_fn_n`
    /// columns (Σ f_n on each link, N) after all the others, as a scenario
    /// with obstacles or walls writes it: for the whole table
    /// (`all = true`) they are selected too; otherwise only the table
    /// grows by their n columns (a `--columns` list does not name them).
    pub fn with_contact_columns(self, links: usize, all: bool) -> ColumnSelection {
        self.with_trailing("contact_fn", links, all)
    }

    /// The selection for the table with the `stop_torque_1 …
    /// stop_torque_{n-1}` columns (the joint stops' torques τ_s, N·m, of
    /// the sign of the joint torques u) after all the others (after the
    /// contact columns, if any), as a scenario with `[joints]` stops
    /// writes it: selected for the whole table (`all = true`), otherwise
    /// only the table grows by their n − 1 columns.
    pub fn with_stop_columns(self, links: usize, all: bool) -> ColumnSelection {
        self.with_trailing("stop_torque", links.saturating_sub(1), all)
    }

    /// The table grown by `count` columns `PREFIX_1 …` after all the
    /// others, selected if `all`.
    fn with_trailing(mut self, prefix: &str, count: usize, all: bool) -> ColumnSelection {
        if all {
            self.names
                .extend((1..=count).map(|i| format!("{prefix}_{i}")));
            self.indices.extend(self.width..self.width + count);
        }
        self.width += count;
        self
    }

    /// The selected columns' names, in output order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The selected columns' positions in the full row, in output order.
    pub fn indices(&self) -> &[usize] {
        &self.indices
    }

    /// Number of selected columns.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether no column is selected (never, for a parsed selection).
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Number of columns of the full table.
    pub fn table_width(&self) -> usize {
        self.width
    }

    /// Whether this is the whole table in table order.
    pub fn is_all(&self) -> bool {
        self.indices.len() == self.width && self.indices.iter().enumerate().all(|(i, &c)| i == c)
    }
}

/// The name of column `index` of the table (see [`column_names_with`]).
fn column_name(index: usize, links: usize, guidance: GuidanceColumns) -> String {
    if index < LEADING.len() {
        return LEADING[index].to_string();
    }
    let joints = links.saturating_sub(1);
    let mut start = LEADING.len();
    for (group, per_link) in COLUMN_GROUPS {
        let count = if per_link { links } else { joints };
        if index < start + count {
            return format!("{group}_{}", index - start + 1);
        }
        start += count;
    }
    match index - start {
        0 => "power".to_string(),
        i => guidance.names()[i - 1].to_string(),
    }
}

/// The valid column names in words: `` `t`, `px`, …, `theta_1` … `theta_5`
/// (`theta_*`), … ``.
fn describe_columns(links: usize, guidance: GuidanceColumns) -> String {
    let joints = links.saturating_sub(1);
    let mut parts: Vec<String> = LEADING.iter().map(|c| format!("`{c}`")).collect();
    for (group, per_link) in COLUMN_GROUPS {
        let count = if per_link { links } else { joints };
        parts.push(match count {
            1 => format!("`{group}_1` (`{group}_*`)"),
            _ => format!("`{group}_1` … `{group}_{count}` (`{group}_*`)"),
        });
    }
    parts.extend(
        std::iter::once("power")
            .chain(guidance.names().iter().copied())
            .map(|c| format!("`{c}`")),
    );
    format!("{} (for {links} links)", parts.join(", "))
}

/// Bytes a CSV number takes on average, with its separator: the
/// trajectories' numbers are mostly 17-digit shortest forms such as
/// `-0.12345678901234567` (19 characters and a comma); 2,000 links over
/// 60 s wrote 1.66 GB for 6,001 × 14,005 numbers, 19.8 bytes each.
pub const CSV_BYTES_PER_VALUE: u64 = 20;

/// About how many bytes a table of `rows` rows and `columns` columns takes
/// as CSV (header included): rows × columns × [`CSV_BYTES_PER_VALUE`]. An
/// estimate for warnings, not a bound.
pub fn estimated_csv_bytes(rows: u64, columns: usize) -> u64 {
    let header = columns as u64 * 12;
    rows.saturating_mul(columns as u64)
        .saturating_mul(CSV_BYTES_PER_VALUE)
        .saturating_add(header)
}

/// CSV text being formatted: a byte buffer that rows are written into in
/// place. It only grows, and [`clear`](Self::clear) keeps its bytes, so
/// formatting batch after batch into one `CsvText` neither allocates nor
/// clears memory nor copies a row once more (as appending to a `Vec<u8>`
/// would: a row is formatted at its longest possible length first).
#[derive(Debug, Clone, Default)]
pub struct CsvText {
    /// Always initialised; the text is `bytes[..len]`.
    bytes: Vec<u8>,
    len: usize,
}

impl CsvText {
    /// An empty text with room for `bytes` bytes.
    pub fn with_capacity(bytes: usize) -> CsvText {
        CsvText {
            bytes: vec![0; bytes],
            len: 0,
        }
    }

    /// The text written so far.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    /// Bytes written so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is written.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forgets the text, keeping the room.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// At least `n` bytes of room after the text (grown, doubling, if
    /// there are fewer).
    fn room(&mut self, n: usize) -> &mut [u8] {
        let needed = self.len + n;
        if self.bytes.len() < needed {
            self.bytes.resize(needed.max(2 * self.bytes.len()), 0);
        }
        &mut self.bytes[self.len..]
    }
}

/// Formats observations as CSV rows into a [`CsvText`]: the rows of
/// [`CsvWriter`], without the output (for formatting in one place and
/// writing in another, e.g. on formatting threads). Numbers use the
/// shortest representation that reads back to the same f64 (zmij, a
/// Schubfach algorithm; byte-for-byte the same text as Ryū, and faster).
/// A non-finite value is refused with an error naming its column and
/// time, so NaN never reaches a file silently; a refused row leaves the
/// text as it was.
pub struct CsvFormatter {
    /// The written columns' names.
    names: Vec<String>,
    number: zmij::Buffer,
    /// With a selection of columns: their positions in the full row, and
    /// the full row's values (reused: no allocation per row).
    selection: Option<(Vec<usize>, Vec<f64>)>,
    /// Columns of the full row.
    width: usize,
}

/// The longest text zmij writes for an f64 (e.g. `-2.2250738585072014e-308`
/// is 24 bytes); its buffer is this long.
const MAX_NUMBER_BYTES: usize = 24;

impl Clone for CsvFormatter {
    fn clone(&self) -> CsvFormatter {
        CsvFormatter {
            names: self.names.clone(),
            number: zmij::Buffer::new(),
            selection: self.selection.clone(),
            width: self.width,
        }
    }
}

impl std::fmt::Debug for CsvFormatter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvFormatter")
            .field("names", &self.names)
            .field("width", &self.width)
            .finish_non_exhaustive()
    }
}

impl CsvFormatter {
    /// Formats the rows of the selected columns (every row then has those
    /// columns, in the selection's order, each the same text as in the
    /// full table). The rows given are still full rows.
    pub fn new(columns: &ColumnSelection) -> CsvFormatter {
        let selection = (!columns.is_all()).then(|| {
            (
                columns.indices().to_vec(),
                Vec::with_capacity(columns.width),
            )
        });
        CsvFormatter {
            names: columns.names().to_vec(),
            number: zmij::Buffer::new(),
            selection,
            width: columns.width,
        }
    }

    /// The header row (the names, comma-separated, and a newline).
    pub fn header(&self) -> String {
        let mut header = self.names.join(",");
        header.push('\n');
        header
    }

    /// The longest a row can be (every number at its longest, each with
    /// its separator).
    pub fn max_row_bytes(&self) -> usize {
        self.names.len().max(1) * (MAX_NUMBER_BYTES + 1)
    }

    /// Appends the row of `obs` to `text`.
    pub fn append(&mut self, obs: &Observation, text: &mut CsvText) -> io::Result<()> {
        let head = [
            obs.t,
            obs.px,
            obs.py,
            obs.vx,
            obs.vy,
            obs.forward_velocity,
            obs.heading,
        ];
        let (guidance, count) = guidance_array(obs);
        // The contact columns (none without obstacles or walls), then the
        // stop torques (none without joint stops), last.
        let stops = if obs.joint_stops {
            &obs.stop_torques[..]
        } else {
            &[]
        };
        self.append_parts(
            &[
                &head,
                &obs.theta,
                &obs.theta_rate,
                &obs.phi,
                &obs.phi_ref,
                &obs.torques,
                &obs.x,
                &obs.y,
                &[obs.power],
                &guidance[..count],
                &obs.contact_normal,
                stops,
            ],
            text,
        )
    }

    /// Appends one row given as its values in column order (as
    /// [`Observation::append_row`] lays them out); the first is the time.
    ///
    /// # Panics
    /// If `values` does not have one value per column.
    pub fn append_row(&mut self, values: &[f64], text: &mut CsvText) -> io::Result<()> {
        assert_eq!(values.len(), self.width, "one value per column");
        self.append_parts(&[values], text)
    }

    /// Appends the row whose values are `parts`, one after the other.
    fn append_parts(&mut self, parts: &[&[f64]], text: &mut CsvText) -> io::Result<()> {
        let count: usize = parts.iter().map(|p| p.len()).sum();
        if count > self.width {
            return Err(self.too_long());
        }
        if count < self.width {
            return Err(self.too_short(count));
        }
        let t = parts.iter().find_map(|p| p.first()).copied().unwrap_or(0.0);
        let room = self.max_row_bytes() + 1;
        let line = text.room(room);
        let end = match self.selection.take() {
            None => {
                let mut end = 0;
                let mut column = 0;
                for part in parts {
                    end = self.put_all(line, end, column, part, t)?;
                    column += part.len();
                }
                Ok(end)
            }
            Some((indices, mut row)) => {
                row.clear();
                for part in parts {
                    row.extend_from_slice(part);
                }
                let mut end = 0;
                let mut written = Ok(());
                for (column, &i) in indices.iter().enumerate() {
                    match self.put_all(line, end, column, &row[i..=i], t) {
                        Ok(e) => end = e,
                        Err(e) => {
                            written = Err(e);
                            break;
                        }
                    }
                }
                self.selection = Some((indices, row));
                written.map(|()| end)
            }
        }?;
        // Each number is followed by a separator: the last one's is the
        // newline.
        let end = if end == 0 {
            line[0] = b'\n';
            1
        } else {
            line[end - 1] = b'\n';
            end
        };
        text.len += end;
        Ok(())
    }

    /// Formats `values`, the values of written columns `column…` at time
    /// `t`, each followed by a comma, at `end` of `line`, and returns the
    /// new end. `line` has room for every column's longest number and
    /// separator.
    #[inline(always)]
    fn put_all(
        &mut self,
        line: &mut [u8],
        mut end: usize,
        column: usize,
        values: &[f64],
        t: f64,
    ) -> io::Result<usize> {
        for (k, &v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(self.non_finite(column + k, v, t));
            }
            let number = self.number.format_finite(v).as_bytes();
            copy_short(&mut line[end..end + MAX_NUMBER_BYTES], number);
            end += number.len();
            line[end] = b',';
            end += 1;
        }
        Ok(end)
    }

    #[cold]
    #[inline(never)]
    fn non_finite(&self, column: usize, v: f64, t: f64) -> io::Error {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "non-finite value {v} in column `{}` at t = {} s",
                self.names[column],
                Compact(t)
            ),
        )
    }

    #[cold]
    fn too_long(&self) -> io::Error {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "a row of more than the table's {} columns (a guidance run needs CsvWriter::with_guidance)",
                self.width
            ),
        )
    }

    #[cold]
    fn too_short(&self, written: usize) -> io::Error {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "a row of {written} values for the table's {} columns",
                self.width
            ),
        )
    }
}

/// Writes observations as CSV rows: a [`CsvFormatter`]'s rows, one write
/// to the output per row.
pub struct CsvWriter<W: Write> {
    out: W,
    format: CsvFormatter,
    /// The row being formatted.
    line: CsvText,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header row for `links` links without guidance. Wrap
    /// files in a `BufWriter`; the writer hands it one whole row at a time.
    pub fn new(out: W, links: usize) -> io::Result<Self> {
        Self::with_guidance(out, links, GuidanceColumns::None)
    }

    /// Writes the header row for `links` links and the guidance columns
    /// `guidance` ([`GuidanceColumns::of`] the model).
    pub fn with_guidance(out: W, links: usize, guidance: GuidanceColumns) -> io::Result<Self> {
        Self::with_columns(out, &ColumnSelection::all(links, guidance))
    }

    /// Writes the header row of the selected columns; every row then has
    /// those columns, in the selection's order, each the same text as in
    /// the full table. The rows given are still full rows (an
    /// [`Observation`] of the selection's table, or [`write_row`](Self::write_row)
    /// with every column).
    pub fn with_columns(mut out: W, columns: &ColumnSelection) -> io::Result<Self> {
        let format = CsvFormatter::new(columns);
        out.write_all(format.header().as_bytes())?;
        Ok(CsvWriter {
            out,
            line: CsvText::with_capacity(format.max_row_bytes() + 1),
            format,
        })
    }

    /// Appends one row.
    pub fn write(&mut self, obs: &Observation) -> io::Result<()> {
        self.line.clear();
        self.format.append(obs, &mut self.line)?;
        self.out.write_all(self.line.as_bytes())
    }

    /// Appends one row given as its values in column order (as
    /// [`Observation::append_row`] lays them out); the first is the time.
    ///
    /// # Panics
    /// If `values` does not have one value per column.
    pub fn write_row(&mut self, values: &[f64]) -> io::Result<()> {
        self.line.clear();
        self.format.append_row(values, &mut self.line)?;
        self.out.write_all(self.line.as_bytes())
    }

    /// The underlying writer.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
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

/// A sample as a row of the table (the core's [`Observation`] has no
/// notion of the table's column order; this crate does).
pub trait TableRow {
    /// The row's values in the order of [`column_names`].
    fn row_values(&self) -> impl Iterator<Item = f64> + '_;

    /// Appends the row's values (in the order of [`column_names`]) to a
    /// row-major table.
    fn append_row(&self, table: &mut Vec<f64>) {
        table.extend(self.row_values());
    }
}

impl TableRow for Observation {
    fn row_values(&self) -> impl Iterator<Item = f64> + '_ {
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
        .chain(guidance_values(self))
    }
}

/// The guidance columns' values of `o` (see [`GuidanceColumns`]): none
/// without guidance.
fn guidance_values(o: &Observation) -> impl Iterator<Item = f64> {
    let (values, count) = guidance_array(o);
    values.into_iter().take(count)
}

/// The guidance columns' values of `o`: the first `count` of the array.
fn guidance_array(o: &Observation) -> ([f64; 5], usize) {
    match o.guidance {
        None => ([0.0; 5], 0),
        Some(g) => (
            [
                g.offset,
                g.heading_ref,
                g.cross_track_error,
                g.segment as f64,
                o.integral_state.unwrap_or(0.0),
            ],
            match (o.guidance_path, o.integral_state) {
                (true, Some(_)) => 5,
                (true, None) => 4,
                _ => 2,
            },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random finite rows of `columns` values (every magnitude and length).
    fn random_rows(columns: usize, count: usize, mut state: u64) -> Vec<Vec<f64>> {
        (0..count)
            .map(|_| {
                (0..columns)
                    .map(|_| {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        let v = f64::from_bits(state);
                        if v.is_finite() {
                            v
                        } else {
                            (state >> 11) as f64 / 7.0
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// The fields of a CSV text: one vector of strings per line.
    fn fields(text: &[u8]) -> Vec<Vec<String>> {
        std::str::from_utf8(text)
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    }

    /// Every selected column of the written table is, byte for byte, the
    /// column of that name in the full table, in the order asked for,
    /// with groups expanded in table order; a full row given as an
    /// observation's values and as a slice writes the same.
    #[test]
    fn a_selection_writes_the_full_tables_columns_byte_for_byte() {
        for (links, guidance) in [
            (5, GuidanceColumns::None),
            (2, GuidanceColumns::None),
            (4, GuidanceColumns::Path),
        ] {
            let width = column_count_with(links, guidance);
            let rows = random_rows(width, 50, 0x1234_5678_9ABC_DEF1 + links as u64);
            let mut full = CsvWriter::with_guidance(Vec::new(), links, guidance).unwrap();
            for row in &rows {
                full.write_row(row).unwrap();
            }
            let full = fields(&full.finish().unwrap());
            let list = match guidance {
                GuidanceColumns::Path => "vt, t,theta_*,phi_2,segment,power,u_*,heading_ref",
                _ => "vt, t,theta_*,phi_1,power,u_*",
            };
            let selection = ColumnSelection::parse(list, links, guidance).unwrap();
            // The names asked for, spelled out independently of the parser.
            let mut expected: Vec<String> = vec!["vt".into(), "t".into()];
            expected.extend((1..=links).map(|i| format!("theta_{i}")));
            match guidance {
                GuidanceColumns::Path => expected.extend(["phi_2".into(), "segment".into()]),
                _ => expected.push("phi_1".into()),
            }
            expected.push("power".into());
            expected.extend((1..links).map(|i| format!("u_{i}")));
            if guidance == GuidanceColumns::Path {
                expected.push("heading_ref".into());
            }
            assert_eq!(selection.names(), expected);
            let mut by_slice = CsvWriter::with_columns(Vec::new(), &selection).unwrap();
            // The formatter alone, into one text grown from nothing.
            let mut formatter = CsvFormatter::new(&selection);
            let mut text = CsvText::default();
            for row in &rows {
                by_slice.write_row(row).unwrap();
                formatter.append_row(row, &mut text).unwrap();
            }
            let by_slice = by_slice.finish().unwrap();
            let header = formatter.header();
            assert_eq!(by_slice[..header.len()], *header.as_bytes());
            assert_eq!(by_slice[header.len()..], *text.as_bytes());
            let picked = fields(&by_slice);
            assert_eq!(picked.len(), full.len());
            assert_eq!(picked[0], expected);
            for (name, column) in expected.iter().zip(0..) {
                let at = full[0].iter().position(|c| c == name).unwrap();
                for (p, f) in picked.iter().zip(&full).skip(1) {
                    assert_eq!(p[column], f[at], "column {name}");
                }
            }
        }
    }

    /// The whole table named column by column in table order is the full
    /// table itself; `NAME_*` is exactly the columns `NAME_<k>`.
    #[test]
    fn groups_and_the_whole_list_match_the_table() {
        let (links, guidance) = (6, GuidanceColumns::Heading);
        let names = column_names_with(links, guidance);
        let everything = ColumnSelection::parse(&names.join(","), links, guidance).unwrap();
        assert!(everything.is_all());
        assert_eq!(everything, ColumnSelection::all(links, guidance));
        for group in ["theta", "dtheta", "phi", "phi_ref", "u", "x", "y"] {
            let selection = ColumnSelection::parse(&format!("{group}_*"), links, guidance).unwrap();
            let members: Vec<&String> = names
                .iter()
                .filter(|n| {
                    n.strip_prefix(group)
                        .and_then(|r| r.strip_prefix('_'))
                        .is_some_and(|k| k.chars().all(|c| c.is_ascii_digit()))
                })
                .collect();
            assert!(members.len() >= links - 1, "{group}");
            assert_eq!(selection.names().iter().collect::<Vec<_>>(), members);
            for (&i, name) in selection.indices().iter().zip(selection.names()) {
                assert_eq!(&names[i], name);
            }
        }
    }

    #[test]
    fn bad_column_lists_name_the_column_and_the_valid_ones() {
        let parse = |list: &str, guidance| ColumnSelection::parse(list, 5, guidance);
        let none = GuidanceColumns::None;
        for bad in [
            "speed", "theta_6", "phi_5", "theta_0", "theta_01", "theta", "foo_*", "T",
        ] {
            let e = parse(&format!("t,{bad}"), none).unwrap_err();
            let text = e.to_string();
            assert!(
                text.contains(&format!("unknown column `{bad}`")),
                "{bad}: {text}"
            );
            for valid in [
                "`vt`",
                "`theta_1` … `theta_5` (`theta_*`)",
                "`phi_1` … `phi_4`",
            ] {
                assert!(text.contains(valid), "{text}");
            }
        }
        // Guidance columns exist only with guidance.
        let e = parse("cross_track_error", GuidanceColumns::Heading).unwrap_err();
        assert!(
            e.to_string()
                .contains("`phi0`, `heading_ref` (for 5 links)"),
            "{e}"
        );
        assert!(parse("cross_track_error", GuidanceColumns::Path).is_ok());
        assert!(matches!(
            parse("t,px,theta_*,theta_2", none),
            Err(ColumnError::Duplicate { name }) if name == "theta_2"
        ));
        assert!(matches!(
            parse("t,t", none),
            Err(ColumnError::Duplicate { .. })
        ));
        for empty in ["", "t,,px", "t,", " "] {
            assert!(
                matches!(parse(empty, none), Err(ColumnError::Empty { .. })),
                "{empty:?}"
            );
        }
    }

    /// A selected non-finite value is refused with its column's name; an
    /// unselected one is not written, so not checked.
    #[test]
    fn a_selection_refuses_non_finite_values_it_writes() {
        let links = 3;
        let selection = ColumnSelection::parse("t,u_2", links, GuidanceColumns::None).unwrap();
        let mut row = vec![0.5; column_count(links)];
        let mut csv = CsvWriter::with_columns(Vec::new(), &selection).unwrap();
        row[1] = f64::NAN; // px, not selected
        csv.write_row(&row).unwrap();
        let u2 = column_names(links).iter().position(|c| c == "u_2").unwrap();
        row[u2] = f64::INFINITY;
        let e = csv.write_row(&row).unwrap_err();
        assert!(e.to_string().contains("column `u_2` at t = 0.5 s"), "{e}");
        assert_eq!(csv.finish().unwrap(), b"t,u_2\n0.5,0.5\n");
    }

    /// A refused row (a non-finite value late in the row, a row of the
    /// wrong length) leaves the text as it was, and the next row goes on
    /// after the last good one; a cleared text is written from its start
    /// again, over the old bytes, without growing.
    #[test]
    fn a_refused_row_leaves_the_text_unchanged() {
        let links = 2;
        let width = column_count(links);
        let mut formatter = CsvFormatter::new(&ColumnSelection::all(links, GuidanceColumns::None));
        let mut text = CsvText::with_capacity(8); // grown by the first row
        let good: Vec<f64> = (0..width).map(|i| i as f64 * 0.25).collect();
        formatter.append_row(&good, &mut text).unwrap();
        let one_row = text.as_bytes().to_vec();
        let expected: Vec<String> = good.iter().map(|v| format!("{v:?}")).collect();
        assert_eq!(one_row, format!("{}\n", expected.join(",")).into_bytes());
        let mut bad = good.clone();
        bad[width - 1] = f64::NEG_INFINITY;
        let e = formatter.append_row(&bad, &mut text).unwrap_err();
        assert!(e.to_string().contains("column `power` at t = 0 s"), "{e}");
        assert_eq!(text.as_bytes(), one_row);
        let short = Observation::new(links + 1); // a row too long for the table
        assert!(formatter.append(&short, &mut text).is_err());
        assert_eq!(text.as_bytes(), one_row);
        formatter.append_row(&good, &mut text).unwrap();
        assert_eq!(text.as_bytes(), [&one_row[..], &one_row[..]].concat());
        let room = text.bytes.len();
        text.clear();
        assert!(text.is_empty());
        formatter.append_row(&good, &mut text).unwrap();
        assert_eq!(text.as_bytes(), one_row);
        assert_eq!(text.bytes.len(), room);
    }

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
