//! Sampled-data analysis of a generated controller: at which sample period does the
//! continuous-time certificate stop describing the loop that actually runs?
//!
//! The loop of [`crate::Simulation`]: the control computed from the sample `x_k` and held
//! (zero-order hold) for `dt`, the controller's internal states `q` (filters, compensation
//! states) advanced by its own `step`. Linearised at a state `x` with the reference `yd` held
//! constant (every Jacobian exact, from [`Linearization`]), with `δ` the deviation from the
//! operating point:
//!
//! ```text
//! [Φ Γ; 0 I] = exp([A B; 0 0]·dt)                                (ZOH, Franklin–Powell–Workman §4.3)
//! δx_{k+1} = Φ δx_k + Γ δu_k,   δu_k = ∂κ/∂x δx_k + ∂κ/∂q δq_k,   δq_{k+1} = ∂ψ/∂x δx_k + ∂ψ/∂q δq_k
//! ```
//!
//! so the loop is locally asymptotically stable at `dt` exactly when the spectral radius of
//! `M(dt) = [Φ + Γ ∂κ/∂x, Γ ∂κ/∂q; ∂ψ/∂x, ∂ψ/∂q]` is below 1 ([`spectral_radius`]). With a
//! one-sample computation delay ([`Delay::OneSample`]: `u_k`, computed from `x_k`, is applied
//! over `[t_{k+1}, t_{k+2})`) the held input becomes a state: `δx⁺ = Φ δx + Γ w`,
//! `w⁺ = ∂κ/∂x δx + ∂κ/∂q δq`.
//!
//! The linearisation point is the caller's: at a state on the reference with the reference
//! constant (`Linearization::reference_state`, `yd_k = 0` for k ≥ 1) it is an equilibrium and
//! the verdict is the local stability of the sampled loop there; elsewhere it is the usual
//! frozen-time linearisation, a guide rather than a proof. The filters are linearised in their
//! linear regime (a command filter's magnitude limit counts through its slope: a clamped
//! command has none); a controller that has not stepped yet is linearised with its filters at
//! their start. An adaptive controller's estimate θ̂ is an internal state, linearised with its
//! unprojected update (inside the bounds, if any); an estimate whose regressors vanish at the
//! operating point (a friction at rest) is a neutral mode, an eigenvalue 1 at every `dt`:
//! [`neutral_states`] names such states (nothing depends on them there), [`max_stable_period`]
//! is 0 with one (the loop is not asymptotically stable), and
//! [`max_stable_period_excluding_neutral`] is the period of the other modes.
//! Sliding mode is linearised in the linear region of its reaching law (a boundary layer
//! inside its layer, `Tanh`; a relay at σ = 0 and super-twisting have none and read NaN);
//! an integral surface's integral is an internal state (the offset `λ∫s₀ − s₀(x(0))`, one
//! per output), advanced as `step` advances it. Terminal surfaces have no linearisation.
//!
//! [`max_stable_period`] is the smallest `dt` at which the spectral radius reaches 1.
//! The spectral radius is not monotone in `dt` in general (a pole pair may leave the unit disc
//! and come back), so it is scanned on a logarithmic grid from well inside the stable range
//! (`dt₀ = 0.01·min_i |Re λ_i| / |λ_i|²` over the continuous-time modes) up to 1 s, 48 points
//! per decade, and the first crossing is then bisected to 1e-9 relative. A window of
//! instability narrower than the grid's 4.9 % spacing can be missed. [`error_system_modes`]
//! gives the continuous-time modes (natural frequency, damping) behind the verdict, and
//! [`design`] chooses gains (and Lyapunov weights, filter constants) that pass it.
//!
//! # Example: the flexible joint of issue 9
//!
//! The analytic law with gains 10 is certified in continuous time, but its error system has a
//! lightly damped pair near `K/I = 226 rad/s`, and the zero-order hold of a 1 kHz loop
//! destabilises it; 10 kHz is fine, and designed weights make 1 kHz stable with margin:
//!
//! ```
//! use smc_runtime::backstepping;
//! use smc_sim::sampled::{self, design};
//!
//! #[backstepping(
//!     state(x1, x2, x3, x4),
//!     input(u),
//!     der(x1) = x2,
//!     der(x2) = -(mgl / il) * x1.sin() - (k / il) * (x1 - x3),
//!     der(x3) = x4,
//!     der(x4) = (k / jm) * (x1 - x3) + u / jm,
//! )]
//! #[derive(Clone, Copy, Debug)]
//! pub struct Joint { pub il: f64, pub jm: f64, pub mgl: f64, pub k: f64 }
//!
//! let plant = Joint { il: 0.031, jm: 0.004, mgl: 0.8, k: 7.0 };
//! let ctrl = JointBackstepping::new(plant, [10.0; 4]);
//! let yd = [0.5, 0.0, 0.0, 0.0, 0.0]; // held: yd_k = 0 for k ≥ 1
//! let (x, _u) = ctrl.reference_state(&yd); // the equilibrium on the reference
//!
//! // The continuous-time modes: a pair −10 ± 225.8i rad/s, ζ = 0.044.
//! let modes = sampled::error_system_modes(&ctrl, &x, &yd);
//! let worst = modes.iter().fold(f64::INFINITY, |a, m| a.min(m.damping));
//! assert!((worst - 0.044).abs() < 0.001);
//!
//! // Sampled: unstable at 1 kHz, stable at 10 kHz; the limit is 0.817 ms.
//! assert!(sampled::spectral_radius(&ctrl, &x, &yd, 1e-3) > 1.0);
//! assert!(sampled::spectral_radius(&ctrl, &x, &yd, 1e-4) < 1.0);
//! let t_max = sampled::max_stable_period(&ctrl, &x, &yd);
//! assert!((t_max - 0.817e-3).abs() < 0.001e-3);
//! // With a one-sample computation delay the limit is a third of that.
//! let t_delay = sampled::max_stable_period_with(&ctrl, &x, &yd, sampled::Delay::OneSample);
//! assert!(t_delay < 0.4 * t_max);
//!
//! // Gains that survive 1 kHz: every error pole at real part −10 rad/s, stable to 2 ms or more.
//! let intent = design::Intent::new(design::Target::Bandwidth(10.0), 1e-3);
//! let d = design::analytic(|k, c| JointBackstepping::new(plant, *k).with_weights(*c), &yd, &intent)
//!     .expect("a bandwidth of 10 rad/s is reachable at 1 kHz");
//! assert!(d.spectral_radius < 1.0 && d.max_stable_period >= 2e-3);
//! let designed = JointBackstepping::new(plant, d.gains).with_weights(d.weights);
//! assert!(sampled::spectral_radius(&designed, &x, &yd, 1e-3) < 1.0);
//! ```

pub mod design;

use nalgebra::{Complex, DMatrix, Schur};
use smc_runtime::{Float, Linearization, Linearized};

/// Whether the control computed from `x_k` is applied at once or one sample later.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Delay {
    /// Applied over `[t_k, t_{k+1})` (what [`crate::Simulation`] does).
    #[default]
    None,
    /// Applied over `[t_{k+1}, t_{k+2})`: a computation that takes a whole sample.
    OneSample,
}

/// One continuous-time mode `λ` of the linearised closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// The eigenvalue `λ` (rad/s).
    pub eigenvalue: Complex<f64>,
    /// `ω_n = |λ|` (rad/s).
    pub natural_frequency: f64,
    /// `ζ = −Re λ / |λ|` (1 for a real stable pole, negative when unstable).
    pub damping: f64,
}

/// Longest sample period the scan looks at (s).
const LONGEST: f64 = 1.0;
/// Grid points per decade of the scan.
const PER_DECADE: f64 = 48.0;

fn to_f64<F: Float, const R: usize, const C: usize>(m: &[[F; C]; R]) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[i][j].to_f64())
}

/// The ZOH discretisation `(Φ, Γ)` of `ẋ = A x + B u` over `dt`:
/// `[Φ Γ; 0 I] = exp([A B; 0 0]·dt)`.
pub fn zero_order_hold(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt));
    let e = aug.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

/// The sampled closed-loop matrix `M(dt)` from a linearisation taken at that `dt`, in the
/// state order `(x, q)` (and `w`, the input held one sample, with [`Delay::OneSample`]).
pub fn loop_matrix<F: Float, const N: usize, const M: usize, const Q: usize>(
    lin: &Linearized<F, N, M, Q>,
    dt: f64,
    delay: Delay,
) -> DMatrix<f64> {
    let (a, b) = (to_f64(&lin.a), to_f64(&lin.b));
    let (kx, kq) = (to_f64(&lin.du_dx), to_f64(&lin.du_dq));
    let (dx, dq) = (to_f64(&lin.dq_dx), to_f64(&lin.dq_dq));
    let (phi, gamma) = zero_order_hold(&a, &b, dt);
    let w = if delay == Delay::OneSample { M } else { 0 };
    let mut out = DMatrix::zeros(N + Q + w, N + Q + w);
    match delay {
        Delay::None => {
            out.view_mut((0, 0), (N, N))
                .copy_from(&(&phi + &gamma * &kx));
            out.view_mut((0, N), (N, Q)).copy_from(&(&gamma * &kq));
        }
        Delay::OneSample => {
            out.view_mut((0, 0), (N, N)).copy_from(&phi);
            out.view_mut((0, N + Q), (N, M)).copy_from(&gamma);
            out.view_mut((N + Q, 0), (M, N)).copy_from(&kx);
            out.view_mut((N + Q, N), (M, Q)).copy_from(&kq);
        }
    }
    out.view_mut((N, 0), (Q, N)).copy_from(&dx);
    out.view_mut((N, N), (Q, Q)).copy_from(&dq);
    out
}

/// Diagonal similarity scaling by powers of two that makes row and column norms comparable
/// (Parlett & Reinsch 1969, as LAPACK's `gebal`), so that the eigenvalues of loops whose
/// gains span many decades keep their digits. Exact: powers of two do not round.
fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let mut f = 1.0;
            let s = c + r;
            while c < r / 2.0 {
                c *= 2.0;
                r /= 2.0;
                f *= 2.0;
            }
            while c >= r * 2.0 {
                c /= 2.0;
                r *= 2.0;
                f /= 2.0;
            }
            if (c + r) < 0.95 * s {
                converged = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

/// The eigenvalues of a square matrix (NaN when the Schur iteration does not converge or the
/// matrix is not finite).
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = m.nrows();
    if n == 0 {
        return Vec::new();
    }
    if m.iter().any(|v| !v.is_finite()) {
        return vec![Complex::new(f64::NAN, f64::NAN); n];
    }
    let mut b = m.clone();
    balance(&mut b);
    match Schur::try_new(b, f64::EPSILON, 10_000) {
        Some(s) => s.complex_eigenvalues().iter().copied().collect(),
        None => vec![Complex::new(f64::NAN, f64::NAN); n],
    }
}

/// `max |λ_i|` (NaN if an eigenvalue could not be computed; 0 for an empty matrix).
fn radius(m: &DMatrix<f64>) -> f64 {
    eigenvalues(m).iter().map(|l| l.norm()).fold(0.0, |a, r| {
        if r.is_nan() || a.is_nan() {
            f64::NAN
        } else {
            a.max(r)
        }
    })
}

/// The spectral radius of the ZOH-sampled closed loop linearised at `x` with `yd` held, at
/// sample period `dt`, without computation delay (see the [module](self) docs); NaN for a
/// `dt` that is negative or not finite (1 at `dt = 0`: nothing moves).
pub fn spectral_radius<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
    dt: f64,
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    spectral_radius_with(ctrl, x, yd, dt, Delay::None)
}

/// [`spectral_radius`] with a choice of computation delay.
pub fn spectral_radius_with<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
    dt: f64,
    delay: Delay,
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    sampled_radius(ctrl, x, yd, dt, delay, &[])
}

/// The spectral radius of the sampled loop without the states `drop` ([`deflated`]); NaN for
/// a `dt` that is negative or not finite.
fn sampled_radius<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
    dt: f64,
    delay: Delay,
    drop: &[usize],
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    if !(dt.is_finite() && dt >= 0.0) {
        return f64::NAN;
    }
    let lin = ctrl.linearize(x, yd, C::Float::from_f64(dt));
    let m = loop_matrix(&lin, dt, delay);
    if drop.is_empty() {
        radius(&m)
    } else {
        radius(&deflated(&m, drop))
    }
}

/// Entries of a loop matrix at most this fraction of its largest are rounding residue for
/// [`neutral_states`] (a regressor that is 0 at `x` multiplies terms that are not: the
/// products come out 1e-14 of 3e4, not 0).
const NEGLIGIBLE: f64 = 1e-12;

/// Whether column `j` of `m` is negligible ([`NEGLIGIBLE`] of the largest entry), its
/// diagonal entry included or not.
fn negligible_column(m: &DMatrix<f64>, j: usize, with_diagonal: bool) -> bool {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (0..m.nrows()).all(|i| (i == j && !with_diagonal) || m[(i, j)].abs() <= NEGLIGIBLE * scale)
}

/// The states of the linearised loop at `x` (in the order `(x, q)` of
/// [`continuous_loop_matrix`]) that nothing depends on there: their column of the
/// continuous-time loop matrix is zero (to rounding: entries at most 1e-12 of its largest),
/// so each is a mode λ = 0 decoupled from the rest, an eigenvalue 1 of the sampled loop at
/// every `dt` — an adaptive estimate whose regressors vanish at `x`, such as a friction
/// estimate at rest.
pub fn neutral_states<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
) -> Vec<usize>
where
    C: Linearization<N, R, M, Q>,
{
    neutral_columns(&continuous_loop_matrix(ctrl, x, yd))
}

/// The [`neutral_states`] of a continuous-time loop matrix `g`.
fn neutral_columns(g: &DMatrix<f64>) -> Vec<usize> {
    if g.iter().any(|v| !v.is_finite()) {
        return Vec::new();
    }
    (0..g.ncols())
        .filter(|&j| negligible_column(g, j, true))
        .collect()
}

/// `m` without the rows and columns `drop`, where each of those columns is negligible off its
/// diagonal (so the eigenvalues of the rest are those of `m` less the diagonal entries, to
/// rounding); an index whose column is not is kept.
fn deflated(m: &DMatrix<f64>, drop: &[usize]) -> DMatrix<f64> {
    let gone: Vec<usize> = drop
        .iter()
        .copied()
        .filter(|&j| j < m.ncols() && negligible_column(m, j, false))
        .collect();
    let keep: Vec<usize> = (0..m.ncols()).filter(|j| !gone.contains(j)).collect();
    DMatrix::from_fn(keep.len(), keep.len(), |i, j| m[(keep[i], keep[j])])
}

/// The smallest sample period at which the spectral radius of the linearised sampled loop
/// reaches 1, without computation delay; `f64::INFINITY` if it stays below 1 up to 1 s, 0 if
/// the continuous-time loop itself is not asymptotically stable there — always so with a
/// [neutral state](neutral_states); see [`max_stable_period_excluding_neutral`].
pub fn max_stable_period<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    max_stable_period_with(ctrl, x, yd, Delay::None)
}

/// [`max_stable_period`] with a choice of computation delay.
pub fn max_stable_period_with<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
    delay: Delay,
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    let g = continuous_loop_matrix(ctrl, x, yd);
    if !neutral_columns(&g).is_empty() {
        return 0.0;
    }
    scan(&eigenvalues(&g), |dt| {
        spectral_radius_with(ctrl, x, yd, dt, delay)
    })
}

/// [`max_stable_period_with`] of the modes other than the [neutral states](neutral_states):
/// the sampled loop's eigenvalue 1 of each is left out of the spectral radius (and its λ = 0
/// out of the continuous-time test), so the result is the period at which one of the other
/// modes leaves the unit disc. What the loop does there is marginal stability in those
/// states (an estimate that stays where it is until its regressor is excited), not
/// convergence. Equal to [`max_stable_period_with`] without neutral states.
pub fn max_stable_period_excluding_neutral<
    C,
    const N: usize,
    const R: usize,
    const M: usize,
    const Q: usize,
>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
    delay: Delay,
) -> f64
where
    C: Linearization<N, R, M, Q>,
{
    let g = continuous_loop_matrix(ctrl, x, yd);
    let neutral = neutral_columns(&g);
    let modes = eigenvalues(&deflated(&g, &neutral));
    scan(&modes, |dt| {
        sampled_radius(ctrl, x, yd, dt, delay, &neutral)
    })
}

/// The scan of [`max_stable_period_with`] (see the [module](self) docs) for continuous-time
/// modes `modes` and the spectral radius `rho(dt)` of the sampled loop.
fn scan(modes: &[Complex<f64>], rho: impl Fn(f64) -> f64) -> f64 {
    if modes.iter().any(|l| l.re >= 0.0 || l.re.is_nan()) {
        return 0.0;
    }
    let dt0 = modes
        .iter()
        .map(|l| -l.re / l.norm_sqr())
        .fold(LONGEST, f64::min)
        * 0.01;
    let unstable = |dt: f64| {
        let r = rho(dt);
        r >= 1.0 || r.is_nan()
    };
    if unstable(dt0) {
        return dt0;
    }
    let steps = (PER_DECADE * (LONGEST / dt0).log10()).ceil().max(1.0) as usize;
    let ratio = (LONGEST / dt0).powf(1.0 / steps as f64);
    let mut lo = dt0;
    for k in 1..=steps {
        let hi = if k == steps {
            LONGEST
        } else {
            dt0 * ratio.powi(k as i32)
        };
        if unstable(hi) {
            return bisect(lo, hi, unstable);
        }
        lo = hi;
    }
    f64::INFINITY
}

/// The boundary between a stable `lo` and an unstable `hi`, to 1e-9 relative.
fn bisect(mut lo: f64, mut hi: f64, unstable: impl Fn(f64) -> bool) -> f64 {
    while hi - lo > 1e-9 * hi {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The generator of the continuous-time loop at `x` (states `(x, q)`):
/// `[A + B ∂κ/∂x, B ∂κ/∂q; ∂φ/∂x, ∂φ/∂q]` with `φ` the internal states' continuous-time
/// dynamics ([`Linearization::internal_rates`]: the filters' ODEs `τ ẋ_c = α − x_c` or the
/// command filter's, and `ξ̇`), which the filtered methods' certificates are about.
pub fn continuous_loop_matrix<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
) -> DMatrix<f64>
where
    C: Linearization<N, R, M, Q>,
{
    let lin = ctrl.linearize(x, yd, C::Float::from_f64(1e-6));
    let (a, b) = (to_f64(&lin.a), to_f64(&lin.b));
    let (kx, kq) = (to_f64(&lin.du_dx), to_f64(&lin.du_dq));
    let (dx, dq) = ctrl.internal_rates(x, yd);
    let mut g = DMatrix::zeros(N + Q, N + Q);
    g.view_mut((0, 0), (N, N)).copy_from(&(&a + &b * &kx));
    g.view_mut((0, N), (N, Q)).copy_from(&(&b * &kq));
    g.view_mut((N, 0), (Q, N)).copy_from(&to_f64(&dx));
    g.view_mut((N, N), (Q, Q)).copy_from(&to_f64(&dq));
    g
}

/// The continuous-time modes of the closed loop linearised at `x` with `yd` held: for
/// analytic backstepping the eigenvalues of the error system `ż = (−K + S(x)) z` (the same
/// as those of `A + B ∂u/∂x`, `z(x)` being a local diffeomorphism), with the filters' modes
/// for the filtered methods. Sorted by natural frequency.
pub fn error_system_modes<C, const N: usize, const R: usize, const M: usize, const Q: usize>(
    ctrl: &C,
    x: &[C::Float; N],
    yd: &[C::Float; R],
) -> Vec<Mode>
where
    C: Linearization<N, R, M, Q>,
{
    let mut modes: Vec<Mode> = eigenvalues(&continuous_loop_matrix(ctrl, x, yd))
        .into_iter()
        .map(|l| {
            let w = l.norm();
            Mode {
                eigenvalue: l,
                natural_frequency: w,
                damping: if w > 0.0 { -l.re / w } else { 1.0 },
            }
        })
        .collect();
    modes.sort_by(|a, b| a.natural_frequency.total_cmp(&b.natural_frequency));
    modes
}
