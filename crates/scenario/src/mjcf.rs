//! MJCF export: the mechanism at one platform pose as a MuJoCo model, to open in MuJoCo's viewer
//! or to cross-check the inverse dynamics against `mj_inverse`.
//!
//! The model is planar: every body lies in the xy plane, every hinge axis is z. Each leg is one
//! open chain from the world: the proximal link (a slide along the guide first when the leg has
//! one, then the base hinge `θ_i`), and the distal link as its child (the elbow hinge, relative
//! angle `β_i − θ_i`), ending in a site at the platform joint `B_i`. The platform is a child of
//! the world with two slides (world x and y) and a hinge, so its joint coordinates are the
//! platform pose `(x, y, φ)` minus the written one. Every loop is closed by a `connect` equality
//! between the leg's tip site and the platform's attachment site.
//!
//! The bodies are written at the pose's inverse kinematics, so `qpos = 0` is the written pose and
//! each joint coordinate is an increment from it: base hinge `θ_i − θ_i⁰`, elbow
//! `(β_i − θ_i) − (β_i⁰ − θ_i⁰)`, guide slide `δ_i − δ_i⁰`, platform `x − x⁰, y − y⁰, φ − φ⁰`.
//! Inertials are the scenario's (mass, centre of mass, inertia about the centre of mass as the
//! z moment; the x and y moments equal it, which is admissible and does not enter planar motion),
//! gravity is the scenario's, contacts are off, and there is no armature, damping or friction.
//! One motor (gear 1) drives each actuated base hinge and each guide slide (a guide holds its
//! offset; its motor's force is the guide force).

use crate::collision::CollisionSpec;
use crate::Scenario;
use nalgebra::{Vector2, Vector3};
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::kinematics;
use pkm_model::mechanism::Mechanism;
use std::fmt::Write;

/// Sizes of the shapes drawn in the viewer (m). They carry no mass and never collide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Visual {
    /// Width of the proximal links.
    pub proximal_width: f64,
    /// Width of the distal links.
    pub distal_width: f64,
}

impl Visual {
    /// The link widths of a scenario's `[collision]` section.
    pub fn from_collision(spec: &CollisionSpec) -> Self {
        Visual {
            proximal_width: spec.proximal_width,
            distal_width: spec.distal_width,
        }
    }
}

/// One leg of the layout: where its bodies sit at the written pose.
#[derive(Clone, Debug, PartialEq)]
pub struct LegLayout {
    /// Base joint `A_i` in the world, guide offset included (m).
    pub base: Vector2<f64>,
    /// Proximal link angle `θ_i⁰` (rad).
    pub theta: f64,
    /// Distal link angle `β_i⁰` (rad).
    pub beta: f64,
    /// Guide direction in the world, when the leg has a guide.
    pub guide: Option<Vector2<f64>>,
}

/// The mechanism's bodies at one pose: the plain data the MJCF text is written from.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The platform pose `(x, y, φ)` (m, m, rad).
    pub pose: Vector3<f64>,
    /// One entry per leg, in leg order.
    pub legs: Vec<LegLayout>,
}

impl Layout {
    /// Solves the inverse kinematics (eq. 1–10) at `pose`; an unreachable pose is an error
    /// naming the leg.
    pub fn at(model: &Mechanism, pose: &Vector3<f64>) -> Result<Self, Error> {
        let mut data = Data::new(model);
        kinematics::position(model, &mut data, pose)?;
        let legs = model
            .legs
            .iter()
            .zip(&data.legs)
            .map(|(leg, st)| LegLayout {
                base: st.base,
                theta: st.theta(),
                beta: st.beta(),
                guide: leg.guide.as_ref().map(|g| g.direction),
            })
            .collect();
        Ok(Layout { pose: *pose, legs })
    }
}

/// `v` rotated by `a` (rad).
fn rotate(v: Vector2<f64>, a: f64) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// A number as MJCF text: the shortest representation that reads back to the same `f64`.
fn num(v: f64) -> String {
    format!("{v:?}")
}

/// `x y 0`.
fn vec3(v: Vector2<f64>) -> String {
    format!("{} {} 0", num(v.x), num(v.y))
}

/// The unit quaternion `w x y z` of a rotation by `a` (rad) about z.
fn quat_z(a: f64) -> String {
    let (s, c) = (0.5 * a).sin_cos();
    format!("{} 0 0 {}", num(c), num(s))
}

/// An `<inertial>` element: centre of mass at `com` in the body frame, z moment `inertia`.
fn inertial(com: Vector2<f64>, mass: f64, inertia: f64) -> String {
    let i = num(inertia);
    format!(
        "<inertial pos=\"{}\" mass=\"{}\" diaginertia=\"{i} {i} {i}\"/>",
        vec3(com),
        num(mass)
    )
}

/// Writes one leg's chain (`k` is the 1-based leg number used in names).
fn write_leg(out: &mut String, model: &Mechanism, lay: &LegLayout, k: usize, vis: &Visual) {
    let leg = &model.legs[k - 1];
    let (p, d) = (&leg.proximal, &leg.distal);
    let _ = writeln!(
        out,
        "    <body name=\"leg{k}_proximal\" pos=\"{}\" quat=\"{}\">",
        vec3(lay.base),
        quat_z(lay.theta)
    );
    if let Some(u) = lay.guide {
        // The slide comes first in the body, so its axis is fixed in the world: written in the
        // body frame, which is rotated by θ⁰.
        let axis = rotate(u, -lay.theta);
        let _ = writeln!(
            out,
            "      <joint name=\"leg{k}_guide\" type=\"slide\" axis=\"{}\"/>",
            vec3(axis)
        );
    }
    let _ = writeln!(
        out,
        "      <joint name=\"leg{k}_theta\" type=\"hinge\" axis=\"0 0 1\"/>\n      {}\n      <geom type=\"capsule\" fromto=\"0 0 0 {} 0 0\" size=\"{}\" rgba=\"0.3 0.4 0.8 1\"/>",
        inertial(Vector2::new(p.com, 0.0), p.mass, p.inertia),
        num(p.length),
        num(0.5 * vis.proximal_width)
    );
    let _ = writeln!(
        out,
        "      <body name=\"leg{k}_distal\" pos=\"{} 0 0\" quat=\"{}\">\n        <joint name=\"leg{k}_elbow\" type=\"hinge\" axis=\"0 0 1\"/>\n        {}\n        <geom type=\"capsule\" fromto=\"0 0 0 {} 0 0\" size=\"{}\" rgba=\"0.8 0.5 0.2 1\"/>\n        <site name=\"leg{k}_tip\" pos=\"{} 0 0\" size=\"0.005\"/>\n      </body>\n    </body>",
        num(p.length),
        quat_z(lay.beta - lay.theta),
        inertial(Vector2::new(d.com, 0.0), d.mass, d.inertia),
        num(d.length),
        num(0.5 * vis.distal_width),
        num(d.length)
    );
}

/// Writes the platform body: slides along world x and y, then the hinge.
fn write_platform(out: &mut String, model: &Mechanism, pose: &Vector3<f64>) {
    let pf = &model.platform;
    let phi = pose.z;
    let _ = writeln!(
        out,
        "    <body name=\"platform\" pos=\"{}\" quat=\"{}\">\n      <joint name=\"platform_x\" type=\"slide\" axis=\"{}\"/>\n      <joint name=\"platform_y\" type=\"slide\" axis=\"{}\"/>\n      <joint name=\"platform_phi\" type=\"hinge\" axis=\"0 0 1\"/>\n      {}",
        vec3(Vector2::new(pose.x, pose.y)),
        quat_z(phi),
        vec3(rotate(Vector2::new(1.0, 0.0), -phi)),
        vec3(rotate(Vector2::new(0.0, 1.0), -phi)),
        inertial(pf.com, pf.mass, pf.inertia)
    );
    for (k, leg) in model.legs.iter().enumerate() {
        let _ = writeln!(
            out,
            "      <site name=\"platform_b{}\" pos=\"{}\" size=\"0.005\"/>",
            k + 1,
            vec3(leg.attach)
        );
    }
    // The platform drawn as the fan of its attachment points (visual only).
    for (k, leg) in model.legs.iter().enumerate() {
        let _ = writeln!(
            out,
            "      <geom name=\"platform_arm{}\" type=\"capsule\" fromto=\"0 0 0 {}\" size=\"0.008\" rgba=\"0.2 0.7 0.3 1\"/>",
            k + 1,
            vec3(leg.attach)
        );
    }
    out.push_str("    </body>\n");
}

/// The export writes the paper's legs (RRR chains actuated at the base, on a guide or not); a
/// leg of another kind, or actuated at another joint, is refused with its index and kind.
fn refuse_other_kinds(model: &Mechanism) -> Result<(), Error> {
    match model.legs.iter().position(|l| !l.is_base_actuated_rrr()) {
        None => Ok(()),
        Some(i) => {
            let l = &model.legs[i];
            Err(Error::Invalid(format!(
                "leg {i} is {} actuated at joint {}: the export writes RRR legs actuated at \
                 their base only (slide joints for P legs are not written)",
                l.kind.name(),
                l.actuated_joint + 1
            )))
        }
    }
}

/// The mechanism at `pose = (x, y, φ)` as MJCF text (see the module documentation). `source`
/// names where the mechanism came from, in a comment.
pub fn mechanism_mjcf(
    model: &Mechanism,
    pose: &Vector3<f64>,
    visual: &Visual,
    source: &str,
) -> Result<String, Error> {
    refuse_other_kinds(model)?;
    let lay = Layout::at(model, pose)?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<mujoco model=\"{}\">\n  <!-- {}: the mechanism at x = {} m, y = {} m, phi = {} rad; written by pkm-harness.\n       Planar: bodies in the xy plane, hinge axes along z. qpos = 0 is this pose. SI units. -->",
        xml_escape(&model.name),
        xml_escape(source),
        num(pose.x),
        num(pose.y),
        num(pose.z)
    );
    let _ = writeln!(
        out,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>\n  <option gravity=\"{}\" jacobian=\"dense\">\n    <flag contact=\"disable\"/>\n  </option>\n  <default>\n    <joint armature=\"0\" damping=\"0\" frictionloss=\"0\" stiffness=\"0\"/>\n    <geom contype=\"0\" conaffinity=\"0\" mass=\"0\"/>\n  </default>\n  <worldbody>\n    <light pos=\"0 0 3\" dir=\"0 0 -1\"/>",
        vec3(model.gravity)
    );
    for (i, leg) in lay.legs.iter().enumerate() {
        write_leg(&mut out, model, leg, i + 1, visual);
    }
    write_platform(&mut out, model, pose);
    out.push_str("  </worldbody>\n  <equality>\n");
    for k in 1..=model.n_legs() {
        let _ = writeln!(
            out,
            "    <connect name=\"leg{k}_closure\" site1=\"leg{k}_tip\" site2=\"platform_b{k}\"/>"
        );
    }
    out.push_str("  </equality>\n  <actuator>\n");
    for (i, leg) in model.legs.iter().enumerate() {
        let k = i + 1;
        if leg.actuated {
            let _ = writeln!(
                out,
                "    <motor name=\"leg{k}_motor\" joint=\"leg{k}_theta\" gear=\"1\"/>"
            );
        }
        if leg.guide.is_some() {
            let _ = writeln!(
                out,
                "    <motor name=\"leg{k}_guide_motor\" joint=\"leg{k}_guide\" gear=\"1\"/>"
            );
        }
    }
    out.push_str("  </actuator>\n</mujoco>\n");
    Ok(out)
}

/// A scenario's mechanism as MJCF at `pose = [x, y, φ]` (m, m, rad), or at the start of its
/// trajectory when `None`; the link widths of its `[collision]` section are drawn.
pub fn scenario_mjcf(sc: &Scenario, pose: Option<[f64; 3]>) -> Result<String, Error> {
    let pose = match pose {
        Some(p) => Vector3::from(p),
        None => sc.trajectory.build()?.sample(0).motion.pos,
    };
    mechanism_mjcf(
        &sc.mechanism,
        &pose,
        &Visual::from_collision(&sc.collision),
        &sc.path.display().to_string(),
    )
    .map_err(|e| Error::Invalid(format!("{}: MJCF export: {e}", sc.path.display())))
}

/// Escapes the five XML special characters.
fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
        .replace("--", "- -")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn bundled(name: &str) -> Scenario {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/{name}.toml"));
        Scenario::from_file(p).expect("bundled scenario")
    }

    /// The chain as written closes every loop: composing each leg's written frames (base, θ⁰,
    /// l1, β⁰ − θ⁰, l2) lands on the platform site composed from the written platform frame.
    #[test]
    fn written_chains_close_the_loops() {
        let mut checked = 0;
        for name in ["3rrr", "4rrr", "prrr_2rrr"] {
            let sc = bundled(name);
            let pose = Vector3::new(0.03, -0.02, 0.3);
            let lay = Layout::at(&sc.mechanism, &pose).expect("layout");
            for (leg, l) in sc.mechanism.legs.iter().zip(&lay.legs) {
                let elbow = l.base + rotate(Vector2::new(leg.proximal.length, 0.0), l.theta);
                let rel = l.beta - l.theta;
                let tip =
                    elbow + rotate(rotate(Vector2::new(leg.distal.length, 0.0), rel), l.theta);
                let site = Vector2::new(pose.x, pose.y) + rotate(leg.attach, pose.z);
                assert!(
                    (tip - site).norm() < 1e-12,
                    "{name}: gap {}",
                    (tip - site).norm()
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 10);
    }

    /// Every leg gets its chain, closure and motor; a guide gets its slide and motor; tags balance.
    #[test]
    fn text_has_one_chain_and_closure_per_leg() {
        let sc = bundled("prrr_2rrr");
        let xml = scenario_mjcf(&sc, None).expect("mjcf");
        assert_eq!(xml.matches("<connect ").count(), 3);
        assert_eq!(
            xml.matches("type=\"slide\"").count(),
            3,
            "guide + platform x, y"
        );
        assert_eq!(xml.matches("_motor\"").count(), 4);
        assert_eq!(
            xml.matches("<body ").count(),
            xml.matches("</body>").count()
        );
        assert!(xml.contains("<flag contact=\"disable\"/>"));
    }

    /// An unreachable pose is an error naming the file and the leg, not a model.
    #[test]
    fn unreachable_pose_is_an_error() {
        let sc = bundled("3rrr");
        let e = scenario_mjcf(&sc, Some([5.0, 0.0, 0.0]))
            .expect_err("must fail")
            .to_string();
        assert!(e.contains("3rrr.toml") && e.contains("leg 0"), "{e}");
    }
}
