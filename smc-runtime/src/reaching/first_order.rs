//! First-order reaching laws without internal state: `v` depends on the current `s` only.

use super::finite_output;
use crate::checked::{Checked, Status};
use crate::{Float, ReachingLaw};

/// The relay law `v = −k sign(s)` of classical sliding-mode control (Utkin 1977, IEEE TAC
/// 22(2); Utkin, Guldner & Shi, *Sliding Mode Control in Electromechanical Systems*, 2009),
/// with `sign(0) = 0`.
///
/// On `ṡ = v + d` with `|d| ≤ D < k`, `s` reaches zero in at most `|s(0)| / (k − D)` seconds;
/// sampled at `dt`, it then chatters in a band of width `(k + D)·dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sign<F> {
    /// Switching gain `k ≥ 0` (input units).
    pub k: F,
}

impl<F: Float> Sign<F> {
    /// The relay law with gain `k`.
    pub fn new(k: F) -> Self {
        Sign { k }
    }

    /// `v(s) = −k sign(s)`.
    #[inline]
    pub fn evaluate(&self, s: F) -> F {
        -self.k * s.sign()
    }
}

/// The boundary-layer law `v = −k sat(s/ε)` (Slotine & Li 1991, *Applied Nonlinear Control*
/// ch. 7, "Sliding control"): linear with slope `k/ε` inside `|s| ≤ ε`, the relay outside.
///
/// `ε ≤ 0` (or NaN) gives the relay law [`Sign`], the limit `ε → 0⁺`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saturation<F> {
    /// Gain `k ≥ 0` (input units).
    pub k: F,
    /// Boundary-layer half-width `ε` (units of `s`).
    pub eps: F,
}

impl<F: Float> Saturation<F> {
    /// The boundary-layer law with gain `k` and half-width `eps`.
    pub fn new(k: F, eps: F) -> Self {
        Saturation { k, eps }
    }

    /// `v(s) = −k sat(s/ε)`.
    #[inline]
    pub fn evaluate(&self, s: F) -> F {
        if self.eps > F::ZERO {
            -self.k * (s / self.eps).sat()
        } else {
            -self.k * s.sign()
        }
    }
}

/// The smooth boundary-layer law `v = −k tanh(s/ε)`: Slotine & Li's boundary layer (1991,
/// ch. 7) with the sigmoid `tanh` in place of `sat` — infinitely differentiable, slope `k/ε` at
/// `s = 0`, and never exactly `±k`.
///
/// `ε ≤ 0` (or NaN) gives the relay law [`Sign`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tanh<F> {
    /// Gain `k ≥ 0` (input units).
    pub k: F,
    /// Layer width `ε` (units of `s`).
    pub eps: F,
}

impl<F: Float> Tanh<F> {
    /// The hyperbolic-tangent law with gain `k` and width `eps`.
    pub fn new(k: F, eps: F) -> Self {
        Tanh { k, eps }
    }

    /// `v(s) = −k tanh(s/ε)`.
    #[inline]
    pub fn evaluate(&self, s: F) -> F {
        if self.eps > F::ZERO {
            -self.k * (s / self.eps).tanh()
        } else {
            -self.k * s.sign()
        }
    }
}

/// The constant-plus-proportional rate reaching law `ṡ = −k sign(s) − q s` of Gao & Hung,
/// "Variable structure control of nonlinear systems: a new approach", IEEE Trans. Ind.
/// Electron. 40(1), 1993: `v = −k sign(s) − q s`.
///
/// The proportional term speeds up reaching far from the surface; the constant term gives
/// finite-time reaching near it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantProportional<F> {
    /// Constant rate `k ≥ 0` (input units).
    pub k: F,
    /// Proportional rate `q ≥ 0` (input units per unit of `s`).
    pub q: F,
}

impl<F: Float> ConstantProportional<F> {
    /// The constant-plus-proportional law with gains `k`, `q`.
    pub fn new(k: F, q: F) -> Self {
        ConstantProportional { k, q }
    }

    /// `v(s) = −k sign(s) − q s`.
    #[inline]
    pub fn evaluate(&self, s: F) -> F {
        -self.k * s.sign() - self.q * s
    }
}

/// The power-rate reaching law of Gao & Hung 1993: `v = −k |s|^a sign(s)`, `0 < a < 1`.
///
/// Continuous at `s = 0` and still finite-time: on `ṡ = v` the reaching time is
/// `|s(0)|^{1−a} / (k (1 − a))`. `a = 0` is the relay law, `a = 1` a linear law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerRate<F> {
    /// Gain `k ≥ 0`.
    pub k: F,
    /// Exponent `a`, normally in `(0, 1)`.
    pub a: F,
}

impl<F: Float> PowerRate<F> {
    /// The power-rate law with gain `k` and exponent `a`.
    pub fn new(k: F, a: F) -> Self {
        PowerRate { k, a }
    }

    /// `v(s) = −k ⌈s⌋^a`.
    #[inline]
    pub fn evaluate(&self, s: F) -> F {
        -self.k * s.signed_pow(self.a)
    }
}

/// The stateless laws share one sampled-data behaviour: `dt` is irrelevant, non-finite `s`
/// gives `0` with [`Status::NonFiniteInput`].
macro_rules! stateless_reaching_law {
    ($($law:ident),*) => {$(
        impl<F: Float> ReachingLaw<F> for $law<F> {
            #[inline]
            fn step(&mut self, s: F, dt: F) -> F {
                self.step_checked(s, dt).value
            }

            fn step_checked(&mut self, s: F, _dt: F) -> Checked<F> {
                if !s.is_finite() {
                    return Checked::new(F::ZERO, Status::NonFiniteInput);
                }
                let (v, status) = finite_output(self.evaluate(s));
                Checked::new(v, status)
            }

            fn reset(&mut self) {}

            fn invalid_gain(&self) -> Option<usize> {
                self.invalid()
            }

            fn linearization(&self, s: F) -> Option<(F, F)> {
                let slope = self.slope(s)?;
                let v = self.evaluate(s);
                if v.is_finite() && slope.is_finite() {
                    Some((v, slope))
                } else {
                    None
                }
            }
        }
    )*};
}

/// `dv/ds` of a relay `−k sign(s)`: 0 away from `s = 0`, none at it.
fn relay_slope<F: Float>(s: F) -> Option<F> {
    if s == F::ZERO || s.is_nan() {
        None
    } else {
        Some(F::ZERO)
    }
}

impl<F: Float> Sign<F> {
    /// `dv/ds`: 0 away from `s = 0`, none at it.
    fn slope(&self, s: F) -> Option<F> {
        relay_slope(s)
    }
}

impl<F: Float> Saturation<F> {
    /// `dv/ds`: `−k/ε` inside the layer, 0 outside, none on its edges (or at 0 for ε ≤ 0).
    fn slope(&self, s: F) -> Option<F> {
        if self.eps <= F::ZERO || self.eps.is_nan() {
            return relay_slope(s);
        }
        let r = s.abs();
        if r < self.eps {
            Some(-self.k / self.eps)
        } else if r > self.eps {
            Some(F::ZERO)
        } else {
            None
        }
    }
}

impl<F: Float> Tanh<F> {
    /// `dv/ds = −(k/ε)(1 − tanh²(s/ε))` (none at 0 for ε ≤ 0).
    fn slope(&self, s: F) -> Option<F> {
        if self.eps <= F::ZERO || self.eps.is_nan() {
            return relay_slope(s);
        }
        let t = (s / self.eps).tanh();
        Some(-self.k / self.eps * (F::ONE - t * t))
    }
}

impl<F: Float> ConstantProportional<F> {
    /// `dv/ds = −q` (none at 0 unless `k = 0`).
    fn slope(&self, s: F) -> Option<F> {
        if (s == F::ZERO && self.k != F::ZERO) || s.is_nan() {
            None
        } else {
            Some(-self.q)
        }
    }
}

impl<F: Float> PowerRate<F> {
    /// `dv/ds = −k a |s|^(a−1)` (none at 0 for a < 1).
    fn slope(&self, s: F) -> Option<F> {
        if s == F::ZERO || s.is_nan() {
            if self.a == F::ONE {
                Some(-self.k)
            } else {
                None
            }
        } else {
            Some(-self.k * self.a * s.abs().powf(self.a - F::ONE))
        }
    }
}

impl<F: Float> Sign<F> {
    /// `k` must be finite and positive.
    fn invalid(&self) -> Option<usize> {
        (!self.k.is_finite_positive()).then_some(1)
    }
}

impl<F: Float> Saturation<F> {
    /// `k` must be finite and positive (`ε ≤ 0` is the documented relay).
    fn invalid(&self) -> Option<usize> {
        (!self.k.is_finite_positive()).then_some(1)
    }
}

impl<F: Float> Tanh<F> {
    /// `k` must be finite and positive (`ε ≤ 0` is the documented relay).
    fn invalid(&self) -> Option<usize> {
        (!self.k.is_finite_positive()).then_some(1)
    }
}

impl<F: Float> ConstantProportional<F> {
    /// `k` finite and positive (it dominates the disturbance), `q` finite and ≥ 0.
    fn invalid(&self) -> Option<usize> {
        if !self.k.is_finite_positive() {
            Some(1)
        } else if !(self.q >= F::ZERO && self.q < F::INFINITY) {
            Some(2)
        } else {
            None
        }
    }
}

impl<F: Float> PowerRate<F> {
    /// `k` and `a` finite and positive.
    fn invalid(&self) -> Option<usize> {
        if !self.k.is_finite_positive() {
            Some(1)
        } else if !self.a.is_finite_positive() {
            Some(2)
        } else {
            None
        }
    }
}

stateless_reaching_law!(Sign, Saturation, Tanh, ConstantProportional, PowerRate);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_law_opposes_s_and_vanishes_at_zero() {
        let mut law = Sign::new(2.0);
        assert_eq!(law.step(0.3, 1e-3), -2.0);
        assert_eq!(law.step(-1e-9, 1e-3), 2.0);
        assert_eq!(law.step(0.0, 1e-3), 0.0);
    }

    #[test]
    fn saturation_is_linear_inside_the_layer_and_relay_outside() {
        let law = Saturation::new(4.0, 0.5);
        assert!((law.evaluate(0.25) + 2.0).abs() < 1e-15);
        assert_eq!(law.evaluate(3.0), -4.0);
        assert_eq!(law.evaluate(-3.0), 4.0);
        assert_eq!(Saturation::new(4.0, 0.0).evaluate(1e-12), -4.0);
        assert_eq!(Saturation::new(4.0, f64::NAN).evaluate(-1e-12), 4.0);
    }

    #[test]
    fn tanh_law_has_slope_k_over_eps_at_zero() {
        let law = Tanh::new(3.0, 0.1);
        let h = 1e-6;
        let slope = (law.evaluate(h) - law.evaluate(-h)) / (2.0 * h);
        assert!((slope + 30.0).abs() < 1e-6, "slope {slope}");
        assert!((law.evaluate(10.0) + 3.0).abs() < 1e-12);
        assert_eq!(Tanh::new(3.0, -1.0).evaluate(0.2), -3.0);
    }

    #[test]
    fn constant_proportional_adds_a_linear_term() {
        let law = ConstantProportional::new(1.0, 5.0);
        assert!((law.evaluate(0.2) + 2.0).abs() < 1e-15);
        assert!((law.evaluate(-0.2) - 2.0).abs() < 1e-15);
        assert_eq!(law.evaluate(0.0), 0.0);
    }

    #[test]
    fn power_rate_matches_its_definition() {
        let law = PowerRate::new(2.0, 0.5);
        assert!((law.evaluate(4.0) + 4.0).abs() < 1e-15);
        assert!((law.evaluate(-0.25) - 1.0).abs() < 1e-15);
        assert_eq!(law.evaluate(0.0), 0.0);
    }

    #[test]
    fn linearization_matches_finite_differences() {
        let h = 1e-7;
        let check = |law: &dyn ReachingLaw<f64>, eval: &dyn Fn(f64) -> f64, s: f64| {
            let (v, dv) = law.linearization(s).expect("differentiable here");
            assert_eq!(v, eval(s));
            let fd = (eval(s + h) - eval(s - h)) / (2.0 * h);
            assert!(
                (dv - fd).abs() < 1e-5 * fd.abs().max(1.0),
                "s = {s}: {dv} vs {fd}"
            );
        };
        let sat = Saturation::new(4.0, 0.5);
        let tanh = Tanh::new(3.0, 0.1);
        let cp = ConstantProportional::new(1.0, 5.0);
        let pr = PowerRate::new(2.0, 0.5);
        for s in [-0.7, -0.2, 0.0, 0.3, 0.9] {
            check(&sat, &|s| sat.evaluate(s), s);
            check(&tanh, &|s| tanh.evaluate(s), s);
        }
        for s in [-0.7, 0.3] {
            check(&cp, &|s| cp.evaluate(s), s);
            check(&pr, &|s| pr.evaluate(s), s);
        }
        assert!(Sign::new(1.0).linearization(0.0).is_none());
        assert!(cp.linearization(0.0).is_none());
        assert!(pr.linearization(0.0).is_none());
        assert!(sat.linearization(0.5).is_none());
        assert_eq!(Sign::new(2.0).linearization(-1.0), Some((2.0, 0.0)));
    }

    #[test]
    fn non_finite_s_gives_zero_and_a_status() {
        let mut law = ConstantProportional::new(1.0, 2.0);
        let out = law.step_checked(f64::NAN, 1e-3);
        assert_eq!(out, Checked::new(0.0, Status::NonFiniteInput));
        let out = law.step_checked(f64::NEG_INFINITY, 0.0);
        assert_eq!(out, Checked::new(0.0, Status::NonFiniteInput));
    }

    #[test]
    fn overflow_is_clamped_and_reported() {
        let mut law = ConstantProportional::new(1.0, 10.0);
        let out = law.step_checked(1e308, 1e-3);
        assert_eq!(out.value, -f64::MAX);
        assert_eq!(out.status, Status::NonFiniteOutput);
    }
}
