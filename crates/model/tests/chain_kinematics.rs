//! Joint rates and accelerations of every leg kind on the general path against central finite
//! differences of the closed-form position ([`chain::leg_pose_from`]) along a smooth motion,
//! in both working modes, and with a guide that moves.

mod common;

use common::{home, machine, prrr_2rrr};
use nalgebra::Vector3;
use pkm_model::chain::{self, velocity::platform_twist, GuideMotion};
use pkm_model::mechanism::{Branch, LegKind, Mechanism};
use pkm_model::Motion;
use std::f64::consts::PI;

/// The platform's motion at time `t` (s): pose, velocity, acceleration of a smooth curve.
fn path(t: f64) -> Motion {
    let p = home()
        + Vector3::new(
            0.03 * (1.3 * t).sin(),
            0.02 * (0.7 * t).cos(),
            0.15 * t.sin(),
        );
    let v = Vector3::new(
        0.039 * (1.3 * t).cos(),
        -0.014 * (0.7 * t).sin(),
        0.15 * t.cos(),
    );
    let a = Vector3::new(
        -0.0507 * (1.3 * t).sin(),
        -0.0098 * (0.7 * t).cos(),
        -0.15 * t.sin(),
    );
    Motion {
        pos: p,
        vel: v,
        acc: a,
    }
}

/// The guide's motion at `t`: δ = −0.1 + 0.05 sin(2t) (m).
fn guide(t: f64) -> GuideMotion {
    GuideMotion {
        offset: -0.1 + 0.05 * (2.0 * t).sin(),
        rate: 0.1 * (2.0 * t).cos(),
        accel: -0.2 * (2.0 * t).sin(),
    }
}

/// Joint coordinates of leg `i` at time `t`, its guide (if any) at `guide(t)`.
fn coords(m: &Mechanism, i: usize, t: f64) -> [f64; 3] {
    let leg = &m.legs[i];
    let base = match &leg.guide {
        Some(g) => leg.base + g.direction * guide(t).offset,
        None => leg.base,
    };
    chain::leg_pose_from(i, leg, base, &path(t).pos)
        .expect("reachable")
        .q
}

/// `a − b`, angles wrapped into (−π, π].
fn diff(m: &Mechanism, i: usize, j: usize, a: f64, b: f64) -> f64 {
    let d = a - b;
    if chain::is_length(m.legs[i].kind, j) {
        d
    } else {
        (d + PI).rem_euclid(2.0 * PI) - PI
    }
}

/// Largest errors of the rates and accelerations of every leg of `m` at three instants.
fn check(m: &Mechanism) -> (f64, f64, usize) {
    let h = 1e-4;
    let (mut e_qd, mut e_qdd, mut n) = (0.0_f64, 0.0_f64, 0);
    for t in [0.3, 1.1, 2.0] {
        let mo = path(t);
        let tp = platform_twist(&mo);
        for (i, leg) in m.legs.iter().enumerate() {
            let gm = if leg.guide.is_some() {
                guide(t)
            } else {
                GuideMotion::default()
            };
            let base = match &leg.guide {
                Some(g) => leg.base + g.direction * gm.offset,
                None => leg.base,
            };
            let pose = chain::leg_pose_from(i, leg, base, &mo.pos).expect("reachable");
            let lm = chain::leg_motion(i, leg, &pose, (&tp.0, &tp.1), gm, 1e-6).expect("regular");
            let (qm, q0, qp) = (coords(m, i, t - h), coords(m, i, t), coords(m, i, t + h));
            for j in 0..3 {
                let fd_qd = diff(m, i, j, qp[j], qm[j]) / (2.0 * h);
                let fd_qdd = (diff(m, i, j, qp[j], q0[j]) - diff(m, i, j, q0[j], qm[j])) / (h * h);
                e_qd = e_qd.max((fd_qd - lm.qd[j]).abs() / (1.0 + lm.qd[j].abs()));
                e_qdd = e_qdd.max((fd_qdd - lm.qdd[j]).abs() / (1.0 + lm.qdd[j].abs()));
                n += 1;
            }
        }
    }
    (e_qd, e_qdd, n)
}

#[test]
fn rates_and_accelerations_match_finite_differences_for_every_kind_and_mode() {
    let mut checked = 0;
    for kind in LegKind::ALL {
        for branch in [Branch::Positive, Branch::Negative] {
            if !kind.has_two_modes() && branch == Branch::Negative {
                continue;
            }
            let m = machine(kind, branch);
            let (e_qd, e_qdd, n) = check(&m);
            println!(
                "{} {branch:?}: rates {e_qd:.2e}, accelerations {e_qdd:.2e} over {n}",
                m.name
            );
            assert!(e_qd < 1e-7, "{} {branch:?} rates: {e_qd:e}", m.name);
            assert!(
                e_qdd < 1e-5,
                "{} {branch:?} accelerations: {e_qdd:e}",
                m.name
            );
            checked += n;
        }
    }
    assert_eq!(checked, 7 * 27);
}

#[test]
fn rates_and_accelerations_follow_a_moving_guide() {
    let m = prrr_2rrr(-0.1);
    let (e_qd, e_qdd, n) = check(&m);
    println!("(P)RRR+2RRR with δ(t): rates {e_qd:.2e}, accelerations {e_qdd:.2e} over {n}");
    assert_eq!(n, 27);
    assert!(e_qd < 1e-7, "{e_qd:e}");
    assert!(e_qdd < 1e-5, "{e_qdd:e}");
}
