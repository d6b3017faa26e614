//! # pkm-explore
//!
//! Design studies over a geometry space (`spaces/*.toml`): a deterministic scrambled Sobol
//! or Latin-hypercube sample of the space ([`sobol`], [`lhs`], [`design`]), a fast analytic screening of every design by a
//! path shortcut whose error is measured ([`screen`]), the Pareto front ([`pareto`]), the
//! reference machines placed against it, and the front's designs written as scenario files for
//! their full validation ([`study`]), which the caller runs (a [`study::FrontValidator`]).
//!
//! Work is split into shards for batch schedulers ([`shard`]): each shard writes its rows
//! atomically; [`merge`] checks that the shards form one complete split of one space and writes
//! the study. A single-process run is shard `0/1` followed by the same merge, so a sharded run
//! merges to the same bytes.
//!
//! The columnar results file is Apache Parquet ([`parquet_out`]) or CSV ([`results`]), both
//! deterministic bytes.
//!
//! **Architecture invariant:** this crate depends on pkm-model and pkm-scenario only (it sits
//! below pkm-report, which renders its study into the validation report, and below the root
//! crate, whose `validate` screens the bundled space); it never runs the simulation or the
//! collision sweep itself, and writes only through `tables::write_atomic`.

pub mod design;
pub mod lhs;
pub mod pareto;
pub mod parquet_out;
pub mod results;
pub mod screen;
pub mod shard;
pub mod sobol;
pub mod space;
pub mod study;
pub mod summary;

pub use shard::ShardId;
pub use space::Space;

use pkm_model::error::Error;
use pkm_scenario::tables::write_atomic;
use std::path::{Path, PathBuf};

/// What a merge wrote and found.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The study.
    pub study: study::Study,
    /// Files written (not counting the validation reports).
    pub written: Vec<PathBuf>,
}

/// Options of [`merge`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeOptions {
    /// The space file (default: the one the shards name).
    pub space: Option<PathBuf>,
    /// How many front designs to validate (default: the space's `validation.designs`).
    pub validate: Option<usize>,
    /// Format of the results file (`results.parquet` or `results.csv`).
    pub format: results::Format,
}

/// Loads the space a set of shards was run on (or `opts.space`), with their design count.
fn space_of(out: &Path, opts: &MergeOptions) -> Result<(Space, Vec<shard::Manifest>), Error> {
    let manifests = shard::complete_split(out)?;
    let path = opts
        .space
        .clone()
        .unwrap_or_else(|| PathBuf::from(&manifests[0].space));
    let mut space = Space::from_file(&path)?;
    space.designs = manifests[0].designs;
    Ok((space, manifests))
}

/// Merges the shards under `out/shards/` into the study: `results.parquet` (or `results.csv`),
/// `front.csv`, `front/*.toml`, `summary.md`, `front.svg`, and `validation/<design>/` for the
/// front designs `validator` runs. Refuses (nothing written) shards of different spaces, a
/// missing shard, or a space file changed since the shards ran.
pub fn merge(
    out: &Path,
    opts: &MergeOptions,
    validator: study::FrontValidator<'_>,
) -> Result<Merged, Error> {
    let (space, manifests) = space_of(out, opts)?;
    let rows = shard::merged_rows(&space, out, &manifests)?;
    let results_file = match opts.format {
        results::Format::Parquet => parquet_out::to_parquet(&space, &rows)?,
        results::Format::Csv => results::to_csv(&space, &rows)?,
    };
    let front = study::front(&space, &rows);
    let shortcut = study::shortcut_errors(&space, &rows)?;
    let references = study::references(&space, &rows, &front)?;
    let front_csv = study::front_csv(&space, &rows, &front)?;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), Error> {
        let p = out.join(name);
        write_atomic(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    put(opts.format.results_file(), &results_file)?;
    put("front.csv", &front_csv)?;
    let validate = opts.validate.unwrap_or(space.validate_designs);
    let validated =
        study::write_and_validate_front(&space, &rows, &front, validate, out, validator)?;
    let st = study::Study {
        rows,
        front,
        shortcut,
        references,
        validated,
    };
    put("summary.md", summary::markdown(&space, &st).as_bytes())?;
    put("front.svg", summary::svg(&space, &st)?.as_bytes())?;
    Ok(Merged { study: st, written })
}
