//! Sliding mode: surface coefficients (positive, and Hurwitz from order 3), the terminal
//! exponent, the integral surface's λ and the reaching gains are refused by
//! `equivalent_control_checked` (surface) and `step` (all) with
//! `ControlError::InvalidGain { index }`; `step` holds its last good output.

use smc_runtime::reaching::{Saturation, Sign, SuperTwisting, Twisting};
use smc_runtime::{ControlError, ReachingLaw, sliding_mode};

const BAD: [f64; 5] = [-30.0, 0.0, -0.0, f64::NAN, f64::INFINITY];

fn invalid(index: usize) -> Option<ControlError> {
    Some(ControlError::InvalidGain { index })
}

// Relative degree 4: s = e⁽³⁾ + c₂ë + c₁ė + c₀e, so c = [c₀, c₁, c₂] must be Hurwitz.
#[sliding_mode(
    state(x1, x2, x3, x4),
    input(u),
    reaching = input_units,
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

const X4: [f64; 4] = [0.1, -0.2, 0.05, 0.3];
const YD4: [f64; 5] = [0.0; 5];

#[test]
fn linear_surface_coefficients_must_be_positive_and_hurwitz() {
    let p = Chain4 { a: 0.5, b: 2.0 };
    let mut c = Chain4SlidingMode::new(p, [6.0, 11.0, 6.0], Saturation::new(5.0, 0.1));
    let good = c.step(&X4, &YD4, 1e-3);
    assert_eq!(c.fault(), None);
    assert!(c.equivalent_control_checked(&X4, &YD4).is_ok());
    for bad in BAD {
        for slot in 0..3 {
            let mut d = c;
            d.c[slot] = bad;
            assert_eq!(
                d.equivalent_control_checked(&X4, &YD4).err(),
                invalid(slot + 1)
            );
            assert_eq!(d.step(&X4, &YD4, 1e-3).to_bits(), good.to_bits());
            assert_eq!(d.fault(), invalid(slot + 1));
        }
    }
    // Positive but not Hurwitz: λ³ + λ² + λ + 1 = (λ + 1)(λ² + 1), and λ³ + λ² + λ + 2.
    for cs in [[1.0, 1.0, 1.0], [2.0, 1.0, 1.0]] {
        let mut d = c;
        d.c = cs;
        assert_eq!(d.equivalent_control_checked(&X4, &YD4).err(), invalid(1));
        d.step(&X4, &YD4, 1e-3);
        assert_eq!(d.fault(), invalid(1));
        // The unchecked calls still compute.
        assert!(d.equivalent_control(&X4, &YD4).is_finite());
    }
    // Reaching gain: index 3 + 1.
    for bad in BAD {
        let mut d = c;
        d.reaching.k = bad;
        assert_eq!(d.reaching.invalid_gain(), Some(1));
        // The surface is fine: the equivalent control does not need the reaching law.
        assert!(d.equivalent_control_checked(&X4, &YD4).is_ok());
        assert_eq!(d.step(&X4, &YD4, 1e-3).to_bits(), good.to_bits());
        assert_eq!(d.fault(), invalid(4));
    }
    c.step(&X4, &YD4, 1e-3);
    assert_eq!(c.fault(), None);
}

#[sliding_mode(
    state(x, v),
    input(u),
    reaching = input_units,
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = terminal,
)]
#[derive(Clone, Copy, Debug)]
pub struct Tsm {
    pub a: f64,
}

#[sliding_mode(
    state(x, v),
    input(u),
    reaching = input_units,
    der(x) = v,
    der(v) = u + a * x.sin(),
    surface = nonsingular_terminal,
)]
#[derive(Clone, Copy, Debug)]
pub struct Ntsm {
    pub a: f64,
}

const X2: [f64; 2] = [0.3, -0.1];
const YD2: [f64; 3] = [0.0; 3];

#[test]
fn terminal_surfaces_check_beta_and_the_exponent_range() {
    let mut c = TsmSlidingMode::new(Tsm { a: 0.4 }, [2.0], Sign::new(3.0));
    let good = c.step(&X2, &YD2, 1e-3);
    assert_eq!(c.fault(), None);
    for bad in BAD {
        let mut d = c;
        d.c[0] = bad;
        assert_eq!(d.equivalent_control_checked(&X2, &YD2).err(), invalid(1));
        assert_eq!(d.step(&X2, &YD2, 1e-3).to_bits(), good.to_bits());
        assert_eq!(d.fault(), invalid(1));
    }
    for gamma in [0.0, 1.0, 1.5, -0.5, f64::NAN, f64::INFINITY] {
        let mut d = c.with_exponent(gamma);
        assert_eq!(d.equivalent_control_checked(&X2, &YD2).err(), invalid(2));
        d.step(&X2, &YD2, 1e-3);
        assert_eq!(d.fault(), invalid(2));
    }
    let mut d = c;
    d.reaching.k = 0.0;
    d.step(&X2, &YD2, 1e-3);
    assert_eq!(d.fault(), invalid(3));

    let mut n = NtsmSlidingMode::new(Ntsm { a: 0.4 }, [2.0], Sign::new(3.0));
    n.step(&X2, &YD2, 1e-3);
    assert_eq!(n.fault(), None);
    for gamma in [1.0, 2.0, 0.5, f64::NAN] {
        let mut d = n.with_exponent(gamma);
        assert_eq!(d.equivalent_control_checked(&X2, &YD2).err(), invalid(2));
        d.step(&X2, &YD2, 1e-3);
        assert_eq!(d.fault(), invalid(2));
    }
}

#[sliding_mode(
    state(theta, omega),
    input(i),
    reaching = input_units,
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
fn the_integral_surface_checks_lambda() {
    let p = ServoIntegral {
        j: 1.2e-4,
        b: 5e-4,
        kt: 0.085,
    };
    let mut c =
        ServoIntegralSlidingMode::new(p, [50.0], SuperTwisting::new(30.0, 200.0)).with_lambda(20.0);
    let good = c.step(&X2, &YD2, 1e-3);
    assert_eq!(c.fault(), None);
    for bad in BAD {
        let mut d = c.with_lambda(bad);
        assert_eq!(d.equivalent_control_checked(&X2, &YD2).err(), invalid(2));
        assert_eq!(d.step(&X2, &YD2, 1e-3).to_bits(), good.to_bits());
        assert_eq!(d.fault(), invalid(2));
        let mut d = c;
        d.reaching.beta = bad;
        d.step(&X2, &YD2, 1e-3);
        assert_eq!(d.fault(), invalid(3));
    }
}

// Two inputs, relative degree 2 each: c = [c₀ of output 1, c₀ of output 2].
#[sliding_mode(
    state(q1, q2, w1, w2),
    input(t1, t2),
    output(q1, q2),
    reaching = normalized,
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = t1 + a * t2,
    der(w2) = t2 - q1.sin(),
)]
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub a: f64,
}

#[test]
fn multi_input_controllers_check_every_output_and_reaching_law() {
    let x = [0.1, -0.2, 0.3, 0.1];
    let yd = [0.0; 6];
    let mut c = PairSlidingMode::new(
        Pair { a: 0.3 },
        [4.0, 5.0],
        [Twisting::new(3.0, 1.0), Twisting::new(2.0, 0.5)],
    );
    let good = c.step(&x, &yd, 1e-3);
    assert_eq!(c.fault(), None);
    for bad in BAD {
        for slot in 0..2 {
            let mut d = c;
            d.c[slot] = bad;
            assert_eq!(
                d.equivalent_control_checked(&x, &yd).err(),
                invalid(slot + 1)
            );
            assert!(d.equivalent_control(&x, &yd).iter().all(|u| !u.is_nan()) || !bad.is_finite());
            assert_eq!(d.step(&x, &yd, 1e-3), good);
            assert_eq!(d.fault(), invalid(slot + 1));
            let mut d = c;
            d.reaching[slot].r2 = bad;
            assert_eq!(d.step(&x, &yd, 1e-3), good);
            assert_eq!(d.fault(), invalid(2 + slot + 1));
        }
    }
    // Twisting needs r₁ > r₂.
    let mut d = c;
    d.reaching[1] = Twisting::new(0.5, 2.0);
    d.step(&x, &yd, 1e-3);
    assert_eq!(d.fault(), invalid(4));
}
