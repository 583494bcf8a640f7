//! Gain design that survives sampling (issue 9): the weighted Lyapunov function of analytic
//! backstepping (its certificate and its error poles), and the designs it gives for the
//! flexible joint at 1 kHz and the f32 DC motor at 10 kHz, simulated.

use smc_runtime::filter::{CommandFilter, ReferenceGenerator};
use smc_sim::reference::Filtered;
use smc_sim::sampled::design::{self, DesignError, FilterKind, Intent, Target};
use smc_sim::sampled::{self, Delay};
use smc_sim::{Simulation, Sinusoid};

#[path = "sampled_common/joint.rs"]
mod joint;
#[path = "sampled_common/motor.rs"]
mod motor;
use joint::{JointBackstepping, JointCfBackstepping, P, PC};
use motor::{M, MotorBackstepping};

const YD: [f64; 5] = [0.5, 0.0, 0.0, 0.0, 0.0];

/// Test points uniform in [−1, 1], seeded.
fn points(n: usize) -> impl Iterator<Item = f64> {
    let mut rng = smc_sim::Rng::new(0x9e37_79b9_7f4a_7c15);
    (0..n).map(move |_| rng.uniform_in(-1.0, 1.0))
}

#[test]
fn unit_weights_are_the_canonical_law() {
    let a = JointBackstepping::new(P, [3.0, 4.0, 5.0, 6.0]);
    let b = a.with_weights([1.0; 4]);
    let mut r = points(900);
    for _ in 0..100 {
        let x = [0.0; 4].map(|_| r.next().unwrap());
        let yd = [0.0; 5].map(|_| r.next().unwrap());
        assert_eq!(a.control(&x, &yd), b.control(&x, &yd));
    }
    // Non-positive or non-finite weights are kept and refused by the checked call, weight
    // c_2 being design parameter n + 2 = 6.
    for bad in [
        [1.0, 0.0, 1.0, 1.0],
        [1.0, -2.0, 1.0, 1.0],
        [1.0, f64::NAN, 1.0, 1.0],
    ] {
        let c = a.with_weights(bad);
        assert_eq!(c.weights().map(f64::to_bits), bad.map(f64::to_bits));
        assert_eq!(
            c.control_checked(&[0.1; 4], &[0.0; 5]),
            Err(smc_runtime::ControlError::InvalidGain { index: 6 })
        );
    }
}

/// V̇ = −Σ c_i k_i z_i² for any weights: V̇ here by central differences of the generated V
/// along the model's vector field (yd constant), independent of `lyapunov_dot`.
#[test]
fn weighted_certificate_holds_for_any_weights() {
    let mut r = points(4000);
    for _ in 0..40 {
        let k = [0.0; 4].map(|_| 2.0 + 5.0 * r.next().unwrap().abs());
        let c = [0.0; 4].map(|_| 10f64.powf(3.0 * r.next().unwrap()));
        let ctrl = JointBackstepping::new(P, k).with_weights(c);
        let x = [0.0; 4].map(|_| 0.5 * r.next().unwrap());
        let yd = [r.next().unwrap(), 0.0, 0.0, 0.0, 0.0];
        let u = ctrl.control(&x, &yd);
        let f = P.dynamics(&x, u);
        let h = 1e-6;
        let shifted = |s: f64| {
            let mut y = x;
            for i in 0..4 {
                y[i] += s * f[i];
            }
            ctrl.lyapunov(&y, &yd)
        };
        let vdot = (shifted(h) - shifted(-h)) / (2.0 * h);
        let z = ctrl.errors(&x, &yd);
        let expected: f64 = -(0..4).map(|i| c[i] * k[i] * z[i] * z[i]).sum::<f64>();
        let scale = (0..4)
            .map(|i| c[i] * k[i] * z[i] * z[i])
            .sum::<f64>()
            .max(1e-12);
        assert!(
            (vdot - expected).abs() < 1e-5 * scale,
            "{vdot} vs {expected}"
        );
        assert!((ctrl.lyapunov_dot(&x, &yd, u) - expected).abs() < 1e-9 * scale);
    }
}

#[test]
fn designed_weights_put_the_error_poles_on_the_gains() {
    let d = design::analytic(
        |k, c| JointBackstepping::new(P, *k).with_weights(*c),
        &YD,
        &Intent::new(Target::Bandwidth(10.0), 1e-3),
    )
    .expect("a design");
    assert_eq!(d.gains, [10.0; 4]);
    // Every pole has real part −ω (the coupling part is similar to a skew matrix) and the
    // imaginary parts are (ω/2)·2cos(jπ/5).
    for m in &d.modes {
        assert!((m.eigenvalue.re + 10.0).abs() < 1e-6, "{:?}", d.modes);
    }
    let mut im: Vec<f64> = d.modes.iter().map(|m| m.eigenvalue.im.abs()).collect();
    im.sort_by(f64::total_cmp);
    let c = |j: f64| 10.0 * (j * std::f64::consts::PI / 5.0).cos();
    assert!(
        (im[0] - c(2.0)).abs() < 1e-6 && (im[3] - c(1.0)).abs() < 1e-6,
        "{im:?}"
    );
    // Uniform unit-weight gains have their pair at 226 rad/s instead.
    let uniform = JointBackstepping::new(P, [10.0; 4]);
    let (xs, _) = uniform.reference_state(&YD);
    let fast = sampled::error_system_modes(&uniform, &xs, &YD);
    assert!(fast.last().unwrap().natural_frequency > 200.0);
    // Real poles asked for: within 3 %.
    let d = design::analytic(
        |k, c| JointBackstepping::new(P, *k).with_weights(*c),
        &YD,
        &Intent::new(Target::Poles(vec![-5.0, -8.0, -12.0, -20.0]), 1e-3),
    )
    .expect("a design");
    let mut re: Vec<f64> = d.modes.iter().map(|m| m.eigenvalue.re).collect();
    re.sort_by(|a, b| b.total_cmp(a));
    for (got, want) in re.iter().zip([-5.0, -8.0, -12.0, -20.0]) {
        assert!((got / want - 1.0).abs() < 0.03, "{re:?}");
    }
}

#[test]
fn too_fast_a_target_is_refused_with_the_fastest_that_passes() {
    let make = |k: &[f64; 4], c: &[f64; 4]| JointBackstepping::new(P, *k).with_weights(*c);
    let err =
        design::analytic(make, &YD, &Intent::new(Target::Bandwidth(1000.0), 1e-3)).unwrap_err();
    let DesignError::TooFast {
        fastest_bandwidth,
        max_stable_period,
    } = err
    else {
        panic!("{err:?}");
    };
    assert!(max_stable_period < 2e-3);
    let ok = design::analytic(
        make,
        &YD,
        &Intent::new(Target::Bandwidth(fastest_bandwidth), 1e-3),
    );
    assert!(ok.is_ok(), "{ok:?}");
    let over = design::analytic(
        make,
        &YD,
        &Intent::new(Target::Bandwidth(1.01 * fastest_bandwidth), 1e-3),
    );
    assert!(matches!(over, Err(DesignError::TooFast { .. })), "{over:?}");
    assert!(matches!(
        design::analytic(
            make,
            &YD,
            &Intent::new(Target::Poles(vec![-1.0, 2.0, -3.0, -4.0]), 1e-3)
        ),
        Err(DesignError::InvalidIntent(_))
    ));
    // With a computation delay the same bandwidth needs more margin.
    let mut delayed = Intent::new(Target::Bandwidth(fastest_bandwidth), 1e-3);
    delayed.delay = Delay::OneSample;
    assert!(design::analytic(make, &YD, &delayed).is_err());
}

/// Tracks yd = 0.5 sin t from rest for 10 s at 1 kHz (as in the issue), RK4 ×10 inside each
/// sample; returns max |x₁ − yd₀| over t ∈ [5, 10] (∞ on divergence).
fn joint_tracking<C>(ctrl: C) -> f64
where
    C: smc_runtime::Controller<4, 5, Float = f64, Input = f64>,
{
    let traj = Simulation::new(P, ctrl)
        .sample_period(1e-3)
        .duration(10.0)
        .substeps(10)
        .reference(Sinusoid::new(0.5, 1.0))
        .divergence_bound(1e3)
        .run();
    if traj.diverged_at.is_some() {
        return f64::INFINITY;
    }
    let from = traj.index_at(5.0);
    traj.tracking_error()[from..]
        .iter()
        .fold(0.0, |a: f64, e| a.max(e.abs()))
}

#[test]
fn designed_gains_work_at_1_khz_on_the_flexible_joint() {
    // The uniform gains: predicted unstable at 1 kHz, and they diverge.
    let uniform = JointBackstepping::new(P, [10.0; 4]);
    let (xs, _) = uniform.reference_state(&YD);
    assert!(sampled::spectral_radius(&uniform, &xs, &YD, 1e-3) > 1.0);
    assert_eq!(joint_tracking(uniform), f64::INFINITY);
    // The design for the same bandwidth: predicted stable with margin, and it tracks.
    let d = design::analytic(
        |k, c| JointBackstepping::new(P, *k).with_weights(*c),
        &YD,
        &Intent::new(Target::Bandwidth(10.0), 1e-3),
    )
    .expect("a design");
    assert!(
        d.spectral_radius < 1.0 && d.max_stable_period > 2e-3,
        "{d:?}"
    );
    let err = joint_tracking(JointBackstepping::new(P, d.gains).with_weights(d.weights));
    println!(
        "designed {:?} / {:?}: max |e| over [5, 10] s = {err:e}",
        d.gains, d.weights
    );
    assert!(err < 1e-3, "{err}");
    // Command filter: the search returns ωₙ (and gains) that pass, and they track too.
    let cf = design::filtered(
        |k, wn| JointCfBackstepping::new(PC, [k; 4], [CommandFilter::new(wn, 1.0); 3]),
        FilterKind::NaturalFrequency,
        &YD,
        &Intent::new(Target::Bandwidth(10.0), 1e-3),
    )
    .expect("a command-filter design");
    let wn = cf.filter.unwrap();
    let c = JointCfBackstepping::new(PC, cf.gains, [CommandFilter::new(wn, 1.0); 3]);
    let (xs, _) = c.reference_state(&YD);
    assert!(sampled::max_stable_period(&c, &xs, &YD) >= 2e-3);
    let err = joint_tracking(c);
    println!(
        "command filter k = {:?}, ωn = {wn:.1}: max |e| = {err:e}",
        cf.gains
    );
    assert!(err < 0.05, "{err}");
}

#[test]
fn designed_gains_work_at_10_khz_on_the_f32_motor() {
    let d = design::analytic(
        |k, c| MotorBackstepping::new(M, k.map(|v| v as f32)).with_weights(c.map(|v| v as f32)),
        &[1.0f32, 0.0, 0.0, 0.0],
        &Intent::new(Target::Bandwidth(300.0), 1e-4),
    )
    .expect("a design");
    let ctrl = MotorBackstepping::new(M, d.gains.map(|v| v as f32))
        .with_weights(d.weights.map(|v| v as f32));
    let (xs, _) = ctrl.reference_state(&[1.0, 0.0, 0.0, 0.0]);
    assert!(sampled::spectral_radius(&ctrl, &xs, &[1.0, 0.0, 0.0, 0.0], 1e-4) < 1.0);
    // ±1 rad steps through the reference generator, as in the issue, in f32 throughout.
    let reference = Filtered::new(
        ReferenceGenerator::<f32, 4>::new(30.0).with_initial(0.0),
        |t| {
            if t < 0.5 { 1.0 } else { -1.0 }
        },
    );
    let traj = Simulation::new(M, ctrl)
        .sample_period(1e-4)
        .duration(1.0)
        .substeps(10)
        .reference(reference)
        .run();
    assert!(traj.diverged_at.is_none());
    let e = traj.tracking_error();
    let settled = |a: f64, b: f64| {
        e[traj.index_at(a)..traj.index_at(b)]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
    };
    let (e1, e2) = (settled(0.3, 0.5), settled(0.8, 1.0));
    println!(
        "motor designed {:?} / {:?}: settled |e| = {e1:e}, {e2:e}",
        d.gains, d.weights
    );
    assert!(e1 < 1e-4 && e2 < 1e-4, "{e1} {e2}");
}

#[test]
fn reference_state_of_the_designed_motor_is_its_equilibrium() {
    let ctrl = MotorBackstepping::new(M, [300.0; 3]).with_weights([1.0, 4.4e-5, 0.049]);
    let (x, u) = ctrl.reference_state(&[0.3, 0.0, 0.0, 0.0]);
    let f = M.dynamics(&x, u);
    assert!(f.iter().all(|v| v.abs() < 1e-3), "{x:?} {u:?} {f:?}");
}
