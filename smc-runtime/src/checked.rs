//! What a runtime block did with its last sample: every `step` has a `step_checked` twin that
//! returns the same value together with a [`Status`].
//!
//! The policy is uniform across the crate:
//! - a non-finite measurement (NaN, ±∞) is never integrated: internal states keep their
//!   previous values and the block returns a documented fallback (see each type);
//! - a step `dt` that is not a finite positive number advances nothing: the block returns its
//!   output at the current sample and keeps its states;
//! - a state update that would overflow is refused: the previous state is kept.
//!
//! So internal states are finite whenever they started finite, and a status says why a value
//! is a fallback. Nothing here panics.

use crate::{ControlError, Float};

/// The 0-based position of the first entry of `params` that is not a finite positive number
/// (zero, negative, NaN, ±∞), or `None`: the design-parameter test of the generated
/// controllers' checked calls (see [`ControlError::InvalidGain`]). One integer comparison per
/// entry ([`Float::is_finite_positive`]), no allocation, never panics.
#[inline]
pub fn first_invalid_gain<F: Float>(params: &[F]) -> Option<usize> {
    // One branch on the good path; the search only when something is wrong.
    let mut all = true;
    for &p in params {
        all &= p.is_finite_positive();
    }
    if all {
        None
    } else {
        first_invalid_gain_cold(params)
    }
}

#[cold]
#[inline(never)]
fn first_invalid_gain_cold<F: Float>(params: &[F]) -> Option<usize> {
    params.iter().position(|&p| !p.is_finite_positive())
}

/// Outcome of the last step of a runtime block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Status {
    /// The sample was used and every state was advanced.
    #[default]
    Ok,
    /// An input sample was NaN or infinite; states were held and the fallback returned.
    NonFiniteInput,
    /// `dt` was zero, negative or not finite; states were held (no time passed).
    InvalidStep,
    /// A gain or time constant is unusable (e.g. a non-positive bandwidth); the block falls back
    /// to the behaviour its documentation gives for that case.
    InvalidParameter,
    /// The update overflowed although every input was finite; the previous state was kept.
    NonFiniteOutput,
}

impl Status {
    /// `true` for [`Status::Ok`].
    #[inline]
    pub fn is_ok(self) -> bool {
        matches!(self, Status::Ok)
    }

    /// The first non-`Ok` of two statuses (so a chain of blocks reports its first problem).
    #[inline]
    pub fn and(self, other: Status) -> Status {
        if self.is_ok() { other } else { self }
    }

    /// The matching [`ControlError`] for generated controllers' checked variants, if any.
    ///
    /// [`Status::InvalidStep`] and [`Status::InvalidParameter`] map to
    /// [`ControlError::NonFiniteInput`]: a controller's caller gave it an unusable number.
    pub fn to_control_error(self) -> Option<ControlError> {
        match self {
            Status::Ok => None,
            Status::NonFiniteInput | Status::InvalidStep | Status::InvalidParameter => {
                Some(ControlError::NonFiniteInput)
            }
            Status::NonFiniteOutput => Some(ControlError::NonFiniteOutput),
        }
    }
}

impl core::fmt::Display for Status {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Status::Ok => "ok",
            Status::NonFiniteInput => "an input sample is not finite; states held",
            Status::InvalidStep => "dt is not a finite positive number; states held",
            Status::InvalidParameter => "a parameter is unusable; documented fallback used",
            Status::NonFiniteOutput => "the update overflowed; previous state kept",
        })
    }
}

/// A value together with the [`Status`] of the step that produced it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checked<T> {
    /// What the unchecked `step` returns (a fallback when `status` is not `Ok`).
    pub value: T,
    /// What happened.
    pub status: Status,
}

impl<T> Checked<T> {
    /// A value with [`Status::Ok`].
    #[inline]
    pub fn ok(value: T) -> Self {
        Checked {
            value,
            status: Status::Ok,
        }
    }

    /// A value with the given status.
    #[inline]
    pub fn new(value: T, status: Status) -> Self {
        Checked { value, status }
    }

    /// `Some(value)` when the status is `Ok`.
    #[inline]
    pub fn into_option(self) -> Option<T> {
        if self.status.is_ok() {
            Some(self.value)
        } else {
            None
        }
    }

    /// `Ok(value)`, or the status as the error.
    #[inline]
    pub fn into_result(self) -> Result<T, Status> {
        if self.status.is_ok() {
            Ok(self.value)
        } else {
            Err(self.status)
        }
    }
}

/// `true` when `dt` can advance a state: finite and strictly positive.
#[inline]
pub(crate) fn valid_step<F: Float>(dt: F) -> bool {
    dt.is_finite() && dt > F::ZERO
}

/// `v` if finite; `±F::MAX` with [`Status::NonFiniteOutput`] if it overflowed to `±∞`; `0` with
/// that status if it is NaN. Every output of the crate passes through this, so outputs are
/// always finite.
#[inline]
pub(crate) fn finite_output<F: Float>(v: F) -> (F, Status) {
    if v.is_finite() {
        (v, Status::Ok)
    } else if v.is_nan() {
        (F::ZERO, Status::NonFiniteOutput)
    } else {
        (v.clamp_to(-F::MAX, F::MAX), Status::NonFiniteOutput)
    }
}

/// [`finite_output`] on every entry; the status is the first problem.
#[inline]
pub(crate) fn finite_outputs<F: Float, const N: usize>(values: [F; N]) -> ([F; N], Status) {
    let mut status = Status::Ok;
    let mut out = values;
    for v in out.iter_mut() {
        let (finite, s) = finite_output(*v);
        *v = finite;
        status = status.and(s);
    }
    (out, status)
}

/// `true` when every entry is finite.
#[inline]
pub(crate) fn all_finite<F: Float>(values: &[F]) -> bool {
    values.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn and_keeps_the_first_problem() {
        assert_eq!(Status::Ok.and(Status::InvalidStep), Status::InvalidStep);
        assert_eq!(
            Status::NonFiniteInput.and(Status::InvalidStep),
            Status::NonFiniteInput
        );
        assert_eq!(Status::Ok.and(Status::Ok), Status::Ok);
    }

    #[test]
    fn checked_converts_by_status() {
        assert_eq!(Checked::ok(1.0).into_option(), Some(1.0));
        assert_eq!(
            Checked::new(0.0, Status::NonFiniteInput).into_result(),
            Err(Status::NonFiniteInput)
        );
        assert_eq!(
            Status::NonFiniteOutput.to_control_error(),
            Some(ControlError::NonFiniteOutput)
        );
        assert_eq!(Status::Ok.to_control_error(), None);
    }

    #[test]
    fn valid_step_rejects_zero_negative_and_non_finite() {
        assert!(valid_step(1e-3f64));
        assert!(!valid_step(0.0f64));
        assert!(!valid_step(-1.0f32));
        assert!(!valid_step(f64::NAN));
        assert!(!valid_step(f64::INFINITY));
    }
}

#[cfg(test)]
mod gain_tests {
    use super::*;

    #[test]
    fn finite_positive_is_exactly_the_open_half_line() {
        for v in [f64::MIN_POSITIVE, 5e-324, 1.0, f64::MAX] {
            assert!(v.is_finite_positive(), "{v}");
            let w = v as f32;
            assert_eq!(w.is_finite_positive(), w > 0.0 && w.is_finite(), "{v}");
        }
        for v in [
            0.0,
            -0.0,
            -1.0,
            -5e-324,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert!(!v.is_finite_positive(), "{v}");
            assert!(!(v as f32).is_finite_positive(), "{v}");
        }
        assert_eq!(first_invalid_gain(&[1.0, 2.0, 0.0, f64::NAN]), Some(2));
        assert_eq!(first_invalid_gain(&[1.0f32, 2.0]), None);
        assert_eq!(first_invalid_gain::<f64>(&[]), None);
    }
}
