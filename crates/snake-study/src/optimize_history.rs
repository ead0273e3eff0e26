//! Reading an optimisation history CSV back (for figures and analysis),
//! and which parameters matter most.
//!
//! "Most important": the largest absolute Spearman rank correlation
//! between the parameter and the objective over the evaluations that have
//! an objective (ties take their mean rank). It is a monotone-dependence
//! measure, so a parameter whose effect is one-signed over the box ranks
//! high whatever its units or scale; ties between parameters keep their
//! order in the file.

use std::path::Path;

use crate::optimize::{HISTORY_LEADING, HISTORY_STATUS};
use crate::Error;

/// An optimisation history as the figure needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryTable {
    /// The parameter keys.
    pub keys: Vec<String>,
    /// Per evaluation: generation.
    pub generation: Vec<u64>,
    /// Per evaluation: the parameter values (one per key).
    pub values: Vec<Vec<f64>>,
    /// Per evaluation: the objective (None: failed).
    pub objective: Vec<Option<f64>>,
    /// Per evaluation: the best objective so far.
    pub best_so_far: Vec<Option<f64>>,
    /// Per evaluation: feasible.
    pub feasible: Vec<bool>,
}

impl HistoryTable {
    /// Reads a history CSV written by `snake-cli optimize`.
    pub fn read_csv(path: &Path) -> Result<HistoryTable, Error> {
        let shown = path.display().to_string();
        let bad = |m: String| Error::input(format!("{shown}: {m}"));
        let mut r = csv::ReaderBuilder::new()
            .flexible(false)
            .from_path(path)
            .map_err(|e| bad(e.to_string()))?;
        let header: Vec<String> = r
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let lead = HISTORY_LEADING.len();
        let status = header.iter().position(|h| h == HISTORY_STATUS[0]);
        let ok_header = header.len() > lead
            && header[..lead]
                .iter()
                .zip(HISTORY_LEADING)
                .all(|(a, b)| a == b)
            && status.is_some_and(|s| {
                s > lead
                    && header.len() >= s + HISTORY_STATUS.len()
                    && header[s..s + HISTORY_STATUS.len()]
                        .iter()
                        .zip(HISTORY_STATUS)
                        .all(|(a, b)| a == b)
            });
        if !ok_header {
            return Err(bad(format!(
                "not an optimisation history (expected the columns {}, the parameters, {}, …, as `snake-cli optimize` writes)",
                HISTORY_LEADING.join(", "),
                HISTORY_STATUS.join(", ")
            )));
        }
        let status = status.unwrap_or(lead);
        let col = |name: &str| header.iter().position(|h| h == name).unwrap_or(0);
        let (c_feasible, c_objective, c_best) =
            (col("feasible"), col("objective"), col("best_so_far"));
        let keys = header[lead..status].to_vec();
        let mut t = HistoryTable {
            keys,
            generation: Vec::new(),
            values: Vec::new(),
            objective: Vec::new(),
            best_so_far: Vec::new(),
            feasible: Vec::new(),
        };
        let cell = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        for (line, record) in r.records().enumerate() {
            let record = record.map_err(|e| bad(e.to_string()))?;
            let generation = record[0].parse::<u64>().map_err(|_| {
                bad(format!(
                    "row {}: `generation` = {:?} is not a whole number",
                    line + 1,
                    &record[0]
                ))
            })?;
            let mut values = Vec::new();
            for (j, key) in t.keys.iter().enumerate() {
                values.push(cell(&record[lead + j]).ok_or_else(|| {
                    bad(format!(
                        "row {}: `{key}` = {:?} is not a finite number",
                        line + 1,
                        &record[lead + j]
                    ))
                })?);
            }
            t.generation.push(generation);
            t.values.push(values);
            t.objective.push(cell(&record[c_objective]));
            t.best_so_far.push(cell(&record[c_best]));
            t.feasible.push(&record[c_feasible] == "true");
        }
        if t.generation.is_empty() {
            return Err(bad("the history has no evaluations".into()));
        }
        Ok(t)
    }

    /// Parameter indices from most to least important (|Spearman ρ| with
    /// the objective; a parameter without a defined ρ, e.g. constant,
    /// counts as 0), with their ρ.
    pub fn importance(&self) -> Vec<(usize, f64)> {
        let rows: Vec<usize> = (0..self.objective.len())
            .filter(|&i| self.objective[i].is_some())
            .collect();
        let y: Vec<f64> = rows.iter().filter_map(|&i| self.objective[i]).collect();
        let mut out: Vec<(usize, f64)> = (0..self.keys.len())
            .map(|j| {
                let x: Vec<f64> = rows.iter().map(|&i| self.values[i][j]).collect();
                (j, spearman(&x, &y).unwrap_or(0.0))
            })
            .collect();
        // Stable: ties keep the file's order.
        out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        out
    }

    /// The index of the final best evaluation (the first whose objective
    /// equals the last best-so-far), if any.
    pub fn best_index(&self) -> Option<usize> {
        let best = (*self.best_so_far.last()?)?;
        self.objective.iter().position(|o| *o == Some(best))
    }
}

/// Ranks from 1, ties at their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation: Pearson's correlation of the ranks (ties
/// at their mean rank). None for fewer than 3 pairs or a constant side.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 3 {
        return None;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    Some(sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_monotone_and_reversed_data_is_one_and_minus_one() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        // Any increasing transform has ρ = 1 (Pearson's would not).
        let y: Vec<f64> = x.iter().map(|v: &f64| v.powi(5)).collect();
        assert!((spearman(&x, &y).unwrap() - 1.0).abs() < 1e-15);
        let r: Vec<f64> = y.iter().map(|v| -v).collect();
        assert!((spearman(&x, &r).unwrap() + 1.0).abs() < 1e-15);
        assert_eq!(spearman(&x, &[1.0; 5]), None);
    }

    #[test]
    fn spearman_matches_the_textbook_formula_without_ties() {
        // ρ = 1 − 6 Σ d² / (n (n² − 1)), d the rank differences.
        let x = [3.1, 0.2, 5.5, 4.0, 1.7, 9.9];
        let y = [2.0, 1.0, 4.0, 6.0, 3.0, 5.0];
        let rx = [3.0, 1.0, 5.0, 4.0, 2.0, 6.0];
        let ry = [2.0, 1.0, 4.0, 6.0, 3.0, 5.0];
        let d2: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - b) * (a - b)).sum();
        let n = 6.0;
        let expected = 1.0 - 6.0 * d2 / (n * (n * n - 1.0));
        assert!((spearman(&x, &y).unwrap() - expected).abs() < 1e-12);
    }

    #[test]
    fn ties_take_their_mean_rank() {
        assert_eq!(ranks(&[5.0, 1.0, 5.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
    }
}
