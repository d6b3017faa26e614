//! Scenario files for legs of every kind: the bundled 3PRR, 3RPR and the (P)RRR+2RRR with a
//! moving guide load with the kinds, sliders and actuators their files say; their poses round
//! trip through the closed-form loop closure and each leg's serial forward kinematics; and each
//! class of bad input is a one-line error naming the file, the leg and the field.

use pkm_harness::model::chain;
use pkm_harness::model::mechanism::{Joint, LegKind};
use pkm_harness::scenario::{GuideMotionSpec, Scenario};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bundled(name: &str) -> Scenario {
    Scenario::from_file(root().join(format!("scenarios/{name}.toml"))).expect("bundled scenario")
}

fn text(name: &str) -> String {
    std::fs::read_to_string(root().join(format!("scenarios/{name}.toml"))).expect("read")
}

fn load_err(text: &str) -> String {
    match Scenario::from_toml(text, Path::new("bad.toml")) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    assert_eq!(msg.lines().count(), 1, "one line: {msg}");
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

/// Each bundled new scenario: the kinds, actuated joints and joint types its file says.
#[test]
fn new_scenarios_load_with_their_kinds_and_actuators() {
    let cases = [
        ("3prr", LegKind::Prr, 0, Joint::Prismatic),
        ("3rpr", LegKind::Rpr, 1, Joint::Prismatic),
    ];
    for (name, kind, joint, jtype) in cases {
        let s = bundled(name);
        let m = &s.mechanism;
        assert_eq!(m.n_legs(), 3, "{name}");
        assert!(
            !m.is_base_actuated_rrr() && s.needs_general_path(),
            "{name}"
        );
        for leg in &m.legs {
            assert_eq!(leg.kind, kind, "{name}");
            assert!(leg.actuated && leg.actuated_joint == joint, "{name}");
            assert_eq!(leg.actuator_joint_type(), Some(jtype), "{name}");
            let sl = leg.slider.as_ref().expect("a slider");
            assert!(sl.stroke.0 < sl.stroke.1);
            if kind != LegKind::Rpr {
                assert!((sl.direction.norm() - 1.0).abs() < 1e-12);
            }
        }
        assert!(s.guide_motions.is_empty() && s.paper_column.is_none());
    }
    let s = bundled("prrr_2rrr_online");
    assert!(s.mechanism.is_base_actuated_rrr() && s.needs_general_path());
    assert_eq!(s.guide_motions.len(), 1);
    let GuideMotionSpec::Profile { knots, offsets } = &s.guide_motions[0] else {
        panic!("a profile: {:?}", s.guide_motions);
    };
    assert_eq!(knots.len(), offsets.len());
    assert_eq!(s.mechanism.guide_offsets(), vec![offsets[0]]);
    let duration = s.trajectory.build().expect("trajectory").duration();
    let p = s.guide_profiles(duration, None).expect("profiles");
    let mid = p[0].eval(0.5 * duration).offset;
    assert!((mid - offsets[2]).abs() < 1e-12, "{mid}");
    // The paper's scenarios stay on the fast path, guides held.
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let s = bundled(name);
        assert!(!s.needs_general_path(), "{name}");
        assert!(s.guide_motions.iter().all(|g| *g == GuideMotionSpec::Fixed));
    }
}

/// TOML → Mechanism → leg_pose → leg_forward: every leg of each new scenario, at sampled poses
/// of its trajectory at every swept φ, returns the pose it started from.
#[test]
fn new_scenarios_round_trip_through_each_legs_forward_kinematics() {
    let mut checked = 0;
    for name in ["3prr", "3rpr", "prrr_2rrr_online"] {
        let s = bundled(name);
        for &phi in &s.sweep.phi {
            let traj = s.trajectory.with_phi(phi).build().expect("trajectory");
            let n = traj.n_samples();
            for k in 0..16 {
                let pos = traj.sample(k * (n - 1) / 15).motion.pos;
                for (i, leg) in s.mechanism.legs.iter().enumerate() {
                    let p = chain::leg_pose(i, leg, &pos).expect("reachable");
                    let back = chain::leg_forward(leg, p.base, p.q);
                    assert!((back - pos).norm() < 1e-12, "{name} leg {i}: {back:?}");
                    if let Some(j) = leg.kind.prismatic_joint() {
                        let (lo, hi) = leg.slider.as_ref().expect("slider").stroke;
                        assert!(p.q[j] >= lo && p.q[j] <= hi);
                    }
                    checked += 1;
                }
            }
        }
    }
    // 3 legs × 16 poses × (7 + 6 + 9) orientations.
    assert_eq!(checked, 3 * 16 * 22);
}

/// The joint string, the actuated joint and the slider: each bad value is a one-line error
/// naming the file, the leg and the field (and, for a kind, the accepted ones).
#[test]
fn bad_kinds_and_sliders_name_file_leg_and_field() {
    let prr = text("3prr");
    for bad in ["RR", "PPR", "PPP", "RXR", "prr"] {
        let t = prr.replacen("joints = \"PRR\"", &format!("joints = \"{bad}\""), 1);
        let e = load_err(&t);
        assert_names(
            &e,
            &["bad.toml", "legs[0].joints", bad, "\"RPR\"", "\"RRP\""],
        );
    }
    let t = prr.replacen(
        "direction = [-0.5000000000, 0.8660254038]",
        "direction = [0.0, 0.0]",
        1,
    );
    assert_names(
        &load_err(&t),
        &["bad.toml", "legs[0].slider.direction", "zero"],
    );
    let t = prr.replacen("stroke = [0.0, 0.65]", "stroke = [0.65, 0.65]", 1);
    assert_names(&load_err(&t), &["legs[0].slider.stroke", "min < max"]);
    // A non-unit direction is normalised.
    let t = prr.replacen("direction = [1.0, 0.0]", "direction = [3.0, 0.0]", 1);
    let s = Scenario::from_toml(&t, Path::new("ok.toml")).expect("normalised");
    assert_eq!(
        s.mechanism.legs[2].slider.as_ref().unwrap().direction.x,
        1.0
    );
    // A stroke the square leaves: named at the corner pose.
    let t = prr.replacen("stroke = [0.0, 0.65]", "stroke = [0.0, 0.3]", 1);
    assert_names(&load_err(&t), &["legs[0].slider.stroke", "stroke", "pose"]);
    // A kind with a P and no slider; an RRR leg with one.
    let t = prr.replacen(
        "[legs.slider]\ndirection = [-0.5000000000, 0.8660254038]\nstroke = [0.0, 0.65]\n",
        "",
        1,
    );
    assert_names(&load_err(&t), &["legs[0].slider", "PRR"]);
    let t = text("3rrr").replacen(
        "actuated = true\n",
        "actuated = true\n[legs.slider]\nstroke = [0.0, 1.0]\n",
        1,
    );
    assert_names(&load_err(&t), &["legs[0].slider", "no prismatic joint"]);
    let rpr = text("3rpr");
    let t = rpr.replacen(
        "actuated = true\nactuated_joint = 2",
        "actuated = true\nactuated_joint = 4",
        1,
    );
    assert_names(&load_err(&t), &["legs[0].actuated_joint", "1, 2 or 3"]);
    let t = rpr.replacen(
        "actuated = true\nactuated_joint = 2",
        "actuated = false\nactuated_joint = 2",
        1,
    );
    assert_names(
        &load_err(&t),
        &["legs[0].actuated_joint", "actuated = false"],
    );
    let t = rpr.replacen(
        "stroke = [0.25, 0.70]",
        "direction = [1.0, 0.0]\nstroke = [0.25, 0.70]",
        1,
    );
    assert_names(&load_err(&t), &["legs[0].slider.direction", "RPR"]);
}

/// A leg driven to its leg singularity at a corner pose is refused, naming the leg.
#[test]
fn a_singular_leg_is_refused_naming_the_leg() {
    // With a 0.27 m link the far corners sit almost at the link's reach across the rail.
    let t = text("3prr").replacen(
        "[links.distal]\nlength = 0.4",
        "[links.distal]\nlength = 0.4\n",
        1,
    );
    assert!(Scenario::from_toml(&t, Path::new("ok.toml")).is_ok());
    let mut refused = 0;
    for l in ["0.27", "0.262"] {
        let t = text("3prr").replacen("length = 0.4\n", &format!("length = {l}\n"), 1);
        let e = load_err(&t);
        assert_names(&e, &["bad.toml", "legs["]);
        assert!(e.contains("singular") || e.contains("unreachable"), "{e}");
        refused += 1;
    }
    assert_eq!(refused, 2);
}

/// A guide's motion: fixed, a profile or the optimiser's request; bad knots and fields that do
/// not belong to the motion are named.
#[test]
fn guide_motions_load_and_bad_ones_are_named() {
    let online = text("prrr_2rrr_online");
    let opt = online.replacen(
        "motion = \"profile\"\nknots = [0.0, 0.25, 0.5, 0.75, 1.0]\noffsets = [0.0, 0.05, 0.1, 0.05, 0.0]",
        "motion = \"optimal\"\nknots = [0.0, 0.5, 1.0]\nrange = [-0.1, 0.2]\noffset = 0.02",
        1,
    );
    let s = Scenario::from_toml(&opt, Path::new("ok.toml")).expect("optimal");
    assert_eq!(
        s.guide_motions,
        vec![GuideMotionSpec::Optimal {
            knots: vec![0.0, 0.5, 1.0],
            range: (-0.1, 0.2),
        }]
    );
    assert_eq!(s.mechanism.guide_offsets(), vec![0.02]);
    let e = s.guide_profiles(10.0, None).unwrap_err().to_string();
    assert!(e.contains("optimal"), "{e}");
    for (from, to, field) in [
        (
            "knots = [0.0, 0.25",
            "knots = [0.1, 0.25",
            "legs[2].guide.knots",
        ),
        (
            "knots = [0.0, 0.25, 0.5, 0.75, 1.0]",
            "knots = [0.0, 1.0]",
            "legs[2].guide.knots",
        ),
        (
            "motion = \"profile\"",
            "motion = \"wobble\"",
            "legs[2].guide.motion",
        ),
        (
            "motion = \"profile\"",
            "motion = \"profile\"\noffset = 0.0",
            "legs[2].guide.offset",
        ),
        (
            "motion = \"profile\"\n",
            "motion = \"fixed\"\n",
            "legs[2].guide.knots",
        ),
        (
            "offsets = [0.0, 0.05, 0.1, 0.05, 0.0]",
            "offsets = [0.0, 0.05, 0.9, 0.05, 0.0]",
            "legs[2]",
        ),
    ] {
        assert!(online.contains(from), "{from}");
        let e = load_err(&online.replacen(from, to, 1));
        assert_names(&e, &["bad.toml", field]);
    }
    let e = load_err(&online.replacen(
        "phi_deg = [0, 10, 20, 30, 45, 60, 70, 80, 90]",
        "phi_deg = [0]\ndelta = [0.1]",
        1,
    ));
    assert_names(&e, &["sweep.delta", "moving guide"]);
}
