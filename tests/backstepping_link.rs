//! `#[backstepping]` on a single rigid link driven by a brushed DC motor, n = 3: link angle
//! θ, speed ω, armature current i, armature voltage v as the input.
//!
//! ```text
//! θ̇ = ω
//! ω̇ = (k_t i − b ω − m g l sin θ) / j
//! i̇ = (v − r i − k_e ω) / l_ind
//! ```
//!
//! Parameters: the one-link robot with a brushed DC motor used by Dawson, Carroll &
//! Schneider, "Integrator backstepping control of a brush DC motor turning a robotic load",
//! IEEE Trans. Control Systems Technology 2(3), 1994, and the many papers that reuse it
//! (quoted from memory, not checked against the paper here): rotor inertia 1.625e-3 kg m²,
//! a link of 0.506 kg and 0.305 m with a 0.434 kg load of radius 0.023 m at its tip,
//! viscous friction 16.25e-3 N m s/rad, armature 5 Ω and 25 mH, k_t = k_e = 0.9. The
//! lumped inertia and gravity terms are
//! `j = J + m_link L0²/3 + M0 L0² + 2 M0 R0²/5 ≈ 0.0578 kg m²` and
//! `m g l = (m_link/2 + M0) g L0`, i.e. `m = 0.687 kg` at `l = 0.305 m`.

mod common;
mod roundtrip;

use common::{
    Jet, SplitMix64, StrictFeedbackJets, Worst, alpha_dot_by_differences, assert_close,
    canonical_law, certificate_residual, control_scale,
};
use smc_runtime::backstepping;
use smc_runtime::filter::ReferenceGenerator;
use smc_sim::reference::Filtered;
use smc_sim::{MetricOptions, Metrics, Simulation, Sinusoid, metrics};

#[backstepping(
    state(theta, omega, i),
    input(v),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega - m * g * l * theta.sin()) / j,
    der(i) = (v - r * i - ke * omega) / l_ind,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorLink {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub ke: f64,
    pub r: f64,
    pub l_ind: f64,
    pub m: f64,
    pub g: f64,
    pub l: f64,
}

#[backstepping(
    state(theta, omega, i),
    input(v),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega - m * g * l * theta.sin()) / j,
    der(i) = (v - r * i - ke * omega) / l_ind,
    float = f32,
)]
#[derive(Clone, Copy, Debug)]
pub struct MotorLink32 {
    pub j: f32,
    pub b: f32,
    pub kt: f32,
    pub ke: f32,
    pub r: f32,
    pub l_ind: f32,
    pub m: f32,
    pub g: f32,
    pub l: f32,
}

impl_generated!(MotorLinkBackstepping, 3, 4);

const M_LINK: f64 = 0.506;
const L0: f64 = 0.305;
const M0: f64 = 0.434;
const R0: f64 = 0.023;

const DAWSON: MotorLink = MotorLink {
    j: 1.625e-3 + M_LINK * L0 * L0 / 3.0 + M0 * L0 * L0 + 2.0 * M0 * R0 * R0 / 5.0,
    b: 16.25e-3,
    kt: 0.9,
    ke: 0.9,
    r: 5.0,
    l_ind: 25e-3,
    m: M_LINK / 2.0 + M0,
    g: 9.81,
    l: L0,
};

/// Gains: the mechanical errors at ≈ 10 rad/s, the current loop at 5× that.
const GAINS: [f64; 3] = [10.0, 10.0, 50.0];

impl StrictFeedbackJets for MotorLink {
    fn n(&self) -> usize {
        3
    }
    fn f(&self, i: usize, x: &[Jet]) -> Jet {
        match i {
            0 => Jet::constant(0.0),
            1 => -(self.b * x[1] + (self.m * self.g * self.l) * x[0].sin()).scale(1.0 / self.j),
            _ => -(self.r * x[2] + self.ke * x[1]).scale(1.0 / self.l_ind),
        }
    }
    fn g(&self, i: usize, _x: &[Jet]) -> Jet {
        Jet::constant(match i {
            0 => 1.0,
            1 => self.kt / self.j,
            _ => 1.0 / self.l_ind,
        })
    }
}

/// The canonical law by hand, with every time derivative written out along the plant
/// (f_1 = 0, g_1 = 1; f_2 = −(bω + N sin θ)/j, g_2 = k_t/j; f_3 = −(r i + k_e ω)/l_ind,
/// g_3 = 1/l_ind; N = m g l). Returns (z, α, v).
fn hand_law(p: &MotorLink, k: [f64; 3], x: [f64; 3], yd: [f64; 4]) -> ([f64; 3], [f64; 2], f64) {
    let [th, om, cur] = x;
    let big_n = p.m * p.g * p.l;
    let z1 = th - yd[0];
    let a1 = yd[1] - k[0] * z1;
    let z2 = om - a1;
    let a1_dot = yd[2] - k[0] * (om - yd[1]);
    let f2 = -(p.b * om + big_n * th.sin()) / p.j;
    let g2 = p.kt / p.j;
    let a2 = (-k[1] * z2 - z1 - f2 + a1_dot) / g2;
    let z3 = cur - a2;
    // α̇2 = d/dt of α2 along θ̇ = ω, ω̇ = f2 + g2 i, ẏd_k = yd_{k+1}.
    let om_dot = f2 + g2 * cur;
    let z1_dot = om - yd[1];
    let a1_ddot = yd[3] - k[0] * (om_dot - yd[2]);
    let z2_dot = om_dot - a1_dot;
    let f2_dot = -(p.b * om_dot + big_n * th.cos() * om) / p.j;
    let a2_dot = (-k[1] * z2_dot - z1_dot - f2_dot + a1_ddot) / g2;
    let f3 = -(p.r * cur + p.ke * om) / p.l_ind;
    let g3 = 1.0 / p.l_ind;
    let v = (-k[2] * z3 - g2 * z2 - f3 + a2_dot) / g3;
    ([z1, z2, z3], [a1, a2], v)
}

fn random_case(rng: &mut SplitMix64) -> (MotorLinkBackstepping, [f64; 3], [f64; 4]) {
    let mut s = || rng.uniform(0.5, 2.0);
    let plant = MotorLink {
        j: DAWSON.j * s(),
        b: DAWSON.b * s(),
        kt: DAWSON.kt * s(),
        ke: DAWSON.ke * s(),
        r: DAWSON.r * s(),
        l_ind: DAWSON.l_ind * s(),
        m: DAWSON.m * s(),
        g: DAWSON.g,
        l: DAWSON.l * s(),
    };
    let gains = rng.array(0.5, 60.0);
    let x = [
        rng.uniform(-3.2, 3.2),
        rng.uniform(-5.0, 5.0),
        rng.uniform(-3.0, 3.0),
    ];
    let yd = [
        rng.uniform(-3.2, 3.2),
        rng.uniform(-5.0, 5.0),
        rng.uniform(-10.0, 10.0),
        rng.uniform(-30.0, 30.0),
    ];
    (MotorLinkBackstepping::new(plant, gains), x, yd)
}

#[test]
fn control_equals_the_hand_derived_law_and_the_independent_recursion() {
    let mut rng = SplitMix64::new(0x11AC);
    let (mut hand, mut jets) = (Worst::default(), Worst::default());
    for s in 0..2000 {
        let (c, x, yd) = random_case(&mut rng);
        let (z, alpha, v) = hand_law(&c.plant, c.gains, x, yd);
        let law = canonical_law(&c.plant, &x, &yd, &c.gains);
        let scale = control_scale(&c, &law, &x, &yd);
        let u = c.control(&x, &yd);
        hand.see((u - v).abs() / scale, s);
        jets.see((u - law.u).abs() / scale, s);
        assert_close("hand vs recursion", v, law.u, scale, 1e-12);
        let ze = c.errors(&x, &yd);
        let ae = c.virtual_controls(&x, &yd);
        for i in 0..3 {
            let sc = x[i].abs()
                + if i == 0 {
                    yd[0].abs()
                } else {
                    alpha[i - 1].abs()
                };
            assert_close("z", ze[i], z[i], sc, 1e-13);
        }
        for i in 0..2 {
            assert_close(
                "α",
                ae[i],
                alpha[i],
                alpha[i].abs() + z[i].abs() + 1.0,
                1e-12,
            );
        }
    }
    println!(
        "max relative |v − hand| = {:e}, |v − recursion| = {:e}",
        hand.rel, jets.rel
    );
    assert!(hand.rel < 2e-14 && jets.rel < 2e-14, "{hand:?} {jets:?}");
}

#[test]
fn certificate_holds_at_random_points() {
    let mut rng = SplitMix64::new(0xCE2);
    let mut worst = Worst::default();
    for s in 0..2000 {
        let (c, x, yd) = random_case(&mut rng);
        let law = canonical_law(&c.plant, &x, &yd, &c.gains);
        worst.see(certificate_residual(&c, &law, &x, &yd), s);
    }
    println!("max |V̇ + Σ k z²| / scale = {:e}", worst.rel);
    assert!(worst.rel < 2e-14, "{worst:?}");
}

#[test]
fn lyapunov_decreases_away_from_zero_error() {
    let mut rng = SplitMix64::new(0xD1);
    for _ in 0..2000 {
        let (c, x, yd) = random_case(&mut rng);
        let z = c.errors(&x, &yd);
        let u = c.control(&x, &yd);
        let vdot = c.lyapunov_dot(&x, &yd, u);
        let k = c.gains;
        let target = -(k[0] * z[0] * z[0] + k[1] * z[1] * z[1] + k[2] * z[2] * z[2]);
        if target > -1e-6 {
            continue;
        }
        assert!(
            vdot < 0.0,
            "V̇ = {vdot} (−Σkz² = {target}) at x = {x:?}, yd = {yd:?}"
        );
        let du = rng.uniform(-10.0, 10.0);
        let slope = z[2] * c.input_gains(&x)[2];
        let moved = c.lyapunov_dot(&x, &yd, u + du) - vdot;
        assert_close(
            "∂V̇/∂v",
            moved,
            slope * du,
            vdot.abs() + (slope * du).abs(),
            1e-11,
        );
    }
}

#[test]
fn errors_virtual_controls_and_their_derivatives_follow_the_definitions() {
    let mut rng = SplitMix64::new(0xE3);
    let mut worst = Worst::default();
    for s in 0..1000 {
        let (c, x, yd) = random_case(&mut rng);
        let z = c.errors(&x, &yd);
        let alpha = c.virtual_controls(&x, &yd);
        assert_eq!(z[0], x[0] - yd[0]);
        for i in 0..2 {
            let sc = x[i + 1].abs() + alpha[i].abs();
            assert_close(
                "z_{i+1} = x_{i+1} − α_i",
                z[i + 1],
                x[i + 1] - alpha[i],
                sc,
                // Two programs (errors, virtual controls), each sharing its own sums and
                // products: equal up to a few roundings.
                1e-14,
            );
        }
        let v = c.lyapunov(&x, &yd);
        assert_close("V", v, 0.5 * z.iter().map(|v| v * v).sum::<f64>(), v, 1e-15);
        let law = canonical_law(&c.plant, &x, &yd, &c.gains);
        let fd = alpha_dot_by_differences(&c, &x, &yd);
        for i in 0..2 {
            let sc = law.alpha_dot[i].abs() + alpha[i].abs() + 1.0;
            worst.see((fd[i] - law.alpha_dot[i]).abs() / sc, s);
            assert_close(
                "α̇ (differences vs recursion)",
                fd[i],
                law.alpha_dot[i],
                sc,
                1e-6,
            );
        }
        let p = c.plant;
        assert_eq!(c.input_gains(&x), [1.0, p.kt / p.j, 1.0 / p.l_ind]);
    }
    println!(
        "max relative |α̇ by differences − α̇ of the recursion| = {:e}",
        worst.rel
    );
}

/// [`DAWSON`] rounded to f32.
fn dawson32() -> MotorLink32 {
    let p = DAWSON;
    MotorLink32 {
        j: p.j as f32,
        b: p.b as f32,
        kt: p.kt as f32,
        ke: p.ke as f32,
        r: p.r as f32,
        l_ind: p.l_ind as f32,
        m: p.m as f32,
        g: p.g as f32,
        l: p.l as f32,
    }
}

#[test]
fn f32_variant_agrees_with_f64_to_f32_precision() {
    let p32 = dawson32();
    // The f64 reference uses the f32-rounded parameters and inputs: only arithmetic differs.
    let p64 = MotorLink {
        j: p32.j.into(),
        b: p32.b.into(),
        kt: p32.kt.into(),
        ke: p32.ke.into(),
        r: p32.r.into(),
        l_ind: p32.l_ind.into(),
        m: p32.m.into(),
        g: p32.g.into(),
        l: p32.l.into(),
    };
    let c32 = MotorLink32Backstepping::new(p32, GAINS.map(|v| v as f32));
    let c64 = MotorLinkBackstepping::new(p64, GAINS);
    let mut rng = SplitMix64::new(0xF3);
    let mut worst = Worst::default();
    for s in 0..2000 {
        let (_, x, yd) = random_case(&mut rng);
        let (x32, yd32) = (x.map(|v| v as f32), yd.map(|v| v as f32));
        let (x, yd) = (x32.map(f64::from), yd32.map(f64::from));
        let law = canonical_law(&c64.plant, &x, &yd, &c64.gains);
        let scale = control_scale(&c64, &law, &x, &yd);
        let rel = (f64::from(c32.control(&x32, &yd32)) - c64.control(&x, &yd)).abs() / scale;
        worst.see(rel, s);
    }
    println!(
        "max relative |v_f32 − v_f64| = {:e} (f32 ε = {:e})",
        worst.rel,
        f32::EPSILON
    );
    // A few dozen roundings plus sinf/cosf (within an ulp); measured ≈ 1–3 ε.
    assert!(worst.rel < 8.0 * f64::from(f32::EPSILON), "{worst:?}");
}

fn link_sim(
    reference: impl smc_sim::Reference<f64, 4> + Send + 'static,
    x0: [f64; 3],
) -> smc_sim::Trajectory {
    Simulation::new(DAWSON, MotorLinkBackstepping::new(DAWSON, GAINS))
        .sample_period(1e-4)
        .duration(3.0)
        .initial_state(x0)
        .reference(reference)
        .record_lyapunov()
        .run()
}

#[test]
fn closed_loop_swings_the_link_to_a_smooth_quarter_turn() {
    // θ from rest at 0 to π/4 through a fourth-order prefilter at 8 rad/s, sampled at 10 kHz
    // (the armature's time constant is l_ind/r = 5 ms).
    let target = core::f64::consts::FRAC_PI_4;
    let reference = Filtered::new(
        ReferenceGenerator::<f64, 4>::new(8.0).with_initial(0.0),
        move |_t| target,
    );
    let traj = link_sim(reference, [0.0, 0.0, 0.0]);
    assert!(traj.diverged_at.is_none());
    let m = Metrics::of(&traj, &MetricOptions::default());
    let err_max = metrics::max_abs(&traj.tracking_error());
    let v_max = metrics::max_abs(&traj.u_commanded[0]);
    let i_max = metrics::max_abs(&traj.x[2]);
    println!(
        "quarter turn: rise {:?} s, settling {:?} s, overshoot {:.4} %, steady-state error {:e} rad, \
         max |θ − θd| {err_max:e} rad, max |v| {v_max:.3} V, max |i| {i_max:.3} A",
        m.rise_time, m.settling_time, m.overshoot_percent, m.steady_state_error
    );
    assert!(m.overshoot_percent < 0.1);
    assert!(m.steady_state_error < 1e-6);
    assert!(err_max < 1e-3, "{err_max}");
    // Holding π/4 against gravity takes i = m g l sin θ / k_t ≈ 1.62 A, v = r i ≈ 8.1 V.
    let i_end = traj.x[2][traj.len() - 1];
    let hold = DAWSON.m * DAWSON.g * DAWSON.l * target.sin() / DAWSON.kt;
    assert!(
        (i_end - hold).abs() < 1e-4,
        "i(end) = {i_end}, holding current {hold}"
    );
}

#[test]
fn closed_loop_tracks_a_sinusoid_from_a_displaced_start() {
    // θd = 0.5 sin(2t) with exact derivatives, from θ = −0.3 rad with the link at rest.
    // In continuous time V(t) ≤ V(0) e^{−2 min(k) t}. The zero-order hold applies each
    // voltage Ts/2 late on average, which leaves a small periodic tracking error (a floor
    // under V) proportional to Ts: V follows the certified bound down to that floor, and
    // halving Ts halves the residual error.
    let run = |ts: f64| {
        Simulation::new(DAWSON, MotorLinkBackstepping::new(DAWSON, GAINS))
            .sample_period(ts)
            .duration(3.0)
            .initial_state([-0.3, 0.0, 0.0])
            .reference(Sinusoid::new(0.5, 2.0))
            .record_lyapunov()
            .run()
    };
    let traj = run(1e-4);
    assert!(traj.diverged_at.is_none());
    let v = traj.lyapunov.as_ref().unwrap();
    let mut worst_ratio: f64 = 0.0;
    for k in 0..traj.len() {
        let bound = v[0] * (-2.0 * 10.0 * traj.t[k]).exp();
        if bound > 1e-6 * v[0] {
            worst_ratio = worst_ratio.max(v[k] / bound);
        }
    }
    let tail = |traj: &smc_sim::Trajectory| {
        let k0 = traj.index_at(traj.t[traj.len() - 1] - 1.0);
        metrics::max_abs(&traj.tracking_error()[k0..])
    };
    let floor = metrics::max_abs(&v[traj.index_at(2.0)..]);
    let fine = run(5e-5);
    let (e1, e2) = (tail(&traj), tail(&fine));
    println!(
        "sinusoid: V(0) = {:.4}, max V/(V(0) e^(-2 k_min t)) = {worst_ratio:.6} while above 1e-6 V(0), \
         V floor {floor:e}, max |θ − θd| over the last second {e1:e} rad at Ts = 100 µs, {e2:e} rad at \
         50 µs (ratio {:.3}), max |v| {:.3} V",
        v[0],
        e1 / e2,
        metrics::max_abs(&traj.u_commanded[0])
    );
    assert!(worst_ratio <= 1.0 + 1e-3, "{worst_ratio}");
    assert!(floor < 1e-7 * v[0], "V floor {floor}");
    assert!(e1 < 1e-4, "{e1}");
    assert!(
        (1.8..2.2).contains(&(e1 / e2)),
        "residual error does not scale with Ts: {e1} vs {e2}"
    );
}

#[test]
fn dynamics_are_the_model_as_written() {
    let p = DAWSON;
    let x = [0.4, -1.2, 0.7];
    let d = p.dynamics(&x, 6.0);
    let expect = [
        -1.2,
        (p.kt * 0.7 - p.b * -1.2 - p.m * p.g * p.l * 0.4f64.sin()) / p.j,
        (6.0 - p.r * 0.7 - p.ke * -1.2) / p.l_ind,
    ];
    for i in 0..3 {
        assert_close("ẋ", d[i], expect[i], expect[i].abs(), 1e-15);
    }
}

/// The DERIVATION says what the generated functions compute (issue 14), in f64 and f32.
#[test]
fn derivation_reads_back_to_the_generated_functions() {
    roundtrip::backstepping_reads_back!(
        MotorLinkBackstepping,
        MotorLinkBackstepping::new(DAWSON, GAINS),
        v,
        [j, b, kt, ke, r, l_ind, m, g, l]
    );
    let p32 = dawson32();
    roundtrip::backstepping_reads_back!(
        MotorLink32Backstepping,
        MotorLink32Backstepping::new(p32, GAINS.map(|v| v as f32)),
        v,
        [j, b, kt, ke, r, l_ind, m, g, l]
    );
}
