//! Gain design that survives sampling: the user states the error dynamics they want (a
//! bandwidth or real poles) and the sample period; the design returns gains (weights of the
//! Lyapunov function for analytic backstepping; τ or ωₙ for the filtered methods) whose
//! linearised sampled loop is stable with a margin, or says why none exist.
//!
//! # Analytic backstepping: weighted Lyapunov function
//!
//! With `V = ½ Σ c_i z_i²` (the generated `with_weights`), the law's cross term is
//! `w_i g_{i−1} z_{i−1}`, `w_i = c_{i−1}/c_i`, and the error system is tridiagonal,
//!
//! ```text
//! ż_i = −k_i z_i + g_i z_{i+1} − w_i g_{i−1} z_{i−1},
//! ```
//!
//! whose characteristic polynomial depends on the diagonal `−k_i` and the products of the
//! off-diagonal pairs `−w_{i+1} g_i² =: −ρ_i²` only (`p_{i+1}(λ) = (λ + k_{i+1}) p_i(λ) +
//! ρ_i² p_{i−1}(λ)`). With unit weights `ρ_i = g_i`: a plant with a large `g_i` (a stiff joint,
//! a fast motor) puts lightly damped error modes near `|g_i|` whatever the gains, and the
//! zero-order hold destabilises them first (issue 9: the flexible joint's ζ ≈ 0.04 pair at
//! 226 rad/s). The design chooses the couplings instead, `c_{i+1}/c_i = g_i²/ρ_i²` with `g_i` at
//! the operating point (read off the linearisation: `g_i = ∂ẋ_i/∂x_{i+1}`, `g_n = ∂ẋ_n/∂u`):
//!
//! - [`Target::Bandwidth`]`(ω)`: `k_i = ω`, `ρ_i = ω/2`, so every error pole has real part
//!   `−ω` (the skew part has zero diagonal) and imaginary parts `±(ω/2)·2cos(jπ/(n+1))`, damping
//!   ≥ 0.77 for n ≤ 8;
//! - [`Target::Poles`]`(p)` (real, negative): `k_i = −p_i`, `ρ_i = 0.1·√(k_i k_{i+1})`, so the
//!   poles are within a few per cent of `p`.
//!
//! The certificate `V̇ = −Σ c_i k_i z_i²` holds exactly for every choice (checked when the
//! macro ran). The design is then checked on the sampled loop ([`super::max_stable_period_with`]
//! at least `margin × dt`); if the target is too fast for the sample period the error names
//! the fastest bandwidth that passes.
//!
//! # Filtered methods: a search
//!
//! DSC and command-filtered backstepping keep the plant's cross term (their certificates are
//! about `V = ½ Σ z_i²`), so the design searches: gains `k_i = κ` from `ω` up (×1.5 steps, to
//! `κ·dt ≤ ½`) and, for each, the filter (DSC `τ`, command filter `ωₙ` with ζ = 1) on a
//! logarithmic grid, keeping the first `κ` for which some filter passes the sampled check
//! (spectral radius below 1 on a grid of periods up to `margin × dt`, then confirmed with
//! [`super::max_stable_period_with`]) and, for that `κ`, the filter with the smallest spectral
//! radius at `dt`.
//!
//! # Scope
//!
//! Single-input backstepping only (`Linearization<N, R, 1, 0>` for the analytic design,
//! `Linearization<N, R, 1, Q>` for the filtered ones): the weighted Lyapunov function and the
//! scalar couplings `ρ_i` are those of a chain. Multi-input (block) backstepping has no
//! `with_weights` and no design here — its gains are chosen by hand and checked with
//! [`super::max_stable_period`], which works for any number of inputs; so is sliding mode.
//! Passing such a controller fails to compile with a trait-bound error naming
//! `Linearization<N, R, 1, _>`.

use smc_runtime::{Float, Linearization};

use super::{Delay, Mode, error_system_modes, max_stable_period_with, spectral_radius_with};

/// The error dynamics asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// Every error pole with real part `−ω` (rad/s).
    Bandwidth(f64),
    /// Real error poles `p_1..p_n < 0` (rad/s), one per state.
    Poles(Vec<f64>),
}

/// What the design must achieve.
#[derive(Clone, Debug, PartialEq)]
pub struct Intent {
    /// The error dynamics.
    pub target: Target,
    /// The sample period the law will run at (s).
    pub sample_period: f64,
    /// Computation delay of the target.
    pub delay: Delay,
    /// The linearised sampled loop must stay stable up to `margin × sample_period` (≥ 1;
    /// 2 by [`Intent::new`]).
    pub margin: f64,
}

impl Intent {
    /// `target` at `sample_period`, no delay, margin 2.
    pub fn new(target: Target, sample_period: f64) -> Intent {
        Intent {
            target,
            sample_period,
            delay: Delay::None,
            margin: 2.0,
        }
    }
}

/// A design that passed the sampled check.
#[derive(Clone, Debug, PartialEq)]
pub struct Designed<const N: usize> {
    /// Gains `k_1..k_n`.
    pub gains: [f64; N],
    /// Weights `c_1..c_n` of `V = ½ Σ c_i z_i²` (all 1 for the filtered methods).
    pub weights: [f64; N],
    /// The filters' parameter (DSC `τ` in s, command filter `ωₙ` in rad/s), if any.
    pub filter: Option<f64>,
    /// Spectral radius of the linearised sampled loop at the sample period.
    pub spectral_radius: f64,
    /// Its largest stable period (s).
    pub max_stable_period: f64,
    /// Continuous-time modes of the designed loop.
    pub modes: Vec<Mode>,
}

/// Why no design was returned.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignError {
    /// The intent is not usable (a non-positive bandwidth or period, a pole that is not real
    /// negative, the wrong number of poles).
    InvalidIntent(String),
    /// An input gain `g_i` vanishes at the operating point: no weight can set its coupling.
    SingularGain {
        /// 1-based `i`.
        index: usize,
    },
    /// The target is too fast for the sample period: the designed loop's largest stable
    /// period is below `margin × dt`.
    TooFast {
        /// The designed loop's largest stable period (s).
        max_stable_period: f64,
        /// The fastest bandwidth (rad/s) whose design passes at this period and margin
        /// (0 if none does).
        fastest_bandwidth: f64,
    },
    /// No gain and filter on the search grid passes (filtered methods).
    NoneFound {
        /// The best largest stable period met on the grid (s), for the gains and filter given.
        best_period: f64,
        /// Those gains' `κ` (rad/s) …
        gain: f64,
        /// … and filter parameter.
        filter: f64,
    },
}

impl core::fmt::Display for DesignError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DesignError::InvalidIntent(why) => write!(f, "unusable intent: {why}"),
            DesignError::SingularGain { index } => write!(
                f,
                "the input gain g_{index} vanishes at the operating point, so no weight can set its coupling"
            ),
            DesignError::TooFast {
                max_stable_period,
                fastest_bandwidth,
            } => write!(
                f,
                "the target is too fast for the sample period: the designed loop is stable only up to \
                 {max_stable_period:.3e} s; the fastest bandwidth that passes is {fastest_bandwidth:.3} rad/s"
            ),
            DesignError::NoneFound {
                best_period,
                gain,
                filter,
            } => write!(
                f,
                "no gains and filter on the search grid keep the sampled loop stable with the margin; the \
                 best (k = {gain:.3}, filter {filter:.3e}) is stable up to {best_period:.3e} s"
            ),
        }
    }
}

impl std::error::Error for DesignError {}

fn check_intent(intent: &Intent, n: usize) -> Result<(), DesignError> {
    let bad = |s: &str| Err(DesignError::InvalidIntent(s.to_string()));
    if !(intent.sample_period > 0.0 && intent.sample_period.is_finite()) {
        return bad("the sample period must be finite and positive");
    }
    if !(intent.margin >= 1.0 && intent.margin.is_finite()) {
        return bad("the margin must be a finite number ≥ 1");
    }
    match &intent.target {
        Target::Bandwidth(w) if !(*w > 0.0 && w.is_finite()) => {
            bad("the bandwidth must be finite and positive")
        }
        Target::Poles(p) if p.len() != n => bad(&format!("{} poles for {n} states", p.len())),
        Target::Poles(p) if p.iter().any(|v| !(*v < 0.0 && v.is_finite())) => {
            bad("every pole must be real, finite and negative")
        }
        _ => Ok(()),
    }
}

/// Gains and couplings `(k_i, ρ_i)` of a target (see the module docs).
fn gains_and_couplings<const N: usize>(target: &Target) -> ([f64; N], [f64; N]) {
    let mut k = [0.0; N];
    let mut rho = [0.0; N];
    match target {
        Target::Bandwidth(w) => {
            k = [*w; N];
            rho = [0.5 * w; N];
        }
        Target::Poles(p) => {
            for i in 0..N {
                k[i] = -p[i];
            }
            for i in 0..N.saturating_sub(1) {
                rho[i] = 0.1 * (k[i] * k[i + 1]).sqrt();
            }
        }
    }
    (k, rho)
}

/// The weights `c` with `c_1 = 1`, `c_{i+1}/c_i = g_i²/ρ_i²`.
fn weights<const N: usize>(g: &[f64; N], rho: &[f64; N]) -> Result<[f64; N], DesignError> {
    let mut c = [1.0; N];
    for i in 1..N {
        let gi = g[i - 1];
        if gi.abs() <= 1e-12 * rho[i - 1].max(1.0) || !gi.is_finite() {
            return Err(DesignError::SingularGain { index: i });
        }
        c[i] = c[i - 1] * (gi / rho[i - 1]).powi(2);
    }
    Ok(c)
}

/// The input gains `g_1..g_n` of a strict-feedback plant, read off the linearisation at `x`:
/// `g_i = ∂ẋ_i/∂x_{i+1}` (`ẋ_i = f_i(x_1..x_i) + g_i(x_1..x_i) x_{i+1}`), `g_n = ∂ẋ_n/∂u`.
pub fn input_gains<C, const N: usize, const R: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
) -> [f64; N]
where
    C: Linearization<N, R, 1, Q>,
{
    let lin = ctrl.linearize(x, yd, C::Float::from_f64(1e-3));
    core::array::from_fn(|i| {
        if i + 1 < N {
            lin.a[i][i + 1].to_f64()
        } else {
            lin.b[i][0].to_f64()
        }
    })
}

/// Designs gains and weights of analytic backstepping for `intent` at the state on the
/// reference `yd` (held constant; `yd_k = 0` for k ≥ 1 makes it an equilibrium). `make`
/// builds the controller from gains and weights, e.g.
/// `|k, c| PBackstepping::new(plant, *k).with_weights(*c)`.
pub fn analytic<C, const N: usize, const R: usize>(
    make: impl Fn(&[f64; N], &[f64; N]) -> C,
    yd: &[C::Float; R],
    intent: &Intent,
) -> Result<Designed<N>, DesignError>
where
    C: Linearization<N, R, 1, 0>,
{
    check_intent(intent, N)?;
    let (k, rho) = gains_and_couplings::<N>(&intent.target);
    let probe = make(&k, &[1.0; N]);
    let (xs, _) = probe.reference_state(yd);
    let g = input_gains(&probe, &xs, yd);
    let attempt = |k: &[f64; N], rho: &[f64; N]| -> Result<(C, f64), DesignError> {
        let c = weights(&g, rho)?;
        let ctrl = make(k, &c);
        let t = max_stable_period_with(&ctrl, &xs, yd, intent.delay);
        Ok((ctrl, t))
    };
    let (ctrl, t) = attempt(&k, &rho)?;
    let dt = intent.sample_period;
    if t < intent.margin * dt {
        // The fastest bandwidth that passes: the period shrinks as the bandwidth grows.
        let passes = |w: f64| {
            let (k, rho) = gains_and_couplings::<N>(&Target::Bandwidth(w));
            matches!(attempt(&k, &rho), Ok((_, t)) if t >= intent.margin * dt)
        };
        let mut hi = match &intent.target {
            Target::Bandwidth(w) => *w,
            Target::Poles(p) => p.iter().fold(0.0f64, |a, v| a.max(-v)),
        };
        let mut lo = hi;
        while lo > 1e-9 && !passes(lo) {
            lo /= 2.0;
        }
        let fastest = if lo > 1e-9 {
            while hi / lo > 1.001 {
                let mid = (lo * hi).sqrt();
                if passes(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        } else {
            0.0
        };
        return Err(DesignError::TooFast {
            max_stable_period: t,
            fastest_bandwidth: fastest,
        });
    }
    let c = weights(&g, &rho)?;
    Ok(Designed {
        gains: k,
        weights: c,
        filter: None,
        spectral_radius: spectral_radius_with(&ctrl, &xs, yd, dt, intent.delay),
        max_stable_period: t,
        modes: error_system_modes(&ctrl, &xs, yd),
    })
}

/// Which filter a filtered design tunes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// DSC: the time constant `τ` (s), searched from `dt/4` to `1/(2ω)`.
    TimeConstant,
    /// Command filter: the natural frequency `ωₙ` (rad/s, ζ = 1), searched from `2ω` to `4/dt`.
    NaturalFrequency,
}

/// Designs gains `k_i = κ` and the filter parameter of DSC or command-filtered backstepping
/// for `intent` (its bandwidth `ω`; for [`Target::Poles`] the slowest pole) at the state on
/// the reference `yd`. `make(κ, p)` builds the controller with gains `[κ; n]` and filters of
/// parameter `p` (see the module docs for the search).
pub fn filtered<C, const N: usize, const R: usize, const Q: usize>(
    make: impl Fn(f64, f64) -> C,
    kind: FilterKind,
    yd: &[C::Float; R],
    intent: &Intent,
) -> Result<Designed<N>, DesignError>
where
    C: Linearization<N, R, 1, Q>,
{
    check_intent(intent, N)?;
    let dt = intent.sample_period;
    let w = match &intent.target {
        Target::Bandwidth(w) => *w,
        Target::Poles(p) => p.iter().fold(f64::INFINITY, |a, v| a.min(-v)),
    };
    let (lo, hi) = match kind {
        FilterKind::TimeConstant => (0.25 * dt, 0.5 / w),
        FilterKind::NaturalFrequency => (2.0 * w, 4.0 / dt),
    };
    let filters: Vec<f64> = if hi > lo {
        (0..12)
            .map(|j| lo * (hi / lo).powf(j as f64 / 11.0))
            .collect()
    } else {
        vec![lo]
    };
    // Periods up to margin·dt on which the radius must stay below 1 (the radius is not
    // monotone in dt, so one point is not enough).
    let periods: Vec<f64> = (0..=16)
        .map(|j| intent.margin * dt * 2f64.powf(-(16 - j) as f64 / 4.0))
        .collect();
    let mut best: Option<(f64, f64, f64)> = None;
    let mut kappa = w;
    while kappa * dt <= 0.5 {
        let mut found: Option<(f64, f64, C)> = None;
        for &p in &filters {
            let ctrl = make(kappa, p);
            let (xs, _) = ctrl.reference_state(yd);
            let modes = error_system_modes(&ctrl, &xs, yd);
            if modes
                .iter()
                .any(|m| m.eigenvalue.re >= 0.0 || m.eigenvalue.re.is_nan())
            {
                continue;
            }
            let radii: Vec<f64> = periods
                .iter()
                .map(|&h| spectral_radius_with(&ctrl, &xs, yd, h, intent.delay))
                .collect();
            if radii.iter().all(|r| *r < 1.0) {
                let r = spectral_radius_with(&ctrl, &xs, yd, dt, intent.delay);
                if found.as_ref().is_none_or(|(_, rf, _)| r < *rf) {
                    found = Some((p, r, ctrl));
                }
            } else {
                let t = max_stable_period_with(&ctrl, &xs, yd, intent.delay);
                if best.is_none_or(|(bt, _, _)| t > bt) {
                    best = Some((t, kappa, p));
                }
            }
        }
        if let Some((p, r, ctrl)) = found {
            let (xs, _) = ctrl.reference_state(yd);
            let t = max_stable_period_with(&ctrl, &xs, yd, intent.delay);
            if t >= intent.margin * dt {
                return Ok(Designed {
                    gains: [kappa; N],
                    weights: [1.0; N],
                    filter: Some(p),
                    spectral_radius: r,
                    max_stable_period: t,
                    modes: error_system_modes(&ctrl, &xs, yd),
                });
            }
        }
        kappa *= 1.5;
    }
    let (best_period, gain, filter) = best.unwrap_or((0.0, w, filters[0]));
    Err(DesignError::NoneFound {
        best_period,
        gain,
        filter,
    })
}
