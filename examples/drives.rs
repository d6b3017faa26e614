//! The `electrical` accounting of the three bundled machines with a drive set: the supply
//! energy and its loss breakdown beside the mechanical energies of eq. (15).
//!
//! ```text
//! cargo run --release --example drives [-- DRIVE_SET.toml]
//! ```
//!
//! Default drive set: `scenarios/drives/servo.toml` (NOT IN THE PAPER), attached to each
//! scenario (its rotor inertia reflected into the proximal links). Each scenario runs its full
//! trajectory as written (the (P)RRR+2RRR at its written guide offset); the 4RRR under every
//! redundancy split and once more peak-limited with its most loaded motor rated at 80 % of its
//! minimum-norm peak joint torque (a limit that binds). Then the report's drive study
//! (`pkm_agreement::drives`) of each scenario, with the time it takes.

use pkm_harness::energy::{self, Accounting};
use pkm_harness::scenario::drives as drive_file;
use pkm_harness::scenario::Scenario;
use pkm_harness::trajectory::Trajectory;
use pkm_harness::Data;
use pkm_harness::Mechanism;
use pkm_model::drives::{self, ActuatorEnergy, Drives, Split};
use std::path::{Path, PathBuf};

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), pkm_harness::Error> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let set: PathBuf = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("scenarios/drives/servo.toml"));
    println!("drive set: {}", set.display());
    println!(
        "{:<10} {:<13} {:>10} {:>10} {:>10} | {:>10} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7}",
        "machine", "split", "mech_net_J", "mech_noreg", "mech_bus_J", "supply_J", "mech_J",
        "friction", "gear", "copper", "amplifier", "regen", "peak_A", "peak_Nm"
    );
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let bare = Scenario::from_file(root.join("scenarios").join(format!("{name}.toml")))?;
        let base = drive_file::load(&set, &bare.mechanism)?;
        let sc = drive_file::attach(&bare, base.clone())?;
        let model = &sc.mechanism;
        let traj = sc.trajectory.build()?;
        // The mechanical energies of the mechanism as written (Table 2's).
        let mech = energy::trajectory_energy(&bare.mechanism, &traj, &mut Data::new(model))?;
        let mut runs: Vec<(String, Drives)> = Vec::new();
        let splits: &[Split] = if model.actuated_legs().count() > 3 {
            &Split::ALL
        } else {
            &[Split::MinimumNorm]
        };
        for &split in splits {
            runs.push((
                split.name().into(),
                Drives {
                    split,
                    ..base.clone()
                },
            ));
        }
        if splits.len() > 1 {
            runs.push(("peak_80%".into(), tight_limits(model, &traj, &base)?));
        }
        for (label, drv) in &runs {
            let e = drives::trajectory_electrical(model, &traj, &mut Data::new(model), drv)?;
            let peak =
                |f: fn(&ActuatorEnergy) -> f64| e.actuators.iter().map(f).fold(0.0, f64::max);
            let p = &e.parts;
            println!(
                "{:<10} {:<13} {:>10.4} {:>10.4} {:>10.4} | {:>10.4} {:>10.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>7.4} {:>7.4}",
                name,
                label,
                mech.energy[Accounting::Net.index()],
                mech.energy[Accounting::NoRegeneration.index()],
                mech.energy[Accounting::SharedBus.index()],
                e.supply,
                p.mechanical,
                p.friction,
                p.gear,
                p.copper,
                p.amplifier,
                e.regeneration_loss,
                peak(|a| a.peak_current),
                peak(|a| a.peak_torque),
            );
        }
    }
    studies(root, &set)
}

/// The report's drive study of each bundled scenario, timed.
fn studies(root: &Path, set: &Path) -> Result<(), pkm_harness::Error> {
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let sc = Scenario::from_file(root.join("scenarios").join(format!("{name}.toml")))?;
        let drv = drive_file::load(set, &sc.mechanism)?;
        let ok = pkm_harness::sweep::run(std::slice::from_ref(&sc))?;
        let t0 = std::time::Instant::now();
        let src = set.display().to_string();
        let study = pkm_harness::agreement::drives::study(&sc, Some((&src, &drv)), &ok)
            .ok_or_else(|| pkm_harness::Error::Invalid("no study".into()))??;
        let secs = t0.elapsed().as_secs_f64();
        let checks = pkm_harness::agreement::drives::checks(&study);
        let failed = checks.iter().filter(|c| !c.passed()).count();
        println!(
            "{name}: drive study in {secs:.2} s ({} cells, {} split runs; {} checks, {failed} failed)",
            study.cells.len(),
            study.splits.len(),
            checks.len()
        );
        for c in &checks {
            println!("  {:<60} {:.3e} (tol {:.1e})", c.name, c.value, c.tolerance);
        }
    }
    Ok(())
}

/// The peak-limited split with a limit that binds: the motor that needs the highest joint
/// torque under the minimum-norm split is rated at 80 % of it, the others as in the drive set.
fn tight_limits(
    model: &Mechanism,
    traj: &Trajectory,
    base: &Drives,
) -> Result<Drives, pkm_harness::Error> {
    let free = Drives {
        split: Split::MinimumNorm,
        ..base.clone()
    };
    let e = drives::trajectory_electrical(model, traj, &mut Data::new(model), &free)?;
    let (k, peak) = e
        .actuators
        .iter()
        .map(|a| a.peak_torque)
        .enumerate()
        .fold((0, 0.0), |m, (k, p)| if p > m.1 { (k, p) } else { m });
    let mut tight = Drives {
        split: Split::PeakLimited,
        ..base.clone()
    };
    tight.actuators[k].rated_effort = Some(0.8 * peak);
    println!(
        "peak_80%: actuator {k} (leg {}) rated at 0.8 × {peak:.4} N·m",
        e.actuators[k].leg
    );
    Ok(tight)
}
