//! Zero tests for certificates: does an expression vanish identically?
//!
//! Exactly when the simplifier reduces it to the constant 0; otherwise by evaluation at many
//! random points, accepting a value when it is zero up to the rounding error its evaluation
//! may carry (see [`Graph::eval_with_scale`]).

use crate::graph::{Graph, Id, Sym};
use crate::hash::FxHashMap;
use crate::rng::SplitMix64;
use crate::wide::Wide;

/// How to sample points for a numeric zero test.
#[derive(Clone, Debug)]
pub struct Sampler {
    ranges: FxHashMap<Sym, (f64, f64)>,
    default: (f64, f64),
    /// Points at which the expression must evaluate finite and vanish.
    pub points: usize,
    /// Seed of the point generator.
    pub seed: u64,
    /// Accept `|value| ≤ rel_tol · scale`.
    pub rel_tol: f64,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler {
            ranges: FxHashMap::default(),
            default: (-2.0, 2.0),
            points: 24,
            seed: 0x5eed_c0de,
            rel_tol: 1e-9,
        }
    }
}

impl Sampler {
    /// Draws symbol `s` uniformly from `[lo, hi)` (e.g. positive ranges for masses, gains).
    pub fn range(mut self, s: Sym, lo: f64, hi: f64) -> Self {
        self.ranges.insert(s, (lo, hi));
        self
    }
    /// The range of symbols not set explicitly.
    pub fn default_range(mut self, lo: f64, hi: f64) -> Self {
        self.default = (lo, hi);
        self
    }
    /// Sets [`Sampler::range`] in place.
    pub fn set_range(&mut self, s: Sym, lo: f64, hi: f64) {
        self.ranges.insert(s, (lo, hi));
    }
    fn range_of(&self, s: Sym) -> (f64, f64) {
        self.ranges.get(&s).copied().unwrap_or(self.default)
    }
}

/// The verdict of a zero test.
#[derive(Clone, Debug, PartialEq)]
pub enum ZeroTest {
    /// The simplifier reduced the expression to the constant 0: a proof.
    Exact,
    /// Zero up to rounding at every sampled point, evaluated with an unbounded exponent (so a
    /// plant with coefficients of 1e308 is checked, not overflowed).
    Numeric {
        /// Points evaluated.
        points: usize,
        /// Largest `|value| / scale` seen.
        max_relative: f64,
        /// Of those points, how many an evaluation in f64 (the arithmetic of the generated
        /// code) could not compute: an intermediate value overflowed.
        f64_failures: usize,
    },
    /// Not zero: a witness.
    NonZero {
        /// The point (symbol, value).
        point: Vec<(Sym, f64)>,
        /// The value there.
        value: f64,
        /// Its rounding scale.
        scale: f64,
    },
    /// Too few points where the expression is defined (finite even without an exponent
    /// bound) to decide.
    Inconclusive {
        /// Points tried.
        tried: usize,
        /// Points where the expression was finite.
        finite: usize,
    },
}

impl ZeroTest {
    /// `true` for `Exact` and `Numeric`.
    pub fn is_zero(&self) -> bool {
        matches!(self, ZeroTest::Exact | ZeroTest::Numeric { .. })
    }
}

impl Graph {
    /// Tests whether `e` vanishes identically.
    pub fn zero_test(&self, e: Id, sampler: &Sampler) -> ZeroTest {
        if self.is_zero(e) {
            return ZeroTest::Exact;
        }
        let order = self.reachable(&[e]);
        let mut syms: Vec<Sym> = order.iter().filter_map(|&id| self.as_sym(id)).collect();
        syms.sort_unstable();
        let mut rng = SplitMix64::new(sampler.seed);
        let mut finite = 0;
        let mut tried = 0;
        let mut max_relative: f64 = 0.0;
        let mut f64_failures = 0;
        let max_tries = sampler.points * 8;
        while finite < sampler.points && tried < max_tries {
            tried += 1;
            let point: Vec<(Sym, f64)> = syms
                .iter()
                .map(|&s| {
                    let (lo, hi) = sampler.range_of(s);
                    (s, rng.uniform(lo, hi))
                })
                .collect();
            let env = |s: Sym| point.iter().find(|p| p.0 == s).map_or(f64::NAN, |p| p.1);
            // f64 first: where it stays finite, normal and passes, the extended-exponent
            // evaluation (the same mantissa arithmetic, several times slower) would agree;
            // anything else is decided by that evaluation.
            let (v64, s64) = self.eval_with_scale_on(&order, e, &env);
            let f64_ok = v64.is_finite() && s64.is_finite();
            if f64_ok && s64 >= f64::MIN_POSITIVE {
                let rel = v64.abs() / s64;
                if rel <= sampler.rel_tol {
                    finite += 1;
                    max_relative = max_relative.max(rel);
                    continue;
                }
            }
            let (value, scale) = self.eval_wide_with_scale_on(&order, e, &env);
            if !value.is_finite() || !scale.is_finite() {
                continue;
            }
            finite += 1;
            let rel = relative(value, scale);
            if rel > sampler.rel_tol {
                return ZeroTest::NonZero {
                    point,
                    value: value.to_f64(),
                    scale: scale.to_f64(),
                };
            }
            max_relative = max_relative.max(rel);
            f64_failures += usize::from(!f64_ok);
        }
        if finite < sampler.points {
            return ZeroTest::Inconclusive { tried, finite };
        }
        ZeroTest::Numeric {
            points: finite,
            max_relative,
            f64_failures,
        }
    }
}

/// `|value| / scale` (or `|value|` for a zero scale), computed without overflow.
fn relative(value: Wide, scale: Wide) -> f64 {
    if scale == Wide::ZERO {
        value.abs().to_f64()
    } else {
        value.abs().mul(scale.recip()).to_f64()
    }
}
