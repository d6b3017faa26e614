//! `cargo xtask`: the command line of pkm-harness. A thin face: it parses arguments and calls
//! the library. One file per subcommand.
//!
//! Exit codes: 0 everything passed, 1 a check failed (a simulation that diverges included),
//! 2 bad input (unreadable or malformed scenario, unknown scenario name, unwritable output).
//! Every line goes through [`common::emit`]: a closed pipe (`… | head`) stops the printing, not
//! the command.

/// `println!` that survives a closed stdout (see [`common::emit`]).
macro_rules! say {
    ($($t:tt)*) => { $crate::common::emit(format_args!($($t)*)) };
}

mod calibrate;
mod collisions;
mod common;
mod energy;
mod explore;
mod export_mjcf;
mod simulate;
mod test;
mod torques;
mod validate;

use clap::{Parser, Subcommand};
use pkm_harness::scenario::Limits;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "pkm-harness: validate the dynamics and energy use of planar parallel kinematic machines"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// Run scenarios whose work exceeds the loader's limits (trajectory samples, sweep samples,
    /// simulation steps, collision poses; each refusal names the field and the figure).
    #[arg(long, global = true)]
    allow_large: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run every check on the bundled (or named) scenarios and write the report under reports/.
    Validate(validate::Args),
    /// Analytic inverse dynamics at user-given platform states (CSV in, CSV out).
    Torques(torques::Args),
    /// Analytic Table-2 sweep: total energy per (scenario, φ, δ) under every accounting.
    Energy(energy::Args),
    /// Closed-chain Rapier simulation: its checks and the full analytic-vs-measured time series.
    Simulate(simulate::Args),
    /// Link-collision sweep over the orientation φ: feasible φ intervals and drawings.
    Collisions(collisions::Args),
    /// Fit the parameters the paper omits to its Table 2, and test the fit on held-out cells.
    Calibrate(calibrate::Args),
    /// Design study over a space file: sample, screen, Pareto front, validate it; sharded for
    /// batch schedulers (`explore merge` combines the shards).
    Explore(explore::Args),
    /// Write the mechanism at one pose as a MuJoCo model (MJCF).
    ExportMjcf(export_mjcf::Args),
    /// Every test: the Rust workspace's, then the Python package's (fresh venv, pytest, MuJoCo).
    Test(test::Args),
}

/// The command line with `--version` on every command (the version line carries the git
/// revision, known only at run time).
fn parse() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    // clap keeps the version as a `&'static str`; the line is built once per process.
    let version: &'static str = Box::leak(common::version().into_boxed_str());
    let cmd = Cli::command().version(version).propagate_version(true);
    let matches = cmd.get_matches();
    Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}

fn main() -> ExitCode {
    let cli = parse();
    let limits = Limits::allowing_large(cli.allow_large);
    let res = match cli.cmd {
        Cmd::Validate(a) => validate::run(a, &limits),
        Cmd::Torques(a) => torques::run(a, &limits),
        Cmd::Energy(a) => energy::run(a, &limits),
        Cmd::Simulate(a) => simulate::run(a, &limits),
        Cmd::Collisions(a) => collisions::run(a, &limits),
        Cmd::Calibrate(a) => calibrate::run(a, &limits),
        Cmd::Explore(a) => explore::run(a),
        Cmd::ExportMjcf(a) => export_mjcf::run(a, &limits),
        Cmd::Test(a) => test::run(a),
    };
    match res {
        Ok(common::Outcome::Passed) => ExitCode::SUCCESS,
        Ok(common::Outcome::Failed) => ExitCode::from(1),
        Err(e) => {
            common::emit_err(format_args!("error: {}", common::message(&e)));
            ExitCode::from(2)
        }
    }
}
