//! The super-twisting algorithm (Levant 1993), discretised explicitly and implicitly.

use super::finite_output;
use crate::checked::{Checked, Status, valid_step};
use crate::{Float, ReachingLaw};

/// The super-twisting algorithm of Levant, "Sliding order and sliding accuracy in sliding mode
/// control", Int. J. Control 58(6), 1993, discretised by explicit Euler:
///
/// ```text
/// v_k     = −α |s_k|^½ sign(s_k) + w_k
/// w_{k+1} = w_k − β·dt·sign(s_k)            (ẇ = −β sign(s))
/// ```
///
/// On `ṡ = v + d` with `|ḋ| ≤ L`, `s = ṡ = 0` is reached in finite time in continuous time
/// (e.g. `α = 1.5√L`, `β = 1.1L`, [`SuperTwisting::from_lipschitz`]) and `w → −d`. Sampled at
/// `dt`, explicit Euler leaves a residual oscillation of order `dt²` in `s` and `dt` in `v`.
/// [`SuperTwistingImplicit`] removes that oscillation without a disturbance (s = 0 exactly
/// after the reaching phase); with one it trades it for an offset of order `dt` in `s`
/// (`|s| ≤ dt·sup|d|`, see its docs) — a new user measured sup|s| 1.1e-5 (explicit) against
/// 1.4e-3 (implicit) at 1 kHz with |ḋ| ≤ 2.5. Choose the implicit law to stop chattering of
/// the control, the explicit one for the smallest |s| under a disturbance.
///
/// Non-finite `s` returns the integral term `w` and holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuperTwisting<F> {
    /// Gain `α` of the square-root term.
    pub alpha: F,
    /// Gain `β` of the integral term.
    pub beta: F,
    w: F,
}

impl<F: Float> SuperTwisting<F> {
    /// Super-twisting with gains `alpha`, `beta` and a zero integral term.
    pub fn new(alpha: F, beta: F) -> Self {
        SuperTwisting {
            alpha,
            beta,
            w: F::ZERO,
        }
    }

    /// Levant's standard gains for a disturbance whose derivative is bounded by `l`:
    /// `α = 1.5 √L`, `β = 1.1 L` (Levant 1998, Automatica 34(3); Shtessel et al. 2014).
    pub fn from_lipschitz(l: F) -> Self {
        Self::new(F::from_f64(1.5) * l.sqrt(), F::from_f64(1.1) * l)
    }

    /// The integral term `w`; on the sliding set it estimates `−d`.
    pub fn integral(&self) -> F {
        self.w
    }

    /// Sets the integral term, e.g. to a known feed-forward `−d(0)` before the first sample.
    pub fn set_integral(&mut self, w: F) {
        if w.is_finite() {
            self.w = w;
        }
    }
}

impl<F: Float> ReachingLaw<F> for SuperTwisting<F> {
    fn invalid_gain(&self) -> Option<usize> {
        if !self.alpha.is_finite_positive() {
            Some(1)
        } else if !self.beta.is_finite_positive() {
            Some(2)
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
            return Checked::new(self.w, Status::NonFiniteInput);
        }
        let (v, mut status) = finite_output(-self.alpha * s.signed_pow(F::HALF) + self.w);
        if !valid_step(dt) {
            return Checked::new(v, status.and(Status::InvalidStep));
        }
        let w_next = self.w - self.beta * dt * s.sign();
        if w_next.is_finite() {
            self.w = w_next;
        } else {
            status = Status::NonFiniteOutput;
        }
        Checked::new(v, status)
    }

    fn reset(&mut self) {
        self.w = F::ZERO;
    }
}

/// The super-twisting algorithm discretised by the implicit Euler method, after Brogliato,
/// Polyakov & Efimov, "The implicit discretization of the super-twisting sliding-mode control
/// algorithm", IEEE TAC 65(8), 2020.
///
/// # What is implemented
///
/// The continuous law on `ṡ = v` is `v = −α⌈s⌋^½ + w`, `ẇ ∈ −β Sgn(s)` (`Sgn` the set-valued
/// sign, `Sgn(0) = [−1, 1]`). Its implicit Euler discretisation with step `h` evaluates the
/// right-hand side at the *end* of the step:
///
/// ```text
/// s_{k+1} = s_k + h·v_k,     v_k = −α⌈s_{k+1}⌋^½ + w_{k+1},
/// w_{k+1} ∈ w_k − hβ·Sgn(s_{k+1}).
/// ```
///
/// The controller predicts `s_{k+1}` with the nominal model and picks the `v_k` that solves
/// these equations. Eliminating `v_k` and `w_{k+1}` leaves one generalised equation in
/// `x = s_{k+1}`, with `z = s_k + h·w_k`:
///
/// ```text
/// x + hα⌈x⌋^½ + h²β·Sgn(x) ∋ z.
/// ```
///
/// Its left side is maximal monotone, so the solution is unique, and it is closed form:
/// - `|z| ≤ h²β`: `x = 0`, with the selection `Sgn(0) ∋ z/(h²β)`, hence
///   `w_{k+1} = w_k − z/h` and `v_k = −s_k/h` — the law steers the prediction exactly to `0`;
/// - otherwise `sign(x) = sign(z)` and `r = |x|^½` solves `r² + hα r = |z| − h²β`:
///   `r = 2c / (hα + √(h²α² + 4c))`, `c = |z| − h²β > 0` (the cancellation-free root), then
///   `w_{k+1} = w_k − hβ sign(z)` and `v_k = −α sign(z)·r + w_{k+1}`.
///
/// No iteration, no data-dependent loop.
///
/// # What it buys, measured (see `tests/reaching.rs`)
///
/// On the discrete plant `s_{k+1} = s_k + h(v_k + d_k)` with `d = 0`, `(s, w)` reaches
/// `(0, 0)` in finitely many samples and stays there (in `f64`, `s` becomes exactly `0.0`),
/// where explicit Euler keeps a residual oscillation of `O(h²)` in `s` and `O(h)` in `v`. With a
/// disturbance the control has no sample-to-sample switching (its second differences are those
/// of `d` itself), but the accuracy is `O(h)`, not `O(h²)`: in the dead zone the law is
/// dead-beat, `v_k = −s_k/h`, so `s_{k+1} = h·d_k` and `|s| ≤ h·sup|d|` — larger than explicit
/// Euler's `O(L h²)` residual. That is a property of this discretisation, not of the
/// implementation; Seeber & Andritsch, "Proper implicit discretization of the super-twisting
/// controller — without and with actuator saturation", Automatica 173, 2025, propose a variant
/// that keeps the `O(L h²)` worst-case accuracy.
///
/// The prediction uses the model `ṡ = v` (unit input gain). In a sliding-mode controller
/// `u = u_eq + v` this holds when `L_g s = 1`; for another known input gain `b > 0` pass
/// `b·α`, `b·β` and divide the result by `b`.
///
/// Non-finite `s` returns the integral term `w` and holds it; a `dt` that is not finite and
/// positive returns `−α⌈s⌋^½ + w` (the explicit value) and advances nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuperTwistingImplicit<F> {
    /// Gain `α` of the square-root term.
    pub alpha: F,
    /// Gain `β` of the integral term.
    pub beta: F,
    w: F,
}

impl<F: Float> SuperTwistingImplicit<F> {
    /// Implicit super-twisting with gains `alpha`, `beta` and a zero integral term.
    pub fn new(alpha: F, beta: F) -> Self {
        SuperTwistingImplicit {
            alpha,
            beta,
            w: F::ZERO,
        }
    }

    /// `α = 1.5 √L`, `β = 1.1 L` for a disturbance whose derivative is bounded by `l` (as
    /// [`SuperTwisting::from_lipschitz`]).
    pub fn from_lipschitz(l: F) -> Self {
        Self::new(F::from_f64(1.5) * l.sqrt(), F::from_f64(1.1) * l)
    }

    /// The integral term `w_k` (the value the next sample starts from).
    pub fn integral(&self) -> F {
        self.w
    }

    /// Sets the integral term (ignored when not finite).
    pub fn set_integral(&mut self, w: F) {
        if w.is_finite() {
            self.w = w;
        }
    }

    /// One implicit step: `(v_k, w_{k+1})` for sample `s_k` and step `h > 0`.
    fn solve(&self, s: F, h: F) -> (F, F) {
        let z = s + h * self.w;
        let h2b = h * h * self.beta;
        if z.abs() <= h2b {
            // s_{k+1} = 0 with Sgn(0) ∋ z / (h²β).
            (-s / h, self.w - z / h)
        } else {
            let sigma = z.sign();
            let ha = h * self.alpha;
            let c = z.abs() - h2b;
            let r = (F::TWO * c) / (ha + (ha * ha + F::TWO * F::TWO * c).sqrt());
            let w_next = self.w - h * self.beta * sigma;
            (-self.alpha * sigma * r + w_next, w_next)
        }
    }
}

impl<F: Float> ReachingLaw<F> for SuperTwistingImplicit<F> {
    fn invalid_gain(&self) -> Option<usize> {
        if !self.alpha.is_finite_positive() {
            Some(1)
        } else if !self.beta.is_finite_positive() {
            Some(2)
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
            return Checked::new(self.w, Status::NonFiniteInput);
        }
        if !valid_step(dt) {
            let (v, status) = finite_output(-self.alpha * s.signed_pow(F::HALF) + self.w);
            return Checked::new(v, status.and(Status::InvalidStep));
        }
        let (v, w_next) = self.solve(s, dt);
        if v.is_finite() && w_next.is_finite() {
            self.w = w_next;
            Checked::ok(v)
        } else {
            let (v, _) = finite_output(v);
            Checked::new(v, Status::NonFiniteOutput)
        }
    }

    fn reset(&mut self) {
        self.w = F::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The implicit step must satisfy the equations it was derived from.
    #[test]
    fn implicit_step_solves_the_implicit_euler_equations() {
        let (alpha, beta, h) = (3.0f64, 5.0, 0.01);
        for &(s, w) in &[
            (1.0, 0.0),
            (-0.3, 2.0),
            (1e-4, -0.01),
            (2e-4, 0.0),
            (-5e-4, 0.01),
        ] {
            let mut law = SuperTwistingImplicit::new(alpha, beta);
            law.set_integral(w);
            let v = law.step(s, h);
            let w_next = law.integral();
            let x = s + h * v;
            // v = −α⌈x⌋^½ + w_{k+1}
            let residual = v - (-alpha * x.signed_pow(0.5) + w_next);
            assert!(
                residual.abs() < 1e-12,
                "residual {residual} at s={s}, w={w}"
            );
            // w_{k+1} − w_k = −hβ·σ with σ ∈ Sgn(x)
            let sigma = (w - w_next) / (h * beta);
            if x.abs() > 1e-15 {
                assert!((sigma - x.sign()).abs() < 1e-9, "σ={sigma}, x={x}");
            } else {
                assert!(sigma.abs() <= 1.0 + 1e-12, "σ={sigma}");
            }
        }
    }

    #[test]
    fn explicit_step_is_forward_euler() {
        let mut law = SuperTwisting::new(2.0f64, 3.0);
        let v = law.step(0.25, 0.1);
        assert!((v + 2.0 * 0.5).abs() < 1e-15);
        assert!((law.integral() + 0.3).abs() < 1e-15);
        law.reset();
        assert_eq!(law.integral(), 0.0);
    }

    #[test]
    fn from_lipschitz_uses_levants_gains() {
        let law = SuperTwisting::from_lipschitz(4.0f64);
        assert!((law.alpha - 3.0).abs() < 1e-15);
        assert!((law.beta - 4.4).abs() < 1e-12);
    }

    #[test]
    fn invalid_inputs_hold_the_integral() {
        let mut law = SuperTwistingImplicit::new(1.0f64, 1.0);
        law.set_integral(0.5);
        let out = law.step_checked(f64::NAN, 1e-3);
        assert_eq!(out, Checked::new(0.5, Status::NonFiniteInput));
        let out = law.step_checked(0.0, 0.0);
        assert_eq!(out, Checked::new(0.5, Status::InvalidStep));
        let out = law.step_checked(0.0, f64::INFINITY);
        assert_eq!(out.status, Status::InvalidStep);
        assert_eq!(law.integral(), 0.5);
        let mut law = SuperTwisting::new(1.0f64, 1.0);
        assert_eq!(law.step_checked(0.25, -1.0).status, Status::InvalidStep);
        assert_eq!(law.integral(), 0.0);
    }
}
