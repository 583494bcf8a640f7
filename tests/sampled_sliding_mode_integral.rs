//! Sampled-data analysis of integral sliding mode (Utkin & Shi 1996) in the linear region of
//! its reaching law (issue 9). The internal state is the offset `q = λ∫s₀ dt − s₀(x(0))`
//! (`σ = s₀(x) + q`, one per output), advanced by `step` as `q⁺ = q + λ dt s₀(x)`.
//!
//! Checked against independent computations: `∂u/∂x`, `∂u/∂q`, the update's `∂q⁺/∂(x, q)`
//! and the model's A, B against central differences of the generated `step`,
//! `internal_state` and `dynamics` at random points; the continuous-time rates against
//! differences of `(q⁺ − q)/dt`; the loop matrix and spectral radius against finite
//! differences of the simulated one-sample map; the predicted largest stable period against
//! bisection in simulation (`smc-sim`, ZOH, RK4 inside the sample) for the DC motor of the
//! issue (one input) and the two-link arm (two inputs).

mod common;
mod sampled_common;

use common::SplitMix64;
use sampled_common::{
    central_differences, check_against_finite_differences, check_period, relative_difference,
    to_matrix,
};
use smc_runtime::reaching::{Saturation, Sign, SuperTwisting, Tanh};
use smc_runtime::{Controller, Linearization, sliding_mode};
use smc_sim::sampled;

#[sliding_mode(
    reaching = input_units,
    surface = integral,
    state(th, om, cur),
    input(v),
    der(th) = om,
    der(om) = (kt * cur - b * om) / j,
    der(cur) = (-r * cur - ke * om + v) / l,
)]
#[derive(Clone, Copy, Debug)]
pub struct Motor {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub ke: f64,
    pub r: f64,
    pub l: f64,
}

/// A nonlinear chain whose input gain depends on the state (so `∂b/∂x` counts when the
/// reaching term is normalized), in both scalings.
#[sliding_mode(
    reaching = normalized,
    surface = integral,
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + a * x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3 * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain {
    pub a: f64,
}

#[sliding_mode(
    reaching = input_units,
    surface = integral,
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + a * x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3 * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct ChainIu {
    pub a: f64,
}

#[sliding_mode(
    state(q1, q2, w1, w2),
    input(t1, t2),
    reaching = normalized,
    surface = integral,
    output(q1, q2),
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = (p3 * (t1 + p2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - g1 * q1.cos() - g2 * (q1 + q2).cos())
        - (p3 + p2 * q2.cos()) * (t2 - p2 * q2.sin() * w1 * w1 - g2 * (q1 + q2).cos()))
        / (p1 * p3 - p3 * p3 - p2 * p2 * q2.cos() * q2.cos()),
    der(w2) = ((p1 + 2.0 * p2 * q2.cos()) * (t2 - p2 * q2.sin() * w1 * w1 - g2 * (q1 + q2).cos())
        - (p3 + p2 * q2.cos()) * (t1 + p2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - g1 * q1.cos() - g2 * (q1 + q2).cos()))
        / (p1 * p3 - p3 * p3 - p2 * p2 * q2.cos() * q2.cos()),
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub g1: f64,
    pub g2: f64,
}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    reaching = normalized,
    surface = integral,
    output(x1, x2),
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupled {}

/// The chain in f32, as firmware would run it.
#[sliding_mode(
    reaching = normalized,
    surface = integral,
    float = f32,
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + a * x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3 * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain32 {
    pub a: f32,
}

const MOTOR: Motor = Motor {
    j: 1e-5,
    b: 1e-5,
    kt: 0.05,
    ke: 0.05,
    r: 1.0,
    l: 1e-3,
};
/// Surface poles −40, −200 (the issue's): s₀ = ë + 240 ė + 8000 e.
const C_MOTOR: [f64; 2] = [8000.0, 240.0];
/// Two 1 kg, 1 m links with their centres at mid-length (tests/sliding_mode_arm.rs).
const ARM: Arm = Arm {
    p1: 1.0 / 12.0 + 1.0 / 12.0 + 0.25 + 1.25,
    p2: 0.5,
    p3: 1.0 / 12.0 + 0.25,
    g1: 1.5 * 9.81,
    g2: 0.5 * 9.81,
};

/// Every block of `linearize` at `(x, q)` against central differences of the generated
/// functions, each evaluation on a fresh copy with `q` set: `u` against `step`, `∂u/∂x`
/// and `∂u/∂q` against differences of `step`, `∂q⁺/∂x` and `∂q⁺/∂q` against differences of
/// `internal_state` after `step`, the continuous-time rates against differences of
/// `(q⁺ − q)/dt`, A and B against differences of the model. The worst relative difference.
#[allow(clippy::too_many_arguments)]
fn against_differences<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    c: &C,
    dynamics: impl Fn(&[f64; N], [f64; M]) -> [f64; N],
    step_vec: impl Fn(&mut C, &[f64; N], &[f64; R], f64) -> [f64; M],
    x: &[f64; N],
    q: &[f64; Q],
    yd: &[f64; R],
    dt: f64,
) -> f64
where
    C: Linearization<N, R, M, Q, Float = f64> + Clone,
{
    let mut at = c.clone();
    at.set_internal_state(q);
    assert_eq!(&at.internal_state(x, yd), q, "set_internal_state");
    let lin = at.linearize(x, yd, dt);
    let arr = |s: &[f64], off: usize| -> [f64; N] { core::array::from_fn(|i| s[off + i]) };
    let qarr = |s: &[f64], off: usize| -> [f64; Q] { core::array::from_fn(|i| s[off + i]) };
    // (u, q⁺) of one step from the point s = (x, q).
    let run = |s: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let (x, q) = (arr(s, 0), qarr(s, N));
        let mut c = c.clone();
        c.set_internal_state(&q);
        let u = step_vec(&mut c, &x, yd, dt);
        (u.to_vec(), c.internal_state(&x, yd).to_vec())
    };
    let s: Vec<f64> = x.iter().chain(q.iter()).copied().collect();
    let (u, _) = run(&s);
    let rel = (0..M)
        .map(|i| (lin.u[i] - u[i]).abs() / u[i].abs().max(1.0))
        .fold(0.0, f64::max);
    assert!(rel < 1e-12, "u {:?} vs step {u:?}", lin.u);
    let du = central_differences(|s| run(s).0, &s);
    let dq = central_differences(|s| run(s).1, &s);
    let rate = central_differences(
        |s| {
            let (_, next) = run(s);
            (0..Q).map(|i| (next[i] - s[N + i]) / dt).collect()
        },
        &s,
    );
    let a = central_differences(|s| dynamics(&arr(s, 0), lin.u).to_vec(), x);
    let b = central_differences(
        |s| dynamics(x, core::array::from_fn(|i| s[i])).to_vec(),
        &lin.u,
    );
    let (rx, rq) = at.internal_rates(x, yd);
    let cols = |m: &nalgebra::DMatrix<f64>, from: usize, n: usize| m.columns(from, n).into_owned();
    [
        relative_difference(&to_matrix(&lin.du_dx), &cols(&du, 0, N)),
        relative_difference(&to_matrix(&lin.du_dq), &cols(&du, N, Q)),
        relative_difference(&to_matrix(&lin.dq_dx), &cols(&dq, 0, N)),
        relative_difference(&to_matrix(&lin.dq_dq), &cols(&dq, N, Q)),
        relative_difference(&to_matrix(&rx), &cols(&rate, 0, N)),
        relative_difference(&to_matrix(&rq), &cols(&rate, N, Q)),
        relative_difference(&to_matrix(&lin.a), &a),
        relative_difference(&to_matrix(&lin.b), &b),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

fn scalar<C: Controller<N, R, Float = f64, Input = f64>, const N: usize, const R: usize>(
    c: &mut C,
    x: &[f64; N],
    yd: &[f64; R],
    dt: f64,
) -> [f64; 1] {
    [c.step(x, yd, dt)]
}

fn vector<
    C: Controller<N, R, Float = f64, Input = [f64; M]>,
    const N: usize,
    const R: usize,
    const M: usize,
>(
    c: &mut C,
    x: &[f64; N],
    yd: &[f64; R],
    dt: f64,
) -> [f64; M] {
    c.step(x, yd, dt)
}

#[test]
fn jacobians_match_central_differences_at_random_points() {
    let mut rng = SplitMix64::new(0x1a7e_6a15);
    let (mut worst_n, mut worst_iu, mut worst_arm, mut worst_cp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..40 {
        let plant = Chain {
            a: rng.uniform(0.2, 2.0),
        };
        let (c, lambda) = (rng.array::<2>(1.0, 10.0), rng.uniform(0.5, 20.0));
        let x = rng.array::<3>(-1.0, 1.0);
        let yd = rng.array::<4>(-1.0, 1.0);
        let q = rng.array::<1>(-2.0, 2.0);
        let dt = rng.uniform(1e-3, 5e-2);
        // Tanh is smooth everywhere; wide layers keep σ inside their steep part.
        let ctrl = ChainSlidingMode::new(plant, c, Tanh::new(30.0, 20.0)).with_lambda(lambda);
        worst_n = worst_n.max(against_differences(
            &ctrl,
            |x, u| plant.dynamics(x, u[0]),
            scalar,
            &x,
            &q,
            &yd,
            dt,
        ));
        let plant = ChainIu { a: plant.a };
        let ctrl = ChainIuSlidingMode::new(plant, c, Tanh::new(5.0, 10.0)).with_lambda(lambda);
        worst_iu = worst_iu.max(against_differences(
            &ctrl,
            |x, u| plant.dynamics(x, u[0]),
            scalar,
            &x,
            &q,
            &yd,
            dt,
        ));

        let ctrl = ArmSlidingMode::new(
            ARM,
            rng.array(1.0, 20.0),
            [Tanh::new(40.0, 5.0), Tanh::new(30.0, 6.0)],
        )
        .with_lambda(rng.uniform(0.5, 20.0));
        let (x, yd) = (rng.array::<4>(-1.5, 1.5), rng.array::<6>(-1.0, 1.0));
        let q = rng.array::<2>(-1.0, 1.0);
        worst_arm = worst_arm.max(against_differences(
            &ctrl,
            |x, u| ARM.dynamics(x, u),
            vector,
            &x,
            &q,
            &yd,
            dt,
        ));
        let ctrl =
            CoupledSlidingMode::new(Coupled {}, [], [Tanh::new(5.0, 10.0), Tanh::new(3.0, 10.0)])
                .with_lambda(rng.uniform(0.5, 20.0));
        // |x1| < 0.8 keeps B = [[1, x1], [x1, 1]] away from singular.
        let (x, yd) = (rng.array::<2>(-0.8, 0.8), rng.array::<4>(-1.0, 1.0));
        let q = rng.array::<2>(-1.0, 1.0);
        worst_cp = worst_cp.max(against_differences(
            &ctrl,
            |x, u| Coupled {}.dynamics(x, u),
            vector,
            &x,
            &q,
            &yd,
            dt,
        ));
    }
    println!(
        "integral SMC: u, ∂u/∂x, ∂u/∂q, ∂q⁺/∂x, ∂q⁺/∂q, rates, A, B against central differences, \
         worst of 40 points: chain normalized {worst_n:.1e}, chain input units {worst_iu:.1e}, \
         arm {worst_arm:.1e}, coupled {worst_cp:.1e}"
    );
    for w in [worst_n, worst_iu, worst_arm, worst_cp] {
        assert!(w < 1e-6, "{worst_n} {worst_iu} {worst_arm} {worst_cp}");
    }
}

/// Before the first step the internal state is where that step starts it: σ = 0, so
/// `q = −s₀(x)`; `set_internal_state` then gives `σ = s₀(x) + q` as `surface` reports it.
#[test]
fn internal_state_is_the_offset_of_sigma() {
    let plant = Chain { a: 1.3 };
    let fresh = ChainSlidingMode::new(plant, [4.0, 3.0], Tanh::new(3.0, 1.0)).with_lambda(5.0);
    let (x, yd) = ([0.3, -0.2, 0.5], [0.1, 0.2, -0.3, 0.4]);
    let mut zero = fresh;
    zero.set_internal_state(&[0.0]);
    let s0 = zero.surface(&x, &yd);
    assert!(s0.abs() > 0.1, "{s0}");
    assert_eq!(fresh.internal_state(&x, &yd), [-s0]);
    let mut set = fresh;
    set.set_internal_state(&[0.7]);
    assert!((set.surface(&x, &yd) - (s0 + 0.7)).abs() < 1e-12);
    // The first step starts σ at 0 and leaves q⁺ = −s₀ + λ dt s₀.
    let mut first = fresh;
    let _ = first.step(&x, &yd, 1e-2);
    let q1 = first.internal_state(&x, &yd)[0];
    assert!((q1 - (-s0 + 5.0 * 1e-2 * s0)).abs() < 1e-12, "{q1}");
    // Non-finite entries are ignored.
    set.set_internal_state(&[f64::NAN]);
    assert_eq!(set.internal_state(&x, &yd), [0.7]);
    // Two inputs: the same per output.
    let fresh = CoupledSlidingMode::new(Coupled {}, [], [Tanh::new(1.0, 1.0); 2]).with_lambda(2.0);
    let (x, yd) = ([0.3, -0.4], [0.1, 0.0, 0.2, 0.0]);
    let mut zero = fresh;
    zero.set_internal_state(&[0.0, 0.0]);
    let s0 = zero.surface(&x, &yd);
    assert_eq!(fresh.internal_state(&x, &yd), [-s0[0], -s0[1]]);
}

#[test]
fn reference_state_is_an_equilibrium_with_sigma_zero() {
    let c = MotorSlidingMode::new(MOTOR, C_MOTOR, Saturation::new(2e-3, 5.0)).with_lambda(300.0);
    let yd = [0.3, 0.0, 0.0, 0.0];
    let (x, u) = Linearization::reference_state(&c, &yd);
    assert!((x[0] - 0.3).abs() < 1e-12 && x[1].abs() < 1e-12, "{x:?}");
    assert!(MOTOR.dynamics(&x, u[0]).iter().all(|v| v.abs() < 1e-9));
    // A fresh controller there holds q = −s₀(x*) = 0: σ = 0, the reaching term 0.
    assert_eq!(c.internal_state(&x, &yd), [0.0]);
    let c = ArmSlidingMode::new(ARM, [10.0, 10.0], [Saturation::new(40.0, 0.1); 2]);
    let yd = [0.7, 0.0, 0.0, -0.4, 0.0, 0.0];
    let (xs, u) = Linearization::reference_state(&c, &yd);
    assert!(ARM.dynamics(&xs, u).iter().all(|v| v.abs() < 1e-9), "{u:?}");
    assert!(c.internal_state(&xs, &yd).iter().all(|q| q.abs() < 1e-12));
}

#[test]
fn spectral_radius_matches_finite_differences_of_the_simulated_map() {
    let c = MotorSlidingMode::new(MOTOR, C_MOTOR, Saturation::new(2e-3, 5.0)).with_lambda(300.0);
    let yd = [0.1, 0.0, 0.0, 0.0];
    let (xs, _) = c.reference_state(&[0.0999, 0.0, 0.0, 0.0]);
    let x = [xs[0], xs[1] + 1e-4, xs[2] - 1e-4];
    for dt in [2e-4, 1e-3] {
        check_against_finite_differences(
            &format!("integral SMC motor, dt = {dt}"),
            &MOTOR,
            &c,
            &x,
            &yd,
            dt,
        );
    }
    // Off a started integral: q ≠ 0 (inside the layer).
    let mut c = c;
    c.set_internal_state(&[0.5]);
    check_against_finite_differences("integral SMC motor, q = 0.5", &MOTOR, &c, &x, &yd, 5e-4);

    let c =
        ArmSlidingMode::new(ARM, [10.0, 10.0], [Saturation::new(40.0, 0.1); 2]).with_lambda(20.0);
    let yd = [0.4, 0.0, 0.0, -0.6, 0.0, 0.0];
    let (xs, _) = c.reference_state(&yd);
    for dt in [1e-3, 4e-3] {
        check_against_finite_differences(
            &format!("integral SMC arm at x*, dt = {dt}"),
            &ARM,
            &c,
            &xs,
            &yd,
            dt,
        );
    }
    let c = CoupledSlidingMode::new(
        Coupled {},
        [],
        [Saturation::new(5.0, 1.0), Saturation::new(3.0, 1.0)],
    )
    .with_lambda(2.0);
    let yd = [0.5, 0.0, -0.3, 0.0];
    let (xs, _) = c.reference_state(&yd);
    check_against_finite_differences(
        "integral SMC coupled at x*, dt = 0.1 s",
        &Coupled {},
        &c,
        &xs,
        &yd,
        0.1,
    );
}

#[test]
fn motor_prediction_matches_simulation() {
    let from = [0.1, 0.0, 0.0, 0.0];
    let to = [0.1001, 0.0, 0.0, 0.0];
    for lambda in [300.0, 3000.0] {
        check_period(
            &format!("DC motor, integral SMC, λ = {lambda}, Saturation(2 mV, ε = 5)"),
            MOTOR,
            || {
                MotorSlidingMode::new(MOTOR, C_MOTOR, Saturation::new(2e-3, 5.0))
                    .with_lambda(lambda)
            },
            from,
            to,
            3000,
        );
    }
}

#[test]
fn arm_prediction_matches_simulation() {
    let from = [0.3, 0.0, 0.0, -0.2, 0.0, 0.0];
    let to = [0.301, 0.0, 0.0, -0.199, 0.0, 0.0];
    let (predicted, _) = check_period(
        "SMC arm, integral, c = 10, λ = 50, Saturation(40, ε = 0.1)",
        ARM,
        || {
            ArmSlidingMode::new(ARM, [10.0, 10.0], [Saturation::new(40.0, 0.1); 2])
                .with_lambda(50.0)
        },
        from,
        to,
        2000,
    );
    // Inside the layer σ̇ = −(k/ε) σ: a pole at −400 beside the surface's −10 and the
    // nominal loop's −λ = −50, on each joint.
    let c =
        ArmSlidingMode::new(ARM, [10.0, 10.0], [Saturation::new(40.0, 0.1); 2]).with_lambda(50.0);
    let (xs, _) = c.reference_state(&to);
    let modes = sampled::error_system_modes(&c, &xs, &to);
    let mut w: Vec<f64> = modes.iter().map(|m| m.natural_frequency).collect();
    w.sort_by(f64::total_cmp);
    for (got, want) in w.iter().zip([10.0, 10.0, 50.0, 50.0, 400.0, 400.0]) {
        assert!((got - want).abs() < 1e-6 * want, "{modes:?}");
    }
    assert!(
        predicted < 2.0 / 400.0 && predicted > 1.0 / 400.0,
        "{predicted}"
    );
}

/// A relay at σ = 0 and super-twisting have no linearisation: the analysis says so.
#[test]
fn laws_without_linearisation_read_nan() {
    let c = MotorSlidingMode::new(MOTOR, C_MOTOR, Sign::new(50.0));
    let to = [0.1, 0.0, 0.0, 0.0];
    let (xs, _) = c.reference_state(&to);
    let lin = c.linearize(&xs, &to, 1e-4);
    assert!(lin.du_dx[0][0].is_nan() && lin.du_dq[0][0].is_nan());
    assert!(sampled::spectral_radius(&c, &xs, &to, 1e-4).is_nan());
    assert_eq!(sampled::max_stable_period(&c, &xs, &to), 0.0);
    let c = CoupledSlidingMode::new(Coupled {}, [], [SuperTwisting::new(1.0, 1.0); 2]);
    let lin = c.linearize(&[0.2, 0.1], &[0.5, 0.0, 0.3, 0.0], 1e-3);
    assert!(lin.du_dq.iter().flatten().all(|v| v.is_nan()), "{lin:?}");
}

/// The f32 controller linearises to the f64 one's Jacobians (to f32 rounding).
#[test]
fn f32_linearisation_matches_f64() {
    let mut c64 =
        ChainSlidingMode::new(Chain { a: 1.3 }, [4.0, 3.0], Tanh::new(3.0, 2.0)).with_lambda(5.0);
    let mut c32 = Chain32SlidingMode::new(Chain32 { a: 1.3 }, [4.0, 3.0], Tanh::new(3.0, 2.0))
        .with_lambda(5.0);
    c64.set_internal_state(&[0.25]);
    c32.set_internal_state(&[0.25]);
    let (x, yd) = ([0.3, -0.2, 0.5], [0.1, 0.2, -0.3, 0.4]);
    let l64 = c64.linearize(&x, &yd, 1e-2);
    let l32 = c32.linearize(&x.map(|v| v as f32), &yd.map(|v| v as f32), 1e-2);
    let wide = |m: &[[f32; 3]; 3]| m.map(|r| r.map(f64::from));
    let pairs = [
        (to_matrix(&l64.a), to_matrix(&wide(&l32.a))),
        (
            to_matrix(&l64.du_dx),
            to_matrix(&[l32.du_dx[0].map(f64::from)]),
        ),
        (
            to_matrix(&l64.du_dq),
            to_matrix(&[[f64::from(l32.du_dq[0][0])]]),
        ),
        (
            to_matrix(&l64.dq_dx),
            to_matrix(&[l32.dq_dx[0].map(f64::from)]),
        ),
    ];
    for (a, b) in pairs {
        assert!(relative_difference(&a, &b) < 1e-5, "{a} {b}");
    }
    assert_eq!(l32.dq_dq, [[1.0]]);
    let (rx, _) = c32.internal_rates(&x.map(|v| v as f32), &yd.map(|v| v as f32));
    assert!(
        relative_difference(
            &to_matrix(&l64.dq_dx),
            &to_matrix(&[rx[0].map(|v| 1e-2 * f64::from(v))])
        ) < 1e-5
    );
}
