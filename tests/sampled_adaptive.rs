//! Sampled-data analysis of adaptive backstepping (`unknown(..)`): the generated
//! `Linearization`, whose internal state is the estimate θ̂ (Q = P, in `unknown(..)` order),
//! against central differences of the generated `control`, `step` and `adaptation` and of the
//! model at random points; the predicted spectral radius against a finite-difference
//! linearisation of the simulated one-sample map (plant, `u`, and θ̂'s update together); the
//! predicted largest stable period against bisection in simulation.
//!
//! Plants: the motor-driven link of tests/adaptive_closed_loop.rs with friction and load
//! unknown, the same link with only the load unknown, and KKK 1995 §4.2's example.

mod common;
#[path = "adaptive_common/link.rs"]
mod link;
mod sampled_common;

use common::SplitMix64;
use link::{GAINS, GAMMA, LINK, MotorLinkBackstepping};
use sampled_common::{
    central_differences, check_against_finite_differences, check_period, relative_difference,
    to_matrix,
};
use smc_runtime::{Linearization, backstepping};
use smc_sim::sampled;

/// The link with its friction known and only the gravity load estimated.
#[backstepping(
    state(q, w, i_a),
    input(v),
    unknown(mgl),
    der(q) = w,
    der(w) = (kt * i_a - b * w - mgl * q.sin()) / jl,
    der(i_a) = (v - ra * i_a) / la,
)]
#[derive(Clone, Copy, Debug)]
pub struct Load {
    pub jl: f64,
    pub kt: f64,
    pub la: f64,
    pub ra: f64,
    pub b: f64,
    pub mgl: f64,
}

const LOAD: Load = Load {
    jl: LINK.jl,
    kt: LINK.kt,
    la: LINK.la,
    ra: LINK.ra,
    b: LINK.b,
    mgl: LINK.mgl,
};

// KKK 1995 §4.2's example.
#[backstepping(
    state(x1, x2),
    input(u),
    unknown(theta),
    der(x1) = x2 + theta * x1 * x1,
    der(x2) = u,
)]
#[derive(Clone, Copy, Debug)]
pub struct Kkk {
    pub theta: f64,
}

/// Every block of `linearize` (∂u/∂x, ∂u/∂θ̂, ∂ψ/∂x, ∂ψ/∂θ̂, A, B) and of `internal_rates`
/// against central differences of `control`, `step` (θ̂ after one sample), `adaptation` and
/// the model, at `x` with the controller's θ̂; the worst relative difference.
macro_rules! against_differences {
    ($c:expr, $x:expr, $yd:expr, $dt:expr, $n:literal, $p:literal) => {{
        let (c, x, yd, dt) = (&$c, &$x, &$yd, $dt);
        let lin = c.linearize(x, yd, dt);
        // The same law in two programs: equal up to the rounding of how each shares its
        // sums and products.
        let u = c.control(x, yd);
        assert!(
            (lin.u[0] - u).abs() <= 1e-13 * (1.0 + u.abs()),
            "{} vs {u}",
            lin.u[0]
        );
        let at = |s: &[f64]| -> (_, [f64; $n], [f64; $p]) {
            let mut k = *c;
            k.theta_hat = core::array::from_fn(|j| s[$n + j]);
            (k, core::array::from_fn(|i| s[i]), k.theta_hat)
        };
        let s: Vec<f64> = x.iter().chain(c.theta_hat.iter()).copied().collect();
        let du = central_differences(
            |s| {
                let (k, x, _) = at(s);
                vec![k.control(&x, yd)]
            },
            &s,
        );
        let psi = central_differences(
            |s| {
                let (mut k, x, _) = at(s);
                k.step(&x, yd, dt);
                k.theta_hat.to_vec()
            },
            &s,
        );
        let rate = central_differences(
            |s| {
                let (k, x, _) = at(s);
                k.adaptation(&x, yd).to_vec()
            },
            &s,
        );
        let a = central_differences(
            |s| {
                c.plant
                    .dynamics(&core::array::from_fn(|i| s[i]), lin.u[0])
                    .to_vec()
            },
            x,
        );
        let b = central_differences(|s| c.plant.dynamics(x, s[0]).to_vec(), &lin.u);
        let (rx, rq) = c.internal_rates(x, yd);
        let cols =
            |m: &nalgebra::DMatrix<f64>, from: usize, len: usize| m.columns(from, len).into_owned();
        [
            relative_difference(&to_matrix(&lin.du_dx), &cols(&du, 0, $n)),
            relative_difference(&to_matrix(&lin.du_dq), &cols(&du, $n, $p)),
            relative_difference(&to_matrix(&lin.dq_dx), &cols(&psi, 0, $n)),
            relative_difference(&to_matrix(&lin.dq_dq), &cols(&psi, $n, $p)),
            relative_difference(&to_matrix(&rx), &cols(&rate, 0, $n)),
            relative_difference(&to_matrix(&rq), &cols(&rate, $n, $p)),
            relative_difference(&to_matrix(&lin.a), &a),
            relative_difference(&to_matrix(&lin.b), &b),
        ]
    }};
}

/// `[1.2e-9, …]`.
fn sci(v: &[f64]) -> String {
    let e: Vec<String> = v.iter().map(|d| format!("{d:.1e}")).collect();
    format!("[{}]", e.join(", "))
}

fn worst(into: &mut [f64; 8], d: [f64; 8]) {
    for (w, v) in into.iter_mut().zip(d) {
        *w = w.max(v);
    }
}

#[test]
fn jacobians_match_central_differences_at_random_points() {
    let mut rng = SplitMix64::new(0x0ada_97ed);
    let (mut link, mut kkk) = ([0.0; 8], [0.0; 8]);
    for _ in 0..50 {
        let mut c = MotorLinkBackstepping::new(LINK, rng.array(5.0, 50.0), rng.array(0.1, 20.0));
        c.theta_hat = [rng.uniform(0.0, 0.05), rng.uniform(0.5, 4.0)];
        let x = [
            rng.uniform(-1.5, 1.5),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-5.0, 5.0),
        ];
        let yd = rng.array::<4>(-1.0, 1.0);
        worst(&mut link, against_differences!(c, x, yd, 1e-3, 3, 2));
        let mut c = KkkBackstepping::new(Kkk { theta: 2.0 }, rng.array(1.0, 10.0), [4.0]);
        c.theta_hat = [rng.uniform(-2.0, 3.0)];
        let (x, yd) = (rng.array::<2>(-1.0, 1.0), rng.array::<3>(-1.0, 1.0));
        worst(&mut kkk, against_differences!(c, x, yd, 1e-2, 2, 1));
    }
    println!(
        "worst relative difference of 50 points, [∂u/∂x, ∂u/∂θ̂, ∂ψ/∂x, ∂ψ/∂θ̂, ∂θ̂̇/∂x, ∂θ̂̇/∂θ̂, A, B]: \
         link {}, KKK {}",
        sci(&link),
        sci(&kkk)
    );
    assert!(
        link.iter().chain(&kkk).all(|d| *d < 1e-6),
        "{link:?} {kkk:?}"
    );
}

#[test]
fn inside_the_bounds_the_linearisation_is_the_unbounded_one() {
    let (x, yd) = ([0.3, -0.5, 1.2], [0.5, 0.2, -0.1, 0.0]);
    let mut free = MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    free.theta_hat = [0.01, 1.5];
    let mut boxed = free;
    boxed.set_bounds([0.0, 1.0], [0.03, 3.0]);
    assert_eq!(
        boxed.linearize(&x, &yd, 1e-3),
        free.linearize(&x, &yd, 1e-3)
    );
    assert_eq!(boxed.internal_state(&x, &yd), [0.01, 1.5]);
    // Setting the internal state keeps θ̂ in the box, as `step` does; NaN is ignored.
    boxed.set_internal_state(&[0.05, 0.5]);
    assert_eq!(boxed.theta_hat, [0.03, 1.0]);
    boxed.set_internal_state(&[f64::NAN, 2.0]);
    assert_eq!(boxed.theta_hat, [0.03, 1.0]);
    free.set_internal_state(&[0.05, 0.5]);
    assert_eq!(free.theta_hat, [0.05, 0.5]);
}

#[test]
fn reference_state_is_an_equilibrium_at_the_nominal_estimate() {
    let yd = [0.5, 0.0, 0.0, 0.0];
    let c = MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    let (xs, u) = Linearization::reference_state(&c, &yd);
    assert!(c.errors(&xs, &yd).iter().all(|z| z.abs() < 1e-15));
    assert!(LINK.dynamics(&xs, u[0]).iter().all(|v| v.abs() < 1e-12));
    assert!(c.adaptation(&xs, &yd).iter().all(|v| v.abs() < 1e-12));
    // The current holds the load: kt i = mgl sin q, v = ra i.
    let i = LINK.mgl * 0.5f64.sin() / LINK.kt;
    assert!((xs[2] - i).abs() < 1e-12 && (u[0] - LINK.ra * i).abs() < 1e-12);
    // With the friction estimate off, the state at rest is still an equilibrium (its
    // regressor −ω/J vanishes there); with the load estimate off it is not.
    let mut c = c;
    c.theta_hat = [0.0, LINK.mgl];
    let (xs, u) = c.reference_state(&yd);
    assert!(LINK.dynamics(&xs, u).iter().all(|v| v.abs() < 1e-12));
    c.theta_hat = [LINK.b, 0.5 * LINK.mgl];
    let (xs, u) = c.reference_state(&yd);
    assert!(c.errors(&xs, &yd).iter().all(|z| z.abs() < 1e-15));
    assert!(LINK.dynamics(&xs, u)[1].abs() > 1.0);
}

#[test]
fn spectral_radius_matches_finite_differences_of_the_simulated_map() {
    // At the state on a constant reference (an equilibrium: the map's Jacobian is the ZOH
    // loop matrix exactly), the update of θ̂ included.
    let yd = [0.5, 0.0, 0.0, 0.0];
    let c = MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    let (xs, _) = c.reference_state(&yd);
    for dt in [1e-4, 1e-3, 4e-3] {
        check_against_finite_differences(
            &format!("link (b, mgl unknown) at x*, dt = {dt}"),
            &LINK,
            &c,
            &xs,
            &yd,
            dt,
        );
    }
    let c = LoadBackstepping::new(LOAD, GAINS, [GAMMA[1]]);
    let (xs, _) = c.reference_state(&yd);
    check_against_finite_differences(
        "link (mgl unknown) at x*, dt = 3 ms",
        &LOAD,
        &c,
        &xs,
        &yd,
        3e-3,
    );
    let kkk = Kkk { theta: 2.0 };
    let c = KkkBackstepping::new(kkk, [2.0, 2.0], [4.0]);
    let yd = [0.8, 0.0, 0.0];
    let (xs, _) = c.reference_state(&yd);
    check_against_finite_differences("KKK at x*, dt = 0.1 s", &kkk, &c, &xs, &yd, 0.1);
    // Off the reference, moving, with θ̂ off the truth: the frozen-time linearisation differs
    // from the map's Jacobian by O(dt²).
    let mut c = MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    c.theta_hat = [0.0, 2.5];
    let (x, yd) = ([0.3, -0.5, 1.2], [0.5, 0.2, -0.1, 0.3]);
    check_against_finite_differences("link off x*, dt = 0.1 ms", &LINK, &c, &x, &yd, 1e-4);
}

#[test]
fn an_unexcited_estimate_is_a_neutral_mode() {
    // At rest the friction regressor −ω/J vanishes: δb̂ moves nothing and nothing moves it,
    // so the loop has the eigenvalue 1 at every dt (and 0 in continuous time).
    let yd = [0.5, 0.0, 0.0, 0.0];
    let c = MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    let (xs, _) = c.reference_state(&yd);
    for dt in [1e-4, 1e-3, 1e-2] {
        let m = sampled::loop_matrix(&c.linearize(&xs, &yd, dt), dt, sampled::Delay::None);
        let eig = sampled::eigenvalues(&m);
        let one = eig
            .iter()
            .map(|l| (l - 1.0).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(one < 1e-12, "dt {dt}: {eig:?}");
        // b̂'s row and column: nothing but its own 1 (to rounding: z₃ ~ 1e-16 at x*).
        for j in (0..5).filter(|&j| j != 3) {
            assert!(
                m[(3, j)].abs() < 1e-12 && m[(j, 3)].abs() < 1e-12,
                "dt {dt}\n{m}"
            );
        }
        assert_eq!(m[(3, 3)], 1.0);
    }
    let modes = sampled::error_system_modes(&c, &xs, &yd);
    assert!(modes[0].natural_frequency < 1e-9, "{modes:?}");
    // Named as such (states q, w, i, then b̂ = 3, m̂gl = 4), whatever sign the rounding gave
    // its λ ≈ 0: max_stable_period says 0 (not asymptotically stable), the variant without
    // it the period of the other modes (checked in simulation below).
    assert_eq!(sampled::neutral_states(&c, &xs, &yd), [3]);
    for delay in [sampled::Delay::None, sampled::Delay::OneSample] {
        assert_eq!(sampled::max_stable_period_with(&c, &xs, &yd, delay), 0.0);
        let t = sampled::max_stable_period_excluding_neutral(&c, &xs, &yd, delay);
        assert!(t.is_finite() && t > 0.0, "{delay:?}: {t}");
    }
    println!(
        "link (b, mgl unknown) at rest: slowest continuous mode {:?}; max_stable_period 0, \
         {:e} s without the neutral b̂",
        modes[0].eigenvalue,
        sampled::max_stable_period_excluding_neutral(&c, &xs, &yd, sampled::Delay::None)
    );
    // An excited estimate has none.
    let l = LoadBackstepping::new(LOAD, GAINS, [GAMMA[1]]);
    let (xl, _) = l.reference_state(&yd);
    assert!(sampled::neutral_states(&l, &xl, &yd).is_empty());
    // A sample period that is not one has no spectral radius.
    for dt in [-1e-3, f64::NAN, f64::INFINITY] {
        assert!(sampled::spectral_radius(&l, &xl, &yd, dt).is_nan(), "{dt}");
    }
    assert_eq!(sampled::spectral_radius(&l, &xl, &yd, 0.0), 1.0);
    assert_eq!(
        sampled::max_stable_period_excluding_neutral(&l, &xl, &yd, sampled::Delay::None),
        sampled::max_stable_period(&l, &xl, &yd)
    );
    // The load's estimate is excited (sin q ≠ 0): with the friction known the loop is
    // asymptotically stable.
    let l = LoadBackstepping::new(LOAD, GAINS, [GAMMA[1]]);
    let (xs, _) = l.reference_state(&yd);
    assert!(sampled::spectral_radius(&l, &xs, &yd, 1e-3) < 1.0);
    let slowest = sampled::error_system_modes(&l, &xs, &yd)[0];
    println!("link with the load unknown: slowest mode {slowest:?}");
    assert!(slowest.eigenvalue.re < 0.0);
}

/// The period without the neutral b̂ against the sampled loop: a small step of the link with
/// both b and mgl unknown ends at rest, where b̂ is neutral; the plant's states settle below
/// the predicted period and not above it (θ̂ carried by the controller, b̂ moving only during
/// the transient). The step is 1 mrad: with 10 mrad the transient moves b̂ enough that the
/// simulated period is 5 % below the prediction (3.40 against 3.58 ms) — the linearisation
/// at rest leaves b̂'s coupling out, which is what a neutral state is, so the prediction is a
/// small-signal one.
#[test]
fn period_without_the_neutral_estimate_matches_simulation() {
    let (from, to) = ([0.5, 0.0, 0.0, 0.0], [0.501, 0.0, 0.0, 0.0]);
    let make = || MotorLinkBackstepping::new(LINK, GAINS, GAMMA);
    let c = make();
    let (xs, _) = c.reference_state(&to);
    assert_eq!(sampled::neutral_states(&c, &xs, &to), [3]);
    let predicted =
        sampled::max_stable_period_excluding_neutral(&c, &xs, &to, sampled::Delay::None);
    let test = sampled_common::StepTest::new(&c, from, to, 3000);
    let simulated = sampled_common::simulated_max_period(
        |dt| test.settles(LINK, make(), dt),
        0.85 * predicted,
        1.15 * predicted,
        0.005,
    );
    println!(
        "link (b, mgl unknown), without the neutral b̂: predicted {:.4} ms, simulated {:.4} ms",
        1e3 * predicted,
        1e3 * simulated
    );
    assert!(
        (simulated / predicted - 1.0).abs() < 0.05,
        "{predicted:e} vs {simulated:e}"
    );
}

#[test]
fn load_prediction_matches_simulation() {
    check_period(
        "link (mgl unknown, γ = 20), adaptive",
        LOAD,
        || LoadBackstepping::new(LOAD, GAINS, [GAMMA[1]]),
        [0.5, 0.0, 0.0, 0.0],
        [0.51, 0.0, 0.0, 0.0],
        3000,
    );
}

#[test]
fn kkk_prediction_matches_simulation() {
    let kkk = Kkk { theta: 2.0 };
    check_period(
        "KKK (θ unknown, γ = 4), adaptive",
        kkk,
        || KkkBackstepping::new(kkk, [2.0, 2.0], [4.0]),
        [0.8, 0.0, 0.0],
        [0.81, 0.0, 0.0],
        3000,
    );
}
