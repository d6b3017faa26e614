//! One results row per design, as CSV (SI units in every header) and back.
//!
//! Floats are written in their shortest round-trip form, so a merged file read back gives the
//! same numbers bit for bit; an infeasible design's unmeasured cells are empty, never NaN.

use crate::design::{self, Design};
use crate::screen::{self, Outcome, Screened};
use crate::space::Space;
use pkm_model::energy::Accounting;
use pkm_model::error::Error;
use pkm_scenario::tables::{csv_table, fmt};
use std::path::Path;

/// Format of the merged results file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Format {
    /// Apache Parquet (`results.parquet`), the default.
    #[default]
    Parquet,
    /// CSV (`results.csv`).
    Csv,
}

impl Format {
    /// Parses `parquet` or `csv`.
    pub fn parse(s: &str) -> Result<Self, Error> {
        match s {
            "parquet" => Ok(Format::Parquet),
            "csv" => Ok(Format::Csv),
            _ => Err(Error::Invalid(format!(
                "--format `{s}`: expected `parquet` or `csv`"
            ))),
        }
    }

    /// The results file's name.
    pub fn results_file(self) -> &'static str {
        match self {
            Format::Parquet => "results.parquet",
            Format::Csv => "results.csv",
        }
    }
}

/// A screened design.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Design index.
    pub design: usize,
    /// `feasible`, or the constraint that failed (see [`Outcome`]).
    pub status: String,
    /// Parameter values, in the space's range order.
    pub values: Vec<f64>,
    /// What the screening measured (absent when the path could not be run).
    pub screened: Option<Screened>,
    /// Why an infeasible design failed (empty when feasible).
    pub reason: String,
}

impl Row {
    /// Whether the design met every constraint.
    pub fn feasible(&self) -> bool {
        self.status == "feasible"
    }

    /// Energy under `acc` (J), when measured.
    pub fn energy(&self, acc: Accounting) -> Option<f64> {
        self.screened.as_ref().map(|s| s.energy[acc.index()])
    }
}

/// Screens design `d` of `space` into a row.
pub fn screen_design(space: &Space, d: &Design) -> Row {
    let values = d.values.iter().map(|(_, v)| *v).collect();
    let outcome = match design::scenario(space, d) {
        Ok((_, sc)) => screen::screen(space, &sc),
        Err(e) => Outcome::Infeasible {
            code: "invalid",
            reason: e.to_string(),
            screened: None,
        },
    };
    match outcome {
        Outcome::Feasible(s) => Row {
            design: d.index,
            status: "feasible".into(),
            values,
            screened: Some(s),
            reason: String::new(),
        },
        Outcome::Infeasible {
            code,
            reason,
            screened,
        } => Row {
            design: d.index,
            status: code.into(),
            values,
            screened,
            reason,
        },
    }
}

/// The CSV header of `space`'s results.
pub fn header(space: &Space) -> Vec<String> {
    let mut h = vec!["design".to_string(), "status".into()];
    h.extend(space.ranges.iter().map(|r| r.param.column().to_string()));
    h.extend(
        Accounting::ALL
            .iter()
            .map(|a| format!("energy_{}_j", a.name())),
    );
    h.extend([
        "min_leg_measure_1".into(),
        "min_parallel_measure_1".into(),
        "samples".into(),
        "reason".into(),
    ]);
    h
}

fn csv_err(e: csv::Error) -> Error {
    Error::Invalid(format!("csv: {e}"))
}

/// `rows` as CSV text (with the header), through the one CSV writer.
pub fn to_csv(space: &Space, rows: &[Row]) -> Result<Vec<u8>, Error> {
    let records: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut rec = vec![r.design.to_string(), r.status.clone()];
            rec.extend(r.values.iter().map(|&v| fmt(v)));
            match &r.screened {
                Some(s) => {
                    rec.extend(s.energy.iter().map(|&e| fmt(e)));
                    rec.push(fmt(s.min_leg_measure));
                    rec.push(fmt(s.min_parallel_measure));
                    rec.push(s.samples.to_string());
                }
                None => rec.extend(std::iter::repeat_n(String::new(), 7)),
            }
            rec.push(r.reason.clone());
            rec
        })
        .collect();
    csv_table(&header(space), &records)
}

/// Reads rows written by [`to_csv`] for `space`; errors name the file and line.
pub fn from_csv(space: &Space, path: &Path, bytes: &[u8]) -> Result<Vec<Row>, Error> {
    let bad = |line: usize, what: String| {
        Error::Invalid(format!("{}: line {line}: {what}", path.display()))
    };
    let mut r = csv::Reader::from_reader(bytes);
    let head: Vec<String> = r
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    if head != header(space) {
        return Err(bad(
            1,
            "header does not match the space's parameters".into(),
        ));
    }
    let np = space.ranges.len();
    let mut rows = Vec::new();
    for (k, rec) in r.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(csv_err)?;
        let f = |i: usize| -> Result<f64, Error> {
            rec.get(i)
                .and_then(|s| s.parse::<f64>().ok())
                .ok_or_else(|| bad(line, format!("column {} is not a number", i + 1)))
        };
        let design = rec
            .get(0)
            .and_then(|s| s.parse::<usize>().ok())
            .ok_or_else(|| bad(line, "no design index".into()))?;
        let values = (0..np).map(|i| f(2 + i)).collect::<Result<_, _>>()?;
        let base = 2 + np;
        let screened = if rec.get(base).is_some_and(|s| !s.is_empty()) {
            Some(Screened {
                energy: [f(base)?, f(base + 1)?, f(base + 2)?, f(base + 3)?],
                min_leg_measure: f(base + 4)?,
                min_parallel_measure: f(base + 5)?,
                samples: f(base + 6)? as usize,
            })
        } else {
            None
        };
        rows.push(Row {
            design,
            status: rec.get(1).unwrap_or_default().to_string(),
            values,
            screened,
            reason: rec.get(base + 7).unwrap_or_default().to_string(),
        });
    }
    Ok(rows)
}
