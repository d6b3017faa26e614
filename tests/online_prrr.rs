//! On-line kinematic redundancy on the paper's (P)RRR+2RRR with the real model (the general
//! path with a moving guide): a held profile on the general path reproduces the fast path's
//! energy; the resolution is never worse than the best held δ and stays in its stroke, on the
//! paper's stroke (where the best held δ sits at its end) and on a wider one (where moving the
//! guide saves energy).

use pkm_harness::agreement::online;
use pkm_harness::scenario::Scenario;
use pkm_model::chain::{self, GuideProfile};
use pkm_model::data::Data;
use pkm_model::energy::{self, Accounting};
use pkm_model::redundancy::{self, Settings};
use std::path::Path;

fn paper() -> Scenario {
    Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/prrr_2rrr.toml"))
        .expect("bundled scenario")
}

/// A held guide on the general path gives the fast path's energies at that δ, under every
/// accounting, on the paper's full path at two orientations and two offsets.
#[test]
fn held_profile_reproduces_the_fast_path() {
    let sc = paper();
    let mut checked = 0;
    for (phi_deg, delta) in [(50.0, 0.3), (0.0, -0.1)] {
        let phi = f64::to_radians(phi_deg);
        let traj = sc.trajectory.with_phi(phi).build().expect("path");
        let model = sc.mechanism_at(Some(delta)).expect("model");
        let fast = energy::trajectory_energy(&model, &traj, &mut Data::new(&model)).expect("fast");
        let held = [GuideProfile::constant(delta, traj.duration())];
        let m = &sc.mechanism;
        let general =
            chain::trajectory_energy(m, &traj, &held, &mut Data::new(m)).expect("general path");
        for a in [
            Accounting::Absolute,
            Accounting::NoRegeneration,
            Accounting::SharedBus,
        ] {
            let (f, g) = (fast.energy[a.index()], general.energy[a.index()]);
            assert!(
                (f - g).abs() <= 1e-10 * f.abs(),
                "{phi_deg}°, {delta} m, {a:?}: {f} vs {g}"
            );
            checked += 1;
        }
        // Net energy is zero up to rounding on this rest-to-rest horizontal path: absolute.
        let (f, g) = (fast.energy[0], general.energy[0]);
        assert!((f - g).abs() <= 1e-10 * fast.energy[1], "net: {f} vs {g}");
    }
    assert_eq!(checked, 6);
}

/// At the report's orientation on the paper's stroke the resolution is never worse than the
/// best held δ, stays in the stroke, and its checks pass (the work–energy balance of the
/// moving-guide run included).
#[test]
fn paper_stroke_never_worse_and_in_range() {
    let sc = paper();
    let run = online::run(&sc, 50f64.to_radians(), "test").expect("runs");
    let (on, fixed) = run.energies();
    assert!(on <= fixed, "{on} vs {fixed}");
    let (lo, hi) = run.resolution.delta_range();
    assert!(lo >= -0.3 - 1e-12 && hi <= 0.3 + 1e-12, "{lo}..{hi}");
    let checks = online::checks(&run);
    assert_eq!(checks.len(), 5);
    for c in &checks {
        assert!(c.passed(), "{}: {} ({})", c.name, c.value, c.detail);
    }
    assert_eq!(run.online.len(), run.fixed.len());
    assert!(run.online.len() > 1000);
}

/// With the guide's stroke opened beyond the paper's grid the best held δ is interior, and the
/// guide moved on-line costs strictly less than it, inside the stroke.
#[test]
fn wider_stroke_saves_energy() {
    let sc = paper();
    let spec = sc.trajectory.with_phi(50f64.to_radians());
    let st = Settings {
        max_sweeps: 2,
        ..Settings::new((0.0, 0.6), (0.05, 0.02))
    };
    let energy = redundancy::chain_energy(&sc.mechanism);
    let acc = Accounting::NoRegeneration;
    let r = redundancy::resolve(&sc.mechanism, &spec, acc, &st, &energy, &redundancy::always)
        .expect("resolves");
    let (on, fixed) = r.energies();
    assert!(
        r.fixed.delta > 0.05 && r.fixed.delta < 0.55,
        "{}",
        r.fixed.delta
    );
    assert!(on < fixed && !r.fell_back, "{on} vs {fixed}");
    let (lo, hi) = r.delta_range();
    assert!(lo >= 0.0 && hi <= 0.6 && hi - lo > 1e-3, "{lo}..{hi}");
    // The moving guide's run closes its work–energy balance (no gravity, rest to rest).
    let t = &r.totals;
    let balance = (t.kinetic.1 - t.kinetic.0) + (t.potential.1 - t.potential.0);
    let rel = (t.energy[0] - balance).abs() / t.energy[1];
    assert!(rel <= online::WORK_ENERGY_TOL, "{rel}");
}
