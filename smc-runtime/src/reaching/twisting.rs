//! The twisting algorithm, a second-order sliding-mode law for relative degree two.

use super::finite_output;
use crate::checked::{Checked, Status, valid_step};
use crate::{Float, ReachingLaw};

/// The twisting algorithm (Levant 1993, Int. J. Control 58(6); Shtessel, Edwards, Fridman & Levant,
/// *Sliding Mode Control and Observation*, 2014):
///
/// ```text
/// v = −r₁ sign(s) − r₂ sign(ṡ),      r₁ > r₂ > 0,
/// ```
///
/// for `s̈ = v + d`, `|d| ≤ D`: with `r₁ − r₂ > D` and `r₂ > D` it drives `s = ṡ = 0` in finite
/// time (a sufficient condition; Levant 1993 gives the sharp one for a varying input gain).
///
/// `sign(ṡ)` is taken from successive samples, `sign(s_k − s_{k−1})` (`dt > 0`, so the sign of
/// the difference quotient is the sign of the difference); on the first sample after
/// construction or [`reset`](ReachingLaw::reset) it is `0`. Non-finite `s` gives `0` and does not
/// replace the stored sample; an invalid `dt` evaluates the law without storing the sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Twisting<F> {
    /// Gain `r₁` of `sign(s)`.
    pub r1: F,
    /// Gain `r₂` of `sign(ṡ)`.
    pub r2: F,
    s_prev: F,
    has_prev: bool,
}

impl<F: Float> Twisting<F> {
    /// The twisting law with gains `r1 > r2 > 0`.
    pub fn new(r1: F, r2: F) -> Self {
        Twisting {
            r1,
            r2,
            s_prev: F::ZERO,
            has_prev: false,
        }
    }

    /// The previous sample of `s`, if there is one.
    pub fn previous_sample(&self) -> Option<F> {
        if self.has_prev {
            Some(self.s_prev)
        } else {
            None
        }
    }
}

impl<F: Float> ReachingLaw<F> for Twisting<F> {
    /// `r₁ > r₂ > 0`, both finite: `r₁` is reported when it is not above `r₂`.
    fn invalid_gain(&self) -> Option<usize> {
        if !self.r2.is_finite_positive() {
            Some(2)
        } else if !(self.r1.is_finite_positive() && self.r1 > self.r2) {
            Some(1)
        } else {
            None
        }
    }

    #[inline]
    fn step(&mut self, s: F, dt: F) -> F {
        self.step_checked(s, dt).value
    }

    fn step_checked(&mut self, s: F, dt: F) -> Checked<F> {
        if !s.is_finite() {
            return Checked::new(F::ZERO, Status::NonFiniteInput);
        }
        let sign_ds = if self.has_prev {
            (s - self.s_prev).sign()
        } else {
            F::ZERO
        };
        let (v, status) = finite_output(-self.r1 * s.sign() - self.r2 * sign_ds);
        if !valid_step(dt) {
            return Checked::new(v, status.and(Status::InvalidStep));
        }
        self.s_prev = s;
        self.has_prev = true;
        Checked::new(v, status)
    }

    fn reset(&mut self) {
        self.s_prev = F::ZERO;
        self.has_prev = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_sample_has_no_derivative_term() {
        let mut law = Twisting::new(3.0f64, 1.0);
        assert_eq!(law.step(0.5, 1e-3), -3.0);
        // s grew: sign(ṡ) = +1 adds −r₂.
        assert_eq!(law.step(0.6, 1e-3), -4.0);
        // s shrank while positive: the terms oppose.
        assert_eq!(law.step(0.55, 1e-3), -2.0);
        law.reset();
        assert_eq!(law.previous_sample(), None);
        assert_eq!(law.step(-0.5, 1e-3), 3.0);
    }

    #[test]
    fn invalid_samples_are_not_stored() {
        let mut law = Twisting::new(3.0f64, 1.0);
        law.step(0.5, 1e-3);
        assert_eq!(law.step_checked(f64::NAN, 1e-3).value, 0.0);
        assert_eq!(law.step_checked(0.7, 0.0).status, Status::InvalidStep);
        assert_eq!(law.previous_sample(), Some(0.5));
    }
}
