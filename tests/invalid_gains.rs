//! Design parameters the certificate needs finite and positive (gains k_i, weights c_i,
//! adaptation gains γ_j, filter parameters τ, ω_n, ζ): every checked call and `step` of every
//! design refuses zero, negative, NaN and +∞ with `ControlError::InvalidGain { index }`
//! (1-based, numbered as the variant documents), `step` holds its last good output and keeps
//! the fault, and the unchecked `control` still evaluates the formula.

use smc_runtime::filter::{CommandFilter, FirstOrderFilter};
use smc_runtime::{ControlError, backstepping};

/// The values no certificate accepts.
const BAD: [f64; 5] = [-30.0, 0.0, -0.0, f64::NAN, f64::INFINITY];

// The new user's magnetic levitation, reduced: g_1 = 1, g_2 = −c/m (constant).
#[backstepping(
    state(x1, x2),
    input(i),
    der(x1) = x2,
    der(x2) = g - c * i / m,
)]
#[derive(Clone, Copy, Debug)]
pub struct MagLev2 {
    pub m: f64,
    pub g: f64,
    pub c: f64,
}

const P: MagLev2 = MagLev2 {
    m: 0.05,
    g: 9.81,
    c: 0.02,
};
const X: [f64; 2] = [0.01, -0.02];
const YD: [f64; 3] = [0.015, 0.0, 0.0];

fn invalid(index: usize) -> Result<f64, ControlError> {
    Err(ControlError::InvalidGain { index })
}

#[test]
fn the_users_negative_gain_is_refused() {
    let c = MagLev2Backstepping::new(P, [20.0, -30.0]);
    assert_eq!(c.control_checked(&X, &YD), invalid(2));
    // The formula is still computed, without a certificate.
    assert!(c.control(&X, &YD).is_finite());
    assert_eq!(
        ControlError::InvalidGain { index: 2 }.to_string(),
        "design parameter 2 is outside what the certificate assumes (finite and positive, or Hurwitz, or in range)"
    );
}

#[test]
fn analytic_backstepping_refuses_every_invalid_gain() {
    for bad in BAD {
        for slot in 0..2 {
            let mut k = [20.0, 30.0];
            k[slot] = bad;
            let c = MagLev2Backstepping::new(P, k);
            assert_eq!(c.control_checked(&X, &YD), invalid(slot + 1), "k = {k:?}");
        }
    }
    // Both invalid: the first is reported.
    let c = MagLev2Backstepping::new(P, [0.0, f64::NAN]);
    assert_eq!(c.control_checked(&X, &YD), invalid(1));
    // Valid gains are unaffected.
    let c = MagLev2Backstepping::new(P, [20.0, 30.0]);
    assert_eq!(c.control_checked(&X, &YD), Ok(c.control(&X, &YD)));
}

#[test]
fn analytic_backstepping_weights_are_checked_and_refused_as_design_parameters_n_plus_i() {
    let c = MagLev2Backstepping::new(P, [20.0, 30.0]).with_weights([1.0, 4.0]);
    assert_eq!(c.weights(), [1.0, 4.0]);
    assert!(c.control_checked(&X, &YD).is_ok());
    for bad in BAD {
        // Kept as given (no silent fallback), refused by the checked call and by step.
        for (at, weights) in [(0, [bad, 1.0]), (1, [1.0, bad])] {
            let mut c = c.with_weights(weights);
            assert_eq!(c.weights()[at].to_bits(), bad.to_bits());
            assert_eq!(c.control_checked(&X, &YD), invalid(2 + at + 1));
            assert_eq!(
                c.step(&X, &YD, 1e-3),
                0.0,
                "held output before any good sample"
            );
            assert_eq!(
                c.fault(),
                Some(ControlError::InvalidGain { index: 2 + at + 1 })
            );
        }
        // A gain is reported before a weight.
        let mut both = c.with_weights([bad, 1.0]);
        both.gains[1] = bad;
        assert_eq!(both.control_checked(&X, &YD), invalid(2));
    }
    // Valid weights again: certified again.
    let c = c.with_weights([f64::NAN, 1.0]).with_weights([2.0, 3.0]);
    assert_eq!(c.control_checked(&X, &YD), Ok(c.control(&X, &YD)));
}

#[test]
fn analytic_step_holds_the_last_good_output_on_an_invalid_gain() {
    let mut c = MagLev2Backstepping::new(P, [20.0, 30.0]);
    let good = c.step(&X, &YD, 1e-3);
    assert_eq!(c.fault(), None);
    for bad in BAD {
        c.gains[1] = bad;
        assert_eq!(c.step(&X, &YD, 1e-3).to_bits(), good.to_bits());
        assert_eq!(c.fault(), Some(ControlError::InvalidGain { index: 2 }));
    }
    c.gains[1] = 30.0;
    assert_eq!(c.step(&X, &YD, 1e-3), good);
    assert_eq!(c.fault(), None);
    // Before any good sample the held output is 0.
    let mut c = MagLev2Backstepping::new(P, [-1.0, 30.0]);
    assert_eq!(c.step(&X, &YD, 1e-3), 0.0);
    assert_eq!(c.fault(), Some(ControlError::InvalidGain { index: 1 }));
}

mod dsc {
    #[smc_runtime::backstepping(
        state(x1, x2, x3),
        input(v),
        der(x1) = x2,
        der(x2) = x3 - a * x2.sin(),
        der(x3) = b * v,
        method = dsc,
    )]
    #[derive(Clone, Copy, Debug)]
    pub struct Chain {
        pub a: f64,
        pub b: f64,
    }
}

mod cf {
    #[smc_runtime::backstepping(
        state(x1, x2, x3),
        input(v),
        der(x1) = x2,
        der(x2) = x3 - a * x2.sin(),
        der(x3) = b * v,
        method = command_filter,
    )]
    #[derive(Clone, Copy, Debug)]
    pub struct Chain {
        pub a: f64,
        pub b: f64,
    }
}

const XC: [f64; 3] = [0.1, -0.2, 0.3];
const YDC: [f64; 4] = [0.0, 0.5, 0.0, 0.0];

#[test]
fn dsc_step_refuses_invalid_gains_and_time_constants() {
    let plant = dsc::Chain { a: 0.5, b: 2.0 };
    let filters = [FirstOrderFilter::new(0.02), FirstOrderFilter::new(0.01)];
    let mut c = dsc::ChainBackstepping::new(plant, [5.0, 6.0, 7.0], filters);
    let good = c.step(&XC, &YDC, 1e-3);
    assert_eq!(c.fault(), None);
    let outputs = c.filter_outputs();
    for bad in BAD {
        for slot in 0..3 {
            let mut d = c;
            d.gains[slot] = bad;
            assert_eq!(d.step(&XC, &YDC, 1e-3).to_bits(), good.to_bits());
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain { index: slot + 1 })
            );
            // Nothing advanced.
            assert_eq!(d.filter_outputs(), outputs);
        }
        for j in 0..2 {
            let mut d = c;
            d.filters[j].set_time_constant(bad);
            assert_eq!(d.step(&XC, &YDC, 1e-3).to_bits(), good.to_bits());
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain { index: 3 + j + 1 })
            );
        }
    }
    // Valid parameters: stepping goes on.
    c.step(&XC, &YDC, 1e-3);
    assert_eq!(c.fault(), None);
}

#[test]
fn command_filter_step_refuses_invalid_gains_and_filter_parameters() {
    let plant = cf::Chain { a: 0.5, b: 2.0 };
    let filters = [
        CommandFilter::new(80.0, 0.9),
        CommandFilter::new(120.0, 0.9),
    ];
    let mut c = cf::ChainBackstepping::new(plant, [5.0, 6.0, 7.0], filters);
    let good = c.step(&XC, &YDC, 1e-3);
    assert_eq!(c.fault(), None);
    for bad in BAD {
        for slot in 0..3 {
            let mut d = c;
            d.gains[slot] = bad;
            assert_eq!(d.step(&XC, &YDC, 1e-3).to_bits(), good.to_bits());
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain { index: slot + 1 })
            );
        }
        for j in 0..2 {
            let mut d = c;
            d.filters[j].set_parameters(bad, 0.9);
            assert_eq!(d.step(&XC, &YDC, 1e-3).to_bits(), good.to_bits());
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain {
                    index: 3 + 2 * j + 1
                })
            );
            let mut d = c;
            d.filters[j].set_parameters(100.0, bad);
            d.step(&XC, &YDC, 1e-3);
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain {
                    index: 3 + 2 * j + 2
                })
            );
        }
    }
    c.step(&XC, &YDC, 1e-3);
    assert_eq!(c.fault(), None);
}

// Two inputs, two blocks: G_1 = I, G_2 = diag(b, 1).
#[backstepping(
    state([q1, q2], [w1, w2]),
    input(t1, t2),
    der(q1) = w1,
    der(q2) = w2,
    der(w1) = b * t1 - q1.sin(),
    der(w2) = t2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub b: f64,
}

#[test]
fn block_backstepping_refuses_every_invalid_gain() {
    let x = [0.1, 0.2, -0.1, 0.3];
    let yd = [0.0; 6];
    let mut c = PairBackstepping::new(Pair { b: 2.0 }, [3.0, 4.0, 5.0, 6.0]);
    let good = c.step(&x, &yd, 1e-3);
    assert_eq!(c.control_checked(&x, &yd), Ok(c.control(&x, &yd)));
    for bad in BAD {
        for slot in 0..4 {
            let mut d = c;
            d.gains[slot] = bad;
            assert_eq!(
                d.control_checked(&x, &yd),
                Err(ControlError::InvalidGain { index: slot + 1 })
            );
            assert_eq!(d.step(&x, &yd, 1e-3), good);
            assert_eq!(
                d.fault(),
                Some(ControlError::InvalidGain { index: slot + 1 })
            );
        }
    }
}

#[backstepping(
    state(x1, x2),
    input(u),
    unknown(a, d),
    der(x1) = x2 + a * x1 * x1,
    der(x2) = b * u + d * x2,
)]
#[derive(Clone, Copy, Debug)]
pub struct Uncertain {
    pub a: f64,
    pub d: f64,
    pub b: f64,
}

#[test]
fn adaptive_backstepping_refuses_invalid_gains_and_adaptation_gains() {
    let plant = Uncertain {
        a: 0.3,
        d: -0.2,
        b: 1.5,
    };
    let x = [0.2, -0.1];
    let yd = [0.1, 0.0, 0.0];
    let mut c = UncertainBackstepping::new(plant, [4.0, 5.0], [2.0, 3.0]);
    let good = c.step(&x, &yd, 1e-3);
    assert_eq!(c.fault(), None);
    let theta = c.theta_hat;
    for bad in BAD {
        for slot in 0..2 {
            let mut d = c;
            d.gains[slot] = bad;
            let e = Err(ControlError::InvalidGain { index: slot + 1 });
            assert_eq!(d.control_checked(&x, &yd), e);
            assert_eq!(d.adaptation_checked(&x, &yd).map(|r| r[0]), e);
            assert_eq!(d.step(&x, &yd, 1e-3), good);
            assert_eq!(d.fault(), e.err());
            assert_eq!(d.theta_hat, theta, "θ̂ is not advanced");
            let mut d = c;
            d.gamma[slot] = bad;
            let e = Err(ControlError::InvalidGain {
                index: 2 + slot + 1,
            });
            assert_eq!(d.control_checked(&x, &yd), e);
            assert_eq!(d.step(&x, &yd, 1e-3), good);
            assert_eq!(d.fault(), e.err());
            assert_eq!(d.theta_hat, theta, "θ̂ is not advanced");
        }
    }
}
