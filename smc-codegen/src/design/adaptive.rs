//! Adaptive backstepping with tuning functions (Krstić, Kanellakopoulos & Kokotović,
//! *Nonlinear and Adaptive Control Design*, Wiley 1995, §4.2, Table 4.1), generalised to known
//! drifts f_i and input gains g_i, with the cross term of the canonical law:
//!
//! ```text
//! ẋ_i = f_i(x̄_i) + φ_i(x̄_i)ᵀθ + g_i(x̄_i) x_{i+1}        (x_{n+1} = u, θ unknown, constant)
//! z_1 = x_1 − yd_0,  α_0 = yd_0,  τ_0 = 0,  z_{i+1} = x_{i+1} − α_i
//! w_i = φ_i − Σ_{k<i} ∂α_{i−1}/∂x_k φ_k                  τ_i = τ_{i−1} + w_i z_i
//! α_i = ( −k_i z_i − g_{i−1} z_{i−1} − f_i − w_iᵀθ̂
//!         + Σ_{k<i} ∂α_{i−1}/∂x_k (f_k + g_k x_{k+1}) + Σ_j ∂α_{i−1}/∂yd_j yd_{j+1}
//!         + ∂α_{i−1}/∂θ̂ Γ τ_i + Σ_{k=2}^{i−1} z_k ∂α_{k−1}/∂θ̂ Γ w_i ) / g_i
//! u = α_n,   θ̂̇ = Γ τ_n
//! V = ½ Σ z_i² + ½ (θ − θ̂)ᵀ Γ⁻¹ (θ − θ̂)   ⇒   V̇ = −Σ k_i z_i²   for every θ, θ̂
//! ```
//!
//! # How the law is computed
//!
//! Write `D` for the time derivative along the certainty-equivalence field (the plant with θ̂
//! in place of θ, θ̂ frozen, the reference shifted `yd_j → yd_{j+1}`), and
//! `c_i = ∂z_i/∂θ̂ = −∂α_{i−1}/∂θ̂`, `σ_i = Σ_{k<i} z_k c_k`. Then `w_i = Σ_k ∂z_i/∂x_k φ_k` and
//! the definition of α_i reads
//!
//! ```text
//! g_i z_{i+1} = D z_i + k_i z_i + g_{i−1} z_{i−1} + c_iᵀ Γ τ_i + σ_iᵀ Γ w_i
//! ```
//!
//! (the analytic design's identity with the two tuning terms added). Every quantity of level
//! i comes from one reverse-mode gradient of z_i ([`Graph::gradient`]) with respect to the
//! states, the reference and θ̂: `D z_i = ∇_x z_i·F̂ + ∇_yd z_i·(yd_{j+1})`, `c_i = ∇_θ̂ z_i`,
//! `w_i = ∇_x z_iᵀ Φ`. The nesting of gradients is what the tuning functions require, and
//! it is exponential in n; one adjoint sweep per level (rather than one forward pass per
//! variable, which is what CasADi's Jacobians amount to) makes the base ≈ 3.2 instead of
//! ≈ 5.4 per order on the benchmark chain.
//!
//! # Projection
//!
//! The law is derived with symbolic adaptation gains γ_j, so it can be evaluated with any
//! effective gains `γ'_j = m_j γ_j`, `m_j ∈ {0, 1}`. With θ̂̇ = Γ'τ_n and the law evaluated at
//! Γ' (V still weighted by Γ⁻¹):
//!
//! ```text
//! V̇ = −Σ k_i z_i² + Σ_j (1 − γ'_j/γ_j) (θ_j − θ̂_j) τ_{n,j}
//! ```
//!
//! which the certificate check below proves as an identity in γ' and γ. Freezing a component
//! (γ'_j = 0) that sits on a bound of a box containing θ while its τ_{n,j} points out of the
//! box makes its term ≤ 0: V̇ ≤ −Σ k_i z_i² (the box projection's property, KKK 1995,
//! Appendix E, with the law kept consistent with the projected update).

use proc_macro2::Span;
use smc_symbolic::{DiffError, FxHashMap, Graph, Id, Lie, Node, Num, Rat, Sampler, Sym};

use super::backstepping::{self, StrictFeedback};
use super::{Design, certificate};
use crate::check;
use crate::ctxt::Ctxt;
use crate::model::{Model, list};

/// A strict-feedback plant linear in its unknown parameters θ:
/// `ẋ_i = f_i + φ_iᵀθ + g_i x_{i+1}`, with θ absent from every g_i.
#[derive(Clone, Debug)]
pub struct LinearlyParametrized {
    /// The plant (its `f_i` include `φ_iᵀθ`).
    pub plant: StrictFeedback,
    /// The unknown parameters θ_1..θ_P (the struct's fields named in `unknown(..)`).
    pub theta: Vec<Sym>,
    /// Regressors `φ[i][j] = ∂ẋ_i/∂θ_j` (free of θ).
    pub phi: Vec<Vec<Id>>,
}

/// The symbols the law is written in.
#[derive(Clone, Debug)]
pub struct Symbols {
    /// Gains k_1..k_n.
    pub k: Vec<Sym>,
    /// Reference derivatives yd_0..yd_n.
    pub yd: Vec<Sym>,
    /// Estimates θ̂_1..θ̂_P.
    pub theta_hat: Vec<Sym>,
    /// Adaptation gains γ_1..γ_P of the law (Γ = diag γ; at run time the effective gains of
    /// the projection).
    pub gamma: Vec<Sym>,
    /// The weights of V, `½ Σ (θ_j − θ̂_j)²/γ_j` (the user's γ, also under projection).
    pub weight: Vec<Sym>,
    /// The rate θ̂̇ that [`AdaptiveLaw::v_dot`] assumes (bound to the update law at run time).
    pub theta_hat_dot: Vec<Sym>,
}

/// The tuning-function law and its certificate, as DAG nodes.
#[derive(Clone, Debug)]
pub struct AdaptiveLaw {
    /// The symbols.
    pub syms: Symbols,
    /// Tracking errors z_1..z_n.
    pub z: Vec<Id>,
    /// Virtual controls α_1..α_{n−1}.
    pub alpha: Vec<Id>,
    /// The control u = α_n.
    pub u: Id,
    /// `w_i` per level i and unknown j.
    pub w: Vec<Vec<Id>>,
    /// Tuning functions `τ_i` per level i and unknown j.
    pub tau: Vec<Vec<Id>>,
    /// The update law θ̂̇ = Γ τ_n.
    pub theta_hat_dot: Vec<Id>,
    /// `V = ½ Σ z_i² + ½ Σ (θ_j − θ̂_j)²/γ_j` (with the weights of [`Symbols::weight`]).
    pub v: Id,
    /// `V̇` along the plant with the true θ, the input free and θ̂ moving at
    /// [`Symbols::theta_hat_dot`].
    pub v_dot: Id,
}

/// Estimate, gain, weight and rate symbols, named after the unknown fields (`θ̂[b]`, `γ[b]`):
/// brackets are not identifier characters, so they cannot meet a user's name.
pub fn symbols(g: &mut Graph, n: usize, unknowns: &[String]) -> Symbols {
    let (k, yd) = backstepping::gain_and_reference_symbols(g, n);
    let named = |g: &mut Graph, head: &str| -> Vec<Sym> {
        unknowns
            .iter()
            .map(|u| g.sym(&format!("{head}[{u}]")))
            .collect()
    };
    Symbols {
        k,
        yd,
        theta_hat: named(g, "θ̂"),
        gamma: named(g, "γ"),
        weight: named(g, "γᵥ"),
        theta_hat_dot: named(g, "θ̂̇"),
    }
}

/// The plant's field with θ → θ̂ (the certainty-equivalence model), `ẋ_n` at u = 0.
fn certainty_equivalence_rates(g: &mut Graph, lp: &LinearlyParametrized, s: &Symbols) -> Vec<Id> {
    let p = &lp.plant;
    let n = p.x.len();
    let mut to_hat = FxHashMap::default();
    for (&t, &th) in lp.theta.iter().zip(&s.theta_hat) {
        to_hat.insert(g.sym_node(t), g.sym_node(th));
    }
    (0..n)
        .map(|i| {
            let d = if i + 1 == n { p.f[i] } else { p.der[i] };
            g.substitute(d, &to_hat)
        })
        .collect()
}

/// The state directions `F̂_k + Σ_j φ_kj γ_j σ_ij` of level i (0-based), k = 0..=i.
///
/// For k < i the sweep of z_i has already computed them: with ∇_x z_{i−1} taken as
/// variables of their own, `∂z_i/∂(∂z_{i−1}/∂x_k) = (F̂_k + ΦΓσ_{i−1} + z_{i−1} ΦΓc_{i−1})/g_{i−1}`
/// (from the product with the direction and from w_{i−1} in τ_{i−1}), and
/// `σ_{i−1} + z_{i−1}c_{i−1} = σ_i`. That adjoint times g_{i−1} is used, so the direction is a
/// node of the sweep instead of a sum of its own — and the next sweep, which runs through it,
/// shares the sweep's structure (253 → 241 operations at n = 4 on the benchmark chain,
/// 772 → 721 at n = 5, 2410 → 2202 at n = 6). The identity holds only if the gradient
/// nodes of level i − 1 occur in z_i nowhere but where the recursion put them, which the
/// graph's canonical forms (a node merged with an equal one, a sum flattened into another)
/// do not promise: it is checked at random points, and the directions are built from F̂ and
/// σ_i where it fails.
#[allow(clippy::too_many_arguments)]
fn state_directions(
    g: &mut Graph,
    lp: &LinearlyParametrized,
    rates: &[Id],
    gam: &[Id],
    sigma: &[Id],
    i: usize,
    prev_gx: &[Id],
    prev_adj: &[Id],
) -> Vec<Id> {
    let np = gam.len();
    let built: Vec<Id> = (0..=i)
        .map(|k| {
            let mut dir = vec![(rates[k], Num::ONE)];
            for j in 0..np {
                if !g.is_zero(lp.phi[k][j]) && !g.is_zero(sigma[j]) {
                    dir.push((g.product(&[lp.phi[k][j], gam[j], sigma[j]]), Num::ONE));
                }
            }
            g.add_terms(Num::ZERO, &dir)
        })
        .collect();
    if i == 0 {
        return built;
    }
    let gain = lp.plant.g[i - 1];
    let mut dirs = built.clone();
    // Random weights, so one test decides every direction of the level.
    let mut diff = Vec::with_capacity(i);
    for k in 0..i {
        if matches!(g.node(prev_gx[k]), Node::Num(_)) || g.is_zero(prev_adj[k]) {
            continue;
        }
        dirs[k] = g.mul(gain, prev_adj[k]);
        let d = g.sub(dirs[k], built[k]);
        diff.push((
            d,
            Num::Rat(Rat::new(2 * k as i64 + 3, 7).unwrap_or(Rat::ONE)),
        ));
    }
    if diff.is_empty() {
        return built;
    }
    let d = g.add_terms(Num::ZERO, &diff);
    let mut smp = Sampler::default();
    smp.points = 4;
    if g.zero_test(d, &smp).is_zero() {
        dirs
    } else {
        built
    }
}

/// Derives the law (see the module documentation for the recursion).
pub fn derive(
    g: &mut Graph,
    lp: &LinearlyParametrized,
    s: Symbols,
) -> Result<AdaptiveLaw, DiffError> {
    let p = &lp.plant;
    let n = p.x.len();
    let np = lp.theta.len();
    let rates = certainty_equivalence_rates(g, lp, &s);
    let gam: Vec<Id> = s.gamma.iter().map(|&v| g.sym_node(v)).collect();
    let x1 = g.sym_node(p.x[0]);
    let yd0 = g.sym_node(s.yd[0]);
    let mut z: Vec<Id> = vec![g.sub(x1, yd0)];
    // Per level: D z_i, c_i, w_i, τ_i.
    let mut dz: Vec<Id> = Vec::with_capacity(n);
    let mut c: Vec<Vec<Id>> = Vec::with_capacity(n);
    let mut w: Vec<Vec<Id>> = Vec::with_capacity(n);
    let mut tau: Vec<Vec<Id>> = Vec::with_capacity(n);
    let mut sigma: Vec<Id> = vec![g.zero(); np];
    let mut u = g.zero();
    let mut prev_gx: Vec<Id> = Vec::new();
    for i in 0..n {
        let zi = z[i];
        // z_{i+1} (0-based i) depends on x_1..x_{i+1}, yd_0..yd_i and θ̂.
        let mut wrt: Vec<Sym> = p.x[..=i].to_vec();
        wrt.extend(&s.yd[..=i]);
        wrt.extend(&s.theta_hat);
        let (grad, prev_adj) = g.gradient_and_adjoints(zi, &wrt, &prev_gx)?;
        let (gx, rest) = grad.split_at(i + 1);
        let (gy, ci) = rest.split_at(i + 1);
        let wi: Vec<Id> = (0..np)
            .map(|j| {
                let t: Vec<(Id, Num)> = (0..=i)
                    .map(|k| (g.mul(gx[k], lp.phi[k][j]), Num::ONE))
                    .collect();
                g.add_terms(Num::ZERO, &t)
            })
            .collect();
        let ti: Vec<Id> = (0..np)
            .map(|j| {
                let wz = g.mul(wi[j], zi);
                if i == 0 { wz } else { g.add(tau[i - 1][j], wz) }
            })
            .collect();
        // g_i z_{i+1} = D z_i + k_i z_i + g_{i−1} z_{i−1} + c_iᵀΓτ_i + σ_iᵀΓw_i, where
        // D z_i + σ_iᵀΓw_i = ∇_x z_i·(F̂ + ΦΓσ_i) + ∇_yd z_i·(yd_{j+1}): σ_iᵀΓw_i folded
        // into the state direction costs one product per state, not one per state and unknown.
        let mut terms: Vec<(Id, Num)> = Vec::with_capacity(2 * i + 4 + np);
        let dirs = state_directions(g, lp, &rates, &gam, &sigma, i, &prev_gx, &prev_adj);
        for k in 0..=i {
            terms.push((g.mul(gx[k], dirs[k]), Num::ONE));
        }
        let shift: Vec<(Id, Num)> = gy
            .iter()
            .enumerate()
            .map(|(j, &gyj)| {
                let next = g.sym_node(s.yd[j + 1]);
                (g.mul(gyj, next), Num::ONE)
            })
            .collect();
        terms.extend_from_slice(&shift);
        let ki = g.sym_node(s.k[i]);
        terms.push((g.mul(ki, zi), Num::ONE));
        if i > 0 {
            terms.push((g.mul(p.g[i - 1], z[i - 1]), Num::ONE));
        }
        // Γτ_i (θ̂̇ at the last level), before the products that contain it.
        for j in 0..np {
            g.mul(gam[j], ti[j]);
        }
        for j in 0..np {
            terms.push((g.product(&[ci[j], gam[j], ti[j]]), Num::ONE));
        }
        let num = g.add_terms(Num::ZERO, &terms);
        prev_gx = gx.to_vec();
        for j in 0..np {
            let zc = g.mul(zi, ci[j]);
            sigma[j] = g.add(sigma[j], zc);
        }
        // D z_i itself (for V̇): ∇_x z_i·F̂ + ∇_yd z_i·(yd_{j+1}).
        let mut d_terms: Vec<(Id, Num)> = (0..=i)
            .map(|k| (g.mul(gx[k], rates[k]), Num::ONE))
            .collect();
        d_terms.extend(shift);
        let dzi = g.add_terms(Num::ZERO, &d_terms);
        dz.push(dzi);
        c.push(ci.to_vec());
        w.push(wi);
        tau.push(ti);
        let q = g.div(num, p.g[i]);
        if i + 1 < n {
            z.push(q);
        } else {
            // 0 = g_n z_{n+1}: u = −(D z_n|_{u=0} + …)/g_n
            u = g.neg(q);
        }
    }
    let theta_hat_dot: Vec<Id> = (0..np).map(|j| g.mul(gam[j], tau[n - 1][j])).collect();
    let alpha: Vec<Id> = (1..n)
        .map(|i| {
            let xi = g.sym_node(p.x[i]);
            g.sub(xi, z[i])
        })
        .collect();
    // V, and V̇ from the design's own ż_i = D z_i + w_iᵀ(θ − θ̂) + c_iᵀθ̂̇ (+ g_n u at i = n).
    let half = Num::Rat(Rat::HALF);
    let mut v_terms: Vec<(Id, Num)> = z.iter().map(|&zi| (g.powi(zi, 2), half)).collect();
    let mut err = Vec::with_capacity(np);
    for j in 0..np {
        let t = g.sym_node(lp.theta[j]);
        let th = g.sym_node(s.theta_hat[j]);
        let e = g.sub(t, th);
        err.push(e);
        let e2 = g.powi(e, 2);
        let wj = g.sym_node(s.weight[j]);
        v_terms.push((g.div(e2, wj), half));
    }
    let v = g.add_terms(Num::ZERO, &v_terms);
    let rate: Vec<Id> = s.theta_hat_dot.iter().map(|&r| g.sym_node(r)).collect();
    let un = g.sym_node(p.u);
    let mut vd_terms = Vec::with_capacity(n + np);
    for i in 0..n {
        let mut zd = vec![(dz[i], Num::ONE)];
        for j in 0..np {
            zd.push((g.mul(w[i][j], err[j]), Num::ONE));
            zd.push((g.mul(c[i][j], rate[j]), Num::ONE));
        }
        if i + 1 == n {
            zd.push((g.mul(p.g[i], un), Num::ONE));
        }
        let zdot = g.add_terms(Num::ZERO, &zd);
        vd_terms.push((g.mul(z[i], zdot), Num::ONE));
    }
    for j in 0..np {
        let wj = g.sym_node(s.weight[j]);
        let q = g.product(&[err[j], rate[j]]);
        vd_terms.push((g.div(q, wj), Num::MINUS_ONE));
    }
    let v_dot = g.add_terms(Num::ZERO, &vd_terms);
    Ok(AdaptiveLaw {
        syms: s,
        z,
        alpha,
        u,
        w,
        tau,
        theta_hat_dot,
        v,
        v_dot,
    })
}

/// The certificate residuals, computed independently of the recursion and of
/// [`AdaptiveLaw::v_dot`]: the Lie derivative of V along the plant with the true θ, the
/// reference shift and θ̂̇ = Γτ_n, then `u := α_n`, plus `Σ k_i z_i²`:
///
/// 1. with the weights of V equal to the law's gains: `V̇ + Σ k_i z_i²`;
/// 2. with independent weights (the projection's effective gains):
///    `V̇ + Σ k_i z_i² − Σ_j (1 − γ_j/γᵥ_j)(θ_j − θ̂_j) τ_{n,j}`.
///
/// Both vanish identically exactly when the certificate holds.
pub fn certificate_residuals(
    g: &mut Graph,
    lp: &LinearlyParametrized,
    law: &AdaptiveLaw,
) -> Result<Vec<Id>, DiffError> {
    let p = &lp.plant;
    let s = &law.syms;
    let n = p.x.len();
    let mut field = backstepping::field(p, g, &s.yd);
    for (&th, &d) in s.theta_hat.iter().zip(&law.theta_hat_dot) {
        field.set_expr(th, d);
    }
    let mut lie = Lie::new(field);
    let vdot = lie.apply(g, law.v)?;
    let mut close = FxHashMap::default();
    close.insert(g.sym_node(p.u), law.u);
    let vdot_cl = g.substitute(vdot, &close);
    let mut terms = vec![(vdot_cl, Num::ONE)];
    for (&ki, &z) in s.k.iter().zip(&law.z) {
        let kn = g.sym_node(ki);
        let z2 = g.powi(z, 2);
        terms.push((g.mul(kn, z2), Num::ONE));
    }
    for j in 0..lp.theta.len() {
        let t = g.sym_node(lp.theta[j]);
        let th = g.sym_node(s.theta_hat[j]);
        let e = g.sub(t, th);
        let gj = g.sym_node(s.gamma[j]);
        let wj = g.sym_node(s.weight[j]);
        let ratio = g.div(gj, wj);
        let one_minus = g.add_terms(Num::ONE, &[(ratio, Num::MINUS_ONE)]);
        let t = g.product(&[one_minus, e, law.tau[n - 1][j]]);
        terms.push((t, Num::MINUS_ONE));
    }
    let general = g.add_terms(Num::ZERO, &terms);
    let mut same = FxHashMap::default();
    for (&wj, &gj) in s.weight.iter().zip(&s.gamma) {
        same.insert(g.sym_node(wj), g.sym_node(gj));
    }
    let plain = g.substitute(general, &same);
    Ok(vec![plain, general])
}

/// The points the certificate is tested at: `base` (the model's ranges) with states and θ̂ in
/// [−1, 1], gains k in [0.5, 2], adaptation gains and weights in [0.5, 2], the reference in
/// [−1, 1]. The residual is an identity, so any open set decides it; a small one keeps the
/// law's values finite — they grow like a polynomial of degree ≈ 2ⁿ in these (at n = 8 over
/// [−1.5, 1.5] and gains up to 3, nine points in ten overflow f64).
pub fn certificate_sampler(base: Sampler, s: &Symbols) -> Sampler {
    let mut smp = base.default_range(-1.0, 1.0);
    for &k in &s.k {
        smp.set_range(k, 0.5, 2.0);
    }
    for &y in &s.yd {
        smp.set_range(y, -1.0, 1.0);
    }
    for &v in s.gamma.iter().chain(&s.weight) {
        smp.set_range(v, 0.5, 2.0);
    }
    smp
}

/// The span of the first occurrence of `s` in `der(x_i)`, else the whole right-hand side.
fn occurrence(m: &Model, i: usize, s: Sym) -> Span {
    m.occurrences[i]
        .get(&s)
        .copied()
        .unwrap_or_else(|| syn::spanned::Spanned::span(&m.der_src[i]))
}

/// The span of `name` in the `unknown(..)` item.
fn listed(m: &Model, name: &str) -> Span {
    m.unknowns
        .iter()
        .find(|u| u.ident == name)
        .map_or_else(Span::call_site, |u| u.ident.span())
}

/// Checks that the unknowns enter linearly and never in an input gain, and extracts the
/// regressors. Every offending (state, unknown) pair is reported, on the unknown's tokens.
pub fn linear_parametrization(
    m: &mut Model,
    sf: StrictFeedback,
    cx: &mut Ctxt,
) -> Option<LinearlyParametrized> {
    let n = m.states.len();
    let smp = check::sampler(m);
    let theta: Vec<Sym> = m.unknowns.iter().map(|u| u.sym).collect();
    let names: Vec<String> = m.unknowns.iter().map(|u| u.ident.to_string()).collect();
    // The drift and gain are `f₀`, `g₀` when the plant has its own `f` or `g`.
    let (fd, gd) = check::placeholders(m);
    let accepted = format!(
        "unknown parameters must enter linearly and never in an input gain: \
         der(x_i) = {fd}_i + φ_i·θ + {gd}_i·x_{{i+1}} with {fd}_i, φ_i, {gd}_i free of the unknowns"
    );
    let mut ok = true;
    let mut phi = vec![Vec::with_capacity(theta.len()); n];
    let mut enters = vec![false; theta.len()];
    for i in 0..n {
        let state = m.states[i].ident.to_string();
        let next = if i + 1 < n {
            format!("the next state `{}`", m.states[i + 1].ident)
        } else {
            format!("the input `{}`", m.inputs[0].ident)
        };
        for (j, &t) in theta.iter().enumerate() {
            let here = m.graph.depends_on(m.der[i], t);
            enters[j] |= here;
            // In the input gain: ∂g_i/∂θ_j ≢ 0.
            let in_gain = match m.graph.diff(sf.g[i], t) {
                Ok(d) => !check::vanishes(&m.graph, d, &smp),
                Err(_) => true,
            };
            if in_gain {
                let how = if i + 1 < n {
                    format!(
                        "multiplies {next} (it is in the gain {gd} of `der({state}) = {fd} + {gd}·{}`)",
                        m.states[i + 1].ident
                    )
                } else {
                    format!(
                        "is in the input gain of the last state (the coefficient {gd} of {next} in `der({state}) = {fd} + {gd}·{}`)",
                        m.inputs[0].ident
                    )
                };
                cx.error_at(
                    occurrence(m, i, t),
                    format!("the unknown `{}` {how}; {accepted}", names[j]),
                );
                ok = false;
                // One error per occurrence: an unknown in a gain usually also enters
                // nonlinearly (`v / la`), which says nothing new.
                phi[i].push(m.graph.zero());
                continue;
            }
            // φ_ij = ∂f_i/∂θ_j must be free of every unknown.
            let phi_ij = match m.graph.diff(sf.f[i], t) {
                Ok(d) => d,
                Err(_) => {
                    cx.error_at(
                        occurrence(m, i, t),
                        format!(
                            "the unknown `{}` enters `der({state})` through a discontinuous function; {accepted}",
                            names[j]
                        ),
                    );
                    ok = false;
                    phi[i].push(m.graph.zero());
                    continue;
                }
            };
            let mut partners = Vec::new();
            for (l, &tl) in theta.iter().enumerate() {
                let curved = match m.graph.diff(phi_ij, tl) {
                    Ok(d) => !check::vanishes(&m.graph, d, &smp),
                    Err(_) => true,
                };
                if curved {
                    partners.push(l);
                }
            }
            if !partners.is_empty() {
                let how = if partners == [j] {
                    "nonlinearly".to_string()
                } else {
                    let others: Vec<String> = partners
                        .iter()
                        .filter(|&&l| l != j)
                        .map(|&l| names[l].clone())
                        .collect();
                    let also = if partners.contains(&j) {
                        "nonlinearly and "
                    } else {
                        ""
                    };
                    format!("{also}multiplied by the unknown {}", list(others))
                };
                cx.error_at(
                    occurrence(m, i, t),
                    format!(
                        "the unknown `{}` enters `der({state})` {how}; {accepted}",
                        names[j]
                    ),
                );
                ok = false;
            }
            phi[i].push(phi_ij);
        }
    }
    for (j, name) in names.iter().enumerate() {
        if !enters[j] {
            cx.error_at(
                listed(m, name),
                format!(
                    "`{name}` is listed in `unknown(..)` but no `der(..)` uses it: there is nothing to \
                     estimate; remove it from `unknown(..)` or use it in the model"
                ),
            );
            ok = false;
        }
    }
    // A regressor that vanishes on every level means the unknown cancelled out.
    for (j, name) in names.iter().enumerate() {
        if enters[j]
            && ok
            && phi
                .iter()
                .all(|row| check::vanishes(&m.graph, row[j], &smp))
        {
            cx.error_at(
                listed(m, name),
                format!(
                    "`{name}` cancels out of every `der(..)` it appears in: there is nothing to estimate; \
                     remove it from `unknown(..)`"
                ),
            );
            ok = false;
        }
    }
    ok.then_some(LinearlyParametrized {
        plant: sf,
        theta,
        phi,
    })
}

/// `method = dsc | command_filter` with `unknown(..)`: refused (the tuning functions need the
/// exact ∂α/∂x and ∂α/∂θ̂ that the filtered designs do away with).
fn refuse_filtered(m: &Model, cx: &mut Ctxt) {
    if backstepping::method_option(m, cx).is_none() {
        return;
    }
    for (key, value) in &m.options {
        if key != crate::parse::METHOD {
            continue;
        }
        if let Some(word) = crate::parse::as_ident(value).filter(|w| w != "analytic") {
            cx.error_spanned(
                value,
                format!(
                    "`method = {word}` cannot be combined with `unknown(..)`: adaptive backstepping with tuning \
                     functions differentiates the virtual controls exactly (∂α/∂x, ∂α/∂θ̂), which filtered \
                     backstepping avoids; remove `method = {word}` (the default is `analytic`) or the unknowns"
                ),
            );
        }
    }
}

/// `#[backstepping(unknown(..))]`: the structure checks, the law, its certificate.
pub fn design(m: &mut Model, cx: &mut Ctxt) -> Option<Design> {
    refuse_filtered(m, cx);
    if m.blocks.is_some() {
        // The key `unknown` (the list's parentheses were rebuilt without the user's span).
        let key = m
            .unknown_src
            .clone()
            .and_then(|ts| ts.into_iter().next())
            .map_or_else(Span::call_site, |t| t.span());
        cx.error_at(
            key,
            "`unknown(..)` is not available with state blocks (multi-input backstepping); list the states \
             without brackets for a single-input plant",
        );
        return None;
    }
    let sf = check::strict_feedback(m, cx)?;
    let lp = linear_parametrization(m, sf, cx)?;
    if !cx.ok() {
        return None;
    }
    let n = m.states.len();
    let names: Vec<String> = m.unknowns.iter().map(|u| u.ident.to_string()).collect();
    let syms = symbols(&mut m.graph, n, &names);
    let smp = certificate_sampler(check::sampler(m), &syms);
    let law = match derive(&mut m.graph, &lp, syms) {
        Ok(l) => l,
        Err(e) => {
            cx.error_at(
                Span::call_site(),
                format!("smc could not derive the adaptive law: {e}"),
            );
            return None;
        }
    };
    let residuals = certificate_residuals(&mut m.graph, &lp, &law);
    if !certificate::require(
        &m.graph,
        residuals,
        &smp,
        "adaptive law",
        "V̇ + Σ k_i z_i² (with θ̂̇ = Γτ_n)",
        cx,
    ) {
        return None;
    }
    Some(Design::Adaptive { plant: lp, law })
}
