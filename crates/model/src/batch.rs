//! The batch energy kernel: [`crate::energy::trajectory_energy`]'s totals computed over packs
//! of [`LANES`] consecutive samples at once.
//!
//! The scalar path ([`crate::dynamics::inverse_dynamics`] per sample) fills a whole per-leg
//! [`crate::data::LegState`] at every sample; the totals need only the actuator powers, the
//! torques' and guide forces' peaks, the positive work and the singularity measures. This kernel
//! computes exactly those, one segment at a time, with every value of a pack held in
//! struct-of-arrays form (one AVX register or two SSE2 registers per quantity):
//!
//! * **Same numbers.** Every lane performs the scalar path's floating-point operations in the
//!   scalar path's order (eq. 1–13 as written in [`crate::kinematics`] and
//!   [`crate::dynamics`], no fused multiply-add), so each sample's powers, torques and measures
//!   are bit-identical to the scalar path's. The sums over samples run in sample order, as in
//!   the scalar path. The totals are therefore the scalar path's to the last bit, on every
//!   instruction set.
//! * **Checks per pack.** Reachability (eq. 3), the leg and parallel singularity thresholds
//!   and the torque solve's definiteness are evaluated branch-free as lane masks and reduced
//!   once per pack. A pack with a failing lane is re-run sample by sample on the scalar path,
//!   so the error names the exact sample, leg and measure the scalar path would name.
//! * **Instruction set chosen at run time.** [`Isa::detect`] picks AVX2 where the processor
//!   has it, the portable build elsewhere; both compile the same generic code.

use crate::data::Data;
use crate::dynamics;
use crate::energy::{self, Energies, EnergyTotals};
use crate::error::{At, Error};
#[cfg(not(target_arch = "x86_64"))]
use crate::lanes::Arr;
#[cfg(target_arch = "x86_64")]
use crate::lanes::{Avx, Sse};
use crate::lanes::{Pack, Scalar};
use crate::mechanism::Mechanism;
use crate::trajectory::{Segment, Trajectory};

pub use crate::lanes::LANES;

/// The instruction set a batch kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The crate's build target (SSE2 on a baseline x86-64 build).
    Portable,
    /// x86-64 with AVX2 (four `f64` lanes per register). Multiply-add fusion is not enabled: it
    /// would change the last bits of the results.
    Avx2,
}

impl Isa {
    /// The widest instruction set this processor supports.
    pub fn detect() -> Self {
        if Isa::Avx2.available() {
            Isa::Avx2
        } else {
            Isa::Portable
        }
    }

    /// Whether this processor can run the kernel built for `self`.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 => false,
        }
    }

    /// Short name (`portable`, `avx2`).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
        }
    }
}

/// Eq. (15)'s totals along `traj` by the batch kernel on the widest instruction set available:
/// the same [`EnergyTotals`] as [`energy::trajectory_energy_scalar`], bit for bit.
pub fn trajectory_energy(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<EnergyTotals, Error> {
    trajectory_energy_on(Isa::detect(), model, traj, data)
}

/// [`trajectory_energy`] on a chosen instruction set; an error if the processor lacks it.
pub fn trajectory_energy_on(
    isa: Isa,
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<EnergyTotals, Error> {
    // Legs the kernel's lanes do not model take the general path.
    if !model.is_base_actuated_rrr() {
        return energy::trajectory_energy_scalar(model, traj, data);
    }
    // The first and last samples on the scalar path: their kinetic and potential energies need
    // the joint positions, which the kernel does not keep. The first one runs before the
    // kernel so that an error there is reported first, as on the scalar path.
    data.check(model)?;
    let (ke0, pe0) = end_energies(model, traj, data, 0)?;
    let acc = totals_on(isa, model, traj, data)?;
    let (ke1, pe1) = end_energies(model, traj, data, traj.n_samples() - 1)?;
    Ok(EnergyTotals {
        energy: acc.energy,
        positive_work: acc.positive_work,
        peak_torque: acc.peak_torque,
        peak_guide_force: acc.peak_guide_force,
        kinetic: (ke0, ke1),
        potential: (pe0, pe1),
        min_leg_measure: acc.min_leg,
        min_parallel_measure: acc.min_par,
        samples: traj.n_samples(),
    })
}

/// Only eq. (15)'s energies under every accounting (J): [`trajectory_energy`]'s `energy`,
/// bit for bit, without the end samples' kinetic and potential energies (for searches that
/// evaluate many short paths).
pub fn trajectory_energies(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<Energies, Error> {
    if !model.is_base_actuated_rrr() {
        return Ok(energy::trajectory_energy_scalar(model, traj, data)?.energy);
    }
    Ok(totals_on(Isa::detect(), model, traj, data)?.energy)
}

/// Runs the kernel built for `isa` over every sample of `traj`.
fn totals_on(
    isa: Isa,
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<Totals, Error> {
    data.check(model)?;
    if !isa.available() {
        return Err(Error::Invalid(format!(
            "the {} batch kernel needs a processor feature this one lacks",
            isa.name()
        )));
    }
    let ctx = Context::new(model, data);
    let mut acc = Totals::new(model.n_legs());
    match isa {
        Isa::Portable => run_portable(&ctx, model, traj, data, &mut acc)?,
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa.available()` checked above that this processor has AVX2.
        Isa::Avx2 => unsafe { run_avx2(&ctx, model, traj, data, &mut acc)? },
        #[cfg(not(target_arch = "x86_64"))]
        Isa::Avx2 => {
            return Err(Error::Invalid(
                "the avx2 batch kernel exists only on x86-64".into(),
            ))
        }
    }
    Ok(acc)
}

/// Kinetic and potential energy at sample `index`, on the scalar path.
fn end_energies(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    index: usize,
) -> Result<(f64, f64), Error> {
    let s = traj.sample(index);
    dynamics::inverse_dynamics(model, data, &s.motion).map_err(|e| {
        e.at(At {
            index,
            time: s.time,
        })
    })?;
    Ok((
        dynamics::kinetic_energy(model, data, &s.motion.vel, s.motion.pos.z),
        dynamics::potential_energy(model, data, &s.motion.pos),
    ))
}

/// The portable build: two SSE2 registers per pack on x86-64 (its baseline), plain arrays
/// elsewhere.
fn run_portable(
    ctx: &Context<f64>,
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    acc: &mut Totals,
) -> Result<(), Error> {
    #[cfg(target_arch = "x86_64")]
    return run::<Sse>(ctx, model, traj, data, acc);
    #[cfg(not(target_arch = "x86_64"))]
    return run::<Arr>(ctx, model, traj, data, acc);
}

/// # Safety
/// The processor must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2(
    ctx: &Context<f64>,
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    acc: &mut Totals,
) -> Result<(), Error> {
    run::<Avx>(ctx, model, traj, data, acc)
}

/// Running totals over the samples, summed in sample order (the scalar path's order).
struct Totals {
    energy: [f64; 4],
    positive_work: Vec<f64>,
    peak_torque: Vec<f64>,
    peak_guide_force: Vec<f64>,
    min_leg: f64,
    min_par: f64,
}

impl Totals {
    fn new(n: usize) -> Self {
        Totals {
            energy: [0.0; 4],
            positive_work: vec![0.0; n],
            peak_torque: vec![0.0; n],
            peak_guide_force: vec![0.0; n],
            min_leg: f64::INFINITY,
            min_par: f64::INFINITY,
        }
    }

    /// Adds lane `l` of a pack with trapezoid weight `w` (s); the same operations as the
    /// scalar path's per-sample visitor in [`energy::trajectory_energy_scalar`].
    #[inline(always)]
    fn add(&mut self, w: f64, out: &PackOut, legs: &[LegOut], l: usize) {
        for k in 0..4 {
            self.energy[k] += w * out.power[k][l];
        }
        let per_leg = self
            .positive_work
            .iter_mut()
            .zip(self.peak_torque.iter_mut())
            .zip(self.peak_guide_force.iter_mut());
        for (o, ((pw, pk), pkf)) in legs.iter().zip(per_leg) {
            *pw += w * o.positive_power[l];
            raise(pk, o.abs_tau[l]);
            raise(pkf, o.guide[l].abs());
        }
        lower(&mut self.min_leg, out.leg_measure[l]);
        lower(&mut self.min_par, out.parallel_measure[l]);
    }
}

impl Totals {
    /// The order-dependent part of [`Totals::add`] (the sums, and the parallel measure's
    /// minimum, whose `±0` ties depend on order) for lane `l` of a pack that passed; the peaks
    /// and the leg measure's minimum go through [`Extremes`].
    #[inline(always)]
    fn add_sums(&mut self, w: f64, out: &PackOut, legs: &[LegOut], l: usize) {
        for k in 0..4 {
            self.energy[k] += w * out.power[k][l];
        }
        for (o, pw) in legs.iter().zip(self.positive_work.iter_mut()) {
            *pw += w * o.positive_power[l];
        }
        lower(&mut self.min_par, out.parallel_measure[l]);
    }
}

/// Lane-wise running peaks of `|τ_i|` and `|f_i|` and minimum of the leg measure. Maxima and
/// minima of values `≥ +0` do not depend on the order they are taken in, so reducing them per
/// lane and then across lanes gives the scalar path's values exactly.
struct Extremes<L> {
    peak_torque: Vec<L>,
    peak_guide_force: Vec<L>,
    min_leg: L,
}

impl<L: Pack> Extremes<L> {
    fn new(n: usize) -> Self {
        Extremes {
            peak_torque: vec![L::splat(0.0); n],
            peak_guide_force: vec![L::splat(0.0); n],
            min_leg: L::splat(f64::INFINITY),
        }
    }

    /// Folds the lanes into the totals' scalar peaks and minimum.
    fn reduce_into(&self, acc: &mut Totals) {
        let per_leg = self.peak_torque.iter().zip(&self.peak_guide_force);
        let totals = acc
            .peak_torque
            .iter_mut()
            .zip(acc.peak_guide_force.iter_mut());
        for ((pt, pf), (at, af)) in per_leg.zip(totals) {
            for (t, f) in pt.to_array().into_iter().zip(pf.to_array()) {
                raise(at, t);
                raise(af, f);
            }
        }
        for m in self.min_leg.to_array() {
            lower(&mut acc.min_leg, m);
        }
    }
}

/// `m = max(m, x)` in the lanes where `ok` holds (a NaN `x` is ignored, as by [`raise`]).
#[inline(always)]
fn raise_lanes<L: Pack>(m: &mut L, x: L, ok: L::Mask) {
    *m = L::select(ok & x.gt(*m), x, *m);
}

/// `m = min(m, x)` in the lanes where `ok` holds.
#[inline(always)]
fn lower_lanes<L: Pack>(m: &mut L, x: L, ok: L::Mask) {
    *m = L::select(ok & x.lt(*m), x, *m);
}

/// `*m = m.max(x)` for a non-NaN `*m` (a NaN `x` is ignored, as by `f64::max`).
#[inline(always)]
fn raise(m: &mut f64, x: f64) {
    if x > *m {
        *m = x;
    }
}

/// `*m = m.min(x)` for a non-NaN `*m` (a NaN `x` is ignored, as by `f64::min`).
#[inline(always)]
fn lower(m: &mut f64, x: f64) {
    if x < *m {
        *m = x;
    }
}

/// Per-leg constants, computed once per trajectory with the scalar path's operations (`T = f64`),
/// then splat into packs (`T = L`) so the kernel reads them as memory operands.
#[derive(Clone)]
struct LegConst<T> {
    base: (T, T),
    attach: (T, T),
    l1: T,
    l2: T,
    l1l1: T,
    l2l2: T,
    /// `4·l1·l1`, as eq. (3)'s discriminant multiplies it.
    four_l1l1: T,
    two_l1: T,
    sign: T,
    inv_l2: T,
    /// `0.5 / (l1 l2)`.
    inv_2l1l2: T,
    /// Proximal link: centre-of-mass distance, mass, inertia.
    c1: T,
    m1: T,
    i1: T,
    c2: T,
    m2: T,
    i2: T,
    actuated: bool,
    /// Guide direction, if the leg has a guide.
    guide: Option<(T, T)>,
    /// Whether the guide's actuator counts in eq. (14)'s sum.
    guide_actuated: bool,
    /// `1/w_i`.
    iw: T,
}

/// The model and workspace constants the kernel needs.
struct Context<T> {
    legs: Vec<LegConst<T>>,
    gravity: (T, T),
    /// Platform mass, inertia and centre of mass in its frame.
    pm: T,
    pi: T,
    pcom: (T, T),
    inv_len: T,
    leg_threshold: T,
    parallel_threshold: T,
}

impl Context<f64> {
    fn new(model: &Mechanism, data: &Data) -> Self {
        let legs = model
            .legs
            .iter()
            .zip(&data.inv_weights)
            .map(|(leg, &iw)| {
                let (l1, l2) = (leg.proximal.length, leg.distal.length);
                let base = leg.base_point();
                LegConst {
                    base: (base.x, base.y),
                    attach: (leg.attach.x, leg.attach.y),
                    l1,
                    l2,
                    l1l1: l1 * l1,
                    l2l2: l2 * l2,
                    four_l1l1: 4.0 * l1 * l1,
                    two_l1: 2.0 * l1,
                    sign: leg.branch.sign(),
                    inv_l2: 1.0 / l2,
                    inv_2l1l2: 0.5 / (l1 * l2),
                    c1: leg.proximal.com,
                    m1: leg.proximal.mass,
                    i1: leg.proximal.inertia,
                    c2: leg.distal.com,
                    m2: leg.distal.mass,
                    i2: leg.distal.inertia,
                    actuated: leg.actuated,
                    guide: leg.guide.as_ref().map(|g| (g.direction.x, g.direction.y)),
                    guide_actuated: leg.guide.as_ref().is_some_and(|g| g.actuated),
                    iw,
                }
            })
            .collect();
        let pf = &model.platform;
        Context {
            legs,
            gravity: (model.gravity.x, model.gravity.y),
            pm: pf.mass,
            pi: pf.inertia,
            pcom: (pf.com.x, pf.com.y),
            inv_len: data.inv_length_scale,
            leg_threshold: data.thresholds.leg,
            parallel_threshold: data.thresholds.parallel,
        }
    }
}

impl Context<f64> {
    /// Every constant splat into a pack.
    fn splat<L: Pack>(&self) -> Context<L> {
        let two = |(x, y): (f64, f64)| (L::splat(x), L::splat(y));
        let legs = self
            .legs
            .iter()
            .map(|c| LegConst {
                base: two(c.base),
                attach: two(c.attach),
                l1: L::splat(c.l1),
                l2: L::splat(c.l2),
                l1l1: L::splat(c.l1l1),
                l2l2: L::splat(c.l2l2),
                four_l1l1: L::splat(c.four_l1l1),
                two_l1: L::splat(c.two_l1),
                sign: L::splat(c.sign),
                inv_l2: L::splat(c.inv_l2),
                inv_2l1l2: L::splat(c.inv_2l1l2),
                c1: L::splat(c.c1),
                m1: L::splat(c.m1),
                i1: L::splat(c.i1),
                c2: L::splat(c.c2),
                m2: L::splat(c.m2),
                i2: L::splat(c.i2),
                actuated: c.actuated,
                guide: c.guide.map(two),
                guide_actuated: c.guide_actuated,
                iw: L::splat(c.iw),
            })
            .collect();
        Context {
            legs,
            gravity: two(self.gravity),
            pm: L::splat(self.pm),
            pi: L::splat(self.pi),
            pcom: two(self.pcom),
            inv_len: L::splat(self.inv_len),
            leg_threshold: L::splat(self.leg_threshold),
            parallel_threshold: L::splat(self.parallel_threshold),
        }
    }
}

/// A pack of platform motions (pose without φ: the rotation is passed separately).
struct MotionPack<L> {
    px: L,
    py: L,
    vx: L,
    vy: L,
    vz: L,
    ax: L,
    ay: L,
    az: L,
}

/// What the second pass over the legs (after the torque solve) needs of the first.
#[derive(Clone, Copy)]
struct LegMid<L> {
    /// Row of the inverse Jacobian (eq. 11), `θ̇ = j·ẋ`.
    j: [L; 3],
    theta_dot: L,
    e_theta: [L; 2],
    e_beta: [L; 2],
    sin_bt: L,
    /// `m₁(a_G1 − g) + m₂(a_G2 − g)` (N).
    force: [L; 2],
    gen_theta: L,
    gen_beta: L,
    /// The force the guide holds (N), after the torque pass.
    guide: L,
}

/// Per-leg outputs of a pack, one value per lane.
#[derive(Clone, Copy, Default)]
struct LegOut {
    /// `max(τ θ̇, 0)` (W).
    positive_power: [f64; LANES],
    /// `|τ|` (N·m).
    abs_tau: [f64; LANES],
    /// The force the guide holds (N); zero without a guide.
    guide: [f64; LANES],
}

/// Per-sample outputs of a pack, one value per lane.
#[derive(Default)]
struct PackOut {
    /// Eq. (14)'s power under every accounting (W).
    power: [[f64; LANES]; 4],
    leg_measure: [f64; LANES],
    parallel_measure: [f64; LANES],
}

/// Scratch for one pack, allocated once per trajectory.
struct Scratch<L> {
    mid: Vec<LegMid<L>>,
    out: Vec<LegOut>,
    /// Each leg's platform joint relative to the reference point, `R(φ) B̄_i` (m).
    r: Vec<(L, L)>,
    /// The platform's centre of mass relative to the reference point, `R(φ) com` (m).
    rg: (L, L),
}

/// `R(φ)·v` for `(c, s) = (cos φ, sin φ)`, as the scalar path rotates every vector.
#[inline(always)]
fn rotate<L: Pack>((c, s): (L, L), (x, y): (L, L)) -> (L, L) {
    (c * x - s * y, s * x + c * y)
}

impl<L: Pack> Scratch<L> {
    /// Zeroed scratch for `n` legs.
    fn new(n: usize) -> Self {
        let zero = L::splat(0.0);
        let mid0 = LegMid {
            j: [zero; 3],
            theta_dot: zero,
            e_theta: [zero; 2],
            e_beta: [zero; 2],
            sin_bt: zero,
            force: [zero; 2],
            gen_theta: zero,
            gen_beta: zero,
            guide: zero,
        };
        Scratch {
            mid: vec![mid0; n],
            out: vec![LegOut::default(); n],
            r: vec![(zero, zero); n],
            rg: (zero, zero),
        }
    }

    /// The rotated platform vectors for rotation `rot`: once per segment at constant φ,
    /// once per pack otherwise.
    #[inline(always)]
    fn set_rotation(&mut self, ctx: &Context<L>, rot: (L, L)) {
        for (r, lc) in self.r.iter_mut().zip(&ctx.legs) {
            *r = rotate(rot, lc.attach);
        }
        self.rg = rotate(rot, ctx.pcom);
    }
}

/// All segments, pack by pack; the generic body of every instruction set's kernel.
#[inline(always)]
fn run<L: Pack>(
    ctx: &Context<f64>,
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    acc: &mut Totals,
) -> Result<(), Error>
where
    f64: Scalar<L>,
{
    let ctx = &ctx.splat::<L>();
    let n = ctx.legs.len();
    let mut ext = Extremes::new(n);
    let mut scratch = Scratch::new(n);
    let mut out = PackOut::default();
    let last = traj.n_samples() - 1;
    let n_seg = traj.segments.len();
    let mut first = 0;
    for (k, seg) in traj.segments.iter().enumerate() {
        // A segment's samples are j = 0..steps; the last segment also has its end sample.
        let count = if k + 1 == n_seg {
            seg.steps + 1
        } else {
            seg.steps
        };
        let geo = SegmentPack::new(seg);
        let constant_phi = geo.dphi == 0.0;
        if constant_phi {
            // φ is the same at every sample: the scalar path's rotation of the first sample.
            let (c, s) = data.rotation_for(geo.phi(0.0));
            scratch.set_rotation(ctx, (L::splat(c), L::splat(s)));
        }
        let mut j0 = 0;
        while j0 < count {
            let valid = (count - j0).min(LANES);
            // Lanes past the segment's end repeat its last sample (computed, never summed);
            // `u = j / steps` as the trajectory's sampler computes it, one division per pack.
            let j = L::from_array(std::array::from_fn(|l| (j0 + l.min(valid - 1)) as f64));
            let u = (j / L::splat(seg.steps as f64)).to_array();
            let prof: [(f64, f64, f64); LANES] = std::array::from_fn(|l| traj.profile.eval(u[l]));
            if !constant_phi {
                let rot = geo.rotations(data, &prof, valid);
                scratch.set_rotation(ctx, rot);
            }
            let mo = geo.motion::<L>(&prof);
            let ok = pack(ctx, &mut scratch, &mut out, &mut ext, &mo);
            let index0 = first + j0;
            if L::all(ok) {
                if index0 > 0 && index0 + valid <= last {
                    // Interior samples: the full step as weight.
                    for l in 0..valid {
                        acc.add_sums(traj.dt, &out, &scratch.out, l);
                    }
                } else {
                    for l in 0..valid {
                        let w = weight(index0 + l, last, traj.dt);
                        acc.add_sums(w, &out, &scratch.out, l);
                    }
                }
            } else {
                rerun_scalar(model, traj, data, acc, index0, valid)?;
            }
            j0 += valid;
        }
        first += seg.steps;
    }
    ext.reduce_into(acc);
    Ok(())
}

/// The trapezoid weight of sample `index` (s): half a step at both ends.
#[inline(always)]
fn weight(index: usize, last: usize, dt: f64) -> f64 {
    if index == 0 || index == last {
        0.5 * dt
    } else {
        dt
    }
}

/// Re-runs samples `index0 .. index0 + count` on the scalar path: the first error is returned
/// naming its sample; samples that pass are added to the totals.
#[cold]
#[inline(never)]
fn rerun_scalar(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    acc: &mut Totals,
    index0: usize,
    count: usize,
) -> Result<(), Error> {
    let last = traj.n_samples() - 1;
    let n = model.n_legs();
    let mut legs = vec![LegOut::default(); n];
    for index in index0..index0 + count {
        let s = traj.sample(index);
        dynamics::inverse_dynamics(model, data, &s.motion).map_err(|e| {
            e.at(At {
                index,
                time: s.time,
            })
        })?;
        // The scalar path's per-sample outputs, in lane 0.
        let p = energy::powers(energy::actuator_powers(model, data));
        let mut out = PackOut::default();
        for (lanes, pk) in out.power.iter_mut().zip(p) {
            lanes[0] = pk;
        }
        out.leg_measure[0] = data.leg_measure;
        out.parallel_measure[0] = data.parallel_measure;
        for (i, o) in legs.iter_mut().enumerate() {
            let (tau, f) = (data.tau[i], data.guide_force[i]);
            let pp = tau * data.legs[i].theta_dot;
            o.positive_power[0] = if pp > 0.0 { pp } else { 0.0 };
            o.abs_tau[0] = tau.abs();
            o.guide[0] = f;
        }
        acc.add(weight(index, last, traj.dt), &out, &legs, 0);
    }
    Ok(())
}

/// One segment's constants, as [`Trajectory`]'s motion of a segment computes them.
struct SegmentPack {
    start: (f64, f64, f64),
    d: (f64, f64),
    dphi: f64,
    inv_t: f64,
}

impl SegmentPack {
    fn new(seg: &Segment) -> Self {
        let d = seg.end - seg.start;
        SegmentPack {
            start: (seg.start.x, seg.start.y, seg.start.z),
            d: (d.x, d.y),
            dphi: d.z,
            inv_t: 1.0 / seg.duration,
        }
    }

    /// φ at profile value `p`.
    #[inline(always)]
    fn phi(&self, p: f64) -> f64 {
        self.start.2 + self.dphi * p
    }

    /// The rotations of a pack whose φ varies: the scalar path's cached `sin_cos`, sample by
    /// sample in order.
    #[inline(never)]
    fn rotations<L: Pack>(
        &self,
        data: &mut Data,
        prof: &[(f64, f64, f64); LANES],
        valid: usize,
    ) -> (L, L) {
        let mut c = [1.0; LANES];
        let mut s = [0.0; LANES];
        for l in 0..LANES {
            let (cl, sl) = if l < valid {
                data.rotation_for(self.phi(prof[l].0))
            } else {
                (c[valid - 1], s[valid - 1])
            };
            c[l] = cl;
            s[l] = sl;
        }
        (L::from_array(c), L::from_array(s))
    }

    /// Pose, velocity and acceleration of a pack from the profile's `(s, s', s'')`:
    /// `start + d·s`, `d·(s'/T)`, `d·(s''/T²)`.
    #[inline(always)]
    fn motion<L: Pack>(&self, prof: &[(f64, f64, f64); LANES]) -> MotionPack<L>
    where
        f64: Scalar<L>,
    {
        let p = L::from_array(std::array::from_fn(|l| prof[l].0));
        let dp = L::from_array(std::array::from_fn(|l| prof[l].1));
        let ddp = L::from_array(std::array::from_fn(|l| prof[l].2));
        let (dx, dy, dz) = (self.d.0, self.d.1, self.dphi);
        let it = self.inv_t;
        let dpt = dp * it;
        let ddpt = ddp * it * it;
        MotionPack {
            px: self.start.0 + dx * p,
            py: self.start.1 + dy * p,
            vx: dx * dpt,
            vy: dy * dpt,
            vz: dz * dpt,
            ax: dx * ddpt,
            ay: dy * ddpt,
            az: dz * ddpt,
        }
    }
}

/// Adds `(v vᵀ)·w` entry by entry to the upper triangle `[g00, g01, g02, g11, g12, g22]`, as
/// the scalar path's `Sym3::add_outer_weighted`.
#[inline(always)]
fn add_outer<L: Pack>(g: &mut [L; 6], v: &[L; 3], w: L) {
    let [x, y, z] = *v;
    g[0] = g[0] + x * x * w;
    g[1] = g[1] + x * y * w;
    g[2] = g[2] + x * z * w;
    g[3] = g[3] + y * y * w;
    g[4] = g[4] + y * z * w;
    g[5] = g[5] + z * z * w;
}

/// Adds `v vᵀ` entry by entry, as the scalar path's `ata += a aᵀ`.
#[inline(always)]
fn add_square<L: Pack>(g: &mut [L; 6], v: &[L; 3]) {
    let [x, y, z] = *v;
    g[0] = g[0] + x * x;
    g[1] = g[1] + x * y;
    g[2] = g[2] + x * z;
    g[3] = g[3] + y * y;
    g[4] = g[4] + y * z;
    g[5] = g[5] + z * z;
}

/// Inverse dynamics of one pack, down to the powers, written to `out` and `scratch.out`;
/// returns whether each lane passed every check.
#[inline(always)]
fn pack<L: Pack>(
    ctx: &Context<L>,
    scratch: &mut Scratch<L>,
    out: &mut PackOut,
    ext: &mut Extremes<L>,
    mo: &MotionPack<L>,
) -> L::Mask
where
    f64: Scalar<L>,
{
    let zero = L::splat(0.0);
    let mut ok = L::all_true();
    let mut ata = [zero; 6];
    let mut gram = [zero; 6];
    let mut w = [zero; 3];
    let mut leg_min = L::splat(f64::INFINITY);
    let legs = ctx.legs.iter().zip(&scratch.r);
    for ((lc, &r), mid) in legs.zip(scratch.mid.iter_mut()) {
        let (row_a, leg_ok) = leg_first_pass(ctx, lc, mo, r, &mut w, mid);
        ok = ok & leg_ok;
        leg_min = leg_min.min(mid.sin_bt.abs());
        if lc.actuated {
            // `accumulate_ata`: A's row with its φ column scaled by 1/L.
            add_square(&mut ata, &[row_a[0], row_a[1], row_a[2] * ctx.inv_len]);
            add_outer(&mut gram, &mid.j, lc.iw);
        }
    }
    let (parallel, par_ok) = parallel_measure(&ata, ctx.parallel_threshold);
    let wrench = platform_wrench(ctx, mo, scratch.rg, w);
    let (y, solve_ok) = solve_spd3(&gram, &wrench);
    ok = ok & par_ok & solve_ok;
    let (mut net, mut abs, mut pos) = (zero, zero, zero);
    let legs = ctx.legs.iter().zip(scratch.mid.iter_mut());
    let peaks = ext
        .peak_torque
        .iter_mut()
        .zip(ext.peak_guide_force.iter_mut());
    for (((lc, m), o), (peak_tau, peak_guide)) in legs.zip(scratch.out.iter_mut()).zip(peaks) {
        let (tau, guide) = leg_torque(lc, m, &y);
        let p = tau * m.theta_dot;
        if lc.actuated {
            net = net + p;
            abs = abs + p.abs();
            pos = pos + p.max(zero);
        }
        o.positive_power = p.pos_part().to_array();
        raise_lanes(peak_tau, tau.abs(), ok);
        raise_lanes(peak_guide, guide.abs(), ok);
        m.guide = guide;
    }
    lower_lanes(&mut ext.min_leg, leg_min, ok);
    // Eq. (14)'s linear actuators, after the rotary ones as in `energy::actuator_powers`: a
    // fixed guide does no work (f·0).
    for (lc, m) in ctx.legs.iter().zip(&scratch.mid) {
        if lc.guide_actuated {
            let p = m.guide * 0.0;
            net = net + p;
            abs = abs + p.abs();
            pos = pos + p.max(zero);
        }
    }
    out.power = [net, abs, pos, net.max(zero)].map(L::to_array);
    out.parallel_measure = parallel.to_array();
    ok
}

/// The torque of one leg from the solve's `y` (zero if unactuated) and the force its guide
/// holds (zero without a guide), as `dynamics::solve_torques_with`.
#[inline(always)]
fn leg_torque<L: Pack>(lc: &LegConst<L>, m: &LegMid<L>, y: &[L; 3]) -> (L, L)
where
    f64: Scalar<L>,
{
    let zero = L::splat(0.0);
    let tau = if lc.actuated {
        lc.iw * ((m.j[0] * y[0] + m.j[1] * y[1]) + m.j[2] * y[2])
    } else {
        zero
    };
    let guide = match lc.guide {
        // Virtual displacement of δ with the platform held.
        Some((ux, uy)) => {
            let dtheta = -(m.e_beta[0] * ux + m.e_beta[1] * uy) / (lc.l1 * m.sin_bt);
            let dbeta = (m.e_theta[0] * ux + m.e_theta[1] * uy) / (lc.l2 * m.sin_bt);
            ((m.force[0] * ux + m.force[1] * uy) + (m.gen_theta - tau) * dtheta)
                + m.gen_beta * dbeta
        }
        None => zero,
    };
    (tau, guide)
}

/// Kinematics (eq. 1–12) and inertia forces of one leg over a pack: adds the leg's share of
/// eq. (13)'s generalised force to `w` and returns what the torque pass needs, the row of `A`
/// and whether every lane is reachable and away from the leg singularity.
#[inline(always)]
fn leg_first_pass<L: Pack>(
    ctx: &Context<L>,
    lc: &LegConst<L>,
    mo: &MotionPack<L>,
    (rx, ry): (L, L),
    w: &mut [L; 3],
    mid: &mut LegMid<L>,
) -> ([L; 3], L::Mask)
where
    f64: Scalar<L>,
{
    let zero = L::splat(0.0);
    // Position (eq. 1–10), as `kinematics::leg_position`.
    let dx = (mo.px + rx) - lc.base.0;
    let dy = (mo.py + ry) - lc.base.1;
    let d2 = dx * dx + dy * dy;
    let q = d2 + lc.l1l1 - lc.l2l2;
    let disc = lc.four_l1l1 * d2 - q * q;
    let reachable = d2.gt(zero) & disc.ge(zero);
    let inv = 1.0 / (lc.two_l1 * d2);
    let h = lc.sign * disc.sqrt();
    let etx = (q * dx - h * dy) * inv;
    let ety = (q * dy + h * dx) * inv;
    let ebx = (dx - etx * lc.l1) * lc.inv_l2;
    let eby = (dy - ety * lc.l1) * lc.inv_l2;
    let sin_bt = -h * lc.inv_2l1l2;
    let cos_bt = (d2 - lc.l1l1 - lc.l2l2) * lc.inv_2l1l2;
    // Velocity (eq. 11–12), as `kinematics::leg_velocity`.
    let regular = sin_bt.abs().ge(ctx.leg_threshold);
    let row_a = [ebx, eby, rx * eby - ry * ebx];
    let row_t = [etx, ety, rx * ety - ry * etx];
    let inv_s = 1.0 / (sin_bt * lc.l1 * lc.l2);
    let (inv_sl1, inv_sl2) = (inv_s * lc.l2, inv_s * lc.l1);
    let j = [row_a[0] * inv_sl1, row_a[1] * inv_sl1, row_a[2] * inv_sl1];
    let neg = -inv_sl2;
    let jb = [row_t[0] * neg, row_t[1] * neg, row_t[2] * neg];
    let td = (j[0] * mo.vx + j[1] * mo.vy) + j[2] * mo.vz;
    let bd = (jb[0] * mo.vx + jb[1] * mo.vy) + jb[2] * mo.vz;
    // Acceleration, as `kinematics::leg_acceleration`.
    let ww = mo.vz * mo.vz;
    let abx = (mo.ax + (-ry) * mo.az) - rx * ww;
    let aby = (mo.ay + rx * mo.az) - ry * ww;
    let td2 = td * td;
    let bd2 = bd * bd;
    let tdd = (((ebx * abx + eby * aby) + lc.l1 * td2 * cos_bt) + lc.l2 * bd2) * inv_sl1;
    let bdd = -(((etx * abx + ety * aby) + lc.l1 * td2) + lc.l2 * bd2 * cos_bt) * inv_sl2;
    // Newton–Euler forces, as `dynamics::leg_forces`.
    let (etpx, etpy) = (-ety, etx);
    let (ebpx, ebpy) = (-eby, ebx);
    let (g, l1) = (ctx.gravity, lc.l1);
    let aex = etpx * (l1 * tdd) - etx * (l1 * td2);
    let aey = etpy * (l1 * tdd) - ety * (l1 * td2);
    let ag1x = etpx * (lc.c1 * tdd) - etx * (lc.c1 * td2);
    let ag1y = etpy * (lc.c1 * tdd) - ety * (lc.c1 * td2);
    let ag2x = (aex + ebpx * (lc.c2 * bdd)) - ebx * (lc.c2 * bd2);
    let ag2y = (aey + ebpy * (lc.c2 * bdd)) - eby * (lc.c2 * bd2);
    let f1 = [(ag1x - g.0) * lc.m1, (ag1y - g.1) * lc.m1];
    let f2 = [(ag2x - g.0) * lc.m2, (ag2y - g.1) * lc.m2];
    let gen_theta =
        (lc.c1 * (etpx * f1[0] + etpy * f1[1]) + lc.i1 * tdd) + l1 * (etpx * f2[0] + etpy * f2[1]);
    let gen_beta = lc.c2 * (ebpx * f2[0] + ebpy * f2[1]) + lc.i2 * bdd;
    for k in 0..3 {
        w[k] = w[k] + (j[k] * gen_theta + jb[k] * gen_beta);
    }
    mid.j = j;
    mid.theta_dot = td;
    mid.sin_bt = sin_bt;
    if lc.guide.is_some() {
        // Only the guide force needs the link directions and forces.
        mid.e_theta = [etx, ety];
        mid.e_beta = [ebx, eby];
        mid.force = [f1[0] + f2[0], f1[1] + f2[1]];
        mid.gen_theta = gen_theta;
        mid.gen_beta = gen_beta;
    }
    (row_a, reachable & regular)
}

/// The platform's share of eq. (13)'s generalised force added to the legs' `w`, as
/// `dynamics::platform_forces`.
#[inline(always)]
fn platform_wrench<L: Pack>(
    ctx: &Context<L>,
    mo: &MotionPack<L>,
    (rgx, rgy): (L, L),
    w: [L; 3],
) -> [L; 3]
where
    f64: Scalar<L>,
{
    let ww = mo.vz * mo.vz;
    let agx = (mo.ax + (-rgy) * mo.az) - rgx * ww;
    let agy = (mo.ay + rgx * mo.az) - rgy * ww;
    let fpx = (agx - ctx.gravity.0) * ctx.pm;
    let fpy = (agy - ctx.gravity.1) * ctx.pm;
    let mz = (rgx * fpy - rgy * fpx) + ctx.pi * mo.az;
    [w[0] + fpx, w[1] + fpy, w[2] + mz]
}

/// The parallel-singularity measure `det(ÃᵀÃ) / (tr/3)³` and its threshold test, as
/// `kinematics::finish_measures` (nalgebra's 3×3 determinant expansion).
#[inline(always)]
fn parallel_measure<L: Pack>(a: &[L; 6], threshold: L) -> (L, L::Mask) {
    let zero = L::splat(0.0);
    let [m11, m12, m13, m22, m23, m33] = *a;
    let (m21, m31, m32) = (m12, m13, m23);
    let tr = (((zero + m11) + m22) + m33) / 3.0;
    let minor_a = m22 * m33 - m32 * m23;
    let minor_b = m21 * m33 - m31 * m23;
    let minor_c = m21 * m32 - m31 * m22;
    let det = m11 * minor_a - m12 * minor_b + m13 * minor_c;
    let measure = L::select(tr.gt(zero), (det / (tr * tr * tr)).max(zero), zero);
    (measure, measure.ge(threshold))
}

/// `G y = w` by the adjugate, as `dynamics::solve_spd3`; the mask is its definiteness test.
#[inline(always)]
fn solve_spd3<L: Pack>(g: &[L; 6], w: &[L; 3]) -> ([L; 3], L::Mask)
where
    f64: Scalar<L>,
{
    let [a, b, c, d, e, f] = *g;
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let det = a * c00 + b * c01 + c * c02;
    let scale = (a * d * f).abs();
    let ok = det.gt(1e-13 * scale) & det.is_finite();
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let inv = 1.0 / det;
    let y = [
        (c00 * w[0] + c01 * w[1] + c02 * w[2]) * inv,
        (c01 * w[0] + c11 * w[1] + c12 * w[2]) * inv,
        (c02 * w[0] + c12 * w[1] + c22 * w[2]) * inv,
    ];
    (y, ok)
}
