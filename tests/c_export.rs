//! The C export agrees with the generated Rust controller: for every plant of the tour
//! (`examples/plants/*.smc`, the tour's plants as plant files) and a sample of the test plants,
//! the exported C compiled with the system `cc -O2` is compared with the macro's Rust at 1 000
//! random points (and along stepped trajectories for the stateful designs): control,
//! `control_checked`'s error codes (singular states and non-finite inputs included), V, V̇,
//! and the C op count, counted on the C text, against `OPS`. Each test prints what it measured.
//!
//! Without a C compiler the tests print `SKIPPED` and pass.

mod c_common;

use c_common::link::{
    LINK_GAINS, Link, LinkBackstepping, LinkCommandFilter, LinkCommandFilterBackstepping, LinkDsc,
    LinkDscBackstepping,
};
use c_common::{Agreement, CPlant, code, fault_code, plant_file};
use smc_runtime::reaching::{
    Adaptive, PowerRate, Saturation, Sign, SuperTwisting, SuperTwistingImplicit, Tanh, Twisting,
};
use smc_runtime::{ReachingLaw, backstepping, sliding_mode};
use smc_sim::Rng;

const POINTS: usize = 1000;
/// f64: C and Rust do the same operations in the same order; only the math libraries
/// (glibc and the libm crate) may differ in the last bit of a transcendental function.
const F64_REL: f64 = 1e-12;

fn uniform<const N: usize>(rng: &mut Rng, lo: [f64; N], hi: [f64; N]) -> [f64; N] {
    core::array::from_fn(|i| rng.uniform_in(lo[i], hi[i]))
}

/// The export was made from the plant the Rust controller was: same derivation, same OPS, and
/// the C op count (counted on the C text) equals OPS.
fn same_plant(c: &CPlant, derivation: &str, ops: usize) {
    assert_eq!(
        c.derivation, derivation,
        "the plant file is not the Rust plant"
    );
    assert_eq!(c.ops, ops);
    assert_eq!(c.api.ops, ops, "the export's program is not the Rust one");
    assert_eq!(c.c_ops(), ops, "operations counted on the C text");
    eprintln!("{}: C op count {} = OPS {}", c.api.prefix, c.c_ops(), ops);
}

/// One point of an analytic backstepping controller `$ctrl` against its export `$c`: control,
/// `control_checked`'s code and value, V, and V̇ with input `$v` (the control when omitted).
macro_rules! analytic_point {
    ($a:expr, $c:expr, $ctrl:expr, $x:expr, $yd:expr $(, $v:expr)?) => {{
        let (x, yd) = (&$x, &$yd);
        let u = $ctrl.control(x, yd);
        $a.value("control", $c.control(x, yd, 0.0), u);
        let (k, uc) = $c.control_checked(x, yd, 0.0);
        $a.code("control_checked", k, code($ctrl.control_checked(x, yd)));
        $a.value("control_checked", uc, u);
        $a.value("lyapunov", $c.lyapunov(x, yd), $ctrl.lyapunov(x, yd));
        #[allow(unused_variables)]
        let v = u;
        $(let v = $v;)?
        $a.value("lyapunov_dot", $c.lyapunov_dot(x, yd, v), $ctrl.lyapunov_dot(x, yd, v));
    }};
}

// ---------------------------------------------------------------------------------------------
// Tour C: the quadrotor (analytic backstepping).

#[backstepping(
    state(z, w),
    input(thrust),
    der(z) = w,
    der(w) = thrust / m - g,
)]
#[derive(Clone, Copy, Debug)]
pub struct QuadAltitude {
    pub m: f64,
    pub g: f64,
}

#[test]
fn quadrotor_agrees() {
    let Some(mut c) = CPlant::build("quad", &plant_file("quad")) else {
        return;
    };
    same_plant(
        &c,
        QuadAltitudeBackstepping::DERIVATION,
        QuadAltitudeBackstepping::OPS,
    );
    let plant = QuadAltitude { m: 1.4, g: 9.81 };
    let gains = [2.5, 3.0];
    c.params(&[plant.m, plant.g]);
    c.gain("k[0]", gains[0]);
    c.gain("k[1]", gains[1]);
    let ctrl = QuadAltitudeBackstepping::new(plant, gains);
    let mut a = Agreement::default();
    let mut rng = Rng::new(13);
    for _ in 0..POINTS {
        let x = uniform(&mut rng, [-5.0, -5.0], [5.0, 5.0]);
        let yd = uniform(&mut rng, [-5.0, -3.0, -10.0], [5.0, 3.0, 10.0]);
        let v = rng.uniform_in(-50.0, 50.0);
        analytic_point!(a, c, ctrl, x, yd, v);
    }
    non_finite(&mut a, &mut c, |x: &[f64; 2], yd: &[f64; 3]| {
        code(ctrl.control_checked(x, yd))
    });
    a.check("quadrotor", F64_REL);
}

/// NaN and ±∞ in each entry of x and yd: the same codes.
fn non_finite<const N: usize, const R: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    rust: impl Fn(&[f64; N], &[f64; R]) -> i32,
) {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..N + R {
            let mut x = [0.3; N];
            let mut yd = [0.1; R];
            if i < N {
                x[i] = bad;
            } else {
                yd[i - N] = bad;
            }
            let (k, _) = c.control_checked(&x, &yd, 1e-3);
            a.code("non-finite input", k, rust(&x, &yd));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A backstepping plant whose input gains vanish: g₁ = sin x1, g₂ = x2 (tests/backstepping_checked).

#[backstepping(
    state(x1, x2),
    input(u),
    der(x1) = x2 * x1.sin(),
    der(x2) = a * x1 + u * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Vanishing {
    pub a: f64,
}

const VANISHING: &str = "
backstepping Vanishing(
    params(a),
    state(x1, x2),
    input(u),
    der(x1) = x2 * x1.sin(),
    der(x2) = a * x1 + u * x2,
)";

#[test]
fn vanishing_gains_give_the_same_codes() {
    let Some(mut c) = CPlant::build("vanishing", VANISHING) else {
        return;
    };
    same_plant(
        &c,
        VanishingBackstepping::DERIVATION,
        VanishingBackstepping::OPS,
    );
    c.params(&[0.7]);
    c.gain("k[0]", 2.0);
    c.gain("k[1]", 3.0);
    c.gain("min_gain", 1e-3);
    let mut ctrl = VanishingBackstepping::new(Vanishing { a: 0.7 }, [2.0, 3.0]);
    ctrl.min_gain = 1e-3;
    let mut a = Agreement::default();
    let mut rng = Rng::new(5);
    for i in 0..POINTS {
        let mut x = uniform(&mut rng, [-2.0, -2.0], [2.0, 2.0]);
        // Every third point near a singularity: g₁ = sin x1 or g₂ = x2 at or below min_gain.
        match i % 6 {
            0 => x[0] = rng.uniform_in(-2e-3, 2e-3),
            3 => x[1] = rng.uniform_in(-2e-3, 2e-3),
            _ => {}
        }
        let yd = uniform(&mut rng, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
        let r = ctrl.control_checked(&x, &yd);
        let (k, uc) = c.control_checked(&x, &yd, 0.0);
        a.code("control_checked", k, code(r));
        if let Ok(u) = r {
            a.value("control_checked", uc, u);
            a.value("control", c.control(&x, &yd, 0.0), ctrl.control(&x, &yd));
        }
        a.value("lyapunov", c.lyapunov(&x, &yd), ctrl.lyapunov(&x, &yd));
    }
    assert!(
        a.faults > 100,
        "singular points were exercised: {}",
        a.faults
    );
    non_finite(&mut a, &mut c, |x: &[f64; 2], yd: &[f64; 3]| {
        code(ctrl.control_checked(x, yd))
    });
    // Invalid gains k_i: InvalidGain { index: i } on both sides.
    let (x, yd) = ([0.5, 0.7], [0.1, 0.0, 0.0]);
    for (i, good) in [(0, 2.0), (1, 3.0)] {
        let refused = invalid_parameter(
            &mut a,
            &mut c,
            &format!("k[{i}]"),
            good,
            &x,
            &yd,
            0.0,
            &mut |v| {
                let mut bad = ctrl;
                bad.gains[i] = v;
                code(bad.control_checked(&x, &yd))
            },
        );
        assert_eq!(refused, INVALID.len());
    }
    a.check("vanishing gains", F64_REL);
}

/// The values no certificate accepts as a gain.
const INVALID: [f64; 5] = [-30.0, 0.0, -0.0, f64::NAN, f64::INFINITY];

/// Design parameter `path` (a C member) set in turn to each of `INVALID` on both sides:
/// `rust(v)` is the Rust code with that value (its `control_checked`, or its `step`'s fault),
/// and the C checked call (and, for a stateful design, `step` from `init`, holding 0) must
/// give the same. `path` is set back to `good` after. Returns the number of refusals.
#[allow(clippy::too_many_arguments)]
fn invalid_parameter(
    a: &mut Agreement,
    c: &mut CPlant,
    path: &str,
    good: f64,
    x: &[f64],
    yd: &[f64],
    dt: f64,
    rust: &mut dyn FnMut(f64) -> i32,
) -> usize {
    let mut refused = 0;
    for v in INVALID {
        c.gain(path, v);
        let r = rust(v);
        refused += usize::from(r <= -101);
        let what = format!("{path} = {v}");
        let multi = c.api.inputs > 1;
        let k = if multi {
            c.controls_checked(x, yd, dt).0
        } else {
            c.control_checked(x, yd, dt).0
        };
        a.code(&what, k, r);
        if c.api.stateful {
            c.init();
            let (u, f) = if multi {
                let (u, f) = c.steps(x, yd, dt);
                (u.iter().map(|v| v.abs()).sum(), f)
            } else {
                c.step(x, yd, dt)
            };
            a.code(&what, f, r);
            if r != 0 {
                a.value(&format!("{what}: held"), u, 0.0);
            }
        }
    }
    c.gain(path, good);
    if c.api.stateful {
        c.init();
    }
    refused
}

// ---------------------------------------------------------------------------------------------
// Tour A: the DC servo (sliding mode, boundary layer or relay, in input units).

#[sliding_mode(
    reaching = input_units,
    state(theta, omega),
    input(i),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega) / j,
)]
#[derive(Clone, Copy, Debug)]
pub struct Servo {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
}

const SERVO: Servo = Servo {
    j: 1.2e-4,
    b: 5e-4,
    kt: 0.085,
};

fn servo_points(rng: &mut Rng) -> ([f64; 2], [f64; 3]) {
    (
        uniform(rng, [-1.0, -50.0], [7.0, 50.0]),
        uniform(rng, [-1.0, -20.0, -1e3], [7.0, 20.0, 1e3]),
    )
}

/// The first gain of a reaching law (`k`), for the invalid-gain comparison.
trait FirstGain {
    fn set_first_gain(&mut self, v: f64);
}

impl FirstGain for Saturation<f64> {
    fn set_first_gain(&mut self, v: f64) {
        self.k = v;
    }
}

impl FirstGain for Sign<f64> {
    fn set_first_gain(&mut self, v: f64) {
        self.k = v;
    }
}

impl FirstGain for Tanh<f64> {
    fn set_first_gain(&mut self, v: f64) {
        self.k = v;
    }
}

impl FirstGain for PowerRate<f64> {
    fn set_first_gain(&mut self, v: f64) {
        self.k = v;
    }
}

/// A stateless reaching law: C `control`/`control_checked` against Rust `step`.
fn servo_with<R: ReachingLaw<f64> + Copy + FirstGain>(
    law_name: &str,
    law: R,
    set: &[(&str, f64)],
    j_scale: f64,
) {
    let text = plant_file("servo").replace(
        "reaching_law = saturation",
        &format!("reaching_law = {law_name}"),
    );
    let Some(mut c) = CPlant::build(&format!("servo_{law_name}"), &text) else {
        return;
    };
    same_plant(
        &c,
        ServoSlidingMode::<Sign<f64>>::DERIVATION,
        ServoSlidingMode::<Sign<f64>>::OPS,
    );
    let plant = Servo {
        j: SERVO.j * j_scale,
        ..SERVO
    };
    c.params(&[plant.j, plant.b, plant.kt]);
    c.gain("c[0]", 50.0);
    for (k, v) in set {
        c.gain(k, *v);
    }
    let mut ctrl = ServoSlidingMode::new(plant, [50.0], law);
    let mut a = Agreement::default();
    let mut rng = Rng::new(7);
    for _ in 0..POINTS {
        let (x, yd) = servo_points(&mut rng);
        let u = ctrl.step(&x, &yd, 5e-5);
        a.code(
            "control_checked",
            c.control_checked(&x, &yd, 0.0).0,
            fault_code(ctrl.fault()),
        );
        a.value("control", c.control(&x, &yd, 0.0), u);
        a.value("control_checked", c.control_checked(&x, &yd, 0.0).1, u);
        a.value("lyapunov", c.lyapunov(&x, &yd), ctrl.lyapunov(&x, &yd));
        a.value(
            "lyapunov_dot",
            c.lyapunov_dot(&x, &yd, u),
            ctrl.lyapunov_dot(&x, &yd, u),
        );
    }
    non_finite(&mut a, &mut c, |x: &[f64; 2], yd: &[f64; 3]| {
        let mut fresh = ServoSlidingMode::new(plant, [50.0], law);
        let _ = fresh.step(x, yd, 5e-5);
        fault_code(fresh.fault())
    });
    // An invalid surface coefficient (index 1) or reaching gain (index 2: the law).
    let (x, yd) = servo_points(&mut rng);
    let refused = invalid_parameter(&mut a, &mut c, "c[0]", 50.0, &x, &yd, 0.0, &mut |v| {
        let mut bad = ServoSlidingMode::new(plant, [v], law);
        bad.step(&x, &yd, 5e-5);
        fault_code(bad.fault())
    });
    assert_eq!(refused, INVALID.len());
    let (k, good) = set[0];
    let refused = invalid_parameter(&mut a, &mut c, k, good, &x, &yd, 0.0, &mut |v| {
        let mut bad = ServoSlidingMode::new(plant, [50.0], law);
        let mut l = law;
        l.set_first_gain(v);
        bad.reaching = l;
        bad.step(&x, &yd, 5e-5);
        fault_code(bad.fault())
    });
    assert_eq!(refused, INVALID.len());
    a.check(&format!("servo, {law_name}"), F64_REL);
}

#[test]
fn servo_boundary_layer_agrees() {
    servo_with(
        "saturation",
        Saturation::new(5.0, 0.05),
        &[("reaching.k", 5.0), ("reaching.eps", 0.05)],
        1.0,
    );
}

#[test]
fn servo_relay_agrees() {
    servo_with("sign", Sign::new(5.0), &[("reaching.k", 5.0)], 1.0);
}

#[test]
fn servo_tanh_and_power_rate_agree() {
    servo_with(
        "tanh",
        Tanh::new(5.0, 0.05),
        &[("reaching.k", 5.0), ("reaching.eps", 0.05)],
        1.3,
    );
    servo_with(
        "power_rate",
        PowerRate::new(2.0, 0.5),
        &[("reaching.k", 2.0), ("reaching.a", 0.5)],
        0.7,
    );
}

// ---------------------------------------------------------------------------------------------
// Stateful designs: C and Rust stepped side by side along one trajectory of random samples,
// with invalid steps and non-finite samples mixed in.

/// `step`: the control and the fault's code.
type StepFn<C, const N: usize, const R: usize> =
    dyn Fn(&mut C, &[f64; N], &[f64; R], f64) -> (f64, i32);
/// A reader of the state and reference (`control`, `lyapunov`).
type ReadFn<C, const N: usize, const R: usize> = dyn Fn(&C, &[f64; N], &[f64; R]) -> f64;
/// `lyapunov_dot`.
type DotFn<C, const N: usize, const R: usize> = dyn Fn(&C, &[f64; N], &[f64; R], f64) -> f64;

/// The Rust controller's methods, as the comparison needs them.
struct Rust<'a, C, const N: usize, const R: usize> {
    step: &'a StepFn<C, N, R>,
    /// `control` where the Rust controller has one (the filtered designs); sliding mode's C
    /// `control` is compared with `step` on a copy.
    control: Option<&'a ReadFn<C, N, R>>,
    lyapunov: &'a ReadFn<C, N, R>,
    lyapunov_dot: &'a DotFn<C, N, R>,
}

fn trajectory<C: Clone, const N: usize, const R: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    ctrl: &mut C,
    rust: &Rust<'_, C, N, R>,
    points: &mut dyn FnMut() -> ([f64; N], [f64; R]),
    dt: f64,
) {
    for k in 0..POINTS {
        let (mut x, yd) = points();
        let dtk = match k % 50 {
            17 => 0.0,
            33 => f64::NAN,
            41 => -dt,
            _ => dt,
        };
        if k % 97 == 5 {
            x[k % N] = f64::NAN;
        }
        // control_checked: what step would do now, on a copy.
        let probe_dt = if c.api.control_takes_dt { dtk } else { dt };
        let mut probe = ctrl.clone();
        let (up, fp) = (rust.step)(&mut probe, &x, &yd, probe_dt);
        let (kc, uc) = c.control_checked(&x, &yd, probe_dt);
        a.code("control_checked", kc, fp);
        if fp == 0 || fp == -3 {
            a.value("control_checked", uc, up);
            let r = match rust.control {
                Some(f) => f(ctrl, &x, &yd),
                None => up,
            };
            a.value("control", c.control(&x, &yd, probe_dt), r);
        }
        if x.iter().all(|v| v.is_finite()) {
            a.value(
                "lyapunov",
                c.lyapunov(&x, &yd),
                (rust.lyapunov)(ctrl, &x, &yd),
            );
        }
        let (u, f) = (rust.step)(ctrl, &x, &yd, dtk);
        let (uc, fc) = c.step(&x, &yd, dtk);
        a.code("step", fc, f);
        a.value("step", uc, u);
        if x.iter().all(|v| v.is_finite()) {
            a.value(
                "lyapunov_dot",
                c.lyapunov_dot(&x, &yd, u),
                (rust.lyapunov_dot)(ctrl, &x, &yd, u),
            );
        }
    }
}

/// `Rust` for a sliding-mode controller `$ty` (reaching law `R`).
macro_rules! smc_rust {
    ($ty:ty) => {
        Rust {
            step: &|c: &mut $ty, x, yd, dt| {
                let u = c.step(x, yd, dt);
                (u, fault_code(c.fault()))
            },
            control: None,
            lyapunov: &|c: &$ty, x, yd| c.lyapunov(x, yd),
            lyapunov_dot: &|c: &$ty, x, yd, u| c.lyapunov_dot(x, yd, u),
        }
    };
}

/// `Rust` for a filtered backstepping controller `$ty`.
macro_rules! filtered_rust {
    ($ty:ty) => {
        Rust {
            step: &|c: &mut $ty, x, yd, dt| {
                let u = c.step(x, yd, dt);
                (u, fault_code(c.fault()))
            },
            control: Some(&|c: &$ty, x, yd| c.control(x, yd)),
            lyapunov: &|c: &$ty, x, yd| c.lyapunov(x, yd),
            lyapunov_dot: &|c: &$ty, x, yd, u| c.lyapunov_dot(x, yd, u),
        }
    };
}

// Tour B: the buck converter (super-twisting, normalized).

#[sliding_mode(
    state(i_l),
    input(d),
    der(i_l) = (d * v_in - r * i_l - v_out) / l,
    reaching = normalized,
)]
#[derive(Clone, Copy, Debug)]
pub struct Buck {
    pub l: f64,
    pub r: f64,
    pub v_in: f64,
    pub v_out: f64,
}

#[test]
fn buck_super_twisting_agrees() {
    let Some(mut c) = CPlant::build("buck", &plant_file("buck")) else {
        return;
    };
    type Ctrl = BuckSlidingMode<SuperTwisting<f64>>;
    same_plant(&c, Ctrl::DERIVATION, Ctrl::OPS);
    let plant = Buck {
        l: 22e-6,
        r: 8e-3,
        v_in: 24.0,
        v_out: 12.0,
    };
    let law = SuperTwisting::from_lipschitz(5e3 / plant.l);
    c.params(&[plant.l, plant.r, plant.v_in, plant.v_out]);
    c.gain("reaching.alpha", law.alpha);
    c.gain("reaching.beta", law.beta);
    c.init();
    let mut ctrl = Ctrl::new(plant, [], law);
    let mut a = Agreement::default();
    let mut rng = Rng::new(21);
    let mut points = || {
        (
            uniform(&mut rng, [-5.0], [25.0]),
            uniform(&mut rng, [0.0, -1e5], [20.0, 1e5]),
        )
    };
    trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &smc_rust!(Ctrl),
        &mut points,
        5e-6,
    );
    a.check("buck, super-twisting", F64_REL);
}

// Tour D: the motor-driven link, analytic, DSC and command filter (the plants are in
// c_common::link, shared with tests/c_closed_loop.rs).

fn link_points(rng: &mut Rng) -> ([f64; 3], [f64; 4]) {
    (
        uniform(rng, [-1.5, -6.0, -6.0], [1.5, 6.0, 6.0]),
        uniform(rng, [-1.0, -2.0, -5.0, -20.0], [1.0, 2.0, 5.0, 20.0]),
    )
}

#[test]
fn link_analytic_agrees() {
    let Some(mut c) = CPlant::build("link", &plant_file("link")) else {
        return;
    };
    same_plant(&c, LinkBackstepping::DERIVATION, LinkBackstepping::OPS);
    let plant = Link::tour();
    c.params(&plant.values());
    for (i, k) in LINK_GAINS.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    let ctrl = LinkBackstepping::new(plant, LINK_GAINS);
    let mut a = Agreement::default();
    let mut rng = Rng::new(3);
    for _ in 0..POINTS {
        let (x, yd) = link_points(&mut rng);
        analytic_point!(a, c, ctrl, x, yd);
    }
    non_finite(&mut a, &mut c, |x: &[f64; 3], yd: &[f64; 4]| {
        code(ctrl.control_checked(x, yd))
    });
    a.check("link, analytic", F64_REL);
    // With Lyapunov weights other than 1 (issue 9): `<p>_set_weights` against `with_weights`.
    let weights = [1.0, 4.0, 0.25];
    assert_eq!(c.set_weights(&weights), 1);
    let ctrl = LinkBackstepping::new(plant, LINK_GAINS).with_weights(weights);
    let mut a = Agreement::default();
    for _ in 0..POINTS {
        let (x, yd) = link_points(&mut rng);
        analytic_point!(a, c, ctrl, x, yd);
    }
    a.check("link, analytic, weights [1, 4, 0.25]", F64_REL);
    // Weight c_i is design parameter n + i on both sides, set_weights keeping bad weights as
    // with_weights does (and saying so with 0).
    let (x, yd) = link_points(&mut rng);
    let mut a = Agreement::default();
    for v in INVALID {
        let bad = [1.0, 4.0, v];
        assert_eq!(c.set_weights(&bad), 0, "{v}");
        let r = code(ctrl.with_weights(bad).control_checked(&x, &yd));
        assert_eq!(r, -100 - 6, "{v}");
        a.code(
            &format!("set_weights c_3 = {v}"),
            c.control_checked(&x, &yd, 0.0).0,
            r,
        );
    }
    assert_eq!(c.set_weights(&weights), 1);
    let refused = invalid_parameter(&mut a, &mut c, "weights[1]", 4.0, &x, &yd, 0.0, &mut |v| {
        code(ctrl.with_weights([1.0, v, 0.25]).control_checked(&x, &yd))
    });
    assert_eq!(refused, INVALID.len());
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "k[2]",
        LINK_GAINS[2],
        &x,
        &yd,
        0.0,
        &mut |v| {
            let mut bad = ctrl;
            bad.gains[2] = v;
            code(bad.control_checked(&x, &yd))
        },
    );
    assert_eq!(refused, INVALID.len());
    a.check("link, analytic, invalid gains and weights", F64_REL);
}

#[test]
fn link_dsc_agrees() {
    let Some(mut c) = CPlant::build("link_dsc", &plant_file("link_dsc")) else {
        return;
    };
    same_plant(
        &c,
        LinkDscBackstepping::DERIVATION,
        LinkDscBackstepping::OPS,
    );
    let plant = LinkDsc::tour();
    c.params(&plant.values());
    for (i, k) in LINK_GAINS.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    let tau = [0.01, 0.002];
    c.gain("tau[0]", tau[0]);
    c.gain("tau[1]", tau[1]);
    c.init();
    use smc_runtime::filter::FirstOrderFilter;
    let mut ctrl = LinkDscBackstepping::new(
        plant,
        LINK_GAINS,
        [FirstOrderFilter::new(tau[0]), FirstOrderFilter::new(tau[1])],
    );
    let mut a = Agreement::default();
    let mut rng = Rng::new(8);
    let mut points = || link_points(&mut rng);
    trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &filtered_rust!(LinkDscBackstepping),
        &mut points,
        5e-4,
    );
    a.check("link, DSC", F64_REL);
    // Invalid gains and time constants: the same codes from control_checked and step.
    let mut a = Agreement::default();
    let fresh = LinkDscBackstepping::new(
        plant,
        LINK_GAINS,
        [FirstOrderFilter::new(tau[0]), FirstOrderFilter::new(tau[1])],
    );
    let (x, yd) = link_points(&mut rng);
    let step_code = |mut ctrl: LinkDscBackstepping| {
        ctrl.step(&x, &yd, 5e-4);
        fault_code(ctrl.fault())
    };
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "k[1]",
        LINK_GAINS[1],
        &x,
        &yd,
        5e-4,
        &mut |v| {
            let mut bad = fresh;
            bad.gains[1] = v;
            step_code(bad)
        },
    );
    assert_eq!(refused, INVALID.len());
    let refused = invalid_parameter(&mut a, &mut c, "tau[1]", tau[1], &x, &yd, 5e-4, &mut |v| {
        let mut bad = fresh;
        bad.filters[1].set_time_constant(v);
        step_code(bad)
    });
    assert_eq!(refused, INVALID.len());
    a.check("link, DSC, invalid parameters", F64_REL);
}

#[test]
fn link_command_filter_agrees() {
    let Some(mut c) = CPlant::build("link_cf", &plant_file("link_command_filter")) else {
        return;
    };
    same_plant(
        &c,
        LinkCommandFilterBackstepping::DERIVATION,
        LinkCommandFilterBackstepping::OPS,
    );
    let plant = LinkCommandFilter::tour();
    c.params(&plant.values());
    for (i, k) in LINK_GAINS.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    // Under-damped with a magnitude limit; over-damped with a rate limit (the sub-stepped,
    // saturated regime).
    let (w, z) = ([150.0, 300.0], [0.7, 1.3]);
    c.gain("filter[0].omega_n", w[0]);
    c.gain("filter[0].zeta", z[0]);
    c.gain("filter[0].lo", -3.0);
    c.gain("filter[0].hi", 3.0);
    c.gain("filter[1].omega_n", w[1]);
    c.gain("filter[1].zeta", z[1]);
    c.gain("filter[1].rate_limit", 400.0);
    c.init();
    use smc_runtime::filter::CommandFilter;
    let mut ctrl = LinkCommandFilterBackstepping::new(
        plant,
        LINK_GAINS,
        [
            CommandFilter::new(w[0], z[0]).with_magnitude_limits(-3.0, 3.0),
            CommandFilter::new(w[1], z[1]).with_rate_limit(400.0),
        ],
    );
    let mut a = Agreement::default();
    let mut rng = Rng::new(9);
    let mut points = || link_points(&mut rng);
    trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &filtered_rust!(LinkCommandFilterBackstepping),
        &mut points,
        5e-4,
    );
    a.check("link, command filter", F64_REL);
    let mut a = Agreement::default();
    let fresh = LinkCommandFilterBackstepping::new(
        plant,
        LINK_GAINS,
        [
            CommandFilter::new(w[0], z[0]).with_magnitude_limits(-3.0, 3.0),
            CommandFilter::new(w[1], z[1]).with_rate_limit(400.0),
        ],
    );
    let (x, yd) = link_points(&mut rng);
    let step_code = |mut ctrl: LinkCommandFilterBackstepping| {
        ctrl.step(&x, &yd, 5e-4);
        fault_code(ctrl.fault())
    };
    for (path, good, j, zeta) in [
        ("filter[0].omega_n", w[0], 0, false),
        ("filter[1].zeta", z[1], 1, true),
    ] {
        let refused = invalid_parameter(&mut a, &mut c, path, good, &x, &yd, 5e-4, &mut |v| {
            let mut bad = fresh;
            let (wn, ze) = bad.filters[j].parameters();
            if zeta {
                bad.filters[j].set_parameters(wn, v);
            } else {
                bad.filters[j].set_parameters(v, ze);
            }
            step_code(bad)
        });
        assert_eq!(refused, INVALID.len(), "{path}");
    }
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "k[0]",
        LINK_GAINS[0],
        &x,
        &yd,
        5e-4,
        &mut |v| {
            let mut bad = fresh;
            bad.gains[0] = v;
            step_code(bad)
        },
    );
    assert_eq!(refused, INVALID.len());
    a.check("link, command filter, invalid parameters", F64_REL);
}

/// The tour's voltage limits for the link (issue 9): ±`LIMIT_V` volts, slewing at most
/// `LIMIT_RATE` V/s.
const LIMIT_V: f64 = 6.0;
const LIMIT_RATE: f64 = 2000.0;

/// Stepped side by side with the input limit of `step` set on both sides (through
/// `<p>_set_input_limit` in C): step's value and fault, the law's u⁰ (`control`), V (which for
/// the command filter reads ξ_n, the integral of u − u⁰) and V̇ at the applied input. Returns
/// how many samples the limit changed the law's value.
fn limited_trajectory<C: Clone, const N: usize, const R: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    ctrl: &mut C,
    rust: &Rust<'_, C, N, R>,
    points: &mut dyn FnMut() -> ([f64; N], [f64; R]),
    dt: f64,
) -> usize {
    let control = rust.control.expect("backstepping has control");
    let mut limited = 0;
    for k in 0..POINTS {
        let (mut x, yd) = points();
        let dtk = match k % 50 {
            17 => 0.0,
            33 => f64::NAN,
            41 => -dt,
            _ => dt,
        };
        if k % 97 == 5 {
            x[k % N] = f64::NAN;
        }
        let finite = x.iter().all(|v| v.is_finite());
        let u0 = control(ctrl, &x, &yd);
        if finite {
            a.value("control", c.control(&x, &yd, dt), u0);
            a.value(
                "lyapunov",
                c.lyapunov(&x, &yd),
                (rust.lyapunov)(ctrl, &x, &yd),
            );
        }
        let (u, f) = (rust.step)(ctrl, &x, &yd, dtk);
        let (uc, fc) = c.step(&x, &yd, dtk);
        a.code("step", fc, f);
        a.value("step", uc, u);
        if (f == 0 || f == -3) && u != u0 {
            limited += 1;
        }
        if finite {
            a.value(
                "lyapunov_dot",
                c.lyapunov_dot(&x, &yd, u),
                (rust.lyapunov_dot)(ctrl, &x, &yd, u),
            );
        }
    }
    limited
}

/// The link's three variants with the voltage limited, stepped at random points (which jump, so
/// the rate limit binds at most samples and the magnitude limit at many).
#[test]
fn input_limits_agree() {
    use smc_runtime::InputLimit;
    use smc_runtime::filter::{CommandFilter, FirstOrderFilter};
    let limit = InputLimit::none()
        .with_magnitude(-LIMIT_V, LIMIT_V)
        .with_rate(LIMIT_RATE);
    let set = |c: &mut CPlant, values: &[f64]| {
        c.params(values);
        for (i, k) in LINK_GAINS.iter().enumerate() {
            c.gain(&format!("k[{i}]"), *k);
        }
        c.set_input_limit(-LIMIT_V, LIMIT_V, LIMIT_RATE);
    };
    let mut rng = Rng::new(16);
    let dt = 5e-4;

    let Some(mut c) = CPlant::build("link_limited", &plant_file("link")) else {
        return;
    };
    set(&mut c, &Link::tour().values());
    c.init();
    let mut ctrl = LinkBackstepping::new(Link::tour(), LINK_GAINS);
    ctrl.input_limit = limit;
    let mut a = Agreement::default();
    let mut points = || link_points(&mut rng);
    let limited = limited_trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &filtered_rust!(LinkBackstepping),
        &mut points,
        dt,
    );
    eprintln!("link, analytic, limited: the limit acted at {limited} of {POINTS} samples");
    assert!(limited > POINTS / 2);
    a.check("link, analytic, input limit", F64_REL);

    let Some(mut c) = CPlant::build("link_dsc_limited", &plant_file("link_dsc")) else {
        return;
    };
    set(&mut c, &LinkDsc::tour().values());
    let tau = [0.01, 0.002];
    c.gain("tau[0]", tau[0]);
    c.gain("tau[1]", tau[1]);
    c.init();
    let mut ctrl = LinkDscBackstepping::new(
        LinkDsc::tour(),
        LINK_GAINS,
        [FirstOrderFilter::new(tau[0]), FirstOrderFilter::new(tau[1])],
    );
    ctrl.input_limit = limit;
    let mut a = Agreement::default();
    let mut points = || link_points(&mut rng);
    let limited = limited_trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &filtered_rust!(LinkDscBackstepping),
        &mut points,
        dt,
    );
    eprintln!("link, DSC, limited: the limit acted at {limited} of {POINTS} samples");
    assert!(limited > POINTS / 2);
    a.check("link, DSC, input limit", F64_REL);

    let Some(mut c) = CPlant::build("link_cf_limited", &plant_file("link_command_filter")) else {
        return;
    };
    set(&mut c, &LinkCommandFilter::tour().values());
    let (w, z) = ([150.0, 300.0], [0.7, 1.3]);
    for i in 0..2 {
        c.gain(&format!("filter[{i}].omega_n"), w[i]);
        c.gain(&format!("filter[{i}].zeta"), z[i]);
    }
    c.init();
    let mut ctrl = LinkCommandFilterBackstepping::new(
        LinkCommandFilter::tour(),
        LINK_GAINS,
        [
            CommandFilter::new(w[0], z[0]),
            CommandFilter::new(w[1], z[1]),
        ],
    );
    ctrl.input_limit = limit;
    let mut a = Agreement::default();
    let mut points = || link_points(&mut rng);
    let limited = limited_trajectory(
        &mut a,
        &mut c,
        &mut ctrl,
        &filtered_rust!(LinkCommandFilterBackstepping),
        &mut points,
        dt,
    );
    eprintln!("link, command filter, limited: the limit acted at {limited} of {POINTS} samples");
    assert!(limited > POINTS / 2);
    a.check("link, command filter, input limit", F64_REL);
}

// ---------------------------------------------------------------------------------------------
// A sample of the test plants: relative degree 3 with sin/cos (tests/sliding_mode_chain3),
// the terminal surfaces (tests/sliding_mode_terminal), the integral surface
// (tests/sliding_mode_integral), the benchmark chain (tests/backstepping_chain), each with a
// different reaching law.

#[sliding_mode(
    reaching = input_units,
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain3 {
    pub a: f64,
}

const CHAIN3: &str = "
sliding_mode Chain3(
    reaching = input_units,
    params(a),
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3,
    reaching_law = LAW,
)";

fn chain3_points(rng: &mut Rng) -> ([f64; 3], [f64; 4]) {
    (
        uniform(rng, [-2.0; 3], [2.0; 3]),
        uniform(rng, [-2.0; 4], [2.0; 4]),
    )
}

#[test]
fn chain3_with_stateful_laws_agrees() {
    type St = Chain3SlidingMode<SuperTwistingImplicit<f64>>;
    for (name, set) in [
        (
            "super_twisting_implicit",
            vec![("reaching.alpha", 3.0), ("reaching.beta", 5.0)],
        ),
        (
            "adaptive_sigma_modification",
            vec![
                ("reaching.gamma", 2.0),
                ("reaching.sigma", 3.0),
                ("reaching.k0", 1.0),
            ],
        ),
        (
            "adaptive_dead_zone",
            vec![
                ("reaching.gamma", 10.0),
                ("reaching.eps", 0.1),
                ("reaching.k_min", 0.5),
                ("reaching.k_max", 4.0),
            ],
        ),
        ("twisting", vec![("reaching.r1", 3.0), ("reaching.r2", 1.0)]),
    ] {
        let Some(mut c) = CPlant::build(&format!("chain3_{name}"), &CHAIN3.replace("LAW", name))
        else {
            return;
        };
        same_plant(&c, St::DERIVATION, St::OPS);
        c.params(&[1.5]);
        c.gain("c[0]", 12.0);
        c.gain("c[1]", 7.0);
        for (k, v) in &set {
            c.gain(k, *v);
        }
        c.init();
        let plant = Chain3 { a: 1.5 };
        let mut a = Agreement::default();
        let mut rng = Rng::new(31);
        let mut points = || chain3_points(&mut rng);
        let dt = 1e-3;
        match name {
            "super_twisting_implicit" => {
                let mut ctrl = Chain3SlidingMode::new(
                    plant,
                    [12.0, 7.0],
                    SuperTwistingImplicit::new(3.0, 5.0),
                );
                trajectory(
                    &mut a,
                    &mut c,
                    &mut ctrl,
                    &smc_rust!(Chain3SlidingMode<SuperTwistingImplicit<f64>>),
                    &mut points,
                    dt,
                );
            }
            "adaptive_sigma_modification" => {
                let mut ctrl = Chain3SlidingMode::new(
                    plant,
                    [12.0, 7.0],
                    Adaptive::sigma_modification(2.0, 3.0, 1.0),
                );
                trajectory(
                    &mut a,
                    &mut c,
                    &mut ctrl,
                    &smc_rust!(Chain3SlidingMode<Adaptive<f64>>),
                    &mut points,
                    dt,
                );
            }
            "adaptive_dead_zone" => {
                let mut ctrl = Chain3SlidingMode::new(
                    plant,
                    [12.0, 7.0],
                    Adaptive::dead_zone(10.0, 0.1).with_bounds(0.5, 4.0),
                );
                trajectory(
                    &mut a,
                    &mut c,
                    &mut ctrl,
                    &smc_rust!(Chain3SlidingMode<Adaptive<f64>>),
                    &mut points,
                    dt,
                );
            }
            _ => {
                let mut ctrl = Chain3SlidingMode::new(plant, [12.0, 7.0], Twisting::new(3.0, 1.0));
                trajectory(
                    &mut a,
                    &mut c,
                    &mut ctrl,
                    &smc_rust!(Chain3SlidingMode<Twisting<f64>>),
                    &mut points,
                    dt,
                );
            }
        }
        a.check(&format!("chain3, {name}"), F64_REL);
    }
}

#[sliding_mode(
    reaching = input_units,
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = terminal,
)]
#[derive(Clone, Copy, Debug)]
pub struct Tsm {
    pub a: f64,
}

#[sliding_mode(
    reaching = input_units,
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = nonsingular_terminal,
)]
#[derive(Clone, Copy, Debug)]
pub struct Ntsm {
    pub a: f64,
}

/// Relative degree 4: the surface polynomial λ³ + c₂λ² + c₁λ + c₀ must be Hurwitz, which both
/// sides test by Routh–Hurwitz (the C export's port of `smc_runtime::surface::is_hurwitz`).
#[sliding_mode(
    reaching = input_units,
    state(x1, x2, x3, x4),
    input(u),
    der(x1) = x2,
    der(x2) = x3,
    der(x3) = x4,
    der(x4) = b * u - a * x1.sin(),
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain4 {
    pub a: f64,
    pub b: f64,
}

const CHAIN4: &str = "
sliding_mode Chain4(
    reaching = input_units,
    params(a, b),
    state(x1, x2, x3, x4),
    input(u),
    der(x1) = x2,
    der(x2) = x3,
    der(x3) = x4,
    der(x4) = b * u - a * x1.sin(),
    reaching_law = sign,
)";

#[test]
fn hurwitz_surfaces_agree() {
    let Some(mut c) = CPlant::build("chain4", CHAIN4) else {
        return;
    };
    type T = Chain4SlidingMode<Sign<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let plant = Chain4 { a: 0.5, b: 2.0 };
    c.params(&[plant.a, plant.b]);
    c.gain("reaching.k", 3.0);
    let mut a = Agreement::default();
    let mut rng = Rng::new(71);
    let (x, yd) = ([0.1, -0.2, 0.05, 0.3], [0.0; 5]);
    let set = |c: &mut CPlant, cs: [f64; 3]| {
        for (i, v) in cs.iter().enumerate() {
            c.gain(&format!("c[{i}]"), *v);
        }
    };
    // λ³ + c₂λ² + c₁λ + c₀ with c_i > 0 is Hurwitz iff c₂c₁ > c₀: the boundary, both sides of
    // it, and random positive coefficients (about half of them not Hurwitz).
    let mut cases = vec![
        [6.0, 11.0, 6.0],
        [1.0, 1.0, 1.0],
        [2.0, 1.0, 1.0],
        [0.999, 1.0, 1.0],
        [-1.0, 11.0, 6.0],
    ];
    for _ in 0..POINTS / 4 {
        cases.push(uniform(&mut rng, [0.01; 3], [20.0; 3]));
    }
    let mut refused = 0;
    for cs in cases {
        set(&mut c, cs);
        let mut ctrl = T::new(plant, cs, Sign::new(3.0));
        let u = ctrl.step(&x, &yd, 1e-3);
        let r = fault_code(ctrl.fault());
        let hurwitz = smc_runtime::surface::is_hurwitz(&cs);
        assert_eq!(r == 0, cs.iter().all(|v| *v > 0.0) && hurwitz, "{cs:?}");
        refused += usize::from(r != 0);
        let (k, uc) = c.control_checked(&x, &yd, 0.0);
        a.code(&format!("c = {cs:?}"), k, r);
        if r == 0 {
            a.value("control_checked", uc, u);
        }
    }
    assert!(refused > 20, "non-Hurwitz surfaces were met: {refused}");
    a.check("chain of four, Hurwitz surfaces", F64_REL);
}

const TERMINAL: &str = "
sliding_mode NAME(
    reaching = input_units,
    params(a),
    state(x, v),
    input(u),
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = SURFACE,
    reaching_law = LAW,
)";

fn terminal_points(rng: &mut Rng, k: &mut usize) -> ([f64; 2], [f64; 3]) {
    *k += 1;
    let mut x = uniform(rng, [-1.0, -1.0], [1.0, 1.0]);
    let yd = uniform(rng, [-0.5, -0.5, -0.5], [0.5, 0.5, 0.5]);
    // The singular and limit points: e = 0 (terminal: singular unless ė = 0 too).
    match *k % 7 {
        2 => x[0] = yd[0],
        4 => {
            x[0] = yd[0];
            x[1] = yd[1];
        }
        _ => {}
    }
    (x, yd)
}

#[test]
fn terminal_surfaces_agree() {
    let Some(mut c) = CPlant::build(
        "tsm",
        &TERMINAL
            .replace("NAME", "Tsm")
            .replace("SURFACE", "terminal")
            .replace("LAW", "saturation"),
    ) else {
        return;
    };
    type T = TsmSlidingMode<Saturation<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    c.params(&[0.8]);
    c.gain("c[0]", 2.0);
    c.gain("reaching.k", 3.0);
    c.gain("reaching.eps", 0.05);
    let mut ctrl = TsmSlidingMode::new(Tsm { a: 0.8 }, [2.0], Saturation::new(3.0, 0.05));
    let mut a = Agreement::default();
    let (mut rng, mut k) = (Rng::new(41), 0);
    for _ in 0..POINTS {
        let (x, yd) = terminal_points(&mut rng, &mut k);
        let u = ctrl.step(&x, &yd, 1e-3);
        let (kc, uc) = c.control_checked(&x, &yd, 0.0);
        a.code("control_checked", kc, fault_code(ctrl.fault()));
        if ctrl.fault().is_none() {
            a.value("control_checked", uc, u);
            a.value("control", c.control(&x, &yd, 0.0), u);
            a.value(
                "lyapunov_dot",
                c.lyapunov_dot(&x, &yd, u),
                ctrl.lyapunov_dot(&x, &yd, u),
            );
        }
        a.value("lyapunov", c.lyapunov(&x, &yd), ctrl.lyapunov(&x, &yd));
    }
    // An exponent outside 0 < γ < 1 (index 2).
    let (x, yd) = ([0.3, -0.2], [0.1, 0.0, 0.0]);
    let refused = invalid_parameter(&mut a, &mut c, "exponent", 0.6, &x, &yd, 0.0, &mut |v| {
        let mut bad =
            TsmSlidingMode::new(Tsm { a: 0.8 }, [2.0], Saturation::new(3.0, 0.05)).with_exponent(v);
        bad.step(&x, &yd, 1e-3);
        fault_code(bad.fault())
    });
    assert_eq!(refused, INVALID.len());
    a.check("terminal surface, saturation", F64_REL);

    let Some(mut c) = CPlant::build(
        "ntsm",
        &TERMINAL
            .replace("NAME", "Ntsm")
            .replace("SURFACE", "nonsingular_terminal")
            .replace("LAW", "adaptive_plestan"),
    ) else {
        return;
    };
    type N = NtsmSlidingMode<Adaptive<f64>>;
    same_plant(&c, N::DERIVATION, N::OPS);
    c.params(&[0.8]);
    c.gain("c[0]", 2.0);
    for (k, v) in [
        ("reaching.k_bar", 200.0),
        ("reaching.eps", 0.01),
        ("reaching.mu", 0.1),
        ("reaching.k_min", 0.5),
        ("reaching.k_max", 50.0),
    ] {
        c.gain(k, v);
    }
    c.init();
    let mut ctrl = NtsmSlidingMode::new(
        Ntsm { a: 0.8 },
        [2.0],
        Adaptive::plestan(200.0, 0.01, 0.1).with_bounds(0.5, 50.0),
    );
    let mut a = Agreement::default();
    let (mut rng, mut k) = (Rng::new(43), 0);
    let mut points = || terminal_points(&mut rng, &mut k);
    trajectory(&mut a, &mut c, &mut ctrl, &smc_rust!(N), &mut points, 1e-3);
    a.check("non-singular terminal surface, adaptive (Plestan)", F64_REL);
}

#[sliding_mode(
    reaching = input_units,
    state(theta, omega),
    input(i),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega) / j,
    surface = integral,
)]
#[derive(Clone, Copy, Debug)]
pub struct ServoIntegral {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
}

#[test]
fn integral_surface_agrees() {
    let text = plant_file("servo")
        .replace("sliding_mode Servo(", "sliding_mode ServoIntegral(")
        .replace(
            "reaching_law = saturation,",
            "surface = integral,\n    reaching_law = constant_proportional,",
        );
    let Some(mut c) = CPlant::build("servo_integral", &text) else {
        return;
    };
    use smc_runtime::reaching::ConstantProportional;
    type T = ServoIntegralSlidingMode<ConstantProportional<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    c.params(&[SERVO.j, SERVO.b, SERVO.kt]);
    c.gain("c[0]", 50.0);
    c.gain("lambda", 20.0);
    c.gain("reaching.k", 1.0);
    c.gain("reaching.q", 30.0);
    c.init();
    let plant = ServoIntegral {
        j: SERVO.j,
        b: SERVO.b,
        kt: SERVO.kt,
    };
    let mut ctrl = T::new(plant, [50.0], ConstantProportional::new(1.0, 30.0)).with_lambda(20.0);
    let mut a = Agreement::default();
    let mut rng = Rng::new(47);
    let mut points = || servo_points(&mut rng);
    trajectory(&mut a, &mut c, &mut ctrl, &smc_rust!(T), &mut points, 5e-5);
    // λ (index 2) and the reaching law's q (index 3; q = 0 is a valid law).
    let (x, yd) = servo_points(&mut rng);
    let fresh = T::new(plant, [50.0], ConstantProportional::new(1.0, 30.0)).with_lambda(20.0);
    let refused = invalid_parameter(&mut a, &mut c, "lambda", 20.0, &x, &yd, 5e-5, &mut |v| {
        let mut bad = fresh.with_lambda(v);
        bad.step(&x, &yd, 5e-5);
        fault_code(bad.fault())
    });
    assert_eq!(refused, INVALID.len());
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "reaching.q",
        30.0,
        &x,
        &yd,
        5e-5,
        &mut |v| {
            let mut bad = fresh;
            bad.reaching.q = v;
            bad.step(&x, &yd, 5e-5);
            fault_code(bad.fault())
        },
    );
    assert_eq!(refused, 3, "q < 0, NaN and ∞ are refused, q = ±0 is not");
    a.check("integral surface, constant + proportional", F64_REL);
}

#[backstepping(
    state(x1, x2, x3, x4),
    input(u),
    der(x1) = x2 + p1 * x1 * x1,
    der(x2) = x3 + p2 * x1.sin() * x2,
    der(x3) = x4 + p3 * x2.sin() * x3,
    der(x4) = u * (1.0 + 0.1 * x1.cos()) + p4 * x4 * x1,
)]
#[derive(Clone, Copy, Debug)]
pub struct Bench4 {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub p4: f64,
}

const BENCH4: &str = "
backstepping Bench4(
    params(p1, p2, p3, p4),
    state(x1, x2, x3, x4),
    input(u),
    der(x1) = x2 + p1 * x1 * x1,
    der(x2) = x3 + p2 * x1.sin() * x2,
    der(x3) = x4 + p3 * x2.sin() * x3,
    der(x4) = u * (1.0 + 0.1 * x1.cos()) + p4 * x4 * x1,
)";

#[test]
fn benchmark_chain_agrees() {
    let Some(mut c) = CPlant::build("bench4", BENCH4) else {
        return;
    };
    same_plant(&c, Bench4Backstepping::DERIVATION, Bench4Backstepping::OPS);
    let p = [0.3, -0.2, 0.25, 0.1];
    let k = [2.0, 3.0, 4.0, 5.0];
    c.params(&p);
    for (i, ki) in k.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *ki);
    }
    let ctrl = Bench4Backstepping::new(
        Bench4 {
            p1: p[0],
            p2: p[1],
            p3: p[2],
            p4: p[3],
        },
        k,
    );
    let mut a = Agreement::default();
    let mut rng = Rng::new(53);
    for _ in 0..POINTS {
        let x = uniform(&mut rng, [-1.0; 4], [1.0; 4]);
        let yd = uniform(&mut rng, [-1.0; 5], [1.0; 5]);
        analytic_point!(a, c, ctrl, x, yd);
    }
    a.check("benchmark chain n = 4", F64_REL);
}

// ---------------------------------------------------------------------------------------------
// float = f32 (tests/sliding_mode_f32): the C `float` export against the Rust f32 controller
// (the same f32 operations), and against the f64 controller within the error budgets
// tests/sliding_mode_f32.rs uses for the Rust f32 controller.

#[sliding_mode(
    reaching = input_units,
    state(theta, omega),
    input(i),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega) / j,
    float = f32,
)]
#[derive(Clone, Copy, Debug)]
pub struct Servo32 {
    pub j: f32,
    pub b: f32,
    pub kt: f32,
}

#[sliding_mode(
    reaching = input_units,
    state(x1, x2, x3),
    input(u),
    der(x1) = x2,
    der(x2) = x3 + x1.sin(),
    der(x3) = (2.0 + x1.cos()) * u - a * x3,
    float = f32,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain32 {
    pub a: f32,
}

fn f32s<const N: usize>(a: [f64; N]) -> [f32; N] {
    a.map(|v| v as f32)
}

fn widen<const N: usize>(a: [f32; N]) -> [f64; N] {
    a.map(f64::from)
}

#[test]
fn servo_f32_agrees_within_the_f32_budgets() {
    let text = plant_file("servo")
        .replace("sliding_mode Servo(", "sliding_mode Servo32(")
        .replace(
            "reaching_law = saturation,",
            "reaching_law = saturation,\n    float = f32,",
        );
    let Some(mut c) = CPlant::build("servo32", &text) else {
        return;
    };
    type T = Servo32SlidingMode<Saturation<f32>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let (j, b, kt, k, eps) = (SERVO.j, SERVO.b, SERVO.kt, 5.0, 0.05);
    c.params(&[j, b, kt]);
    c.gain("c[0]", 50.0);
    c.gain("reaching.k", k);
    c.gain("reaching.eps", eps);
    let p32 = Servo32 {
        j: j as f32,
        b: b as f32,
        kt: kt as f32,
    };
    let mut c32 = T::new(p32, [50.0], Saturation::new(k as f32, eps as f32));
    let mut c64 = ServoSlidingMode::new(SERVO, [50.0], Saturation::new(k, eps));
    let ulp = f64::from(f32::EPSILON);
    let (mut a, mut rng, mut worst_budget) = (Agreement::default(), Rng::new(41), 0.0f64);
    for _ in 0..POINTS {
        let x = uniform(&mut rng, [-1.0, -50.0], [1.0, 50.0]);
        let yd = uniform(&mut rng, [-1.0, -20.0, -1e3], [1.0, 20.0, 1e3]);
        let (x32, yd32) = (f32s(x), f32s(yd));
        let (xw, ydw) = (widen(x32), widen(yd32));
        let u32 = f64::from(c32.step(&x32, &yd32, 1e-4));
        let uc = c.control(&xw, &ydw, 0.0);
        a.value("control (f32)", uc, u32);
        a.value(
            "lyapunov (f32)",
            c.lyapunov(&xw, &ydw),
            f64::from(c32.lyapunov(&x32, &yd32)),
        );
        // The budget of tests/sliding_mode_f32.rs for u against the f64 controller.
        let s_tol = 4.0 * ulp * (x[1].abs() + yd[1].abs() + 50.0 * (x[0].abs() + yd[0].abs()));
        let ueq_tol = 8.0
            * ulp
            * (j / kt * (yd[2].abs() + 50.0 * (x[1].abs() + yd[1].abs())) + b / kt * x[1].abs());
        let u_tol = ueq_tol + 4.0 * ulp * k + k / eps * s_tol;
        let u64 = c64.step(&x, &yd, 1e-4);
        worst_budget = worst_budget.max((uc - u64).abs() / u_tol);
    }
    eprintln!("servo f32: |u_C − u_f64| at most {worst_budget:.3} of the f32 test's budget");
    assert!(worst_budget <= 1.0);
    // f32: the same f32 operations; glibc's and libm's f32 functions are not called here.
    a.check("servo, f32", 4.0 * f64::from(f32::EPSILON));
}

#[test]
fn chain_f32_agrees_within_the_f32_budgets() {
    let text = CHAIN3.replace("Chain3(", "Chain32(").replace(
        "reaching_law = LAW,",
        "reaching_law = sign,\n    float = f32,",
    );
    let Some(mut c) = CPlant::build("chain32", &text) else {
        return;
    };
    type T = Chain32SlidingMode<Sign<f32>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    c.params(&[1.5]);
    c.gain("c[0]", 12.0);
    c.gain("c[1]", 7.0);
    c.gain("reaching.k", 1.0);
    let mut c32 = T::new(Chain32 { a: 1.5 }, [12.0, 7.0], Sign::new(1.0));
    let c64 = Chain3SlidingMode::new(Chain3 { a: 1.5 }, [12.0, 7.0], Sign::new(1.0));
    let (mut a, mut rng, mut worst_budget) = (Agreement::default(), Rng::new(42), 0.0f64);
    for _ in 0..POINTS {
        let x: [f64; 3] = uniform(&mut rng, [-2.0; 3], [2.0; 3]);
        let yd: [f64; 4] = uniform(&mut rng, [-2.0; 4], [2.0; 4]);
        let (x32, yd32) = (f32s(x), f32s(yd));
        let (xw, ydw) = (widen(x32), widen(yd32));
        let u32 = f64::from(c32.step(&x32, &yd32, 1e-3));
        let uc = c.control(&xw, &ydw, 0.0);
        a.value("control (f32)", uc, u32);
        a.value(
            "lyapunov (f32)",
            c.lyapunov(&xw, &ydw),
            f64::from(c32.lyapunov(&x32, &yd32)),
        );
        // tests/sliding_mode_f32.rs: |Δs| ≤ 2e-5, |Δu_eq| ≤ 5e-5 against f64; u = u_eq − sign(s)
        // where the sign of s is the same.
        let s = c64.surface(&x, &yd);
        if s.abs() > 2e-5 {
            let u64 = c64.equivalent_control(&x, &yd) - s.signum();
            worst_budget = worst_budget.max((uc - u64).abs() / 5e-5);
        }
    }
    eprintln!("chain f32: |u_C − u_f64| at most {worst_budget:.3} of the f32 test's budget");
    assert!(worst_budget <= 1.0);
    a.check("chain, f32", 64.0 * f64::from(f32::EPSILON));
}

// ---------------------------------------------------------------------------------------------
// Golden files: the servo's exported header and source, as a reviewer (and a firmware team)
// reads them. Regenerate with `INSTA_UPDATE=always cargo test --test c_export golden` and read
// the diff.

fn servo_export() -> smc_codegen::c::Export {
    let pf = smc_cli::parse_plant(&plant_file("servo")).expect("the servo plant file");
    let d = smc_cli::derive(&pf).expect("derives");
    smc_cli::export_c(&pf, &d, "servo.smc").expect("exports")
}

#[test]
fn golden_servo_header() {
    insta::assert_snapshot!("servo_h", servo_export().header);
}

#[test]
fn golden_servo_source() {
    insta::assert_snapshot!("servo_c", servo_export().source);
}

#[test]
fn export_is_deterministic() {
    let first = servo_export();
    for _ in 0..3 {
        let again = servo_export();
        assert_eq!(again.header, first.header);
        assert_eq!(again.source, first.source);
    }
}

// ---------------------------------------------------------------------------------------------
// Tour G: the two-link arm (multi-input block backstepping).

#[backstepping(
    state([q1, q2], [w1, w2]),
    input(t1, t2),
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = (a3 * (t1 + a2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - b1 * q1.cos() - b2 * (q1 + q2).cos())
        - (a3 + a2 * q2.cos()) * (t2 - a2 * q2.sin() * w1 * w1 - b2 * (q1 + q2).cos()))
        / ((a1 + 2.0 * a2 * q2.cos()) * a3 - (a3 + a2 * q2.cos()) * (a3 + a2 * q2.cos())),
    der(w2) = ((a1 + 2.0 * a2 * q2.cos()) * (t2 - a2 * q2.sin() * w1 * w1 - b2 * (q1 + q2).cos())
        - (a3 + a2 * q2.cos()) * (t1 + a2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - b1 * q1.cos() - b2 * (q1 + q2).cos()))
        / ((a1 + 2.0 * a2 * q2.cos()) * a3 - (a3 + a2 * q2.cos()) * (a3 + a2 * q2.cos())),
)]
#[derive(Clone, Copy, Debug)]
pub struct Arm {
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub b1: f64,
    pub b2: f64,
}

/// The code of a multi-input checked result.
fn code2(r: Result<[f64; 2], smc_runtime::ControlError>) -> i32 {
    code(r.map(|u| u[0]))
}

#[test]
fn arm_agrees() {
    let Some(mut c) = CPlant::build("arm", &plant_file("arm")) else {
        return;
    };
    same_plant(&c, ArmBackstepping::DERIVATION, ArmBackstepping::OPS);
    let gains = [10.0, 10.0, 20.0, 20.0];
    for (i, k) in gains.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    let mut a = Agreement::default();
    let mut rng = Rng::new(21);
    // The tour's arm, and one whose det M vanishes at q2 = 0 (SingularGain { index: 2 }).
    for plant in [
        Arm {
            a1: 1.667,
            a2: 0.5,
            a3: 0.333,
            b1: 14.715,
            b2: 4.905,
        },
        Arm {
            a1: 1.04,
            a2: 0.2,
            a3: 1.0,
            b1: 1.0,
            b2: 1.0,
        },
    ] {
        c.params(&[plant.a1, plant.a2, plant.a3, plant.b1, plant.b2]);
        let ctrl = ArmBackstepping::new(plant, gains);
        for k in 0..POINTS / 2 {
            let mut x = uniform(&mut rng, [-3.0, -3.0, -5.0, -5.0], [3.0, 3.0, 5.0, 5.0]);
            if k % 10 == 0 {
                x[1] = 0.0; // the singular state of the second arm
            }
            let yd = uniform(&mut rng, [-2.0; 6], [2.0; 6]);
            let u = ctrl.control(&x, &yd);
            for (cv, rv) in c.controls(&x, &yd, 0.0).iter().zip(&u) {
                a.value("control", *cv, *rv);
            }
            let (kc, uc) = c.controls_checked(&x, &yd, 0.0);
            let rust = ctrl.control_checked(&x, &yd);
            a.code("control_checked", kc, code2(rust));
            if let Ok(ur) = rust {
                for (cv, rv) in uc.iter().zip(&ur) {
                    a.value("control_checked", *cv, *rv);
                }
            }
            a.value("lyapunov", c.lyapunov(&x, &yd), ctrl.lyapunov(&x, &yd));
            let v = uniform(&mut rng, [-50.0; 2], [50.0; 2]);
            a.value(
                "lyapunov_dot",
                c.lyapunov_dot_inputs(&x, &yd, &v),
                ctrl.lyapunov_dot(&x, &yd, &v),
            );
        }
        for bad in [f64::NAN, f64::INFINITY] {
            for i in 0..10 {
                let mut x = [0.3; 4];
                let mut yd = [0.1; 6];
                if i < 4 {
                    x[i] = bad;
                } else {
                    yd[i - 4] = bad;
                }
                let (kc, _) = c.controls_checked(&x, &yd, 0.0);
                a.code("non-finite input", kc, code2(ctrl.control_checked(&x, &yd)));
            }
        }
        // An invalid gain k_4: InvalidGain { index: 4 } on both sides.
        let (x, yd) = ([0.3; 4], [0.1; 6]);
        let refused = invalid_parameter(&mut a, &mut c, "k[3]", gains[3], &x, &yd, 0.0, &mut |v| {
            let mut bad = ctrl;
            bad.gains[3] = v;
            code2(bad.control_checked(&x, &yd))
        });
        assert_eq!(refused, INVALID.len());
    }
    assert!(
        a.faults > 50,
        "the singular arm must be met: {} faults",
        a.faults
    );
    a.check("arm", F64_REL);
}

// ---------------------------------------------------------------------------------------------
// Multi-input sliding mode (tests/sliding_mode_arm.rs): the decoupling matrix B(x) solved at
// run time, by `smc_runtime::__private::solve_arrays` in Rust and its C port in the export.
// The two-joint arm (B = M(q)⁻¹), and the coupled plant `ẋ1 = u1 + x1 u2`, `ẋ2 = x1 u1 + u2`
// (B = [[1, x1], [x1, 1]], singular at x1 = ±1) with a linear and an integral surface.

#[sliding_mode(
    state(q1, q2, w1, w2),
    input(t1, t2),
    output(q1, q2),
    reaching = normalized,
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
pub struct TwoJointArm {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub g1: f64,
    pub g2: f64,
}

const TWO_JOINT_ARM: &str = "
sliding_mode TwoJointArm(
    params(p1, p2, p3, g1, g2),
    state(q1, q2, w1, w2),
    input(t1, t2),
    output(q1, q2),
    reaching = normalized,
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = (p3 * (t1 + p2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - g1 * q1.cos() - g2 * (q1 + q2).cos())
        - (p3 + p2 * q2.cos()) * (t2 - p2 * q2.sin() * w1 * w1 - g2 * (q1 + q2).cos()))
        / (p1 * p3 - p3 * p3 - p2 * p2 * q2.cos() * q2.cos()),
    der(w2) = ((p1 + 2.0 * p2 * q2.cos()) * (t2 - p2 * q2.sin() * w1 * w1 - g2 * (q1 + q2).cos())
        - (p3 + p2 * q2.cos()) * (t1 + p2 * q2.sin() * (2.0 * w1 * w2 + w2 * w2) - g1 * q1.cos() - g2 * (q1 + q2).cos()))
        / (p1 * p3 - p3 * p3 - p2 * p2 * q2.cos() * q2.cos()),
    reaching_law = LAW,
)";

/// Links of 1 kg and 1 m (tests/sliding_mode_arm.rs), and an arm whose det M vanishes at
/// q2 = 0 (p3 (p1 − p3) = p2²): there B = M⁻¹ overflows or is refused.
const TWO_JOINT_ARMS: [TwoJointArm; 2] = [
    TwoJointArm {
        p1: 1.0 / 12.0 + 1.0 / 12.0 + 0.25 + 1.25,
        p2: 0.5,
        p3: 1.0 / 12.0 + 0.25,
        g1: 1.5 * 9.81,
        g2: 0.5 * 9.81,
    },
    TwoJointArm {
        p1: 1.04,
        p2: 0.2,
        p3: 1.0,
        g1: 1.0,
        g2: 1.0,
    },
];

fn arm_params(c: &mut CPlant, p: &TwoJointArm) {
    c.params(&[p.p1, p.p2, p.p3, p.g1, p.g2]);
}

/// Random states, one in ten at q2 = 0 (where the second arm is singular), the others with
/// 0.1 ≤ |q2| ≤ 3: near q2 = 0, det M = p3 (p1 − p3) − p2² cos² q2 of the second arm cancels,
/// and the last-bit differences of glibc's and the libm crate's cos (the only difference of the
/// two computations) grow by 1/q2² (to 2·10⁻¹³ at |q2| = 0.02), past what the comparison can
/// tell from a real one.
fn arm_point(rng: &mut Rng, k: usize) -> ([f64; 4], [f64; 6]) {
    let mut x = uniform(rng, [-3.0, 0.1, -2.0, -2.0], [3.0, 3.0, 2.0, 2.0]);
    if rng.uniform_in(-1.0, 1.0) < 0.0 {
        x[1] = -x[1];
    }
    if k.is_multiple_of(10) {
        x[1] = 0.0;
    }
    (x, uniform(rng, [-1.0; 6], [1.0; 6]))
}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    output(x1, x2),
    reaching = normalized,
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupled {}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    output(x1, x2),
    reaching = normalized,
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
    surface = integral,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledIntegral {}

/// `NAME` and `SURFACE` (`linear` or `integral`) and `LAW` filled in by the tests.
const COUPLED: &str = "
sliding_mode NAME(
    state(x1, x2),
    input(u1, u2),
    output(x1, x2),
    reaching = normalized,
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
    surface = SURFACE,
    reaching_law = LAW,
)";

/// Random states, one in six exactly on the singularity x1 = ±1, one in six within 10⁻⁹ of it
/// (Hadamard ratio ≈ 10⁻⁹ < √ε: refused), one in six within 10⁻⁷ (≈ 10⁻⁷: accepted), one in
/// six with |ẏd| = 10³⁰⁵ near the singularity (the solve overflows: NON_FINITE_OUTPUT).
fn coupled_point(rng: &mut Rng, k: usize) -> ([f64; 2], [f64; 4]) {
    let mut x = uniform(rng, [-2.0, -2.0], [2.0, 2.0]);
    let mut yd = uniform(rng, [-1.0; 4], [1.0; 4]);
    let side = if rng.uniform_in(-1.0, 1.0) < 0.0 {
        -1.0
    } else {
        1.0
    };
    match k % 6 {
        0 => x[0] = side,
        1 => x[0] = side * (1.0 - 1e-9),
        2 => x[0] = side * (1.0 - 1e-7),
        3 => {
            x[0] = side * 0.9999;
            yd[1] = side * 1e305;
        }
        _ => {}
    }
    (x, yd)
}

/// `step` of a multi-input controller: the inputs and the fault's code.
type StepsFn<C, const N: usize, const R: usize, const M: usize> =
    dyn Fn(&mut C, &[f64; N], &[f64; R], f64) -> ([f64; M], i32);
/// `lyapunov_dot` of a multi-input controller.
type DotsFn<C, const N: usize, const R: usize, const M: usize> =
    dyn Fn(&C, &[f64; N], &[f64; R], &[f64; M]) -> f64;

/// The Rust multi-input controller's methods, as the comparison needs them.
struct RustInputs<'a, C, const N: usize, const R: usize, const M: usize> {
    step: &'a StepsFn<C, N, R, M>,
    lyapunov: &'a ReadFn<C, N, R>,
    lyapunov_dot: &'a DotsFn<C, N, R, M>,
}

/// `RustInputs` for a multi-input sliding-mode controller `$ty`.
macro_rules! smc_inputs {
    ($ty:ty) => {
        RustInputs {
            step: &|c: &mut $ty, x, yd, dt| {
                let u = c.step(x, yd, dt);
                (u, fault_code(c.fault()))
            },
            lyapunov: &|c: &$ty, x, yd| c.lyapunov(x, yd),
            lyapunov_dot: &|c: &$ty, x, yd, u| c.lyapunov_dot(x, yd, *u),
        }
    };
}

/// A multi-input stateless controller at random points: C `control_checked`'s code against the
/// fault of Rust `step`, C `control` and `control_checked` against its value, V, and V̇ with
/// input `v`. Returns the fault's code.
fn inputs_point<C, const N: usize, const R: usize, const M: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    ctrl: &mut C,
    rust: &RustInputs<'_, C, N, R, M>,
    (x, yd, v): ([f64; N], [f64; R], [f64; M]),
) -> i32 {
    let (u, fault) = (rust.step)(ctrl, &x, &yd, 1e-3);
    let (kc, uc) = c.controls_checked(&x, &yd, 0.0);
    a.code("control_checked", kc, fault);
    let cu = c.controls(&x, &yd, 0.0);
    if fault == 0 {
        for j in 0..M {
            a.value("control_checked", uc[j], u[j]);
            a.value("control", cu[j], u[j]);
        }
    } else {
        // u untouched by control_checked; NaN from control.
        assert!(uc.iter().chain(&cu).all(|v| v.is_nan()), "{uc:?} {cu:?}");
    }
    a.value(
        "lyapunov",
        c.lyapunov(&x, &yd),
        (rust.lyapunov)(ctrl, &x, &yd),
    );
    a.value(
        "lyapunov_dot",
        c.lyapunov_dot_inputs(&x, &yd, &v),
        (rust.lyapunov_dot)(ctrl, &x, &yd, &v),
    );
    fault
}

#[test]
fn two_joint_arm_sliding_mode_agrees() {
    let Some(mut c) = CPlant::build("two_joint_arm", &TWO_JOINT_ARM.replace("LAW", "saturation"))
    else {
        return;
    };
    type T = TwoJointArmSlidingMode<Saturation<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let (cs, laws) = (
        [5.0, 8.0],
        [Saturation::new(40.0, 0.1), Saturation::new(30.0, 0.05)],
    );
    c.gain("c[0]", cs[0]);
    c.gain("c[1]", cs[1]);
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].k"), l.k);
        c.gain(&format!("reaching[{j}].eps"), l.eps);
    }
    let mut a = Agreement::default();
    let mut rng = Rng::new(61);
    let mut codes = std::collections::BTreeMap::new();
    for plant in TWO_JOINT_ARMS {
        arm_params(&mut c, &plant);
        let mut ctrl = T::new(plant, cs, laws);
        for k in 0..POINTS / 2 {
            let (x, yd) = arm_point(&mut rng, k);
            let v = uniform(&mut rng, [-50.0; 2], [50.0; 2]);
            let f = inputs_point(&mut a, &mut c, &mut ctrl, &smc_inputs!(T), (x, yd, v));
            *codes.entry(f).or_insert(0usize) += 1;
        }
        non_finite_inputs(&mut a, &mut c, |x: &[f64; 4], yd: &[f64; 6]| {
            let mut fresh = T::new(plant, cs, laws);
            let _ = fresh.step(x, yd, 1e-3);
            fault_code(fresh.fault())
        });
    }
    eprintln!("two-joint arm: control_checked codes (code: count) {codes:?}");
    // B = M⁻¹ = adj M / det M: its first row, [p3, −(p3 + p2 cos q2)]/det M, is the one of
    // smaller norm (p1 > p3), so the singular arm reports row 1.
    assert!(
        codes.get(&1).is_some_and(|&n| n > 10),
        "the singular arm must be met: {codes:?}"
    );
    a.check("two-joint arm, sliding mode, saturation", F64_REL);
}

/// NaN and ±∞ in each entry of x and yd of a multi-input design: the same codes.
fn non_finite_inputs<const N: usize, const R: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    rust: impl Fn(&[f64; N], &[f64; R]) -> i32,
) {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..N + R {
            let mut x = [0.3; N];
            let mut yd = [0.1; R];
            if i < N {
                x[i] = bad;
            } else {
                yd[i - N] = bad;
            }
            let (k, _) = c.controls_checked(&x, &yd, 1e-3);
            a.code("non-finite input", k, rust(&x, &yd));
        }
    }
}

#[test]
fn coupled_singular_decoupling_agrees() {
    let text = COUPLED
        .replace("NAME", "Coupled")
        .replace("SURFACE", "linear")
        .replace("LAW", "sign");
    let Some(mut c) = CPlant::build("coupled", &text) else {
        return;
    };
    type T = CoupledSlidingMode<Sign<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let laws = [Sign::new(1.0), Sign::new(2.5)];
    c.gain("reaching[0].k", 1.0);
    c.gain("reaching[1].k", 2.5);
    let mut ctrl = T::new(Coupled {}, [], laws);
    let mut a = Agreement::default();
    let mut rng = Rng::new(62);
    let mut singular = [0usize; 3];
    for k in 0..POINTS {
        let (x, yd) = coupled_point(&mut rng, k);
        let v = uniform(&mut rng, [-5.0; 2], [5.0; 2]);
        match inputs_point(&mut a, &mut c, &mut ctrl, &smc_inputs!(T), (x, yd, v)) {
            f @ (1 | 2) => singular[f as usize - 1] += 1,
            -2 => singular[2] += 1,
            _ => {}
        }
    }
    eprintln!(
        "coupled: SingularGain {{ index: 1 }} {}×, {{ index: 2 }} {}×, NonFiniteOutput {}×",
        singular[0], singular[1], singular[2]
    );
    // Both rows of B have the norm 1 + |x1|: the first of equal norms is reported, as in Rust.
    assert!(
        singular[0] > 100 && singular[2] > 100,
        "the faults were met: {singular:?}"
    );
    non_finite_inputs(&mut a, &mut c, |x: &[f64; 2], yd: &[f64; 4]| {
        let mut fresh = T::new(Coupled {}, [], laws);
        let _ = fresh.step(x, yd, 1e-3);
        fault_code(fresh.fault())
    });
    // The threshold is a gain: at 0.5, x1 = 0.6 (η = 0.64/1.36 = 0.47) is refused.
    c.gain("min_conditioning", 0.5);
    ctrl.min_conditioning = 0.5;
    for x1 in [0.5, 0.6, -0.6] {
        let (x, yd) = ([x1, 0.1], [0.2, 0.1, -0.3, 0.4]);
        let _ = ctrl.step(&x, &yd, 1e-3);
        a.code(
            "min_conditioning",
            c.controls_checked(&x, &yd, 0.0).0,
            fault_code(ctrl.fault()),
        );
    }
    a.check("coupled, singular B, sign", F64_REL);
}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    output(x1, x2),
    reaching = normalized,
    der(x1) = u1 + x1 * u2,
    der(x2) = (x1 * u1 + u2) / d,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledScaled {
    pub d: f64,
}

/// The weakest row of a refused B, as the Rust solve reports it: with `ẋ2 = (x1 u1 + u2)/d`,
/// B = [[1, x1], [x1/d, 1/d]] is singular at x1 = ±1, its second row the smaller for d > 1
/// and the larger for d < 1 (which `decoupling::weakest_row` ignores: it compares unit rows);
/// d = 0 makes the second row infinite and d = NaN makes it NaN (named at once).
#[test]
fn weakest_row_agrees() {
    let text = COUPLED
        .replace("NAME", "CoupledScaled")
        .replace("SURFACE", "linear")
        .replace("LAW", "saturation")
        .replace("state(", "params(d),\n    state(")
        .replace("der(x2) = x1 * u1 + u2,", "der(x2) = (x1 * u1 + u2) / d,");
    let Some(mut c) = CPlant::build("coupled_scaled", &text) else {
        return;
    };
    type T = CoupledScaledSlidingMode<Saturation<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let laws = [Saturation::new(1.0, 0.1), Saturation::new(2.0, 0.2)];
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].k"), l.k);
        c.gain(&format!("reaching[{j}].eps"), l.eps);
    }
    let mut a = Agreement::default();
    let mut rng = Rng::new(68);
    let mut codes = std::collections::BTreeMap::new();
    for d in [2.0, 0.5, 0.0, f64::NAN] {
        c.params(&[d]);
        let mut ctrl = T::new(CoupledScaled { d }, [], laws);
        for k in 0..POINTS / 4 {
            let (x, yd) = coupled_point(&mut rng, k);
            let v = uniform(&mut rng, [-5.0; 2], [5.0; 2]);
            let f = inputs_point(&mut a, &mut c, &mut ctrl, &smc_inputs!(T), (x, yd, v));
            *codes.entry((d.to_string(), f)).or_insert(0usize) += 1;
        }
    }
    eprintln!("coupled, scaled: (d, code): count {codes:?}");
    // The refused row does not depend on the rows' scale (d): at x1 = ±1 the two rows are
    // collinear and the first is named, whatever d; with d = 0 or NaN row 2 is not finite.
    for (d, row) in [("2", 1), ("0.5", 1), ("0", 2), ("NaN", 2)] {
        assert!(
            codes.get(&(d.to_string(), row)).is_some_and(|&n| n > 50),
            "d = {d} refuses row {row}: {codes:?}"
        );
    }
    a.check("coupled, scaled rows, saturation", F64_REL);
}

#[sliding_mode(
    state(x1, x2),
    input(u1, u2),
    output(x1, x2),
    reaching = normalized,
    der(x1) = u1 + x1 * u2,
    der(x2) = x1 * u1 + u2,
    float = f32,
)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupled32 {}

/// `float = f32`: the C `float` export against the Rust f32 controller (the same f32
/// operations, no transcendental function), the default `min_conditioning` = √ε of f32
/// (3.5·10⁻⁴) included: x1 within 10⁻⁷ of ±1 is refused here, unlike in f64.
#[test]
fn coupled_f32_agrees() {
    let text = COUPLED
        .replace("NAME", "Coupled32")
        .replace("SURFACE", "linear")
        .replace("LAW", "saturation,\n    float = f32");
    let Some(mut c) = CPlant::build("coupled32", &text) else {
        return;
    };
    type T = Coupled32SlidingMode<Saturation<f32>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let laws = [Saturation::new(1.0f32, 0.1), Saturation::new(2.0, 0.2)];
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].k"), f64::from(l.k));
        c.gain(&format!("reaching[{j}].eps"), f64::from(l.eps));
    }
    let mut ctrl = T::new(Coupled32 {}, [], laws);
    let mut a = Agreement::default();
    let mut rng = Rng::new(69);
    let mut codes = std::collections::BTreeMap::new();
    for k in 0..POINTS {
        let (x, yd) = coupled_point(&mut rng, k);
        // f32 inputs, passed to C as the same f32 values; 10³⁰⁵ overflows to ∞ (NON_FINITE_INPUT).
        let (x, yd) = (f32s(x), f32s(yd));
        let v = f32s(uniform(&mut rng, [-5.0; 2], [5.0; 2]));
        let u = ctrl.step(&x, &yd, 1e-3);
        let fault = fault_code(ctrl.fault());
        *codes.entry(fault).or_insert(0usize) += 1;
        let (xw, ydw) = (widen(x), widen(yd));
        let (kc, uc) = c.controls_checked(&xw, &ydw, 0.0);
        a.code("control_checked", kc, fault);
        if fault == 0 {
            for j in 0..2 {
                a.value("control_checked (f32)", uc[j], f64::from(u[j]));
            }
        }
        a.value(
            "lyapunov (f32)",
            c.lyapunov(&xw, &ydw),
            f64::from(ctrl.lyapunov(&x, &yd)),
        );
        a.value(
            "lyapunov_dot (f32)",
            c.lyapunov_dot_inputs(&xw, &ydw, &widen(v)),
            f64::from(ctrl.lyapunov_dot(&x, &yd, v)),
        );
    }
    eprintln!("coupled, f32: codes (code: count) {codes:?}");
    assert!(codes.get(&1).is_some_and(|&n| n > 300), "{codes:?}");
    a.check("coupled, f32", 4.0 * f64::from(f32::EPSILON));
}

// Stateful multi-input designs along trajectories.

/// [`trajectory`] for several inputs: C and Rust stepped side by side, with invalid steps and
/// non-finite samples mixed in; `control_checked` and `control` against `step` on a copy.
fn trajectory_inputs<C: Clone, const N: usize, const R: usize, const M: usize>(
    a: &mut Agreement,
    c: &mut CPlant,
    ctrl: &mut C,
    rust: &RustInputs<'_, C, N, R, M>,
    points: &mut dyn FnMut(usize) -> ([f64; N], [f64; R]),
    dt: f64,
) {
    for k in 0..POINTS {
        let (mut x, yd) = points(k);
        let dtk = match k % 50 {
            17 => 0.0,
            33 => f64::NAN,
            41 => -dt,
            _ => dt,
        };
        if k % 97 == 5 {
            x[k % N] = f64::NAN;
        }
        let mut probe = ctrl.clone();
        let (up, fp) = (rust.step)(&mut probe, &x, &yd, dtk);
        let (kc, uc) = c.controls_checked(&x, &yd, dtk);
        a.code("control_checked", kc, fp);
        let cu = c.controls(&x, &yd, dtk);
        if fp == 0 || fp == -3 {
            for j in 0..M {
                a.value("control_checked", uc[j], up[j]);
                a.value("control", cu[j], up[j]);
            }
        } else {
            assert!(uc.iter().chain(&cu).all(|v| v.is_nan()), "{uc:?} {cu:?}");
        }
        if x.iter().all(|v| v.is_finite()) {
            a.value(
                "lyapunov",
                c.lyapunov(&x, &yd),
                (rust.lyapunov)(ctrl, &x, &yd),
            );
        }
        let (u, f) = (rust.step)(ctrl, &x, &yd, dtk);
        let (uc, fc) = c.steps(&x, &yd, dtk);
        a.code("step", fc, f);
        for j in 0..M {
            // Held outputs too: the last good input (0 before the first).
            a.value("step", uc[j], u[j]);
        }
        if x.iter().all(|v| v.is_finite()) {
            a.value(
                "lyapunov_dot",
                c.lyapunov_dot_inputs(&x, &yd, &u),
                (rust.lyapunov_dot)(ctrl, &x, &yd, &u),
            );
        }
    }
}

#[test]
fn two_joint_arm_super_twisting_agrees() {
    let Some(mut c) = CPlant::build(
        "two_joint_arm_st",
        &TWO_JOINT_ARM.replace("LAW", "super_twisting"),
    ) else {
        return;
    };
    type T = TwoJointArmSlidingMode<SuperTwisting<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let laws = [SuperTwisting::new(6.0, 8.0), SuperTwisting::new(4.0, 5.0)];
    c.gain("c[0]", 5.0);
    c.gain("c[1]", 8.0);
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].alpha"), l.alpha);
        c.gain(&format!("reaching[{j}].beta"), l.beta);
    }
    let mut a = Agreement::default();
    let mut rng = Rng::new(63);
    for plant in TWO_JOINT_ARMS {
        arm_params(&mut c, &plant);
        c.init();
        let mut ctrl = T::new(plant, [5.0, 8.0], laws);
        let mut points = |k| arm_point(&mut rng, k);
        trajectory_inputs(
            &mut a,
            &mut c,
            &mut ctrl,
            &smc_inputs!(T),
            &mut points,
            1e-3,
        );
        // An invalid coefficient c[1] (index 2) or super-twisting gain of law 2 (index 2 + 2).
        let (x, yd) = ([0.3, -0.4, 0.5, 0.2], [0.1; 6]);
        for path in ["c[1]", "reaching[1].beta"] {
            let good = if path == "c[1]" { 8.0 } else { laws[1].beta };
            let refused = invalid_parameter(&mut a, &mut c, path, good, &x, &yd, 1e-3, &mut |v| {
                let mut bad = T::new(plant, [5.0, 8.0], laws);
                if path == "c[1]" {
                    bad.c[1] = v;
                } else {
                    bad.reaching[1].beta = v;
                }
                bad.step(&x, &yd, 1e-3);
                fault_code(bad.fault())
            });
            assert_eq!(refused, INVALID.len(), "{path}");
        }
    }
    assert!(a.faults > 50, "singular states were met: {}", a.faults);
    a.check("two-joint arm, sliding mode, super-twisting", F64_REL);
}

#[sliding_mode(
    state(q1, q2, w1, w2),
    input(t1, t2),
    output(q1, q2),
    reaching = normalized,
    surface = integral,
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
pub struct TwoJointArmIntegral {
    pub p1: f64,
    pub p2: f64,
    pub p3: f64,
    pub g1: f64,
    pub g2: f64,
}

/// The integral surface with relative degree 2: `c` and `λ` both in the gains.
#[test]
fn two_joint_arm_integral_surface_agrees() {
    let text = TWO_JOINT_ARM
        .replace("TwoJointArm(", "TwoJointArmIntegral(")
        .replace(
            "reaching_law = LAW",
            "surface = integral,\n    reaching_law = saturation",
        );
    let Some(mut c) = CPlant::build("two_joint_arm_integral", &text) else {
        return;
    };
    type T = TwoJointArmIntegralSlidingMode<Saturation<f64>>;
    same_plant(&c, T::DERIVATION, T::OPS);
    let laws = [Saturation::new(40.0, 0.1), Saturation::new(30.0, 0.05)];
    c.gain("c[0]", 5.0);
    c.gain("c[1]", 8.0);
    c.gain("lambda", 3.0);
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].k"), l.k);
        c.gain(&format!("reaching[{j}].eps"), l.eps);
    }
    let mut a = Agreement::default();
    let mut rng = Rng::new(70);
    for p in TWO_JOINT_ARMS {
        let plant = TwoJointArmIntegral {
            p1: p.p1,
            p2: p.p2,
            p3: p.p3,
            g1: p.g1,
            g2: p.g2,
        };
        arm_params(&mut c, &p);
        c.init();
        let mut ctrl = T::new(plant, [5.0, 8.0], laws).with_lambda(3.0);
        let mut points = |k| arm_point(&mut rng, k);
        trajectory_inputs(
            &mut a,
            &mut c,
            &mut ctrl,
            &smc_inputs!(T),
            &mut points,
            1e-3,
        );
    }
    assert!(a.faults > 50, "singular states were met: {}", a.faults);
    a.check("two-joint arm, integral surface, saturation", F64_REL);
}

#[test]
fn coupled_stateful_laws_agree() {
    type Tw = CoupledSlidingMode<Twisting<f64>>;
    let text = COUPLED
        .replace("NAME", "Coupled")
        .replace("SURFACE", "linear")
        .replace("LAW", "twisting");
    let Some(mut c) = CPlant::build("coupled_twisting", &text) else {
        return;
    };
    same_plant(&c, Tw::DERIVATION, Tw::OPS);
    let laws = [Twisting::new(3.0, 1.0), Twisting::new(2.0, 0.5)];
    for (j, l) in laws.iter().enumerate() {
        c.gain(&format!("reaching[{j}].r1"), l.r1);
        c.gain(&format!("reaching[{j}].r2"), l.r2);
    }
    c.init();
    let mut ctrl = Tw::new(Coupled {}, [], laws);
    let mut a = Agreement::default();
    let mut rng = Rng::new(64);
    let mut points = |k| coupled_point(&mut rng, k);
    trajectory_inputs(
        &mut a,
        &mut c,
        &mut ctrl,
        &smc_inputs!(Tw),
        &mut points,
        1e-3,
    );
    assert!(a.faults > 300, "singular states were met: {}", a.faults);
    a.check("coupled, singular B, twisting", F64_REL);

    type Ad = CoupledSlidingMode<Adaptive<f64>>;
    let Some(mut c) = CPlant::build(
        "coupled_adaptive",
        &text.replace("twisting", "adaptive_dead_zone"),
    ) else {
        return;
    };
    let laws = [
        Adaptive::dead_zone(10.0, 0.1).with_bounds(0.5, 4.0),
        Adaptive::dead_zone(5.0, 0.05).with_bounds(0.2, 3.0),
    ];
    for (j, (gamma, eps, lo, hi)) in [(10.0, 0.1, 0.5, 4.0), (5.0, 0.05, 0.2, 3.0)]
        .into_iter()
        .enumerate()
    {
        c.gain(&format!("reaching[{j}].gamma"), gamma);
        c.gain(&format!("reaching[{j}].eps"), eps);
        c.gain(&format!("reaching[{j}].k_min"), lo);
        c.gain(&format!("reaching[{j}].k_max"), hi);
    }
    c.init();
    let mut ctrl = Ad::new(Coupled {}, [], laws);
    let mut a = Agreement::default();
    let mut rng = Rng::new(65);
    let mut points = |k| coupled_point(&mut rng, k);
    trajectory_inputs(
        &mut a,
        &mut c,
        &mut ctrl,
        &smc_inputs!(Ad),
        &mut points,
        1e-3,
    );
    a.check("coupled, singular B, adaptive (dead zone)", F64_REL);
}

#[test]
fn coupled_integral_surface_agrees() {
    for (law, seed) in [("saturation", 66), ("super_twisting_implicit", 67)] {
        let text = COUPLED
            .replace("NAME", "CoupledIntegral")
            .replace("SURFACE", "integral")
            .replace("LAW", law);
        let Some(mut c) = CPlant::build(&format!("coupled_integral_{law}"), &text) else {
            return;
        };
        c.gain("lambda", 4.0);
        let mut a = Agreement::default();
        let mut rng = Rng::new(seed);
        let mut points = |k| coupled_point(&mut rng, k);
        if law == "saturation" {
            type T = CoupledIntegralSlidingMode<Saturation<f64>>;
            same_plant(&c, T::DERIVATION, T::OPS);
            let laws = [Saturation::new(3.0, 0.01), Saturation::new(2.0, 0.02)];
            for (j, l) in laws.iter().enumerate() {
                c.gain(&format!("reaching[{j}].k"), l.k);
                c.gain(&format!("reaching[{j}].eps"), l.eps);
            }
            c.init();
            let mut ctrl = T::new(CoupledIntegral {}, [], laws).with_lambda(4.0);
            trajectory_inputs(
                &mut a,
                &mut c,
                &mut ctrl,
                &smc_inputs!(T),
                &mut points,
                1e-3,
            );
        } else {
            type T = CoupledIntegralSlidingMode<SuperTwistingImplicit<f64>>;
            same_plant(&c, T::DERIVATION, T::OPS);
            let laws = [
                SuperTwistingImplicit::new(3.0, 5.0),
                SuperTwistingImplicit::new(2.0, 4.0),
            ];
            for (j, l) in laws.iter().enumerate() {
                c.gain(&format!("reaching[{j}].alpha"), l.alpha);
                c.gain(&format!("reaching[{j}].beta"), l.beta);
            }
            c.init();
            let mut ctrl = T::new(CoupledIntegral {}, [], laws).with_lambda(4.0);
            trajectory_inputs(
                &mut a,
                &mut c,
                &mut ctrl,
                &smc_inputs!(T),
                &mut points,
                1e-3,
            );
        }
        assert!(a.faults > 300, "singular states were met: {}", a.faults);
        a.check(&format!("coupled, integral surface, {law}"), F64_REL);
    }
}

// ---------------------------------------------------------------------------------------------
// Adaptive backstepping with tuning functions (issue 10): the link of tour F with its friction
// and load unknown (examples/plants/link_adaptive.smc), three unknowns at three levels with a
// state-dependent gain (tests/adaptive_projection), and vanishing input gains
// (tests/adaptive_checked). θ̂ is set to the same values on both sides at every point.

#[backstepping(
    state(theta, omega, i),
    input(v),
    unknown(b, mgl),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega - mgl * theta.sin()) / j,
    der(i) = (v - r * i - ke * omega) / l_ind,
)]
#[derive(Clone, Copy, Debug)]
pub struct LinkAdaptive {
    pub j: f64,
    pub b: f64,
    pub kt: f64,
    pub ke: f64,
    pub r: f64,
    pub l_ind: f64,
    pub mgl: f64,
}

impl LinkAdaptive {
    /// Tour F's link: section D's with the load lumped, `mgl = m g l`.
    fn tour() -> Self {
        let d = Link::tour();
        LinkAdaptive {
            j: d.j,
            b: d.b,
            kt: d.kt,
            ke: d.ke,
            r: d.r,
            l_ind: d.l_ind,
            mgl: d.m * d.g * d.l,
        }
    }

    fn values(&self) -> [f64; 7] {
        [
            self.j, self.b, self.kt, self.ke, self.r, self.l_ind, self.mgl,
        ]
    }
}

/// Adaptation gains γ_b, γ_mgl (tour F's rule, rounded).
const LINK_GAMMA: [f64; 2] = [0.3, 1.0];

/// One point of an adaptive controller `$ctrl` against its export `$c`, θ̂ already the same on
/// both sides: control, adaptation, both checked variants (codes and values), V for the true
/// θ `$theta` and V̇ with input `$v` and with the control.
macro_rules! adaptive_point {
    ($a:expr, $c:expr, $ctrl:expr, $x:expr, $yd:expr, $theta:expr, $v:expr) => {{
        let (x, yd, theta) = (&$x, &$yd, &$theta);
        let u = $ctrl.control(x, yd);
        $a.value("control", $c.control(x, yd, 0.0), u);
        let rate = $ctrl.adaptation(x, yd);
        let rate_c = $c.adaptation(x, yd);
        assert_eq!(rate_c.len(), rate.len());
        for (cv, rv) in rate_c.iter().zip(rate) {
            $a.value("adaptation", *cv, rv);
        }
        let (k, uc) = $c.control_checked(x, yd, 0.0);
        let r = $ctrl.control_checked(x, yd);
        $a.code("control_checked", k, code(r));
        if let Ok(ur) = r {
            $a.value("control_checked", uc, ur);
        }
        let (k, rc) = $c.adaptation_checked(x, yd);
        let rr = $ctrl.adaptation_checked(x, yd);
        $a.code("adaptation_checked", k, code(rr.map(|r| r[0])));
        if let Ok(rr) = rr {
            for (cv, rv) in rc.iter().zip(rr) {
                $a.value("adaptation_checked", *cv, rv);
            }
        }
        $a.value(
            "lyapunov",
            $c.lyapunov_theta(x, yd, theta),
            $ctrl.lyapunov(x, yd, theta),
        );
        $a.value(
            "lyapunov_dot",
            $c.lyapunov_dot_theta(x, yd, $v, theta),
            $ctrl.lyapunov_dot(x, yd, $v, theta),
        );
        // Under the control V̇ = −Σ k_i z_i² is what is left of z_n g_n u and terms of its
        // size: compared relative to that size, which the last bit of a libm function scales.
        let n = x.len();
        let scale = ($ctrl.errors(x, yd)[n - 1] * $ctrl.input_gains(x)[n - 1] * u).abs();
        $a.value_scaled(
            "lyapunov_dot under the control",
            $c.lyapunov_dot_theta(x, yd, u, theta),
            $ctrl.lyapunov_dot(x, yd, u, theta),
            scale,
        );
        rate
    }};
}

fn link_adaptive_export() -> Option<(CPlant, LinkAdaptiveBackstepping)> {
    let mut c = CPlant::build("link_adaptive", &plant_file("link_adaptive"))?;
    same_plant(
        &c,
        LinkAdaptiveBackstepping::DERIVATION,
        LinkAdaptiveBackstepping::OPS,
    );
    assert_eq!(c.api.unknowns, ["b", "mgl"]);
    let plant = LinkAdaptive::tour();
    c.params(&plant.values());
    for (i, k) in LINK_GAINS.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    for (j, g) in LINK_GAMMA.iter().enumerate() {
        c.gain(&format!("gamma[{j}]"), *g);
    }
    c.init();
    let ctrl = LinkAdaptiveBackstepping::new(plant, LINK_GAINS, LINK_GAMMA);
    assert_eq!(c.theta_hat(), ctrl.theta_hat, "init starts at the params");
    Some((c, ctrl))
}

/// An estimate in `lo..hi` per component; with `faces`, on a face two times in three.
fn estimate<const P: usize>(rng: &mut Rng, lo: [f64; P], hi: [f64; P], faces: bool) -> [f64; P] {
    core::array::from_fn(|j| match (faces, rng.next_u64() % 3) {
        (true, 0) => lo[j],
        (true, 1) => hi[j],
        _ => rng.uniform_in(lo[j], hi[j]),
    })
}

#[test]
fn link_adaptive_agrees() {
    let Some((mut c, mut ctrl)) = link_adaptive_export() else {
        return;
    };
    let plant = LinkAdaptive::tour();
    let (lo, hi) = ([0.0, 0.0], [2.0 * plant.b, 2.0 * plant.mgl]);
    let mut a = Agreement::default();
    let mut rng = Rng::new(10);
    for _ in 0..POINTS {
        let th = estimate(&mut rng, lo, hi, false);
        ctrl.theta_hat = th;
        c.set_theta_hat(&th);
        let (x, yd) = link_points(&mut rng);
        let theta = estimate(&mut rng, lo, hi, false);
        let v = rng.uniform_in(-50.0, 50.0);
        adaptive_point!(a, c, ctrl, x, yd, theta, v);
    }
    non_finite(&mut a, &mut c, |x: &[f64; 3], yd: &[f64; 4]| {
        code(ctrl.control_checked(x, yd))
    });
    // Invalid gains k_i and adaptation gains γ_j (n + j); θ̂ back at the start on both sides.
    let fresh = LinkAdaptiveBackstepping::new(plant, LINK_GAINS, LINK_GAMMA);
    c.set_theta_hat(&fresh.theta_hat);
    let (x, yd) = link_points(&mut rng);
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "k[1]",
        LINK_GAINS[1],
        &x,
        &yd,
        1e-3,
        &mut |v| {
            let mut bad = fresh;
            bad.gains[1] = v;
            code(bad.control_checked(&x, &yd))
        },
    );
    assert_eq!(refused, INVALID.len());
    let refused = invalid_parameter(
        &mut a,
        &mut c,
        "gamma[1]",
        LINK_GAMMA[1],
        &x,
        &yd,
        1e-3,
        &mut |v| {
            let mut bad = fresh;
            bad.gamma[1] = v;
            let mut stepped = bad;
            stepped.step(&x, &yd, 1e-3);
            assert_eq!(
                fault_code(stepped.fault()),
                code(bad.control_checked(&x, &yd))
            );
            code(bad.control_checked(&x, &yd))
        },
    );
    assert_eq!(refused, INVALID.len());
    a.check("link, adaptive", F64_REL);
}

#[test]
fn link_adaptive_projection_agrees() {
    let Some((mut c, mut ctrl)) = link_adaptive_export() else {
        return;
    };
    let plant = LinkAdaptive::tour();
    let (lo, hi) = (
        [0.5 * plant.b, 0.5 * plant.mgl],
        [1.5 * plant.b, 1.5 * plant.mgl],
    );
    // set_bounds clamps, reset starts in the box, clear_bounds removes it; lo > hi clamps as
    // the Rust does.
    let bounds_agree = |c: &mut CPlant, ctrl: &LinkAdaptiveBackstepping, what: &str| {
        assert_eq!(c.theta_hat(), ctrl.theta_hat, "{what}");
    };
    for (th, l, h) in [
        ([7.0, -7.0], lo, hi),
        ([-7.0, 7.0], [1.0, 0.0], [0.0, 3.0]),
        ([-7.0, 7.0], lo, hi),
    ] {
        ctrl.theta_hat = th;
        c.set_theta_hat(&th);
        ctrl.set_bounds(l, h);
        c.set_bounds(&l, &h);
        bounds_agree(&mut c, &ctrl, "set_bounds");
        ctrl.reset();
        c.reset();
        bounds_agree(&mut c, &ctrl, "reset");
    }
    ctrl.clear_bounds();
    c.clear_bounds();
    ctrl.reset();
    c.reset();
    bounds_agree(&mut c, &ctrl, "clear_bounds");
    ctrl.set_bounds(lo, hi);
    c.set_bounds(&lo, &hi);
    let mut a = Agreement::default();
    let mut rng = Rng::new(11);
    let mut frozen = 0;
    for _ in 0..POINTS {
        let th = estimate(&mut rng, lo, hi, true);
        ctrl.theta_hat = th;
        c.set_theta_hat(&th);
        let (x, yd) = link_points(&mut rng);
        let theta = estimate(&mut rng, lo, hi, false);
        let v = rng.uniform_in(-50.0, 50.0);
        let rate = adaptive_point!(a, c, ctrl, x, yd, theta, v);
        frozen += rate.iter().filter(|r| **r == 0.0).count();
    }
    eprintln!("link, projection: {frozen} frozen components at {POINTS} points");
    assert!(
        frozen > POINTS / 4,
        "the projection was exercised: {frozen}"
    );
    a.check("link, adaptive, projection", F64_REL);
}

#[test]
fn link_adaptive_steps_agree() {
    let Some((mut c, mut ctrl)) = link_adaptive_export() else {
        return;
    };
    let plant = LinkAdaptive::tour();
    let (lo, hi) = (
        [0.5 * plant.b, 0.5 * plant.mgl],
        [1.5 * plant.b, 1.5 * plant.mgl],
    );
    ctrl.set_bounds(lo, hi);
    c.set_bounds(&lo, &hi);
    let mut a = Agreement::default();
    let mut rng = Rng::new(12);
    let mut on_face = 0;
    let dt = 1e-3;
    for k in 0..POINTS {
        let (mut x, yd) = link_points(&mut rng);
        let dtk = match k % 50 {
            17 => 0.0,
            33 => f64::NAN,
            41 => -dt,
            _ => dt,
        };
        if k % 97 == 5 {
            x[k % 3] = f64::NAN;
        }
        let u = ctrl.step(&x, &yd, dtk);
        let (uc, fc) = c.step(&x, &yd, dtk);
        a.code("step", fc, fault_code(ctrl.fault()));
        a.value("step", uc, u);
        for (cv, rv) in c.theta_hat().iter().zip(ctrl.theta_hat) {
            a.value("theta_hat", *cv, rv);
        }
        on_face += (0..2)
            .filter(|&j| ctrl.theta_hat[j] == lo[j] || ctrl.theta_hat[j] == hi[j])
            .count();
    }
    eprintln!("link, steps: θ̂ on a face {on_face} times in {POINTS} steps");
    assert!(on_face > 100, "the clamp was exercised: {on_face}");
    assert!(a.faults > 50, "faults were exercised: {}", a.faults);
    a.check("link, adaptive, step", F64_REL);
}

#[backstepping(
    state(theta, omega, i),
    input(v),
    unknown(b, mgl),
    der(theta) = omega,
    der(omega) = (kt * i - b * omega - mgl * theta.sin()) / j,
    der(i) = (v - r * i - ke * omega) / l_ind,
    float = f32,
)]
#[derive(Clone, Copy, Debug)]
pub struct LinkAdaptive32 {
    pub j: f32,
    pub b: f32,
    pub kt: f32,
    pub ke: f32,
    pub r: f32,
    pub l_ind: f32,
    pub mgl: f32,
}

/// The `float = f32` export of tour F's link against the `float = f32` Rust controller: the
/// same straight-line program in single precision on both sides, so they differ only where
/// the C library's `sinf`/`cosf` and the Rust's differ in the last bit. Pointwise (θ̂ set the
/// same, inside and on the faces of the box), then a run of `step`s with the projection
/// active, θ̂ carried by each side.
#[test]
fn link_adaptive_f32_agrees() {
    let text = plant_file("link_adaptive")
        .replace("LinkAdaptive(", "LinkAdaptive32(")
        .replace("unknown(b, mgl),", "unknown(b, mgl),\n    float = f32,");
    let Some(mut c) = CPlant::build("link_adaptive32", &text) else {
        return;
    };
    type T = LinkAdaptive32Backstepping;
    same_plant(&c, T::DERIVATION, T::OPS);
    let p = LinkAdaptive::tour();
    let p32 = LinkAdaptive32 {
        j: p.j as f32,
        b: p.b as f32,
        kt: p.kt as f32,
        ke: p.ke as f32,
        r: p.r as f32,
        l_ind: p.l_ind as f32,
        mgl: p.mgl as f32,
    };
    c.params(&widen([
        p32.j, p32.b, p32.kt, p32.ke, p32.r, p32.l_ind, p32.mgl,
    ]));
    let (k32, g32) = (f32s(LINK_GAINS), f32s(LINK_GAMMA));
    for (i, k) in widen(k32).iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    for (j, g) in widen(g32).iter().enumerate() {
        c.gain(&format!("gamma[{j}]"), *g);
    }
    c.init();
    let mut ctrl = T::new(p32, k32, g32);
    assert_eq!(
        c.theta_hat(),
        widen(ctrl.theta_hat),
        "init starts at the params"
    );
    let lo = [0.5 * p32.b, 0.5 * p32.mgl];
    let hi = [1.5 * p32.b, 1.5 * p32.mgl];
    ctrl.set_bounds(lo, hi);
    c.set_bounds(&widen(lo), &widen(hi));
    let mut a = Agreement::default();
    let mut rng = Rng::new(13);
    for _ in 0..POINTS {
        let th = f32s(estimate(&mut rng, widen(lo), widen(hi), true));
        ctrl.theta_hat = th;
        c.set_theta_hat(&widen(th));
        let (x, yd) = link_points(&mut rng);
        let (x32, yd32) = (f32s(x), f32s(yd));
        let (xw, ydw) = (widen(x32), widen(yd32));
        a.value(
            "control (f32)",
            c.control(&xw, &ydw, 0.0),
            f64::from(ctrl.control(&x32, &yd32)),
        );
        let rate = ctrl.adaptation(&x32, &yd32);
        for (cv, rv) in c.adaptation(&xw, &ydw).iter().zip(rate) {
            a.value("adaptation (f32)", *cv, f64::from(rv));
        }
        let (k, uc) = c.control_checked(&xw, &ydw, 0.0);
        let r = ctrl.control_checked(&x32, &yd32).map(f64::from);
        a.code("control_checked (f32)", k, code(r));
        if let Ok(ur) = r {
            a.value("control_checked (f32)", uc, ur);
        }
    }
    // A run: θ̂ starts at the params on both sides and each advances its own.
    ctrl.reset();
    c.reset();
    let mut on_face = 0;
    for _ in 0..POINTS {
        let (x, yd) = link_points(&mut rng);
        let (x32, yd32) = (f32s(x), f32s(yd));
        let u = ctrl.step(&x32, &yd32, 1e-3);
        let (uc, fc) = c.step(&widen(x32), &widen(yd32), 1e-3);
        a.code("step (f32)", fc, fault_code(ctrl.fault()));
        a.value("step (f32)", uc, f64::from(u));
        for (cv, rv) in c.theta_hat().iter().zip(ctrl.theta_hat) {
            a.value("theta_hat (f32)", *cv, f64::from(rv));
        }
        on_face += (0..2)
            .filter(|&j| ctrl.theta_hat[j] == lo[j] || ctrl.theta_hat[j] == hi[j])
            .count();
    }
    eprintln!("link, f32 steps: θ̂ on a face {on_face} times in {POINTS} steps");
    assert!(on_face > 100, "the projection was exercised: {on_face}");
    a.check("link, adaptive, f32", 16.0 * f64::from(f32::EPSILON));
}

#[backstepping(
    state(x1, x2, x3),
    input(u),
    unknown(a, c, d),
    der(x1) = x2 + a * x1 * x1,
    der(x2) = x3 * (1.5 + 0.5 * x1.sin()) + c * x2.atan(),
    der(x3) = u + d * x3 * x1 + a * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Chain3Adaptive {
    pub a: f64,
    pub c: f64,
    pub d: f64,
}

const CHAIN3_ADAPTIVE: &str = "
backstepping Chain3Adaptive(
    params(a, c, d),
    state(x1, x2, x3),
    input(u),
    unknown(a, c, d),
    der(x1) = x2 + a * x1 * x1,
    der(x2) = x3 * (1.5 + 0.5 * x1.sin()) + c * x2.atan(),
    der(x3) = u + d * x3 * x1 + a * x2,
)";

#[test]
fn chain3_adaptive_projection_agrees() {
    let Some(mut c) = CPlant::build("chain3_adaptive", CHAIN3_ADAPTIVE) else {
        return;
    };
    type Ctrl = Chain3AdaptiveBackstepping;
    same_plant(&c, Ctrl::DERIVATION, Ctrl::OPS);
    let (lo, hi) = ([-1.0, 0.0, -0.5], [1.0, 2.0, 0.5]);
    let (gains, gamma) = ([1.5, 2.0, 2.5], [0.7, 1.3, 2.2]);
    let plant = Chain3Adaptive {
        a: 0.2,
        c: 1.0,
        d: -0.1,
    };
    c.params(&[plant.a, plant.c, plant.d]);
    for (i, k) in gains.iter().enumerate() {
        c.gain(&format!("k[{i}]"), *k);
    }
    for (j, g) in gamma.iter().enumerate() {
        c.gain(&format!("gamma[{j}]"), *g);
    }
    c.init();
    let mut ctrl = Ctrl::new(plant, gains, gamma);
    let mut a = Agreement::default();
    let mut rng = Rng::new(14);
    // Without bounds, then with: θ̂ inside the box, and on its faces (up to three frozen).
    for bounded in [false, true] {
        if bounded {
            ctrl.set_bounds(lo, hi);
            c.set_bounds(&lo, &hi);
        }
        let mut frozen = [0usize; 4];
        for _ in 0..POINTS {
            let th = estimate(&mut rng, lo, hi, bounded);
            ctrl.theta_hat = th;
            c.set_theta_hat(&th);
            let x = uniform(&mut rng, [-1.0; 3], [1.0; 3]);
            let yd = uniform(&mut rng, [-1.0; 4], [1.0; 4]);
            let theta = estimate(&mut rng, lo, hi, false);
            let v = rng.uniform_in(-20.0, 20.0);
            let rate = adaptive_point!(a, c, ctrl, x, yd, theta, v);
            frozen[rate.iter().filter(|r| **r == 0.0).count()] += 1;
        }
        if bounded {
            eprintln!("chain3, projection: points with 0, 1, 2, 3 frozen components: {frozen:?}");
            assert!(frozen[2] + frozen[3] > 0, "several frozen at once");
        }
    }
    a.check("chain3, adaptive, three unknowns", F64_REL);
}

#[backstepping(
    state(x1, x2),
    input(u),
    unknown(a),
    der(x1) = x2 * x1.cos() + a * x1,
    der(x2) = u * x2 + a * x1 * x1,
)]
#[derive(Clone, Copy, Debug)]
pub struct VanishingAdaptive {
    pub a: f64,
}

const VANISHING_ADAPTIVE: &str = "
backstepping VanishingAdaptive(
    params(a),
    state(x1, x2),
    input(u),
    unknown(a),
    der(x1) = x2 * x1.cos() + a * x1,
    der(x2) = u * x2 + a * x1 * x1,
)";

#[test]
fn vanishing_adaptive_gains_give_the_same_codes() {
    let Some(mut c) = CPlant::build("vanishing_adaptive", VANISHING_ADAPTIVE) else {
        return;
    };
    type Ctrl = VanishingAdaptiveBackstepping;
    same_plant(&c, Ctrl::DERIVATION, Ctrl::OPS);
    c.params(&[0.3]);
    c.gain("k[0]", 1.0);
    c.gain("k[1]", 2.0);
    c.gain("gamma[0]", 1.5);
    c.gain("min_gain", 1e-3);
    c.init();
    let mut ctrl = Ctrl::new(VanishingAdaptive { a: 0.3 }, [1.0, 2.0], [1.5]);
    ctrl.min_gain = 1e-3;
    let half_pi = core::f64::consts::FRAC_PI_2;
    let mut a = Agreement::default();
    let mut rng = Rng::new(15);
    for i in 0..POINTS {
        let mut x = uniform(&mut rng, [-2.0, -2.0], [2.0, 2.0]);
        // Every third point near a singularity: g₁ = cos x1 or g₂ = x2 at or below min_gain.
        match i % 6 {
            0 => x[0] = half_pi + rng.uniform_in(-2e-3, 2e-3),
            3 => x[1] = rng.uniform_in(-2e-3, 2e-3),
            _ => {}
        }
        let th = [rng.uniform_in(-1.0, 1.0)];
        ctrl.theta_hat = th;
        c.set_theta_hat(&th);
        let yd = uniform(&mut rng, [-1.0; 3], [1.0; 3]);
        let theta = [rng.uniform_in(-1.0, 1.0)];
        let v = rng.uniform_in(-5.0, 5.0);
        adaptive_point!(a, c, ctrl, x, yd, theta, v);
    }
    assert!(
        a.faults > 100,
        "singular points were exercised: {}",
        a.faults
    );
    non_finite(&mut a, &mut c, |x: &[f64; 2], yd: &[f64; 3]| {
        code(ctrl.control_checked(x, yd))
    });
    a.check("vanishing gains, adaptive", F64_REL);
}
