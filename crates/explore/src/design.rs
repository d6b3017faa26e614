//! Designs: point `i` of the scrambled Sobol sequence mapped onto the space's ranges, and the
//! scenario it stands for — the template's TOML with the varied fields rewritten, so a front
//! design written to disk is exactly the machine the screening evaluated.

use crate::lhs::LatinHypercube;
use crate::sobol::Sobol;
use crate::space::{Method, Param, Space};
use pkm_model::error::Error;
use pkm_scenario::Scenario;
use std::path::Path;
use toml::Value;

/// One design: its index and its parameter values (in the space's range order, each in the
/// parameter's unit).
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Index in the sequence (the same design on every machine and shard split).
    pub index: usize,
    /// `(parameter, value)` in the space's range order.
    pub values: Vec<(Param, f64)>,
}

/// The unit-cube point of design `i` under the space's sampling method.
enum Sampler {
    Sobol(Sobol),
    Lhs(LatinHypercube),
}

impl Sampler {
    fn new(space: &Space) -> Result<Self, Error> {
        let bad = || {
            Error::Invalid(format!(
                "{}: cannot sample this space",
                space.path.display()
            ))
        };
        Ok(match space.method {
            Method::Sobol => {
                Sampler::Sobol(Sobol::new(space.ranges.len(), space.seed).ok_or_else(bad)?)
            }
            Method::LatinHypercube => Sampler::Lhs(
                LatinHypercube::new(space.ranges.len(), space.designs as u64, space.seed)
                    .ok_or_else(bad)?,
            ),
        })
    }

    fn point(&self, i: usize) -> Result<Vec<f64>, Error> {
        match self {
            Sampler::Sobol(s) => {
                let index = u32::try_from(i)
                    .map_err(|_| Error::Invalid(format!("design index {i} beyond 2³²")))?;
                Ok(s.point(index))
            }
            Sampler::Lhs(l) => Ok(l.point(i as u64)),
        }
    }
}

/// The designs `range` of `space` (point `i` of its sample scaled onto the ranges).
pub fn designs(space: &Space, range: std::ops::Range<usize>) -> Result<Vec<Design>, Error> {
    let sampler = Sampler::new(space)?;
    range
        .map(|i| {
            let u = sampler.point(i)?;
            let values = space
                .ranges
                .iter()
                .zip(u)
                .map(|(r, u)| {
                    let v = r.low + u * (r.high - r.low);
                    // A whole-valued parameter takes the code whose cell holds the point.
                    let v = if r.param.discrete() {
                        v.floor().clamp(r.low, r.high - 1.0)
                    } else {
                        v
                    };
                    (r.param, v)
                })
                .collect();
            Ok(Design { index: i, values })
        })
        .collect()
}

/// The scenario name of design `index` of the space named `space`.
pub fn scenario_name(space: &str, index: usize) -> String {
    format!("{space}_{index:06}")
}

fn table_mut<'a>(t: &'a mut toml::Table, key: &str) -> Result<&'a mut toml::Table, Error> {
    t.get_mut(key)
        .and_then(Value::as_table_mut)
        .ok_or_else(|| Error::Invalid(format!("template: `{key}` is not a table")))
}

fn num(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn point(v: &Value) -> Option<[f64; 2]> {
    let a = v.as_array()?;
    Some([num(a.first()?)?, num(a.get(1)?)?])
}

fn set_point(v: &mut Value, p: [f64; 2]) {
    *v = Value::Array(vec![Value::Float(p[0]), Value::Float(p[1])]);
}

/// Scales a link table to length `l`: a bar of the same cross-section (`m ∝ l`, `c ∝ l`,
/// `I ∝ m l² ∝ l³`, about whichever point the template names).
fn scale_link(link: &mut toml::Table, l: f64) -> Result<(), Error> {
    let l0 = link
        .get("length")
        .and_then(num)
        .ok_or_else(|| Error::Invalid("template: a link without a numeric `length`".into()))?;
    let k = l / l0;
    for (key, power) in [("length", 1), ("mass", 1), ("com", 1), ("inertia", 3)] {
        if let Some(v) = link.get(key).and_then(num) {
            link.insert(key.into(), Value::Float(v * k.powi(power)));
        }
    }
    link.insert("length".into(), Value::Float(l));
    Ok(())
}

fn legs_mut(t: &mut toml::Table) -> Result<&mut Vec<Value>, Error> {
    t.get_mut("legs")
        .and_then(Value::as_array_mut)
        .ok_or_else(|| Error::Invalid("template: `legs` is not an array".into()))
}

/// Rewrites `t` (a copy of the template) to value `v` of `param`.
fn apply(t: &mut toml::Table, param: Param, v: f64) -> Result<(), Error> {
    match param {
        Param::BaseRadius => {
            let legs = legs_mut(t)?;
            let pts: Vec<[f64; 2]> = legs
                .iter()
                .map(|l| l.get("base").and_then(point))
                .collect::<Option<_>>()
                .ok_or_else(|| Error::Invalid("template: a leg without a `base` point".into()))?;
            let n = pts.len() as f64;
            let c = [
                pts.iter().map(|p| p[0]).sum::<f64>() / n,
                pts.iter().map(|p| p[1]).sum::<f64>() / n,
            ];
            for (leg, p) in legs.iter_mut().zip(pts) {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let r = dx.hypot(dy);
                if let Some(b) = leg.get_mut("base") {
                    set_point(b, [c[0] + dx * v / r, c[1] + dy * v / r]);
                }
            }
        }
        Param::PlatformRadius => {
            let plat = table_mut(t, "platform")?;
            let att = plat
                .get_mut("attachments")
                .and_then(Value::as_array_mut)
                .ok_or_else(|| Error::Invalid("template: no `platform.attachments`".into()))?;
            for a in att.iter_mut() {
                let p =
                    point(a).ok_or_else(|| Error::Invalid("template: bad attachment".into()))?;
                let r = p[0].hypot(p[1]);
                set_point(a, [p[0] * v / r, p[1] * v / r]);
            }
        }
        Param::ProximalLength | Param::DistalLength => {
            let key = if param == Param::ProximalLength {
                "proximal"
            } else {
                "distal"
            };
            scale_link(table_mut(table_mut(t, "links")?, key)?, v)?;
            for leg in legs_mut(t)?.iter_mut() {
                if let Some(link) = leg.get_mut(key).and_then(Value::as_table_mut) {
                    scale_link(link, v)?;
                }
            }
        }
        Param::PhiDeg => {
            table_mut(t, "trajectory")?.insert("phi_deg".into(), Value::Float(v));
        }
        Param::WorkingModes => {
            let code = v as u32;
            for (k, leg) in legs_mut(t)?.iter_mut().enumerate() {
                let leg = leg
                    .as_table_mut()
                    .ok_or_else(|| Error::Invalid("template: a leg is not a table".into()))?;
                let branch = if code >> k & 1 == 1 { -1 } else { 1 };
                leg.insert("branch".into(), Value::Integer(branch));
            }
        }
        Param::Delta => {
            for leg in legs_mut(t)?.iter_mut() {
                if let Some(g) = leg.get_mut("guide").and_then(Value::as_table_mut) {
                    g.insert("offset".into(), Value::Float(v));
                }
            }
        }
    }
    Ok(())
}

/// The scenario text of design `d`: the template with the varied fields rewritten, its own
/// name, no paper column and no sweep (a single cell at the design's φ and δ).
pub fn scenario_toml(space: &Space, d: &Design) -> Result<String, Error> {
    let mut t = space.template.clone();
    for &(p, v) in &d.values {
        apply(&mut t, p, v)?;
    }
    t.insert(
        "name".into(),
        Value::String(scenario_name(&space.name, d.index)),
    );
    let described: Vec<String> = d
        .values
        .iter()
        .map(|(p, v)| format!("{} = {v}", p.column()))
        .collect();
    t.insert(
        "description".into(),
        Value::String(format!(
            "design {} of space `{}` (template {}): {}",
            d.index,
            space.name,
            space.scenario.name,
            described.join(", ")
        )),
    );
    t.remove("paper_column");
    t.remove("sweep");
    toml::to_string(&t).map_err(|e| Error::Invalid(format!("design {}: {e}", d.index)))
}

/// The scenario of design `d`, loaded and checked as any scenario file is.
pub fn scenario(space: &Space, d: &Design) -> Result<(String, Scenario), Error> {
    let text = scenario_toml(space, d)?;
    let label = format!("{}#design{}", space.path.display(), d.index);
    let sc = Scenario::from_toml(&text, Path::new(&label))?;
    Ok((text, sc))
}
