//! The exact linearisation of a generated controller and its nominal plant at one operating
//! point: what `smc_sim::sampled` needs to predict the sampled-data loop.
//!
//! A sampled controller with internal states `q` (filter states, compensated-error states,
//! parameter estimates, an integral sliding surface's integral; none for analytic or block
//! backstepping or a linear sliding surface)
//! is, per sample of `dt` seconds,
//!
//! ```text
//! u_k     = κ(x_k, q_k, yd)                   (the law, held over [t_k, t_k + dt))
//! q_{k+1} = ψ(x_k, q_k, yd, dt)                (its internal update, as `step` computes it)
//! ẋ       = f(x, u)                            (the nominal plant)
//! ```
//!
//! and [`Linearization::linearize`] returns, at `(x, q)`, the plant's `A = ∂f/∂x`,
//! `B = ∂f/∂u` (at `u = κ(x, q, yd)`), the law's `∂κ/∂x`, `∂κ/∂q`, and the update's
//! `∂ψ/∂x`, `∂ψ/∂q`. All derivatives of the law and of the model are derived on the expression
//! DAG at compile time (exact, not finite differences); the update's are the runtime filters'
//! own discretisation, differentiated by hand next to it. The sampled closed loop, with the
//! plant discretised for a zero-order hold (`[Φ Γ; 0 I] = exp([A B; 0 0]·dt)`), is then
//!
//! ```text
//! [δx; δq]_{k+1} = [Φ + Γ ∂κ/∂x   Γ ∂κ/∂q] [δx; δq]_k
//!                  [   ∂ψ/∂x        ∂ψ/∂q ]
//! ```
//!
//! Sizes are const generics: `N` states, `R` reference entries, `M` inputs, `Q` internal
//! states (the generated controllers document their `Q` and its order). Everything is
//! fixed-size and on the stack: no heap, no panics, `no_std`.

use crate::Float;

/// The Jacobians of a sampled loop at one operating point (see the [module](self) docs).
/// Matrices are arrays of rows: `a[i][j] = ∂f_i/∂x_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearized<F, const N: usize, const M: usize, const Q: usize> {
    /// The control `u = κ(x, q, yd)` at the operating point.
    pub u: [F; M],
    /// `A = ∂f/∂x` at `(x, u)`.
    pub a: [[F; N]; N],
    /// `B = ∂f/∂u` at `(x, u)`.
    pub b: [[F; M]; N],
    /// `∂κ/∂x`.
    pub du_dx: [[F; N]; M],
    /// `∂κ/∂q`.
    pub du_dq: [[F; Q]; M],
    /// `∂ψ/∂x`: how this sample's state moves the internal states of the next sample.
    pub dq_dx: [[F; N]; Q],
    /// `∂ψ/∂q`.
    pub dq_dq: [[F; Q]; Q],
}

impl<F: Float, const N: usize, const M: usize, const Q: usize> Linearized<F, N, M, Q> {
    /// All zero.
    pub fn zero() -> Self {
        Linearized {
            u: [F::ZERO; M],
            a: [[F::ZERO; N]; N],
            b: [[F::ZERO; M]; N],
            du_dx: [[F::ZERO; N]; M],
            du_dq: [[F::ZERO; Q]; M],
            dq_dx: [[F::ZERO; N]; Q],
            dq_dq: [[F::ZERO; Q]; Q],
        }
    }
}

/// `(∂φ/∂x, ∂φ/∂q)` of the internal states' continuous-time dynamics `q̇ = φ(x, q, yd)`
/// ([`Linearization::internal_rates`]).
pub type Rates<F, const N: usize, const Q: usize> = ([[F; N]; Q], [[F; Q]; Q]);

/// A controller whose law, internal update and nominal plant can be linearised exactly.
///
/// Implemented by every controller `#[backstepping]` generates and by `#[sliding_mode]`'s on
/// linear and integral surfaces, with these internal states `q`:
///
/// | controller | `M` | `Q` and the order of `q` |
/// |---|---|---|
/// | analytic backstepping | 1 | 0 |
/// | block (multi-input) backstepping | M | 0 |
/// | `method = dsc` | 1 | n − 1: the filter outputs `x_{2,c}..x_{n,c}` |
/// | `method = command_filter` | 1 | 3(n − 1) + 1: `x_{2,c}..x_{n,c}`, their rates, ξ_1..ξ_n |
/// | adaptive (`unknown(..)`) | 1 | P: the estimates θ̂ in the order of `unknown(..)` |
/// | sliding mode, linear surface | 1 or M | 0 |
/// | sliding mode, integral surface | 1 or M | M: per output the offset `q_j = λ·∫s₀_j dt − s₀_j(x(0))`, so `σ_j = s₀_j(x) + q_j` |
///
/// The adaptive controllers are linearised with their unprojected update
/// `θ̂ + dt·Γτ_n(x, θ̂, yd)`: with bounds set, the linearisation holds while θ̂ is inside the
/// box, not on a face (where the projection freezes components and `step` clamps). The
/// integral sliding surface's update is `step`'s forward-Euler integral, `q⁺ = q + λ dt s₀(x)`;
/// before the first step `q = −s₀(x)`, which that step starts σ at (σ = 0). Sliding-mode
/// controllers are linearised with their reaching law's slope
/// ([`ReachingLaw::linearization`](crate::ReachingLaw::linearization): the boundary layer
/// inside its layer, `Tanh`); a relay at σ = 0 or a law with states of its own
/// (super-twisting) has none, and the Jacobians then read NaN. Terminal and non-singular
/// terminal sliding surfaces have no implementation: `⌈e⌋^γ` (0 < γ < 1) in the terminal
/// surface and `⌈ė⌋^(2−γ)` in the non-singular terminal law's equivalent control are not
/// differentiable at e = 0, respectively ė = 0, which includes the reference.
///
/// `N` states, `R` reference entries (`yd[k]` the k-th derivative), `M` inputs, `Q` internal
/// states. The internal state `q` is the one the law reads at the next [`step`]: before the
/// first step of a filtered controller, the state its filters will start from.
///
/// [`step`]: crate::Controller::step
pub trait Linearization<const N: usize, const R: usize, const M: usize, const Q: usize> {
    /// The scalar type (`f32` or `f64`).
    type Float: Float;

    /// The Jacobians at state `x` with the reference `yd` held, the internal states as they
    /// are now, for a sample of `dt` seconds (`dt` enters only `∂ψ/∂x`, `∂ψ/∂q`).
    fn linearize(
        &self,
        x: &[Self::Float; N],
        yd: &[Self::Float; R],
        dt: Self::Float,
    ) -> Linearized<Self::Float, N, M, Q>;

    /// The continuous-time internal dynamics `q̇ = φ(x, q, yd)` that the update `ψ`
    /// discretises (`ψ = q + dt·φ + O(dt²)`), linearised: `(∂φ/∂x, ∂φ/∂q)`. This is what the
    /// continuous-time design (and its certificate) is about; it gives the continuous-time
    /// modes of the loop. The default derives it from [`linearize`](Self::linearize) as the
    /// derivative of `ψ` at `dt → 0` (Richardson extrapolation from `dt = h` and `h/2`, with
    /// `h·‖∂ψ/dt‖ ≈ 10⁻⁴`): fine in `f64` (error ~10⁻⁸), coarse in `f32`, so the generated
    /// controllers override it with the exact rates.
    fn internal_rates(
        &self,
        x: &[Self::Float; N],
        yd: &[Self::Float; R],
    ) -> Rates<Self::Float, N, Q> {
        let rows = |h: Self::Float| -> Rates<Self::Float, N, Q> {
            let lin = self.linearize(x, yd, h);
            let mut dx = lin.dq_dx;
            let mut dq = lin.dq_dq;
            for (i, (rx, rq)) in dx.iter_mut().zip(dq.iter_mut()).enumerate() {
                for v in rx.iter_mut() {
                    *v /= h;
                }
                for (j, v) in rq.iter_mut().enumerate() {
                    if i == j {
                        *v -= Self::Float::ONE;
                    }
                    *v /= h;
                }
            }
            (dx, dq)
        };
        let probe = Self::Float::from_f64(1e-6);
        let (dx, dq) = rows(probe);
        let mut scale = Self::Float::from_f64(1e-300);
        for v in dx.iter().flatten().chain(dq.iter().flatten()) {
            scale = scale.max(v.abs());
        }
        let h = (Self::Float::from_f64(1e-4) / scale).min(Self::Float::ONE);
        let (dx1, dq1) = rows(h);
        let (mut dx2, mut dq2) = rows(h * Self::Float::HALF);
        for (a, b) in dx2.iter_mut().flatten().zip(dx1.iter().flatten()) {
            *a = Self::Float::TWO * *a - *b;
        }
        for (a, b) in dq2.iter_mut().flatten().zip(dq1.iter().flatten()) {
            *a = Self::Float::TWO * *a - *b;
        }
        (dx2, dq2)
    }

    /// The internal states the law reads now (at the state `x` and reference `yd`: before the
    /// first step, the filters' start depends on them).
    fn internal_state(&self, x: &[Self::Float; N], yd: &[Self::Float; R]) -> [Self::Float; Q];

    /// Sets the internal states (as if a step had left them there); the controller counts as
    /// started. Non-finite entries are ignored.
    fn set_internal_state(&mut self, q: &[Self::Float; Q]);

    /// The state on the reference and the input that holds it: for backstepping the
    /// recursion `x₁ = yd₀`, `x_{i+1} = α_i(x₁..x_i, yd)` (all `z_i = 0`; block by block with
    /// each output's state at its reference value) and `u* = α_n`, for the filtered variants
    /// the same with the filters at rest, for adaptive backstepping the same at the current
    /// θ̂; for sliding mode a state with every `e⁽ⁱ⁾ = 0`. Held with `yd` constant
    /// (`yd_k = 0` for k ≥ 1) it is an equilibrium of the closed loop (for adaptive
    /// backstepping, when θ̂ is the plant's values of the unknowns, or the regressors there do
    /// not see the difference).
    fn reference_state(&self, yd: &[Self::Float; R]) -> ([Self::Float; N], [Self::Float; M]);
}
