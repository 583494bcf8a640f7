//! Sliding-mode control of plants affine in their inputs (Utkin 1977; Slotine & Li 1991
//! ch. 7; Edwards & Spurgeon 1998; Isidori 1995 §5.1 for the relative degree):
//!
//! ```text
//! ẋ = f(x) + Σ_k g_k(x) u_k,   y_j = h_j(x)
//! relative degree r_j: L_{g_k} L_f^i h_j ≡ 0 for i < r_j − 1, and not for i = r_j − 1
//! e_j⁽ⁱ⁾ = L_f^i h_j − yd_{j,i}                       (i < r_j)
//! s_j = e_j⁽ʳ⁻¹⁾ + Σ_{i=0..r_j−2} c_{j,i} e_j⁽ⁱ⁾          (linear surface)
//! ṡ_j = a_j(x, yd) + Σ_k B_jk(x) u_k,   B_jk = L_{g_k} L_f^{r_j−1} h_j
//! u_eq: ṡ = 0  ⇒  B u_eq = −a
//! ```
//!
//! Surface variants: integral (Utkin & Shi 1996), terminal (Man, Paplinski & Wu 1994) and
//! non-singular terminal (Feng, Yu & Man 2002) for one input of relative degree 2.

use proc_macro2::TokenStream;
use quote::quote;
use smc_symbolic::{
    DiffError, Func, FxHashMap, Graph, Id, Lie, Num, Rate, Sampler, Sym, VectorField,
};

use super::Design;
use crate::check;
use crate::ctxt::Ctxt;
use crate::model::{self, Model};
use crate::parse;

/// A plant affine in its inputs: `ẋ_i = f_i(x) + Σ_k g_ik(x) u_k`.
#[derive(Clone, Debug)]
pub struct AffinePlant {
    /// States.
    pub x: Vec<Sym>,
    /// Inputs.
    pub u: Vec<Sym>,
    /// `ẋ_i` as written.
    pub der: Vec<Id>,
}

/// One output's chain of Lie derivatives up to its relative degree.
#[derive(Clone, Debug)]
pub struct OutputChain {
    /// `h(x)`.
    pub h: Id,
    /// Relative degree r ≥ 1.
    pub r: usize,
    /// `L_f^i h` for i = 0..=r (with every input zero).
    pub lf: Vec<Id>,
    /// `L_{g_k} L_f^{r−1} h` for each input k.
    pub b: Vec<Id>,
}

/// Why the relative degree is not defined.
#[derive(Clone, Debug)]
pub enum RelativeDegreeError {
    /// The output depends on an input directly (relative degree 0).
    Feedthrough,
    /// `y, ẏ, …, y⁽ⁿ⁾` never depend on an input.
    Undefined {
        /// n
        n: usize,
    },
    /// Differentiating the output met a non-differentiable function or unknown rate.
    Diff(DiffError),
}

/// The surface family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// `s = e⁽ʳ⁻¹⁾ + Σ c_i e⁽ⁱ⁾`.
    Linear,
    /// `σ = s₀(x) − s₀(x₀) + λ ∫ s₀ dt`: starts on the surface (Utkin & Shi 1996).
    Integral,
    /// `s = ė + β ⌈e⌋^γ`, 0 < γ < 1 (finite-time on the surface; singular at e = 0, ė ≠ 0).
    Terminal,
    /// `s = e + (1/β) ⌈ė⌋^γ`, 1 < γ < 2 (Feng, Yu & Man 2002; no singularity).
    NonsingularTerminal,
}

impl Surface {
    /// The option's name.
    pub fn name(self) -> &'static str {
        match self {
            Surface::Linear => "linear",
            Surface::Integral => "integral",
            Surface::Terminal => "terminal",
            Surface::NonsingularTerminal => "nonsingular_terminal",
        }
    }
}

/// The derived law as DAG nodes.
#[derive(Clone, Debug)]
pub struct SmcLaw {
    /// Surface family.
    pub surface: Surface,
    /// Output chains.
    pub outputs: Vec<OutputChain>,
    /// Surface coefficients per output (`c_{j,0..r_j−2}`; for terminal surfaces `[β]`).
    pub c: Vec<Vec<Sym>>,
    /// Reference derivatives per output (`yd_{j,0..r_j}`).
    pub yd: Vec<Vec<Sym>>,
    /// Exponent γ of terminal surfaces, λ of the integral surface.
    pub param: Option<Sym>,
    /// The surfaces `s_j` (for the integral surface, `s₀_j`).
    pub s: Vec<Id>,
    /// The same surfaces written so the DAG can differentiate them where the signed powers
    /// of terminal surfaces are (`⌈e⌋^γ = e·|e|^(γ−1)`, equal for e ≠ 0); for certificates.
    pub s_smooth: Vec<Id>,
    /// `a_j`: `ṡ_j = a_j + Σ_k B_jk u_k` (for the integral surface, of `s₀`; for the
    /// non-singular terminal surface, see [`SmcLaw::u_eq`]).
    pub a: Vec<Id>,
    /// The decoupling matrix `B_jk`.
    pub bmat: Vec<Vec<Id>>,
    /// The equivalent (for the integral surface, nominal) control, one input only.
    pub u_eq: Option<Id>,
    /// Terminal surface only: `(e, ė, u_eq at e = ė = 0)`. There `β γ |e|^(γ−1) ė` is 0·∞ in
    /// floating point, while its limit along the sliding motion (ė = −β⌈e⌋^γ) is 0 for γ > ½;
    /// the generated code takes this value at the origin.
    pub terminal_origin: Option<(Id, Id, Id)>,
    /// `ṡ_j` along the model with the inputs free (of `s₀` for the integral surface).
    pub s_dot: Vec<Id>,
    /// Dimension of the internal dynamics, `n − Σ r_j`.
    pub internal: usize,
    /// The zero dynamics, for one input of relative degree below n whose model can be
    /// linearised (see [`super::zero_dynamics`]).
    pub zero_dynamics: Option<super::zero_dynamics::ZeroDynamics>,
}

/// `e` with every input set to zero.
fn without_inputs(g: &mut Graph, e: Id, u: &[Sym]) -> Id {
    let mut map = FxHashMap::default();
    let zero = g.zero();
    for &k in u {
        map.insert(g.sym_node(k), zero);
    }
    g.substitute(e, &map)
}

/// The plant's field with the inputs' rates unknown (asking for them is an error).
pub fn field(p: &AffinePlant) -> VectorField {
    let mut f = VectorField::new(Rate::Zero);
    for (&x, &d) in p.x.iter().zip(&p.der) {
        f.set_expr(x, d);
    }
    for &u in &p.u {
        f.set(u, Rate::Unknown);
    }
    f
}

/// The relative degree of `h` and its Lie derivatives, with `vanishes` deciding "identically
/// zero" (exactly or at random points).
pub fn output_chain(
    g: &mut Graph,
    p: &AffinePlant,
    h: Id,
    lie: &mut Lie,
    vanishes: &dyn Fn(&Graph, Id) -> bool,
) -> Result<OutputChain, RelativeDegreeError> {
    let n = p.x.len();
    if p.u.iter().any(|&u| g.depends_on(h, u)) {
        return Err(RelativeDegreeError::Feedthrough);
    }
    let mut lf = vec![h];
    let mut e = h;
    for _ in 1..=n {
        let d = lie.apply(g, e).map_err(RelativeDegreeError::Diff)?;
        let mut b = Vec::with_capacity(p.u.len());
        let mut any = false;
        for &u in &p.u {
            let bk = g.diff(d, u).map_err(RelativeDegreeError::Diff)?;
            let bk = without_inputs(g, bk, &p.u);
            if !vanishes(g, bk) {
                any = true;
            }
            b.push(bk);
        }
        let d0 = without_inputs(g, d, &p.u);
        lf.push(d0);
        if any {
            let r = lf.len() - 1;
            return Ok(OutputChain { h, r, lf, b });
        }
        e = d0;
    }
    Err(RelativeDegreeError::Undefined { n })
}

/// Derives the law for outputs with known chains. `c`, `yd` and `param` are the symbols to
/// use for coefficients, references and the variant's parameter.
pub fn derive(
    g: &mut Graph,
    p: &AffinePlant,
    outputs: Vec<OutputChain>,
    surface: Surface,
    c: Vec<Vec<Sym>>,
    yd: Vec<Vec<Sym>>,
    param: Option<Sym>,
) -> SmcLaw {
    let m = outputs.len();
    let mut s = Vec::with_capacity(m);
    let mut s_smooth = Vec::with_capacity(m);
    let mut a = Vec::with_capacity(m);
    let mut bmat = Vec::with_capacity(m);
    let mut s_dot = Vec::with_capacity(m);
    let mut u_eq = None;
    let mut terminal_origin = None;
    let inputs: Vec<Id> = p.u.iter().map(|&u| g.sym_node(u)).collect();
    for (j, out) in outputs.iter().enumerate() {
        let r = out.r;
        // e⁽ⁱ⁾ = L_f^i h − yd_i for i = 0..=r (e⁽ʳ⁾ without the input term).
        let e: Vec<Id> = (0..=r)
            .map(|i| {
                let y = g.sym_node(yd[j][i]);
                g.sub(out.lf[i], y)
            })
            .collect();
        let bu: Vec<(Id, Num)> = out
            .b
            .iter()
            .zip(&inputs)
            .map(|(&b, &u)| (g.mul(b, u), Num::ONE))
            .collect();
        let input_term = g.add_terms(Num::ZERO, &bu);
        match surface {
            Surface::Linear | Surface::Integral => {
                let mut st = vec![(e[r - 1], Num::ONE)];
                let mut at = vec![(e[r], Num::ONE)];
                for i in 0..r.saturating_sub(1) {
                    let ci = g.sym_node(c[j][i]);
                    st.push((g.mul(ci, e[i]), Num::ONE));
                    at.push((g.mul(ci, e[i + 1]), Num::ONE));
                }
                let sj = g.add_terms(Num::ZERO, &st);
                let aj = g.add_terms(Num::ZERO, &at);
                s.push(sj);
                s_smooth.push(sj);
                a.push(aj);
                s_dot.push(g.add(aj, input_term));
            }
            Surface::Terminal => {
                // s = ė + β |e|^γ sign(e),  ṡ = ë + β γ |e|^(γ−1) ė
                let beta = g.sym_node(c[j][0]);
                let gamma = g.sym_node(param.expect("terminal surfaces have an exponent"));
                let abs_e = g.abs(e[0]);
                let sg = g.signum(e[0]);
                let pw = g.func(Func::Powf, &[abs_e, gamma]);
                let sj = {
                    let t = g.product(&[beta, pw, sg]);
                    g.add(e[1], t)
                };
                let gm1 = g.add_terms(Num::MINUS_ONE, &[(gamma, Num::ONE)]);
                let pw1 = g.func(Func::Powf, &[abs_e, gm1]);
                let t = g.product(&[beta, gamma, pw1, e[1]]);
                let aj = g.add(e[2], t);
                let smooth = g.product(&[beta, e[0], pw1]);
                s_smooth.push(g.add(e[1], smooth));
                s.push(sj);
                a.push(aj);
                s_dot.push(g.add(aj, input_term));
            }
            Surface::NonsingularTerminal => {
                // s = e + (1/β) |ė|^γ sign(ė),  ṡ = ė + (γ/β) |ė|^(γ−1) (ë + b u)
                let beta = g.sym_node(c[j][0]);
                let gamma = g.sym_node(param.expect("terminal surfaces have an exponent"));
                let abs_d = g.abs(e[1]);
                let sg = g.signum(e[1]);
                let pw = g.func(Func::Powf, &[abs_d, gamma]);
                let t = g.product(&[pw, sg]);
                let t = g.div(t, beta);
                let sj = g.add(e[0], t);
                let gm1 = g.add_terms(Num::MINUS_ONE, &[(gamma, Num::ONE)]);
                let pw1 = g.func(Func::Powf, &[abs_d, gm1]);
                let w = g.product(&[gamma, pw1]);
                let w = g.div(w, beta);
                let acc = g.add(e[2], input_term);
                let wacc = g.mul(w, acc);
                let smooth = g.product(&[e[1], pw1]);
                let smooth = g.div(smooth, beta);
                s_smooth.push(g.add(e[0], smooth));
                s.push(sj);
                // ṡ = a + B u with a = ė + w ë₀ and B = w b: B vanishes at ė = 0, which is why
                // the equivalent control below is taken from ë = −(β/γ)|ė|^(2−γ) sign(ė).
                let we = g.mul(w, e[2]);
                a.push(g.add(e[1], we));
                s_dot.push(g.add(e[1], wacc));
                bmat.push(out.b.iter().map(|&bk| g.mul(w, bk)).collect());
            }
        }
        if surface != Surface::NonsingularTerminal {
            bmat.push(out.b.clone());
        }
    }
    if m == 1 {
        // The plain input gain L_g L_f^(r−1) h (for the non-singular terminal surface the
        // ṡ coefficient carries an extra factor that vanishes at ė = 0).
        let b = outputs[0].b[0];
        if surface == Surface::Terminal {
            let out = &outputs[0];
            let y0 = g.sym_node(yd[0][0]);
            let y1 = g.sym_node(yd[0][1]);
            let y2 = g.sym_node(yd[0][2]);
            let e0 = g.sub(out.lf[0], y0);
            let e1 = g.sub(out.lf[1], y1);
            let e2 = g.sub(out.lf[2], y2);
            let q = g.div(e2, b);
            terminal_origin = Some((e0, e1, g.neg(q)));
        }
        u_eq = Some(match surface {
            Surface::Linear | Surface::Terminal => {
                let q = g.div(a[0], b);
                g.neg(q)
            }
            Surface::Integral => {
                // Nominal control u₀ = −(a + λ s₀)/b: ṡ₀ = −λ s₀ on the model, σ̇ = 0.
                let lambda = g.sym_node(param.expect("the integral surface has λ"));
                let ls = g.mul(lambda, s[0]);
                let num = g.add(a[0], ls);
                let q = g.div(num, b);
                g.neg(q)
            }
            Surface::NonsingularTerminal => {
                // ë_eq = −(β/γ) |ė|^(2−γ) sign(ė);  u_eq = (ë_eq − ë₀)/b
                let out = &outputs[0];
                let ydd = g.sym_node(yd[0][2]);
                let ydot = g.sym_node(yd[0][1]);
                let e1 = g.sub(out.lf[1], ydot);
                let e2 = g.sub(out.lf[2], ydd);
                let beta = g.sym_node(c[0][0]);
                let gamma = g.sym_node(param.expect("exponent"));
                let abs_d = g.abs(e1);
                let sg = g.signum(e1);
                let two_m = g.add_terms(Num::from(2), &[(gamma, Num::MINUS_ONE)]);
                let pw = g.func(Func::Powf, &[abs_d, two_m]);
                let t = g.product(&[beta, pw, sg]);
                let t = g.div(t, gamma);
                let num = g.add_terms(Num::ZERO, &[(t, Num::MINUS_ONE), (e2, Num::MINUS_ONE)]);
                g.div(num, b)
            }
        });
    }
    let used: usize = outputs.iter().map(|o| o.r).sum();
    SmcLaw {
        surface,
        internal: p.x.len().saturating_sub(used),
        outputs,
        c,
        yd,
        param,
        s,
        s_smooth,
        a,
        bmat,
        u_eq,
        terminal_origin,
        s_dot,
        zero_dynamics: None,
    }
}

/// The certificate, checked independently of the derivation. With `ṡ_j` recomputed as the
/// Lie derivative of `s_j` along the model (the reference shifted `yd_i → yd_{i+1}`, the
/// inputs free), these all vanish identically:
/// - `ṡ_j − (a_j + Σ_k B_jk u_k)`: the decoupled form the control is solved from is right;
/// - with one input, `ṡ(u_eq)` (`ṡ₀(u₀) + λ s₀` for the integral surface): the equivalent
///   control holds the surface, so `V̇ = s ṡ` reduces to the reaching term.
pub fn certificate_residuals(
    g: &mut Graph,
    p: &AffinePlant,
    law: &SmcLaw,
) -> Result<Vec<Id>, DiffError> {
    let mut f = field(p);
    for yd in &law.yd {
        for w in yd.windows(2) {
            f.set_expr(w[0], g.sym_node(w[1]));
        }
        if let Some(last) = yd.last() {
            f.set(*last, Rate::Unknown);
        }
    }
    let mut lie = Lie::new(f);
    let inputs: Vec<Id> = p.u.iter().map(|&u| g.sym_node(u)).collect();
    let mut out = Vec::new();
    let mut sdots = Vec::new();
    for j in 0..law.s.len() {
        let sdot = lie.apply(g, law.s_smooth[j])?;
        let mut terms = vec![(sdot, Num::ONE), (law.a[j], Num::MINUS_ONE)];
        for (k, &u) in inputs.iter().enumerate() {
            terms.push((g.mul(law.bmat[j][k], u), Num::MINUS_ONE));
        }
        out.push(g.add_terms(Num::ZERO, &terms));
        sdots.push(sdot);
    }
    if let Some(u_eq) = law.u_eq {
        let mut map = FxHashMap::default();
        map.insert(inputs[0], u_eq);
        let closed = g.substitute(sdots[0], &map);
        out.push(match law.surface {
            Surface::Integral => {
                let lambda = g.sym_node(law.param.expect("λ"));
                let ls = g.mul(lambda, law.s[0]);
                g.add(closed, ls)
            }
            _ => closed,
        });
    }
    Ok(out)
}

/// A sampler for certificate checks: coefficients, gains and exponents in their valid ranges.
pub fn certificate_sampler(base: Sampler, law: &SmcLaw) -> Sampler {
    let mut s = base;
    for cs in &law.c {
        for &c in cs {
            s.set_range(c, 0.5, 3.0);
        }
    }
    for yd in &law.yd {
        for &y in yd {
            s.set_range(y, -1.0, 1.0);
        }
    }
    if let Some(p) = law.param {
        let (lo, hi) = match law.surface {
            Surface::Terminal => (0.3, 0.9),
            Surface::NonsingularTerminal => (1.2, 1.8),
            _ => (0.5, 3.0),
        };
        s.set_range(p, lo, hi);
    }
    s
}

/// How the reaching term enters the input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reaching {
    /// `u = u_eq + sign(b)·v(s)`: `v` in input units (one input only).
    InputUnits,
    /// `u = u_eq + B⁻¹ v(s)`: `ṡ = v` on the nominal model.
    Normalized,
}

use super::backstepping::subscript as sub;

/// A symbol name for generated quantities that cannot meet a user's identifier: `preferred`
/// unless a user symbol has that name, then with primes appended (a prime is not an
/// identifier character).
fn fresh(g: &mut Graph, preferred: &str) -> Sym {
    let name = smc_symbolic::fresh_name(g, preferred);
    g.sym(&name)
}

/// Symbols for coefficients (`c₀…` or `c[j]ᵢ`), references (`yd₀…` or `yd[j]ᵢ`, output j's
/// i-th derivative: a bracket, not a superscript, which the text uses for derivatives as in
/// `y₁⁽¹⁾`) and the variant's parameter (γ or λ), given the relative degrees.
pub fn symbols(
    g: &mut Graph,
    r: &[usize],
    surface: Surface,
) -> (Vec<Vec<Sym>>, Vec<Vec<Sym>>, Option<Sym>) {
    let multi = r.len() > 1;
    let tag = |j: usize| {
        if multi {
            format!("[{}]", j + 1)
        } else {
            String::new()
        }
    };
    let mut c = Vec::new();
    let mut yd = Vec::new();
    for (j, &rj) in r.iter().enumerate() {
        let nc = match surface {
            Surface::Terminal | Surface::NonsingularTerminal => 1,
            _ => rj - 1,
        };
        let names: Vec<String> = match surface {
            Surface::Terminal | Surface::NonsingularTerminal => vec!["β".to_string()],
            _ => (0..nc).map(|i| format!("c{}{}", tag(j), sub(i))).collect(),
        };
        c.push(names.iter().map(|n| fresh(g, n)).collect());
        yd.push(
            (0..=rj)
                .map(|i| fresh(g, &format!("yd{}{}", tag(j), sub(i))))
                .collect(),
        );
    }
    let param = match surface {
        Surface::Terminal | Surface::NonsingularTerminal => Some(fresh(g, "γ")),
        Surface::Integral => Some(fresh(g, "λ")),
        Surface::Linear => None,
    };
    (c, yd, param)
}

/// The variant options: the surface (with its span) and the reaching scaling.
struct Options {
    surface: Surface,
    surface_span: Option<proc_macro2::Span>,
    reaching: Reaching,
}

/// The words `surface = ..` accepts.
pub(crate) const SURFACES: [&str; 4] = ["linear", "integral", "terminal", "nonsingular_terminal"];

/// The words `reaching = ..` accepts.
pub(crate) const REACHINGS: [&str; 2] = ["input_units", "normalized"];

/// The error on a `surface = ..` value that is none of [`SURFACES`].
pub(crate) fn unknown_surface(value: &syn::Expr, word: Option<&str>, cx: &mut Ctxt) {
    let hint = crate::option_hint(value, word, &SURFACES);
    cx.error_spanned(
        value,
        format!(
            "unknown surface{hint}: `surface` must be `linear` (default), `integral`, `terminal` or \
             `nonsingular_terminal`"
        ),
    );
}

/// The error on a `reaching = ..` value that is none of [`REACHINGS`].
pub(crate) fn unknown_reaching(value: &syn::Expr, word: Option<&str>, cx: &mut Ctxt) {
    let hint = crate::option_hint(value, word, &REACHINGS);
    cx.error_spanned(
        value,
        format!(
            "unknown reaching mode{hint}: `reaching` must be `input_units` (u = u_eq + sign(b)·v) \
             or `normalized` (u = u_eq + v/b)"
        ),
    );
}

/// `surface = ..`, `reaching = ..` (required: the two scalings put the reaching law's gain in
/// different units, and a default that differs with the number of inputs misled users).
fn options(m: &Model, cx: &mut Ctxt) -> Options {
    let multi = m.inputs.len() > 1;
    let mut surface = Surface::Linear;
    let mut surface_span = None;
    let mut reaching = Reaching::Normalized;
    let mut reaching_given = false;
    for (key, value) in &m.options {
        if key == parse::REACHING {
            reaching_given = true;
        }
        let word = parse::as_ident(value).map(|i| i.to_string());
        if key == parse::SURFACE {
            surface_span = Some(syn::spanned::Spanned::span(value));
            surface = match word.as_deref() {
                Some("linear") => Surface::Linear,
                Some("integral") => Surface::Integral,
                Some("terminal") => Surface::Terminal,
                Some("nonsingular_terminal") => Surface::NonsingularTerminal,
                _ => {
                    unknown_surface(value, word.as_deref(), cx);
                    Surface::Linear
                }
            };
        } else if key == parse::REACHING {
            reaching = match word.as_deref() {
                Some("input_units") if multi => {
                    cx.error_spanned(
                        value,
                        "with several inputs the reaching term is always normalized by the decoupling matrix \
                         (`u = u_eq + B⁻¹ v`): `reaching = input_units` has no direction-safe meaning; write \
                         `reaching = normalized` (each reaching law's gain is then in units of its ṡ_j)",
                    );
                    Reaching::Normalized
                }
                Some("input_units") => Reaching::InputUnits,
                Some("normalized") => Reaching::Normalized,
                _ => {
                    unknown_reaching(value, word.as_deref(), cx);
                    reaching
                }
            };
        }
    }
    if !reaching_given {
        let choice = if multi {
            "with several inputs write `reaching = normalized` (the law solves B·u = −ṡ|u=0 + v, so each \
             reaching law's gain is in units of its ṡ_j; `input_units` has no direction-safe meaning there)"
                .to_string()
        } else {
            "write `reaching = input_units` (u = u_eq + sign(b)·v: the reaching law's gain is in units of \
             the input) or `reaching = normalized` (u = u_eq + v/b: ṡ = v, the gain is in units of ṡ)"
                .to_string()
        };
        cx.error_at(
            proc_macro2::Span::call_site(),
            format!(
                "`#[sliding_mode]` needs its reaching scaling stated: {choice}. There is no default, since \
                 the two scalings give the same gains different units"
            ),
        );
    }
    Options {
        surface,
        surface_span,
        reaching,
    }
}

/// The outputs, one per input (a single-input plant defaults to its first state).
fn outputs(m: &Model, cx: &mut Ctxt) -> Option<Vec<(Id, TokenStream)>> {
    let multi = m.inputs.len() > 1;
    let outputs: Vec<(Id, TokenStream)> = if m.outputs.is_empty() {
        if multi {
            let names: Vec<String> = m.inputs.iter().map(|u| u.ident.to_string()).collect();
            cx.error_spanned(
                &m.inputs[1].ident,
                format!(
                    "a plant with {} inputs needs one output per input: add `output({})` with {} expressions of the states",
                    names.len(),
                    (1..=names.len()).map(|i| format!("y{i}")).collect::<Vec<_>>().join(", "),
                    names.len()
                ),
            );
            return None;
        }
        let x1 = m.graph.sym_node(m.states[0].sym);
        let first = &m.states[0].ident;
        vec![(x1, quote!(#first))]
    } else {
        m.outputs.clone()
    };
    if outputs.len() != m.inputs.len() {
        cx.error_spanned(
            &outputs[0].1,
            format!(
                "{} output(s) for {} input(s): `#[sliding_mode]` needs exactly one output per input (a square system)",
                outputs.len(),
                m.inputs.len()
            ),
        );
        return None;
    }
    Some(outputs)
}

/// The chain of Lie derivatives of each output up to its relative degree; an output whose
/// relative degree is not defined is reported on its tokens.
fn chains(
    m: &mut Model,
    plant: &AffinePlant,
    outputs: &[(Id, TokenStream)],
    cx: &mut Ctxt,
) -> Vec<OutputChain> {
    let smp = check::sampler(m);
    let mut lie = Lie::new(field(plant));
    let mut chains = Vec::new();
    for (idx, (h, src)) in outputs.iter().enumerate() {
        let h = *h;
        let vanishes = |g: &smc_symbolic::Graph, e| check::vanishes(g, e, &smp);
        match output_chain(&mut m.graph, plant, h, &mut lie, &vanishes) {
            Ok(c) => chains.push(c),
            Err(RelativeDegreeError::Feedthrough) => {
                // Point at the input inside the output expression.
                let at = m
                    .output_occurrences
                    .get(idx)
                    .and_then(|occ| m.inputs.iter().find_map(|u| occ.get(&u.sym).copied()));
                let msg = "the output depends on an input directly (relative degree 0): a sliding surface needs an \
                           output of the states only";
                match at {
                    Some(span) => cx.error_at(span, msg),
                    None => cx.error_spanned(src, msg),
                }
            }
            Err(RelativeDegreeError::Undefined { n }) => {
                let inputs = model::list(m.inputs.iter().map(|u| u.ident.to_string()));
                cx.error_spanned(
                    src,
                    format!(
                        "the relative degree of this output is undefined: y and its derivatives y⁽¹⁾ … y⁽{}⁾ along the plant \
                         never depend on {inputs} (L_g L_f^k h ≡ 0 for k = 0..{}), so no surface built from them can be \
                         steered; choose an output the input reaches within n = {n} derivatives",
                        crate::superscript(n),
                        n - 1
                    ),
                );
            }
            Err(RelativeDegreeError::Diff(e)) => {
                // The function the user wrote: the failing node itself, or (when the
                // derivative of a kink made it, say signum from abs) the first
                // non-smooth function of the model.
                let own = match &e {
                    smc_symbolic::DiffError::NotDifferentiable { node, func } => {
                        m.src.get(node).map(|r| (r.tokens(), *func))
                    }
                    _ => None,
                };
                let found = own.or_else(|| check::first_nonsmooth(m));
                let (at, what) = match found {
                    Some((t, f)) if f.smoothness() == smc_symbolic::Smoothness::Discontinuous => (
                        t,
                        format!(
                            "`{f}` is discontinuous, so its derivative does not exist where its argument changes sign"
                        ),
                    ),
                    Some((t, f)) => (
                        t,
                        format!(
                            "`{f}` has a kink, so its derivative jumps there and the next one does not exist"
                        ),
                    ),
                    None => (src.clone(), e.to_string()),
                };
                cx.error_spanned(
                    &at,
                    format!(
                        "sliding mode differentiates output {} along the plant up to its relative degree, but {what}; \
                         write a smooth approximation (such as `(x / eps).tanh()` for `x.signum()`, \
                         `(x * x + eps * eps).sqrt()` for `x.abs()`)",
                        idx + 1
                    ),
                );
            }
        }
    }
    chains
}

/// Terminal surfaces need one input of relative degree 2; several inputs need a decoupling
/// matrix that is not singular everywhere.
fn check_variant(
    m: &Model,
    chains: &[OutputChain],
    outputs: &[(Id, TokenStream)],
    opts: &Options,
    cx: &mut Ctxt,
) -> bool {
    let multi = m.inputs.len() > 1;
    let rs: Vec<usize> = chains.iter().map(|c| c.r).collect();
    if matches!(
        opts.surface,
        Surface::Terminal | Surface::NonsingularTerminal
    ) && (multi || rs[0] != 2)
    {
        cx.error_at(
            opts.surface_span.unwrap_or_else(proc_macro2::Span::call_site),
            format!(
                "terminal surfaces are defined for one input and relative degree 2; this plant has {} input(s) and \
                 relative degree {}: use `surface = linear` or `integral`",
                m.inputs.len(),
                rs.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", ")
            ),
        );
        return false;
    }
    if multi {
        let bmat: Vec<Vec<Id>> = chains.iter().map(|c| c.b.clone()).collect();
        if check::singular_everywhere(&m.graph, &bmat, &check::sampler(m)) {
            let all: Vec<TokenStream> = outputs.iter().map(|o| o.1.clone()).collect();
            cx.error_spanned(
                quote!(#(#all)*),
                "the decoupling matrix of these outputs (B_jk = ∂ṡ_j/∂u_k) is singular at every sampled state: \
                 the inputs cannot steer the surfaces independently; choose outputs that each input reaches \
                 differently (no two outputs with proportional input gains)",
            );
            return false;
        }
    }
    true
}

/// `#[sliding_mode]`: options, outputs and their relative degrees, the law, its certificate.
pub fn design(m: &mut Model, cx: &mut Ctxt) -> Option<Design> {
    let opts = options(m, cx);
    let outputs = outputs(m, cx)?;
    let plant = check::affine_in_inputs(m, cx)?;
    let chains = chains(m, &plant, &outputs, cx);
    if !cx.ok() || !check_variant(m, &chains, &outputs, &opts, cx) {
        return None;
    }
    let rs: Vec<usize> = chains.iter().map(|c| c.r).collect();
    let (c, yd, param) = symbols(&mut m.graph, &rs, opts.surface);
    let mut law = derive(&mut m.graph, &plant, chains, opts.surface, c, yd, param);
    if law.outputs.len() == 1 {
        let smp = check::sampler(m);
        let vanishes = |g: &Graph, e| check::vanishes(g, e, &smp);
        // A model that cannot be differentiated once more has no linearisation to report;
        // the documentation says so.
        law.zero_dynamics = super::zero_dynamics::derive(
            &mut m.graph,
            &plant,
            &law.outputs[0],
            &law.yd[0],
            &vanishes,
        )
        .ok()
        .flatten();
    }
    let residuals = certificate_residuals(&mut m.graph, &plant, &law);
    let smp = certificate_sampler(check::sampler(m), &law);
    let what = "ṡ − (ṡ|u=0 + B·u), or ṡ at u = u_eq,";
    if !super::certificate::require(&m.graph, residuals, &smp, "sliding surface", what, cx) {
        return None;
    }
    Some(Design::SlidingMode {
        law,
        reaching: opts.reaching,
    })
}
