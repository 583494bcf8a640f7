//! The certificate check every design runs before any code is emitted: residuals that must
//! vanish identically (`V̇ + Σ k z² ≡ 0`, `ṡ(u_eq) ≡ 0`, …), tested exactly by the simplifier
//! or at random points (see [`crate::check::vanishes`]). One mechanism for all designs, so a
//! verdict and its message mean the same thing whichever law was derived. The numeric test
//! runs with an unbounded exponent, so an overflow of the test is never taken for a failure
//! of the certificate; that f64 (the generated code's arithmetic) overflows at the sampled
//! points is reported as what it is.

use proc_macro2::Span;
use smc_symbolic::{DiffError, Graph, Id, Sampler, ZeroTest};

use crate::check;
use crate::ctxt::Ctxt;

/// Why a certificate was not accepted.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// A residual is not zero at a sampled point: the law is wrong for this model.
    NonZero {
        /// The residual's value.
        value: f64,
        /// Its rounding scale.
        scale: f64,
    },
    /// Too few sampled points gave a finite residual to decide.
    Inconclusive {
        /// Points tried.
        tried: usize,
        /// Points where the residual was finite.
        finite: usize,
    },
    /// The residual could not be formed (a derivative that does not exist).
    Diff(String),
    /// The certificate holds (checked with an unbounded exponent), but in f64, the
    /// arithmetic of the generated code, its evaluation overflows at most of the sampled
    /// points.
    F64Range {
        /// Points checked.
        points: usize,
        /// Points where f64 evaluation failed.
        failures: usize,
    },
    /// Constants of the derivation overflowed or underflowed while folding (products of
    /// the model's coefficients beyond f64's range): neither the check nor the code can
    /// compute the law.
    Constants,
}

/// Tests every residual; `Ok` when all vanish identically.
pub fn verify(g: &Graph, residuals: &[Id], smp: &Sampler) -> Result<(), Failure> {
    if g.has_constant_out_of_f64_range(residuals) {
        return Err(Failure::Constants);
    }
    let mut range: Option<(usize, usize)> = None;
    for &r in residuals {
        match g.zero_test(r, smp) {
            ZeroTest::Exact => {}
            ZeroTest::Numeric {
                points,
                f64_failures,
                ..
            } => {
                // A plant may overflow on part of the sampled box (x.powi(1000) for |x| > 1);
                // when f64 fails at most points, the generated code is useless.
                if 2 * f64_failures > points && range.is_none_or(|(_, f)| f64_failures > f) {
                    range = Some((points, f64_failures));
                }
            }
            ZeroTest::NonZero { value, scale, .. } => {
                return Err(Failure::NonZero { value, scale });
            }
            ZeroTest::Inconclusive { tried, finite } => {
                if !check::vanishes(g, r, smp) {
                    return Err(Failure::Inconclusive { tried, finite });
                }
            }
        }
    }
    match range {
        Some((points, failures)) => Err(Failure::F64Range { points, failures }),
        None => Ok(()),
    }
}

/// [`verify`] for residuals that may not have been formed, reporting a failure in `cx`:
/// `what` names the certificate (e.g. "V̇ + Σ k_i z_i²") in the message. Returns `true` when
/// the certificate holds.
pub fn require(
    g: &Graph,
    residuals: Result<Vec<Id>, DiffError>,
    smp: &Sampler,
    law: &str,
    what: &str,
    cx: &mut Ctxt,
) -> bool {
    let verdict = match residuals {
        Ok(rs) => verify(g, &rs, smp),
        Err(e) => Err(Failure::Diff(e.to_string())),
    };
    let detail = match verdict {
        Ok(()) => return true,
        Err(Failure::NonZero { value, scale }) => {
            format!("{what} = {value:e} at a random point (scale {scale:e})")
        }
        Err(Failure::Inconclusive { tried, finite }) => format!(
            "the law is defined at only {finite} of {tried} random points (elsewhere it is NaN, \
             even evaluated without overflow), too few to check it"
        ),
        Err(Failure::Diff(e)) => e,
        Err(Failure::Constants) => {
            cx.error_at(
                Span::call_site(),
                format!(
                    "computing the {law} leaves the range of f64: products of the model's \
                     constants overflow or underflow it (beyond ±1.8e308 or below 2.2e-308), so \
                     neither the certificate check nor the generated code can compute the law. \
                     Rescale the model (choose units that bring its coefficients nearer 1). No \
                     code was generated"
                ),
            );
            return false;
        }
        Err(Failure::F64Range { points, failures }) => {
            cx.error_at(
                Span::call_site(),
                format!(
                    "the Lyapunov certificate of the {law} holds ({what} vanishes at {points} random \
                     points, checked without overflow), but in f64, the arithmetic of the generated \
                     code, evaluating it overflows at {failures} of them: the generated code would \
                     not be finite for most states of the sampled range. The model's values are too \
                     large or too small for f64 there (its constants, or powers such as \
                     `x.powi(1000)`); rescale the model (choose units that bring its coefficients \
                     nearer 1). No code was generated"
                ),
            );
            return false;
        }
    };
    cx.error_at(
        Span::call_site(),
        format!(
            "the Lyapunov certificate of the {law} does not hold ({detail}); no code was generated"
        ),
    );
    false
}
