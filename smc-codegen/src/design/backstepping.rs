//! Backstepping for strict-feedback plants (Krstić, Kanellakopoulos & Kokotović, *Nonlinear
//! and Adaptive Control Design*, Wiley 1995, §6.1 with the cross term of Lemma 2.8):
//!
//! ```text
//! ẋ_i = f_i(x_1..x_i) + g_i(x_1..x_i) x_{i+1}        (x_{n+1} = u)
//! z_1 = x_1 − yd_0,   α_0 = yd_0
//! α_i = (−k_i z_i − g_{i−1} z_{i−1} − f_i + α̇_{i−1}) / g_i        (g_0 z_0 = 0)
//! z_{i+1} = x_{i+1} − α_i,   u = α_n
//! V = ½ Σ z_i²  ⇒  V̇ = −Σ k_i z_i²
//! ```
//!
//! α̇_{i−1} is exact: all the time derivatives the recursion needs are carried as Taylor
//! series along the plant's vector field (with `yd_k → yd_{k+1}`), so the law costs O(n³)
//! operations rather than the exponential growth of differentiating α̇ symbolically at every
//! step (see [`derive()`]).

use smc_symbolic::{DiffError, Graph, Id, Lie, Num, Rate, Sym, Taylor, VectorField};

use super::filtered::{self, Method};
use super::{Design, certificate, series};
use crate::check;
use crate::ctxt::Ctxt;
use crate::model::Model;
use crate::parse;

/// A plant in strict-feedback form: `ẋ_i = f_i + g_i x_{i+1}`, `x_{n+1} = u`.
#[derive(Clone, Debug)]
pub struct StrictFeedback {
    /// States in chain order.
    pub x: Vec<Sym>,
    /// The input.
    pub u: Sym,
    /// `ẋ_i` as written.
    pub der: Vec<Id>,
    /// Drift terms `f_i`.
    pub f: Vec<Id>,
    /// Input gains `g_i`.
    pub g: Vec<Id>,
}

/// The derived law and its certificate, as DAG nodes.
#[derive(Clone, Debug)]
pub struct Law {
    /// Gains `k_1..k_n`.
    pub k: Vec<Sym>,
    /// Reference derivatives `yd_0..yd_n`.
    pub yd: Vec<Sym>,
    /// Tracking errors `z_1..z_n`.
    pub z: Vec<Id>,
    /// `ż_1..ż_n` along the model with the input as a free symbol.
    pub z_dot: Vec<Id>,
    /// Virtual controls `α_1..α_{n−1}`.
    pub alpha: Vec<Id>,
    /// Their exact time derivatives `α̇_1..α̇_{n−1}`.
    pub alpha_dot: Vec<Id>,
    /// The control `u = α_n`.
    pub u: Id,
    /// `V = ½ Σ z_i²`.
    pub v: Id,
    /// `V̇ = Σ z_i ż_i` with the input as a free symbol.
    pub v_dot: Id,
    /// The weights of `V = ½ Σ c_i z_i²` when derived by [`derive_weighted`] with them
    /// (then `V` and `V̇` above carry the `c_i`).
    pub weights: Option<Weights>,
}

/// The vector field of the plant extended by the reference shift `yd_k → yd_{k+1}`.
/// Parameters and gains are constant; the input's and `yd_n`'s rates are unknown.
pub fn field(p: &StrictFeedback, g: &Graph, yd: &[Sym]) -> VectorField {
    let mut field = VectorField::new(Rate::Zero);
    for (xi, &d) in p.x.iter().zip(&p.der) {
        field.set_expr(*xi, d);
    }
    for w in yd.windows(2) {
        field.set_expr(w[0], g.sym_node(w[1]));
    }
    if let Some(last) = yd.last() {
        field.set(*last, Rate::Unknown);
    }
    field.set(p.u, Rate::Unknown);
    field
}

/// Derives the law. `k` and `yd` are the symbols to use for the gains and the reference.
///
/// The errors are computed through the identity that defines the design,
/// `g_i z_{i+1} = ż_i + k_i z_i + g_{i−1} z_{i−1}` (for i < n it is `ż_i` along the plant,
/// which never involves the input), as Taylor series along the field:
///
/// ```text
/// Z_1 = X_1 − Yd,   Z_{i+1} = (Ż_i + k_i Z_i + G_{i−1} Z_{i−1}) / G_i
/// u   = −(k_n z_n + g_{n−1} z_{n−1} + ż_n|_{u=0}) / g_n
/// ```
///
/// This is the canonical law exactly (`z_{i+1} = x_{i+1} − α_i` with α_i as above, since
/// `ż_i = f_i + g_i (z_{i+1} + α_i) − α̇_{i−1}`), and it shares the plant's Lie derivatives
/// between all levels instead of rebuilding α̇ at each one. `α_i = x_{i+1} − z_{i+1}` and
/// `α̇_i = ẋ_{i+1} − ż_{i+1}` are read off the same series.
pub fn derive(g: &mut Graph, p: &StrictFeedback, k: &[Sym], yd: &[Sym]) -> Result<Law, DiffError> {
    derive_weighted(g, p, k, yd, None)
}

/// Symbols of the weights of `V = ½ Σ c_i z_i²`: `c_1..c_n` and the ratios
/// `w_i = c_{i−1}/c_i` (`i = 2..n`) the law reads.
#[derive(Clone, Debug)]
pub struct Weights {
    /// `c_1..c_n`.
    pub c: Vec<Sym>,
    /// `w_2..w_n`, `w_i = c_{i−1}/c_i`.
    pub w: Vec<Sym>,
}

impl Weights {
    /// Fresh symbols `c₁..cₙ`, `w₂..wₙ`.
    pub fn symbols(g: &mut Graph, n: usize) -> Weights {
        Weights {
            c: (1..=n)
                .map(|i| g.sym(&format!("c{}", subscript(i))))
                .collect(),
            w: (2..=n)
                .map(|i| g.sym(&format!("w{}", subscript(i))))
                .collect(),
        }
    }
}

/// [`derive()`] with a weighted Lyapunov function `V = ½ Σ c_i z_i²` (c_i > 0): the cross term
/// becomes `w_i g_{i−1} z_{i−1}` with `w_i = c_{i−1}/c_i`, so that in
/// `V̇ = Σ c_i z_i ż_i` the terms `c_i g_i z_i z_{i+1}` and `c_{i+1} w_{i+1} g_i z_i z_{i+1}`
/// still cancel and `V̇ = −Σ c_i k_i z_i²` exactly, for any weights. The error system is
/// `ż_i = −k_i z_i + g_i z_{i+1} − w_i g_{i−1} z_{i−1}`: tridiagonal with the products
/// `−w_{i+1} g_i²` of its off-diagonal pairs, which the weights set at will, so its
/// eigenvalues follow the gains instead of the plant's `g_i` (KKK 1995 Lemma 2.8 with a
/// scaled storage function). `None` is [`derive()`]: unit weights folded away.
pub fn derive_weighted(
    g: &mut Graph,
    p: &StrictFeedback,
    k: &[Sym],
    yd: &[Sym],
    weights: Option<&Weights>,
) -> Result<Law, DiffError> {
    let n = p.x.len();
    // Along the field with u = 0 (ẋ_n = f_n): the input enters ż_n affinely with coefficient
    // g_n (∂z_n/∂x_n = 1), so ż_n|_{u=0} is what the law needs.
    let mut field0 = field(p, g, yd);
    field0.set_expr(p.x[n - 1], p.f[n - 1]);
    let mut tay = Taylor::new(field0);
    let yd0 = g.sym_node(yd[0]);
    let x1 = g.sym_node(p.x[0]);
    let yds = tay.series(g, yd0, n)?;
    let x1s = tay.series(g, x1, n)?;
    // zs[i] holds Z_{i+1} to order n − i.
    let mut zs: Vec<Vec<Id>> = vec![series::sub(g, &x1s, &yds)];
    let mut gs: Vec<Vec<Id>> = Vec::with_capacity(n);
    for i in 0..n {
        let order = n - i - 1;
        gs.push(tay.series(g, p.g[i], order)?);
        if i + 1 == n {
            break;
        }
        let ki = g.sym_node(k[i]);
        let zd = series::derivative(g, &zs[i]);
        let mut num = Vec::with_capacity(order + 1);
        for j in 0..=order {
            let kz = g.mul(ki, zs[i][j]);
            let mut terms = vec![(zd[j], Num::ONE), (kz, Num::ONE)];
            if i > 0 {
                let mut cross = series::mul_at(g, &gs[i - 1], &zs[i - 1], j);
                if let Some(wt) = weights {
                    let w = g.sym_node(wt.w[i - 1]);
                    cross = g.mul(w, cross);
                }
                terms.push((cross, Num::ONE));
            }
            num.push(g.add_terms(Num::ZERO, &terms));
        }
        let next = series::div(g, &num, &gs[i]);
        zs.push(next);
    }
    let z: Vec<Id> = zs.iter().map(|s| s[0]).collect();
    // ż_i along the model with the input free.
    let u_node = g.sym_node(p.u);
    let mut z_dot: Vec<Id> = zs.iter().map(|s| s[1]).collect();
    let gu = g.mul(p.g[n - 1], u_node);
    z_dot[n - 1] = g.add(z_dot[n - 1], gu);
    // u = −(k_n z_n + g_{n−1} z_{n−1} + ż_n|_{u=0}) / g_n
    let kn = g.sym_node(k[n - 1]);
    let kz = g.mul(kn, z[n - 1]);
    let mut terms = vec![(kz, Num::ONE), (zs[n - 1][1], Num::ONE)];
    if n > 1 {
        let mut cross = g.mul(p.g[n - 2], z[n - 2]);
        if let Some(wt) = weights {
            let w = g.sym_node(wt.w[n - 2]);
            cross = g.mul(w, cross);
        }
        terms.push((cross, Num::ONE));
    }
    let s = g.add_terms(Num::ZERO, &terms);
    let q = g.div(s, p.g[n - 1]);
    let u = g.neg(q);
    let mut alpha = Vec::with_capacity(n.saturating_sub(1));
    let mut alpha_dot = Vec::with_capacity(n.saturating_sub(1));
    for i in 1..n {
        let xi = g.sym_node(p.x[i]);
        alpha.push(g.sub(xi, z[i]));
        let xd = tay.coeff(g, xi, 1)?;
        alpha_dot.push(g.sub(xd, zs[i][1]));
    }
    let half = Num::Rat(smc_symbolic::Rat::HALF);
    let weight = |g: &mut Graph, i: usize, e: Id| match weights {
        Some(wt) => {
            let c = g.sym_node(wt.c[i]);
            g.mul(c, e)
        }
        None => e,
    };
    let sq: Vec<(Id, Num)> = (0..n)
        .map(|i| {
            let z2 = g.powi(z[i], 2);
            (weight(g, i, z2), half)
        })
        .collect();
    let v = g.add_terms(Num::ZERO, &sq);
    let prods: Vec<Id> = (0..n)
        .map(|i| {
            let p = g.mul(z[i], z_dot[i]);
            weight(g, i, p)
        })
        .collect();
    let v_dot = g.sum(&prods);
    Ok(Law {
        k: k.to_vec(),
        yd: yd.to_vec(),
        z,
        z_dot,
        alpha,
        alpha_dot,
        u,
        v,
        v_dot,
        weights: weights.cloned(),
    })
}

/// `V̇` of the law's `V` as the forward-mode Lie derivative along the plant (independent of the
/// design's Taylor series), then `u := α_n`.
fn closed_loop_vdot(g: &mut Graph, p: &StrictFeedback, law: &Law) -> Result<Id, DiffError> {
    let mut lie = Lie::new(field(p, g, &law.yd));
    let vdot = lie.apply(g, law.v)?;
    let mut map = smc_symbolic::FxHashMap::default();
    map.insert(g.sym_node(p.u), law.u);
    Ok(g.substitute(vdot, &map))
}

/// `V̇ + Σ k_i z_i²` in closed loop, with V̇ computed independently of the design's Taylor
/// series: the forward-mode Lie derivative of `V = ½ Σ z_i²` along the plant, then `u := α_n`.
/// It vanishes identically exactly when the certificate holds.
pub fn certificate_residual(g: &mut Graph, p: &StrictFeedback, law: &Law) -> Result<Id, DiffError> {
    let vdot_cl = closed_loop_vdot(g, p, law)?;
    let claimed = claimed_v_dot(g, &law.k, &law.z);
    Ok(g.sub(vdot_cl, claimed))
}

/// What the certificate says V̇ is under the law: `−Σ k_i z_i²`.
pub fn claimed_v_dot(g: &mut Graph, k: &[Sym], z: &[Id]) -> Id {
    let terms: Vec<(Id, Num)> = k
        .iter()
        .zip(z)
        .map(|(&ki, &zi)| {
            let kn = g.sym_node(ki);
            let z2 = g.powi(zi, 2);
            (g.mul(kn, z2), Num::MINUS_ONE)
        })
        .collect();
    g.add_terms(Num::ZERO, &terms)
}

/// What the certificate of a weighted law says V̇ is under it: `−Σ c_i k_i z_i²`.
pub fn claimed_weighted_v_dot(g: &mut Graph, k: &[Sym], weights: &Weights, z: &[Id]) -> Id {
    let terms: Vec<(Id, Num)> = k
        .iter()
        .zip(&weights.c)
        .zip(z)
        .map(|((&ki, &ci), &zi)| {
            let (kn, cn) = (g.sym_node(ki), g.sym_node(ci));
            let z2 = g.powi(zi, 2);
            (g.product(&[cn, kn, z2]), Num::MINUS_ONE)
        })
        .collect();
    g.add_terms(Num::ZERO, &terms)
}

/// [`certificate_residual`] for a law derived with `weights`: `V̇ + Σ c_i k_i z_i²` in
/// closed loop with `w_i := c_{i−1}/c_i`, V̇ again the Lie derivative of V along the plant.
pub fn weighted_certificate_residual(
    g: &mut Graph,
    p: &StrictFeedback,
    law: &Law,
    weights: &Weights,
) -> Result<Id, DiffError> {
    let vdot_cl = closed_loop_vdot(g, p, law)?;
    let claimed = claimed_weighted_v_dot(g, &law.k, weights, &law.z);
    let r = g.sub(vdot_cl, claimed);
    let mut ratios = smc_symbolic::FxHashMap::default();
    for (i, &w) in weights.w.iter().enumerate() {
        let (prev, this) = (g.sym_node(weights.c[i]), g.sym_node(weights.c[i + 1]));
        ratios.insert(g.sym_node(w), g.div(prev, this));
    }
    Ok(g.substitute(r, &ratios))
}

/// Subscript digits (`k₁`, `yd₀`): symbol names of generated quantities, which cannot collide
/// with Rust identifiers since subscripts are not identifier characters.
pub use smc_symbolic::subscript;

/// Symbols of the gains `k₁..kₙ` and the reference `yd₀..ydₙ`.
pub fn gain_and_reference_symbols(g: &mut Graph, n: usize) -> (Vec<Sym>, Vec<Sym>) {
    let k = (1..=n)
        .map(|i| g.sym(&format!("k{}", subscript(i))))
        .collect();
    let yd = (0..=n)
        .map(|i| g.sym(&format!("yd{}", subscript(i))))
        .collect();
    (k, yd)
}

/// `method = analytic | dsc | command_filter` (`None`: analytic).
/// The words `method = ..` accepts.
pub(crate) const METHODS: [&str; 3] = ["analytic", "dsc", "command_filter"];

/// The error on a `method = ..` value that is none of [`METHODS`].
pub(crate) fn unknown_method(value: &syn::Expr, word: Option<&str>, cx: &mut Ctxt) {
    let hint = crate::option_hint(value, word, &METHODS);
    cx.error_spanned(
        value,
        format!(
            "unknown method{hint}: `method` must be `analytic` (the default: exact α̇), `dsc` \
             (dynamic surface control) or `command_filter` (command-filtered backstepping)"
        ),
    );
}

pub(crate) fn method_option(m: &Model, cx: &mut Ctxt) -> Option<Method> {
    let mut method = None;
    for (key, value) in &m.options {
        if key != parse::METHOD {
            continue;
        }
        match parse::as_ident(value).map(|i| i.to_string()).as_deref() {
            Some("analytic") => {}
            Some("dsc") => method = Some(Method::Dsc),
            Some("command_filter") => method = Some(Method::CommandFilter),
            other => unknown_method(value, other, cx),
        }
        if method.is_some() && m.states.len() < 2 {
            cx.error_spanned(
                value,
                "filtered backstepping needs at least two states (one virtual control to filter)",
            );
        }
    }
    method
}

/// `#[backstepping]`: the structure check, the law of the chosen method, its certificate.
pub fn design(m: &mut Model, cx: &mut Ctxt) -> Option<Design> {
    let method = method_option(m, cx);
    let sf = check::strict_feedback(m, cx)?;
    if !cx.ok() {
        return None;
    }
    let n = m.states.len();
    let (k, yd) = gain_and_reference_symbols(&mut m.graph, n);
    let mut smp = check::sampler(m);
    for &ki in &k {
        smp.set_range(ki, 0.5, 3.0);
    }
    for &y in &yd {
        smp.set_range(y, -1.0, 1.0);
    }
    if let Some(method) = method {
        let syms = filtered::filter_symbols(&mut m.graph, n, method);
        let fl = filtered::derive(&mut m.graph, &sf, method, &k, &yd, syms);
        for &s in fl.syms.rate.iter() {
            smp.set_range(s, 0.5, 20.0);
        }
        let residual = filtered::certificate_residual(&mut m.graph, &sf, &fl).map(|r| vec![r]);
        let what = match method {
            Method::Dsc => "V̇ + Σ k_i z_i² − Σ g_i z_i (x_{i+1,c} − α_i)",
            Method::CommandFilter => "V̇ + Σ k_i v_i²",
        };
        if !certificate::require(&m.graph, residual, &smp, "filtered law", what, cx) {
            return None;
        }
        return Some(Design::Filtered { plant: sf, law: fl });
    }
    let weights = Weights::symbols(&mut m.graph, n);
    for &c in &weights.c {
        smp.set_range(c, 0.5, 3.0);
    }
    let law = match derive_weighted(&mut m.graph, &sf, &k, &yd, Some(&weights)) {
        Ok(l) => l,
        Err(e) => {
            cx.error_at(
                proc_macro2::Span::call_site(),
                format!("smc could not derive the law: {e}"),
            );
            return None;
        }
    };
    // The certificate, checked independently of the derivation: V̇ + Σ c k z² ≡ 0 for all
    // weights (w_i = c_{i−1}/c_i substituted).
    let residual =
        weighted_certificate_residual(&mut m.graph, &sf, &law, &weights).map(|r| vec![r]);
    if !certificate::require(
        &m.graph,
        residual,
        &smp,
        "derived law",
        "V̇ + Σ c_i k_i z_i²",
        cx,
    ) {
        return None;
    }
    Some(Design::Backstepping { plant: sf, law })
}
