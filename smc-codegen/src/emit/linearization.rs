//! The exact linearisation the generated controllers expose (`smc_runtime::Linearization`):
//! the plant's `A = ∂f/∂x`, `B = ∂f/∂u`, the law's `∂u/∂x` and `∂u/∂q` (q: the internal
//! states), the internal update's `∂q_{k+1}/∂(x_k, q_k)`, and the state on the reference.
//! One emitter per kind of law: without internal state ([`Analytic`]: single-input and block
//! backstepping), filtered ([`FilteredLin`]), adaptive ([`AdaptiveLin`]), sliding mode on a
//! linear or integral surface ([`SlidingLin`], [`SlidingMimoLin`]; the integral surface with
//! its offset `q = λ∫s₀ dt − s₀(x(0))` as the internal state). Terminal and non-singular
//! terminal surfaces have none: the terminal surface's `⌈e⌋^γ` (0 < γ < 1) is not
//! differentiable at e = 0, and the non-singular terminal law's equivalent control carries
//! `⌈ė⌋^(2−γ)` (1 < γ < 2), not differentiable at ė = 0; both sets contain the reference, so
//! the loop has no linearisation at the operating point the analysis is about.
//!
//! Every partial derivative of the model and the law is taken on the DAG (reverse mode,
//! [`Jacobian::of`]) and emitted as one straight-line program per function; the filters' share
//! of the update is their own exact discretisation (`FirstOrderFilter::decay`,
//! `CommandFilter::transition`), composed here with the DAG's `∂α_i`, and the multi-input
//! sliding law's run-time solve is differentiated as the equation it solves.

use core::ops::Range;

use proc_macro2::{Literal, TokenStream};
use quote::quote;
use smc_symbolic::{Graph, Id, Sym};

use super::{Bindings, allow_lints, body, float_ty, local};
use crate::design::adaptive::AdaptiveLaw;
use crate::design::filtered::{Filtered, Method};
use crate::model::Model;

/// A Jacobian `∂outs[r]/∂wrt[c]` as DAG nodes, row-major; entries that do not exist (a
/// discontinuous function whose argument moves) are marked and read NaN in the code.
#[derive(Clone, Debug)]
pub struct Jacobian {
    rows: usize,
    cols: usize,
    ids: Vec<Id>,
    missing: Vec<bool>,
}

impl Jacobian {
    /// `∂outs/∂wrt` on the DAG: each row by reverse mode ([`Graph::gradient`], one pass for
    /// all columns, so the row's DAG stays a small multiple of the output's; at n = 12 on the
    /// benchmark chain forward mode made the whole macro four times slower). A row through a
    /// discontinuous function falls back to forward mode entry by entry, so only the entries
    /// that really do not exist are marked.
    pub fn of(g: &mut Graph, outs: &[Id], wrt: &[Sym]) -> Jacobian {
        let mut ids = Vec::with_capacity(outs.len() * wrt.len());
        let mut missing = Vec::with_capacity(ids.capacity());
        for &o in outs {
            if let Ok(row) = g.gradient(o, wrt) {
                ids.extend(row);
                missing.extend(wrt.iter().map(|_| false));
                continue;
            }
            for &w in wrt {
                match g.diff(o, w) {
                    Ok(d) => {
                        ids.push(d);
                        missing.push(false);
                    }
                    Err(_) => {
                        ids.push(g.zero());
                        missing.push(true);
                    }
                }
            }
        }
        Jacobian {
            rows: outs.len(),
            cols: wrt.len(),
            ids,
            missing,
        }
    }

    /// The sub-Jacobian of rows `rows` and columns `cols` (so that one reverse sweep per
    /// output can serve several blocks of variables).
    fn block(&self, rows: Range<usize>, cols: Range<usize>) -> Jacobian {
        let (mut ids, mut missing) = (Vec::new(), Vec::new());
        for r in rows.clone() {
            for c in cols.clone() {
                ids.push(self.ids[r * self.cols + c]);
                missing.push(self.missing[r * self.cols + c]);
            }
        }
        Jacobian {
            rows: rows.len(),
            cols: cols.len(),
            ids,
            missing,
        }
    }

    /// `[[e00, e01, …], …]` from this Jacobian's slice of a program's outputs.
    fn tokens(&self, outputs: &[TokenStream], nan: &TokenStream) -> TokenStream {
        let rows = self.rows(outputs, nan);
        quote!([#(#rows),*])
    }

    /// The rows `[e_r0, e_r1, …]`.
    fn rows(&self, outputs: &[TokenStream], nan: &TokenStream) -> Vec<TokenStream> {
        (0..self.rows)
            .map(|r| {
                let cols = (0..self.cols).map(|c| {
                    let k = r * self.cols + c;
                    if self.missing[k] {
                        nan.clone()
                    } else {
                        outputs[k].clone()
                    }
                });
                quote!([#(#cols),*])
            })
            .collect()
    }
}

/// Splits a program's outputs into consecutive blocks of the given lengths.
fn split<'a>(mut outs: &'a [TokenStream], lens: &[usize]) -> Vec<&'a [TokenStream]> {
    let mut parts = Vec::with_capacity(lens.len());
    for &l in lens {
        let (head, tail) = outs.split_at(l);
        parts.push(head);
        outs = tail;
    }
    parts
}

/// The `Linearization` methods of a law without internal state (`Q = 0`) with `inputs`
/// inputs whose type `ctrl` has an inherent `reference_state(&self, yd) -> ([F; N], U)`
/// (`U = F` for one input, `[F; M]` for several).
fn stateless_methods(
    f: &TokenStream,
    n: usize,
    nyd: usize,
    inputs: usize,
    ctrl: &TokenStream,
) -> TokenStream {
    let lit = Literal::usize_unsuffixed;
    let (nn, nr, mm) = (lit(n), lit(nyd), lit(inputs));
    let (x, yd, q, xs, u) = (local("x"), local("yd"), local("q"), local("xs"), local("u"));
    let u_arr = if inputs == 1 {
        quote!([#u])
    } else {
        quote!(#u)
    };
    quote! {
        fn internal_state(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> [#f; 0] {
            let _ = (#x, #yd);
            []
        }
        fn set_internal_state(&mut self, #q: &[#f; 0]) {
            let _ = #q;
        }
        fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], [#f; #mm]) {
            let (#xs, #u) = #ctrl::reference_state(self, #yd);
            (#xs, #u_arr)
        }
    }
}

/// `impl P { pub fn jacobians(&self, x, u) }`: `A = ∂f/∂x`, `B = ∂f/∂u` of the model as
/// written, for both macros.
pub fn plant_jacobians(m: &mut Model) -> TokenStream {
    let xs: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
    let us: Vec<Sym> = m.inputs.iter().map(|s| s.sym).collect();
    let der = m.der.clone();
    let a = Jacobian::of(&mut m.graph, &der, &xs);
    let b = Jacobian::of(&mut m.graph, &der, &us);
    let m = &*m;
    let mut bind = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut bind);
    super::plant::bind_params(m, &mut bind, &quote!(self));
    let mut roots = a.ids.clone();
    roots.extend(&b.ids);
    let prog = body(&m.graph, &roots, &bind, m.float);
    let fl = float_ty(m.float);
    let (f, nan) = (fl.tokens(), fl.literal(f64::NAN));
    let parts = split(&prog.outputs, &[a.ids.len(), b.ids.len()]);
    let (at, bt) = (a.tokens(parts[0], &nan), b.tokens(parts[1], &nan));
    let stmts = &prog.stmts;
    let plant = &m.item.ident;
    let nn = Literal::usize_unsuffixed(m.states.len());
    let mm = Literal::usize_unsuffixed(m.inputs.len());
    let ut = super::plant::input_type(m);
    let (x, u) = (local("x"), local("u"));
    let allow = allow_lints();
    quote! {
        impl #plant {
            /// The model's Jacobians at `(x, u)`: `A = ∂f/∂x` and `B = ∂f/∂u` (rows: state
            /// derivatives), derived on the expression DAG when the macro ran. An entry through
            /// a discontinuous function (`signum`) reads NaN.
            #allow
            #[inline]
            #[must_use]
            pub fn jacobians(&self, #x: &[#f; #nn], #u: #ut) -> ([[#f; #nn]; #nn], [[#f; #mm]; #nn]) {
                #stmts
                (#at, #bt)
            }
        }
    }
}

/// The linearisation of a backstepping law without internal state (`Q = 0`): analytic
/// single-input backstepping and block (multi-input) backstepping. `∂u/∂x` on the DAG, one
/// reverse-mode row per input.
pub struct Analytic {
    du_dx: Jacobian,
}

/// How a stateless backstepping controller reads its reference and applies its law, for
/// [`Analytic::emit`].
pub struct Stateless<'a> {
    /// Entries of `yd`.
    pub nyd: usize,
    /// The entry of `yd` holding each output's value (`x_j = yd[outputs[j]]` on the
    /// reference, j < M): `[0]` for one input, `j·(B + 1)` for block backstepping.
    pub outputs: &'a [usize],
    /// Whether `step` passes the law through `self.input_limit` (one input only).
    pub input_limit: bool,
}

impl Analytic {
    /// Derives `∂u/∂x` of the inputs `u` (one row each).
    pub fn derive(g: &mut Graph, x: &[Sym], u: &[Id]) -> Analytic {
        Analytic {
            du_dx: Jacobian::of(g, u, x),
        }
    }

    /// `control_jacobian`, `reference_state` and `impl Linearization` for `ctrl`; `bind` are
    /// the bindings of the controller's other functions and `prelude` the statements that
    /// bind their arrays (`gains`, `weights`, …). The controller has an inherent
    /// `control(&self, x, yd)` returning `F` (one input) or `[F; M]`, and `errors(&self, x,
    /// yd) -> [F; N]` with `z_{i+1} = x_{i+1} − α_i(x₁..x_i)` in state order.
    pub fn emit(
        &self,
        m: &Model,
        bind: &Bindings,
        ctrl: &syn::Ident,
        prelude: &TokenStream,
        layout: &Stateless,
    ) -> TokenStream {
        let n = m.states.len();
        let mi = m.inputs.len();
        let scalar = mi == 1;
        let fl = float_ty(m.float);
        let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
        let prog = body(&m.graph, &self.du_dx.ids, bind, m.float);
        let rows = self.du_dx.rows(&prog.outputs, &nan);
        let stmts = &prog.stmts;
        let lit = Literal::usize_unsuffixed;
        let (nn, nr, mm, first) = (lit(n), lit(layout.nyd), lit(mi), lit(mi));
        let (x, yd, dt) = (local("x"), local("yd"), local("dt"));
        let (xs, i, z, u, out) = (
            local("xs"),
            local("i"),
            local("z"),
            local("u"),
            local("out"),
        );
        let (u_ty, jac_ty, jac, u_arr, jac_arr) = if scalar {
            let row = &rows[0];
            (
                quote!(#f),
                quote!([#f; #nn]),
                quote!(#row),
                quote!([#u]),
                quote!([self.control_jacobian(#x, #yd)]),
            )
        } else {
            (
                quote!([#f; #mm]),
                quote!([[#f; #nn]; #mm]),
                quote!([#(#rows),*]),
                quote!(#u),
                quote!(self.control_jacobian(#x, #yd)),
            )
        };
        let on_reference = layout.outputs.iter().enumerate().map(|(j, &k)| {
            let (j, k) = (lit(j), lit(k));
            quote!(#xs[#j] = #yd[#k];)
        });
        let apply = if layout.input_limit {
            quote! {
                let _ = #dt;
                // The input applied: u⁰ through the magnitude limit (slope 0 where it clamps).
                let u0 = self.control(#x, #yd);
                let s = self.input_limit.slope(u0);
                let #u = self.input_limit.magnitude_limited(u0);
                let (a, b) = self.plant.jacobians(#x, #u);
                let mut #out = ::smc_runtime::Linearized::zero();
                #out.u = #u_arr;
                #out.a = a;
                #out.b = b;
                #out.du_dx = [self.control_jacobian(#x, #yd).map(|v| s * v)];
                #out
            }
        } else {
            quote! {
                let _ = #dt;
                let #u = self.control(#x, #yd);
                let (a, b) = self.plant.jacobians(#x, #u);
                let mut #out = ::smc_runtime::Linearized::zero();
                #out.u = #u_arr;
                #out.a = a;
                #out.b = b;
                #out.du_dx = #jac_arr;
                #out
            }
        };
        let jac_doc = if scalar {
            [
                " `∂u/∂x` of [`Self::control`] at `(x, yd)`, derived on the expression DAG",
                " when the macro ran (exact; an entry through `signum` reads NaN).",
            ]
        } else {
            [
                " `∂u/∂x` of [`Self::control`] at `(x, yd)` (`[r][j] = ∂u_r/∂x_j`), derived on the",
                " expression DAG when the macro ran (exact; an entry through `signum` reads NaN).",
            ]
        };
        let allow = allow_lints();
        let stateless = stateless_methods(&f, n, layout.nyd, mi, &quote!(#ctrl));
        quote! {
            #allow
            impl #ctrl {
                #(#[doc = #jac_doc])*
                #[must_use]
                #[inline]
                pub fn control_jacobian(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> #jac_ty {
                    #prelude
                    #stmts
                    #jac
                }

                /// The state on the reference and the input that holds it: each output's state
                /// at its reference value (`x₁ = yd₀`), each later state at its virtual control
                /// `x_{i+1} = α_i(x₁..x_i, yd)` (every `z_i = 0`), and `u* = α_n`. With `yd` held
                /// constant (its derivatives 0) it is an equilibrium of the closed loop.
                /// Computed from [`Self::errors`]: `z_{i+1} = x_{i+1} − α_i(x₁..x_i)`, so
                /// `α_i = −z_{i+1}` at `x_{i+1} = 0`.
                #[must_use]
                pub fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], #u_ty) {
                    let mut #xs = [#zero; #nn];
                    #(#on_reference)*
                    for #i in #first..#nn {
                        let #z = self.errors(&#xs, #yd);
                        #xs[#i] = -#z[#i];
                    }
                    let #u = self.control(&#xs, #yd);
                    (#xs, #u)
                }
            }

            #allow
            impl ::smc_runtime::Linearization<#nn, #nr, #mm, 0> for #ctrl {
                type Float = #f;
                fn linearize(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #dt: #f) -> ::smc_runtime::Linearized<#f, #nn, #mm, 0> {
                    #apply
                }
                #stateless
            }
        }
    }
}

/// The linearisation of dynamic surface control and command-filtered backstepping.
///
/// Internal states `q` (`Q` of them), in this order: DSC, the filter outputs
/// `x_{2,c}..x_{n,c}` (`Q = n − 1`); command filter, `x_{2,c}..x_{n,c}`, their rates
/// `ẋ_{2,c}..ẋ_{n,c}` and the compensation states `ξ_1..ξ_n` (`Q = 3(n − 1) + 1`). The update
/// `ψ` is what `step` does: each filter advanced over `dt` with `α_i` held (its exact
/// discretisation, through the runtime filter's `decay` or `transition` and, for a magnitude
/// limit, `command_slope`), and ξ by implicit Euler from ξ_n (driven by the input limit's
/// deficit, through `InputLimit::slope`) down to ξ_1.
pub struct FilteredLin {
    method: Method,
    u: Id,
    alpha: Vec<Id>,
    g: Vec<Id>,
    du_dx: Jacobian,
    du_dq: Jacobian,
    da_dx: Jacobian,
    da_dq: Jacobian,
    dg_dx: Jacobian,
    rest_z: Vec<Id>,
    rest_u: Id,
}

impl FilteredLin {
    /// The internal-state symbols in the order above.
    fn q_syms(f: &Filtered) -> Vec<Sym> {
        let mut q = f.syms.xc.clone();
        if f.method == Method::CommandFilter {
            q.extend(&f.syms.rate);
            q.extend(&f.syms.xi);
        }
        q
    }

    /// Derives every partial derivative the update needs.
    pub fn derive(g: &mut Graph, x: &[Sym], f: &Filtered) -> FilteredLin {
        let law = &f.running;
        let q = Self::q_syms(f);
        let gs: Vec<Id> = law.g.clone();
        let dg_dx = if f.method == Method::CommandFilter {
            Jacobian::of(g, &gs, x)
        } else {
            Jacobian::of(g, &[], x)
        };
        FilteredLin {
            method: f.method,
            u: law.u,
            alpha: law.alpha.clone(),
            g: gs,
            du_dx: Jacobian::of(g, &[law.u], x),
            du_dq: Jacobian::of(g, &[law.u], &q),
            da_dx: Jacobian::of(g, &law.alpha, x),
            da_dq: Jacobian::of(g, &law.alpha, &q),
            dg_dx,
            rest_z: f.start.z.clone(),
            rest_u: f.start.u,
        }
    }

    /// `reference_state`, `impl Linearization` for `ctrl`. `prelude` binds `gains`,
    /// `filters` (as the law sees them), `xc`, `rate` and (command filter) `xi`, as the
    /// controller's other functions do; `bind` are their symbol bindings.
    pub fn emit(
        &self,
        m: &Model,
        bind: &Bindings,
        ctrl: &syn::Ident,
        prelude: &TokenStream,
    ) -> TokenStream {
        let n = m.states.len();
        let n1 = n - 1;
        let cf = self.method == Method::CommandFilter;
        let qn = if cf { 3 * n1 + 1 } else { n1 };
        let fl = float_ty(m.float);
        let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
        let lit = Literal::usize_unsuffixed;
        let (nn, nr, nq, nl1) = (lit(n), lit(n + 1), lit(qn), lit(n1));
        let (n1x2,) = (lit(2 * n1),);
        let ng = lit(if cf { n } else { n1 });
        let n1x3 = lit(3 * n1);

        let mut roots = vec![self.u];
        roots.extend(&self.alpha);
        if cf {
            roots.extend(&self.g);
        }
        let jacs = [
            &self.du_dx,
            &self.du_dq,
            &self.da_dx,
            &self.da_dq,
            &self.dg_dx,
        ];
        for j in jacs {
            roots.extend(&j.ids);
        }
        let prog = body(&m.graph, &roots, bind, m.float);
        let mut lens = vec![1, self.alpha.len(), if cf { self.g.len() } else { 0 }];
        lens.extend(jacs.iter().map(|j| j.ids.len()));
        let parts = split(&prog.outputs, &lens);
        let u_out = &parts[0][0];
        let alpha_out = parts[1];
        let g_out = parts[2];
        let du_dx = &self.du_dx.rows(parts[3], &nan)[0];
        let du_dq = &self.du_dq.rows(parts[4], &nan)[0];
        let da_dx = self.da_dx.tokens(parts[5], &nan);
        let da_dq = self.da_dq.tokens(parts[6], &nan);
        let dg_dx = self.dg_dx.tokens(parts[7], &nan);
        let stmts = &prog.stmts;

        let rest = body(
            &m.graph,
            &[self.rest_z.as_slice(), &[self.rest_u]].concat(),
            bind,
            m.float,
        );
        let (rest_stmts, rest_z, rest_u) = (&rest.stmts, &rest.outputs[..n], &rest.outputs[n]);

        let (x, yd, dt, q) = (local("x"), local("yd"), local("dt"), local("q"));
        let (gains, filters, xc, rate, xi) = (
            local("gains"),
            local("filters"),
            local("xc"),
            local("rate"),
            local("xi"),
        );
        let (xs, i, j, l, z, u, out) = (
            local("xs"),
            local("i"),
            local("j"),
            local("l"),
            local("z"),
            local("u"),
            local("out"),
        );
        let (alpha, gi, dadx, dadq, dgdx) = (
            local("alpha"),
            local("gi"),
            local("da_dx"),
            local("da_dq"),
            local("dg_dx"),
        );

        let (dudx, dudq, u0, su) = (local("du_dx"), local("du_dq"), local("u0"), local("su"));
        let update = if cf {
            let (e, s, den, drive, next, row_x, row_q, nx, nq_) = (
                local("e"),
                local("s"),
                local("den"),
                local("drive"),
                local("xi_next"),
                local("row_x"),
                local("row_q"),
                local("next_x"),
                local("next_q"),
            );
            quote! {
                // Filters: [x_c − c; ẋ_c]⁺ = E [x_c − c; ẋ_c], c = S_M(α_i).
                for #i in 0..#nl1 {
                    let #e = #filters[#i].transition(#dt);
                    let #s = #filters[#i].command_slope(#alpha[#i]);
                    let (w0, w1) = (#s * (1.0 - #e[0][0]), -#s * #e[1][0]);
                    for #j in 0..#nn {
                        #out.dq_dx[#i][#j] = w0 * #dadx[#i][#j];
                        #out.dq_dx[#nl1 + #i][#j] = w1 * #dadx[#i][#j];
                    }
                    for #l in 0..#nq {
                        #out.dq_dq[#i][#l] = w0 * #dadq[#i][#l];
                        #out.dq_dq[#nl1 + #i][#l] = w1 * #dadq[#i][#l];
                    }
                    #out.dq_dq[#i][#i] += #e[0][0];
                    #out.dq_dq[#i][#nl1 + #i] += #e[0][1];
                    #out.dq_dq[#nl1 + #i][#i] += #e[1][0];
                    #out.dq_dq[#nl1 + #i][#nl1 + #i] += #e[1][1];
                }
                // ξ_n⁺ = (ξ_n + dt g_n (u − u⁰)) / (1 + dt k_n), u = S(u⁰) the applied input;
                // then ξ_i⁺ = (ξ_i + dt g_i (ξ_{i+1}⁺ + x_{i+1,c} − α_i)) / (1 + dt k_i), downwards.
                let #den = 1.0 + #dt * #gains[#nl1];
                let #drive = #u - #u0;
                let mut #nx = [#zero; #nn];
                let mut #nq_ = [#zero; #nq];
                for #j in 0..#nn {
                    #nx[#j] = #dt * (#dgdx[#nl1][#j] * #drive + #gi[#nl1] * (#su - 1.0) * #dudx[#j]) / #den;
                }
                for #l in 0..#nq {
                    #nq_[#l] = #dt * #gi[#nl1] * (#su - 1.0) * #dudq[#l] / #den;
                }
                #nq_[#n1x3] += 1.0 / #den;
                let mut #next: #f = (#xi[#nl1] + #dt * #gi[#nl1] * #drive) / #den;
                #out.dq_dx[#n1x3] = #nx;
                #out.dq_dq[#n1x3] = #nq_;
                for #i in (0..#nl1).rev() {
                    let #den = 1.0 + #dt * #gains[#i];
                    let #drive = #next + #xc[#i] - #alpha[#i];
                    let mut #row_x = [#zero; #nn];
                    let mut #row_q = [#zero; #nq];
                    for #j in 0..#nn {
                        #row_x[#j] = #dt * (#dgdx[#i][#j] * #drive + #gi[#i] * (#nx[#j] - #dadx[#i][#j])) / #den;
                    }
                    for #l in 0..#nq {
                        #row_q[#l] = #dt * #gi[#i] * (#nq_[#l] - #dadq[#i][#l]) / #den;
                    }
                    #row_q[#i] += #dt * #gi[#i] / #den;
                    #row_q[#n1x2 + #i] += 1.0 / #den;
                    #next = (#xi[#i] + #dt * #gi[#i] * #drive) / #den;
                    #out.dq_dx[#n1x2 + #i] = #row_x;
                    #out.dq_dq[#n1x2 + #i] = #row_q;
                    #nx = #row_x;
                    #nq_ = #row_q;
                }
            }
        } else {
            let dec = local("dec");
            quote! {
                // x_{i+1,c}⁺ = α_i + e^{−dt/τ}(x_{i+1,c} − α_i).
                for #i in 0..#nl1 {
                    let #dec = #filters[#i].decay(#dt);
                    for #j in 0..#nn {
                        #out.dq_dx[#i][#j] = (1.0 - #dec) * #dadx[#i][#j];
                    }
                    for #l in 0..#nq {
                        #out.dq_dq[#i][#l] = (1.0 - #dec) * #dadq[#i][#l];
                    }
                    #out.dq_dq[#i][#i] += #dec;
                }
            }
        };
        let (g_arr, dg_arr) = if cf {
            (quote!([#(#g_out),*]), dg_dx)
        } else {
            (quote!([#zero; #ng]), quote!([[#zero; #nn]; #ng]))
        };
        let rates = if cf {
            let (w, zeta, s, xin, dr) = (
                local("w"),
                local("zeta"),
                local("s"),
                local("xi_up"),
                local("drive"),
            );
            quote! {
                // ẋ_c = ẋ_c,  ẍ_c = ωₙ² (S_M(α_i) − x_c) − 2ζωₙ ẋ_c  (linear regime).
                for #i in 0..#nl1 {
                    let (#w, #zeta) = #filters[#i].parameters();
                    let #s = #filters[#i].command_slope(#alpha[#i]);
                    #out.1[#i][#nl1 + #i] = 1.0;
                    for #j in 0..#nn {
                        #out.0[#nl1 + #i][#j] = #w * #w * #s * #dadx[#i][#j];
                    }
                    for #l in 0..#nq {
                        #out.1[#nl1 + #i][#l] = #w * #w * #s * #dadq[#i][#l];
                    }
                    #out.1[#nl1 + #i][#i] -= #w * #w;
                    #out.1[#nl1 + #i][#nl1 + #i] -= 2.0 * #zeta * #w;
                    // ξ̇_i = −k_i ξ_i + g_i (ξ_{i+1} + x_{i+1,c} − α_i)
                    let #xin = #xi[#i + 1];
                    let #dr = #xin + #xc[#i] - #alpha[#i];
                    for #j in 0..#nn {
                        #out.0[#n1x2 + #i][#j] = #dgdx[#i][#j] * #dr - #gi[#i] * #dadx[#i][#j];
                    }
                    for #l in 0..#nq {
                        #out.1[#n1x2 + #i][#l] = -#gi[#i] * #dadq[#i][#l];
                    }
                    #out.1[#n1x2 + #i][#n1x2 + #i] -= #gains[#i];
                    #out.1[#n1x2 + #i][#i] += #gi[#i];
                    #out.1[#n1x2 + #i][#n1x2 + #i + 1] += #gi[#i];
                }
                // ξ̇_n = −k_n ξ_n + g_n (u − u⁰)
                let #dr = #u - #u0;
                for #j in 0..#nn {
                    #out.0[#n1x3][#j] = #dgdx[#nl1][#j] * #dr + #gi[#nl1] * (#su - 1.0) * #dudx[#j];
                }
                for #l in 0..#nq {
                    #out.1[#n1x3][#l] = #gi[#nl1] * (#su - 1.0) * #dudq[#l];
                }
                #out.1[#n1x3][#n1x3] -= #gains[#nl1];
            }
        } else {
            quote! {
                // ẋ_{i+1,c} = (α_i − x_{i+1,c}) / τ  (zero rows for a pass-through filter, τ ≤ 0).
                for #i in 0..#nl1 {
                    for #j in 0..#nn {
                        #out.0[#i][#j] = #rate[#i] * #dadx[#i][#j];
                    }
                    for #l in 0..#nq {
                        #out.1[#i][#l] = #rate[#i] * #dadq[#i][#l];
                    }
                    #out.1[#i][#i] -= #rate[#i];
                }
            }
        };
        let (read_q, set_q) = if cf {
            (
                quote! {
                    let mut #q = [#zero; #nq];
                    for #i in 0..#nl1 {
                        #q[#i] = #xc[#i];
                        #q[#nl1 + #i] = #rate[#i];
                    }
                    for #i in 0..#nn {
                        #q[#n1x2 + #i] = #xi[#i];
                    }
                    #q
                },
                quote! {
                    for #i in 0..#nl1 {
                        self.filters[#i] = self.filters[#i].with_initial(#q[#i], #q[#nl1 + #i]);
                    }
                    for #i in 0..#nn {
                        self.xi[#i] = #q[#n1x2 + #i];
                    }
                },
            )
        } else {
            (
                quote!(#xc),
                quote! {
                    for #i in 0..#nl1 {
                        self.filters[#i] = self.filters[#i].with_initial(#q[#i]);
                    }
                },
            )
        };
        let allow = allow_lints();
        quote! {
            #allow
            impl #ctrl {
                /// The law with the filters at rest at the virtual controls (`ẋ_c = 0`, ξ = 0):
                /// `(z, u)`.
                #[inline]
                fn rest_law(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([#f; #nn], #f) {
                    let #gains = &self.gains;
                    #rest_stmts
                    ([#(#rest_z),*], #rest_u)
                }

                /// `u`, `α`, `g_1..g_{n−1}` and `∂u/∂x`, `∂u/∂q`, `∂α/∂x`, `∂α/∂q`, `∂g/∂x` at the
                /// filters' current states (DAG-derived).
                #[allow(clippy::type_complexity)]
                fn law_jacobians(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> (#f, [#f; #nl1], [#f; #ng], [#f; #nn], [#f; #nq], [[#f; #nn]; #nl1], [[#f; #nq]; #nl1], [[#f; #nn]; #ng]) {
                    #prelude
                    #stmts
                    let #gi: [#f; #ng] = #g_arr;
                    let #dgdx: [[#f; #nn]; #ng] = #dg_arr;
                    (#u_out, [#(#alpha_out),*], #gi, #du_dx, #du_dq, #da_dx, #da_dq, #dgdx)
                }

                /// The state the law holds with its filters at rest, and the input there:
                /// `x₁ = yd₀`, `x_{i+1} = α_i(x₁..x_i, yd)` with `x_{i,c} = α_{i−1}`, `ẋ_c = 0`,
                /// ξ = 0 (every `z_i = 0`), `u* = α_n`. With `yd` held constant (`yd₁ = 0`) it is
                /// an equilibrium of the closed loop, the same as the analytic law's.
                #[must_use]
                pub fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], #f) {
                    let mut #xs = [#zero; #nn];
                    #xs[0] = #yd[0];
                    for #i in 1..#nn {
                        let (#z, _) = self.rest_law(&#xs, #yd);
                        #xs[#i] = -#z[#i];
                    }
                    let (_, #u) = self.rest_law(&#xs, #yd);
                    (#xs, #u)
                }
            }

            #allow
            impl ::smc_runtime::Linearization<#nn, #nr, 1, #nq> for #ctrl {
                type Float = #f;
                fn linearize(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #dt: #f) -> ::smc_runtime::Linearized<#f, #nn, 1, #nq> {
                    #prelude
                    let (#u0, #alpha, #gi, #dudx, #dudq, #dadx, #dadq, #dgdx) = self.law_jacobians(#x, #yd);
                    // The input applied: u⁰ through the magnitude limit (slope 0 where it clamps).
                    let #su = self.input_limit.slope(#u0);
                    let #u = self.input_limit.magnitude_limited(#u0);
                    let (a, b) = self.plant.jacobians(#x, #u);
                    let mut #out = ::smc_runtime::Linearized::zero();
                    #out.u = [#u];
                    #out.a = a;
                    #out.b = b;
                    #out.du_dx = [#dudx.map(|v| #su * v)];
                    #out.du_dq = [#dudq.map(|v| #su * v)];
                    #update
                    #out
                }
                fn internal_rates(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([[#f; #nn]; #nq], [[#f; #nq]; #nq]) {
                    #prelude
                    let (#u0, #alpha, #gi, #dudx, #dudq, #dadx, #dadq, #dgdx) = self.law_jacobians(#x, #yd);
                    let #su = self.input_limit.slope(#u0);
                    let #u = self.input_limit.magnitude_limited(#u0);
                    let mut #out = ([[#zero; #nn]; #nq], [[#zero; #nq]; #nq]);
                    #rates
                    #out
                }
                fn internal_state(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> [#f; #nq] {
                    #prelude
                    #read_q
                }
                fn set_internal_state(&mut self, #q: &[#f; #nq]) {
                    if !#q.iter().all(|v| v.is_finite()) {
                        return;
                    }
                    #set_q
                    self.started = true;
                }
                fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], [#f; 1]) {
                    let (#xs, #u) = #ctrl::reference_state(self, #yd);
                    (#xs, [#u])
                }
            }
        }
    }
}

/// `output_errors` and `reference_state` of a sliding-mode controller (items of its inherent
/// impl): the output errors `e = L_f^i h_j(x) − yd[yd_index]` (`lf` their `L_f^i h_j`,
/// `dlf` their Jacobian in x) and a state where they all vanish, by Gauss–Newton with the
/// minimum-norm step from `x = 0` (a fixed 32 iterations), with the equivalent control
/// there (`equivalent_control` returns `u_ty`).
fn output_reference(
    m: &Model,
    bind: &Bindings,
    lf: &[Id],
    dlf: &Jacobian,
    yd_index: &[usize],
    nyd: usize,
    u_ty: &TokenStream,
) -> TokenStream {
    let (n, r) = (m.states.len(), lf.len());
    let fl = float_ty(m.float);
    let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
    let lit = Literal::usize_unsuffixed;
    let (nn, nr, rr) = (lit(n), lit(nyd), lit(r));
    let mut roots = lf.to_vec();
    roots.extend(&dlf.ids);
    let prog = body(&m.graph, &roots, bind, m.float);
    let parts = split(&prog.outputs, &[r, r * n]);
    let lf_o = parts[0];
    let jac_o = dlf.tokens(parts[1], &nan);
    let stmts = &prog.stmts;
    let ri: Vec<Literal> = yd_index.iter().map(|&i| lit(i)).collect();
    let (x, yd, i, j, k) = (local("x"), local("yd"), local("i"), local("j"), local("k"));
    let (xs, u, e, jac, a, rhs) = (
        local("xs"),
        local("u"),
        local("e"),
        local("jac"),
        local("a"),
        local("rhs"),
    );
    quote! {
        /// The output errors `e⁽ⁱ⁾ = L_f^i h − yd_i` (i below each output's relative degree)
        /// and their Jacobian.
        #[allow(clippy::type_complexity)]
        fn output_errors(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([#f; #rr], [[#f; #nn]; #rr]) {
            #stmts
            ([#( #lf_o - #yd[#ri] ),*], #jac_o)
        }

        /// A state with every output error `e⁽ⁱ⁾ = L_f^i h − yd_i` zero (i below each output's
        /// relative degree) and the equivalent control there: Gauss–Newton with the
        /// minimum-norm step from x = 0, 32 iterations (exact in one for a chain
        /// `y⁽ⁱ⁾ = x_{i+1}`). With the relative degrees summing to n and `yd` constant it is an
        /// equilibrium of the closed loop; with internal dynamics it is one point of the
        /// manifold, not necessarily at rest.
        #[must_use]
        pub fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], #u_ty) {
            let mut #xs = [#zero; #nn];
            for _ in 0..32 {
                let (#e, #jac) = self.output_errors(&#xs, #yd);
                let mut #a = [[#zero; #rr]; #rr];
                let mut #rhs = [#zero; #rr];
                for #i in 0..#rr {
                    #rhs[#i] = -#e[#i];
                    for #k in 0..#rr {
                        for #j in 0..#nn {
                            #a[#i][#k] += #jac[#i][#j] * #jac[#k][#j];
                        }
                    }
                }
                match ::smc_runtime::__private::solve_arrays(&#a, &#rhs, #zero) {
                    ::core::result::Result::Ok(y) => {
                        for #j in 0..#nn {
                            for #i in 0..#rr {
                                #xs[#j] += #jac[#i][#j] * y[#i];
                            }
                        }
                    }
                    ::core::result::Result::Err(_) => break,
                }
            }
            let #u = self.equivalent_control(&#xs, #yd);
            (#xs, #u)
        }
    }
}

/// The linearisation of single-input sliding mode on a linear or integral surface:
/// `u = u_eq + sign(b)·v(σ)` (input units) or `u = u_eq + v(σ)/b` (normalized), differentiated
/// with the reaching law's own slope `dv/dσ` (`ReachingLaw::linearization`: the boundary layer
/// inside its layer, `Tanh`; none for a relay at `σ = 0` or super-twisting, which then read
/// NaN). The state on the reference solves `L_f^i h(x) = yd_i` (i < r) by Gauss–Newton with
/// the minimum-norm step from `x = 0` (a fixed 32 iterations): the unique solution when the
/// relative degree is n, one point of the zero-error manifold otherwise.
///
/// On a linear surface σ = s and there is no internal state (`Q = 0`). On the integral surface
/// (Utkin & Shi 1996) `u_eq` is the nominal control `u₀ = −(ṡ₀|u=0 + λ s₀)/b` and
/// `σ = s₀(x) − s₀(x(0)) + λ∫s₀ dt`; its internal state (`Q = 1`) is the offset
/// `q = λ·∫s₀ dt − s₀(x(0))`, so `σ = s₀(x) + q` (before the first step `q = −s₀(x)`, where the
/// first step starts it: σ = 0). `step` advances the integral by forward Euler with the
/// sample's `s₀`, so `q⁺ = q + λ dt s₀(x)`: `∂q⁺/∂x = λ dt ∂s₀/∂x`, `∂q⁺/∂q = 1`, and its
/// continuous-time rates are `∂(λ s₀)/∂x` and 0; `∂u/∂q` is the reaching term's slope
/// (`sign(b)·dv/dσ` or `(dv/dσ)/b`).
pub struct SlidingLin {
    s: Id,
    u_eq: Id,
    b: Id,
    ds: Jacobian,
    du_eq: Jacobian,
    db: Jacobian,
    lf: Vec<Id>,
    dlf: Jacobian,
    integral: bool,
}

impl SlidingLin {
    /// `None` unless the law has one output and a linear or integral surface.
    pub fn derive(
        g: &mut Graph,
        x: &[Sym],
        law: &crate::design::sliding_mode::SmcLaw,
    ) -> Option<SlidingLin> {
        use crate::design::sliding_mode::Surface;
        if law.outputs.len() != 1 || !matches!(law.surface, Surface::Linear | Surface::Integral) {
            return None;
        }
        let out = &law.outputs[0];
        let (s, u_eq, b) = (law.s[0], law.u_eq?, out.b[0]);
        let lf: Vec<Id> = out.lf[..out.r].to_vec();
        Some(SlidingLin {
            s,
            u_eq,
            b,
            ds: Jacobian::of(g, &[s], x),
            du_eq: Jacobian::of(g, &[u_eq], x),
            db: Jacobian::of(g, &[b], x),
            dlf: Jacobian::of(g, &lf, x),
            lf,
            integral: law.surface == Surface::Integral,
        })
    }

    /// `reference_state` and `impl Linearization` for `ctrl<R>`; `bind_c` binds the surface
    /// coefficients as the controller's other functions do (and λ as `self.lambda`, for the
    /// integral surface).
    pub fn emit(
        &self,
        m: &Model,
        bind: &Bindings,
        ctrl: &syn::Ident,
        bind_c: &TokenStream,
        normalized: bool,
        nyd: usize,
    ) -> TokenStream {
        let n = m.states.len();
        let r = self.lf.len();
        let fl = float_ty(m.float);
        let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
        let lit = Literal::usize_unsuffixed;
        let (nn, nr, qq) = (lit(n), lit(nyd), lit(usize::from(self.integral)));
        let mut roots = vec![self.s, self.u_eq, self.b];
        for j in [&self.ds, &self.du_eq, &self.db] {
            roots.extend(&j.ids);
        }
        let prog = body(&m.graph, &roots, bind, m.float);
        let parts = split(&prog.outputs, &[3, n, n, n]);
        let (s_o, ueq_o, b_o) = (&parts[0][0], &parts[0][1], &parts[0][2]);
        let ds = &self.ds.rows(parts[1], &nan)[0];
        let du = &self.du_eq.rows(parts[2], &nan)[0];
        let db = &self.db.rows(parts[3], &nan)[0];
        let stmts = &prog.stmts;
        let yd_index: Vec<usize> = (0..r).collect();
        let reference = output_reference(m, bind, &self.lf, &self.dlf, &yd_index, nyd, &f);
        let (x, yd, dt, j, u, q) = (
            local("x"),
            local("yd"),
            local("dt"),
            local("j"),
            local("u"),
            local("q"),
        );
        let (sv, ueq, bv, dsv, duv, dbv, lin) = (
            local("s"),
            local("u_eq"),
            local("b"),
            local("ds"),
            local("du"),
            local("db"),
            local("lin"),
        );
        let (sigma, slope) = (local("sigma"), local("slope"));
        // ∂u/∂σ (the reaching term's slope in u), with v = v(σ), dv = dv/dσ.
        let combine = if normalized {
            quote! {
                let #u = #ueq + v / #bv;
                let #slope = dv / #bv;
                let mut du_dx = [#zero; #nn];
                for #j in 0..#nn {
                    du_dx[#j] = #duv[#j] + dv * #dsv[#j] / #bv - v * #dbv[#j] / (#bv * #bv);
                }
            }
        } else {
            quote! {
                let o = ::smc_runtime::__private::orientation(#bv);
                let #u = #ueq + o * v;
                let #slope = o * dv;
                let mut du_dx = [#zero; #nn];
                for #j in 0..#nn {
                    du_dx[#j] = #duv[#j] + o * dv * #dsv[#j];
                }
                let _ = #dbv;
            }
        };
        let allow = allow_lints();
        let (sigma_of, integral_items, update, internal) = if self.integral {
            (
                quote!(let #sigma = #sv + self.integral_offset(#sv);),
                quote! {
                    /// The integral surface's internal state `q = λ·∫s₀ dt − s₀(x(0))`
                    /// (`σ = s₀ + q`) given `s₀` at the state the next step sees: before the
                    /// first step `−s₀`, where that step starts it (σ = 0).
                    #[inline]
                    fn integral_offset(&self, s0: #f) -> #f {
                        if self.started {
                            self.lambda * self.integral[0] - self.s0_start[0]
                        } else {
                            -s0
                        }
                    }
                },
                quote! {
                    #lin.du_dq = [[#slope]];
                    // q⁺ = q + λ dt s₀(x): the integral's forward-Euler step in `step`.
                    for #j in 0..#nn {
                        #lin.dq_dx[0][#j] = self.lambda * #dt * #dsv[#j];
                    }
                    #lin.dq_dq = [[1.0]];
                },
                quote! {
                    fn internal_rates(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([[#f; #nn]; 1], [[#f; 1]; 1]) {
                        let (_, _, _, #dsv, _, _) = self.surface_jacobians(#x, #yd);
                        ([#dsv.map(|v| self.lambda * v)], [[#zero]])
                    }
                    fn internal_state(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> [#f; 1] {
                        let (#sv, _, _, _, _, _) = self.surface_jacobians(#x, #yd);
                        [self.integral_offset(#sv)]
                    }
                    /// Sets `q = λ·∫s₀ dt − s₀(x(0))` (as `s₀(x(0)) = −q` with the integral 0;
                    /// σ and every later step are the same) and marks the integral started.
                    fn set_internal_state(&mut self, #q: &[#f; 1]) {
                        if !#q[0].is_finite() {
                            return;
                        }
                        self.s0_start = [-#q[0]];
                        self.integral = [#zero];
                        self.started = true;
                    }
                    fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], [#f; 1]) {
                        let (xs, u) = #ctrl::<R>::reference_state(self, #yd);
                        (xs, [u])
                    }
                },
            )
        } else {
            (
                quote!(let #sigma = #sv;),
                quote!(),
                quote!(let _ = (#dt, #slope);),
                stateless_methods(&f, n, nyd, 1, &quote!(#ctrl::<R>)),
            )
        };
        let surface_doc = if self.integral {
            " `s₀`, the nominal control `u₀`, `b` and their gradients in x (DAG-derived)."
        } else {
            " `s`, `u_eq`, `b` and their gradients in x (DAG-derived)."
        };
        quote! {
            #allow
            impl<R: ::smc_runtime::ReachingLaw<#f>> #ctrl<R> {
                #[doc = #surface_doc]
                #[allow(clippy::type_complexity)]
                fn surface_jacobians(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> (#f, #f, #f, [#f; #nn], [#f; #nn], [#f; #nn]) {
                    #bind_c
                    #stmts
                    (#s_o, #ueq_o, #b_o, #ds, #du, #db)
                }

                #integral_items

                #reference
            }

            #allow
            impl<R: ::smc_runtime::ReachingLaw<#f>> ::smc_runtime::Linearization<#nn, #nr, 1, #qq> for #ctrl<R> {
                type Float = #f;
                fn linearize(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #dt: #f) -> ::smc_runtime::Linearized<#f, #nn, 1, #qq> {
                    let (#sv, #ueq, #bv, #dsv, #duv, #dbv) = self.surface_jacobians(#x, #yd);
                    #sigma_of
                    // v(σ) and dv/dσ from the reaching law; NaN where it has no linearisation.
                    let (v, dv) = match ::smc_runtime::ReachingLaw::linearization(&self.reaching, #sigma) {
                        ::core::option::Option::Some(p) => p,
                        ::core::option::Option::None => (#nan, #nan),
                    };
                    #combine
                    let (a, b) = self.plant.jacobians(#x, #u);
                    let mut #lin = ::smc_runtime::Linearized::zero();
                    #lin.u = [#u];
                    #lin.a = a;
                    #lin.b = b;
                    #lin.du_dx = [du_dx];
                    #update
                    #lin
                }
                #internal
            }
        }
    }
}

/// The linearisation of multi-input sliding mode on linear or integral surfaces. On linear
/// surfaces (no internal state) the law `step` applies is `B(x) u = −a(x) + v(s)` (`ṡ = a + B u`,
/// the reaching term normalized, `v_j` from `reaching[j]`), so, differentiating it,
/// `B ∂u/∂x_l = −∂a/∂x_l + diag(dv_j/ds_j) ∂s/∂x_l − (∂B/∂x_l) u`: `∂a`, `∂s`, `∂B` on the DAG,
/// the M × M solves at run time with `step`'s own solve (NaN where it refuses B, and where a
/// reaching law has no linearisation). The state on the reference is the single-input
/// one's, every output's errors zero.
///
/// On integral surfaces the law is `B u = −a − λ s₀ + v(σ)` with `σ_j = s₀_j(x) + q_j`, the
/// internal states (`Q = M`, one per output) the offsets `q_j = λ·∫s₀_j dt − s₀_j(x(0))`
/// (`−s₀_j(x)` before the first step, which starts σ at 0), advanced as `step` advances the
/// integrals, `q_j⁺ = q_j + λ dt s₀_j(x)`. Then
/// `B ∂u/∂x_l = −∂a/∂x_l − λ ∂s₀/∂x_l + diag(dv_j/dσ_j) ∂s₀/∂x_l − (∂B/∂x_l) u`,
/// `B ∂u/∂q = diag(dv_j/dσ_j)`, `∂q⁺/∂x = λ dt ∂s₀/∂x`, `∂q⁺/∂q = I`.
pub struct SlidingMimoLin {
    s: Vec<Id>,
    a: Vec<Id>,
    bmat: Vec<Id>,
    ds: Jacobian,
    da: Jacobian,
    db: Jacobian,
    lf: Vec<Id>,
    dlf: Jacobian,
    yd_index: Vec<usize>,
    integral: bool,
}

impl SlidingMimoLin {
    /// `None` unless the law has several outputs and linear or integral surfaces.
    pub fn derive(
        g: &mut Graph,
        x: &[Sym],
        law: &crate::design::sliding_mode::SmcLaw,
    ) -> Option<SlidingMimoLin> {
        use crate::design::sliding_mode::Surface;
        if law.outputs.len() < 2 || !matches!(law.surface, Surface::Linear | Surface::Integral) {
            return None;
        }
        let bmat: Vec<Id> = law.bmat.iter().flatten().copied().collect();
        let (mut lf, mut yd_index, mut offset) = (Vec::new(), Vec::new(), 0);
        for (out, yd) in law.outputs.iter().zip(&law.yd) {
            lf.extend(&out.lf[..out.r]);
            yd_index.extend(offset..offset + out.r);
            offset += yd.len();
        }
        Some(SlidingMimoLin {
            ds: Jacobian::of(g, &law.s, x),
            da: Jacobian::of(g, &law.a, x),
            db: Jacobian::of(g, &bmat, x),
            dlf: Jacobian::of(g, &lf, x),
            s: law.s.clone(),
            a: law.a.clone(),
            bmat,
            lf,
            yd_index,
            integral: law.surface == Surface::Integral,
        })
    }

    /// `reference_state` and `impl Linearization` for `ctrl<R>` (`reaching: [R; M]`,
    /// `min_conditioning`); `bind_c` binds the surface coefficients as the controller's other
    /// functions do (and λ as `self.lambda`, for integral surfaces).
    pub fn emit(
        &self,
        m: &Model,
        bind: &Bindings,
        ctrl: &syn::Ident,
        bind_c: &TokenStream,
        nyd: usize,
    ) -> TokenStream {
        let (n, mi) = (m.states.len(), self.s.len());
        let fl = float_ty(m.float);
        let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
        let lit = Literal::usize_unsuffixed;
        let (nn, nr, mm, mm2) = (lit(n), lit(nyd), lit(mi), lit(mi * mi));
        let qq = lit(if self.integral { mi } else { 0 });
        let mut roots = self.s.clone();
        roots.extend(&self.a);
        roots.extend(&self.bmat);
        for j in [&self.ds, &self.da, &self.db] {
            roots.extend(&j.ids);
        }
        let prog = body(&m.graph, &roots, bind, m.float);
        let parts = split(
            &prog.outputs,
            &[mi, mi, mi * mi, mi * n, mi * n, mi * mi * n],
        );
        let (s_o, a_o) = (parts[0], parts[1]);
        let b_rows = parts[2].chunks(mi).map(|row| quote!([#(#row),*]));
        let ds = self.ds.tokens(parts[3], &nan);
        let da = self.da.tokens(parts[4], &nan);
        let db = self.db.tokens(parts[5], &nan);
        let stmts = &prog.stmts;
        let u_ty = quote!([#f; #mm]);
        let reference = output_reference(m, bind, &self.lf, &self.dlf, &self.yd_index, nyd, &u_ty);
        let (x, yd, dt, i, j, k, l, q) = (
            local("x"),
            local("yd"),
            local("dt"),
            local("i"),
            local("j"),
            local("k"),
            local("l"),
            local("q"),
        );
        let (sv, av, bm, dsv, dav, dbv) = (
            local("s"),
            local("a"),
            local("bm"),
            local("ds"),
            local("da"),
            local("db"),
        );
        let (rhs, dv, u, du, col, lin, sigma, off) = (
            local("rhs"),
            local("dv"),
            local("u"),
            local("du_dx"),
            local("col"),
            local("lin"),
            local("sigma"),
            local("offset"),
        );
        let allow = allow_lints();
        // The integral surfaces' share: σ = s₀ + q, the nominal term −λ s₀ (and its slope),
        // ∂u/∂q and the update q⁺ = q + λ dt s₀.
        let (sigma_of, nominal, nominal_slope, update, internal, integral_items) = if self.integral
        {
            (
                quote! {
                    let #off = self.integral_offset(&#sv);
                    let mut #sigma = #sv;
                    for #j in 0..#mm {
                        #sigma[#j] += #off[#j];
                    }
                },
                quote!(- self.lambda * #sv[#j]),
                quote!(- self.lambda * #dsv[#j][#l]),
                quote! {
                    // B ∂u/∂q_k = dv_k e_k.
                    for #k in 0..#mm {
                        let mut #col = [#zero; #mm];
                        #col[#k] = #dv[#k];
                        let #col = match ::smc_runtime::__private::solve_arrays(&#bm, &#col, self.min_conditioning) {
                            ::core::result::Result::Ok(c) => c,
                            ::core::result::Result::Err(_) => [#nan; #mm],
                        };
                        for #i in 0..#mm {
                            #lin.du_dq[#i][#k] = #col[#i];
                        }
                    }
                    // q⁺ = q + λ dt s₀(x): the integrals' forward-Euler step in `step`.
                    for #j in 0..#mm {
                        for #l in 0..#nn {
                            #lin.dq_dx[#j][#l] = self.lambda * #dt * #dsv[#j][#l];
                        }
                        #lin.dq_dq[#j][#j] = 1.0;
                    }
                },
                quote! {
                    fn internal_rates(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([[#f; #nn]; #mm], [[#f; #mm]; #mm]) {
                        let (_, _, _, #dsv, _, _) = self.surface_jacobians(#x, #yd);
                        (#dsv.map(|row| row.map(|v| self.lambda * v)), [[#zero; #mm]; #mm])
                    }
                    fn internal_state(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> [#f; #mm] {
                        let (#sv, _, _, _, _, _) = self.surface_jacobians(#x, #yd);
                        self.integral_offset(&#sv)
                    }
                    /// Sets `q_j = λ·∫s₀_j dt − s₀_j(x(0))` (as `s₀(x(0)) = −q` with the
                    /// integrals 0; σ and every later step are the same) and marks the
                    /// integrals started.
                    fn set_internal_state(&mut self, #q: &[#f; #mm]) {
                        if !#q.iter().all(|v| v.is_finite()) {
                            return;
                        }
                        self.s0_start = #q.map(|v| -v);
                        self.integral = [#zero; #mm];
                        self.started = true;
                    }
                    fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], [#f; #mm]) {
                        #ctrl::<R>::reference_state(self, #yd)
                    }
                },
                quote! {
                    /// The integral surfaces' internal states `q_j = λ·∫s₀_j dt − s₀_j(x(0))`
                    /// (`σ_j = s₀_j + q_j`) given `s₀` at the state the next step sees: before
                    /// the first step `−s₀`, where that step starts them (σ = 0).
                    #[inline]
                    fn integral_offset(&self, s0: &[#f; #mm]) -> [#f; #mm] {
                        let mut #off = [#zero; #mm];
                        for #j in 0..#mm {
                            #off[#j] = if self.started {
                                self.lambda * self.integral[#j] - self.s0_start[#j]
                            } else {
                                -s0[#j]
                            };
                        }
                        #off
                    }
                },
            )
        } else {
            (
                quote!(let #sigma = #sv;),
                quote!(),
                quote!(),
                quote!(let _ = #dt;),
                stateless_methods(&f, n, nyd, mi, &quote!(#ctrl::<R>)),
                quote!(),
            )
        };
        let surface_doc = if self.integral {
            " `s₀`, `a`, `B` (`ṡ₀ = a + B u`) and the Jacobians in x of `s₀`, `a` and of B's \
             entries row by row (`[j·M + k][l] = ∂B_jk/∂x_l`), DAG-derived."
        } else {
            " `s`, `a`, `B` (`ṡ = a + B u`) and the Jacobians in x of `s`, `a` and of B's \
             entries row by row (`[j·M + k][l] = ∂B_jk/∂x_l`), DAG-derived."
        };
        quote! {
            #allow
            impl<R: ::smc_runtime::ReachingLaw<#f>> #ctrl<R> {
                #[doc = #surface_doc]
                #[allow(clippy::type_complexity)]
                fn surface_jacobians(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([#f; #mm], [#f; #mm], [[#f; #mm]; #mm], [[#f; #nn]; #mm], [[#f; #nn]; #mm], [[#f; #nn]; #mm2]) {
                    #bind_c
                    #stmts
                    ([#(#s_o),*], [#(#a_o),*], [#(#b_rows),*], #ds, #da, #db)
                }

                #integral_items

                #reference
            }

            #allow
            impl<R: ::smc_runtime::ReachingLaw<#f>> ::smc_runtime::Linearization<#nn, #nr, #mm, #qq> for #ctrl<R> {
                type Float = #f;
                fn linearize(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #dt: #f) -> ::smc_runtime::Linearized<#f, #nn, #mm, #qq> {
                    let (#sv, #av, #bm, #dsv, #dav, #dbv) = self.surface_jacobians(#x, #yd);
                    #sigma_of
                    // v(σ) and dv/dσ from the reaching laws; NaN where one has no linearisation.
                    let mut #rhs = [#zero; #mm];
                    let mut #dv = [#zero; #mm];
                    for #j in 0..#mm {
                        let (v, d) = match ::smc_runtime::ReachingLaw::linearization(&self.reaching[#j], #sigma[#j]) {
                            ::core::option::Option::Some(p) => p,
                            ::core::option::Option::None => (#nan, #nan),
                        };
                        #rhs[#j] = v - #av[#j] #nominal;
                        #dv[#j] = d;
                    }
                    let #u = match ::smc_runtime::__private::solve_arrays(&#bm, &#rhs, self.min_conditioning) {
                        ::core::result::Result::Ok(#u) => #u,
                        ::core::result::Result::Err(_) => [#nan; #mm],
                    };
                    // B ∂u/∂x_l = −∂a/∂x_l (− λ ∂s₀/∂x_l) + diag(dv) ∂s/∂x_l − (∂B/∂x_l) u,
                    // column by column.
                    let mut #du = [[#zero; #nn]; #mm];
                    for #l in 0..#nn {
                        let mut #col = [#zero; #mm];
                        for #j in 0..#mm {
                            #col[#j] = #dv[#j] * #dsv[#j][#l] - #dav[#j][#l] #nominal_slope;
                            for #k in 0..#mm {
                                #col[#j] -= #dbv[#j * #mm + #k][#l] * #u[#k];
                            }
                        }
                        let #col = match ::smc_runtime::__private::solve_arrays(&#bm, &#col, self.min_conditioning) {
                            ::core::result::Result::Ok(c) => c,
                            ::core::result::Result::Err(_) => [#nan; #mm],
                        };
                        for #i in 0..#mm {
                            #du[#i][#l] = #col[#i];
                        }
                    }
                    let (a, b) = self.plant.jacobians(#x, #u);
                    let mut #lin = ::smc_runtime::Linearized::zero();
                    #lin.u = #u;
                    #lin.a = a;
                    #lin.b = b;
                    #lin.du_dx = #du;
                    #update
                    #lin
                }
                #internal
            }
        }
    }
}

/// The linearisation of adaptive backstepping with tuning functions.
///
/// Internal states `q = θ̂` (`Q = P`, in the order of `unknown(..)`). The update is what
/// `step` does, forward Euler over the sample: `ψ = θ̂ + dt·Γτ_n(x, θ̂, yd)`, so
/// `∂ψ/∂x = dt·∂(Γτ_n)/∂x` and `∂ψ/∂θ̂ = I + dt·∂(Γτ_n)/∂θ̂`; its continuous-time rates are
/// `∂(Γτ_n)/∂(x, θ̂)`. All four blocks, and `∂u/∂x`, `∂u/∂θ̂`, come from one reverse-mode sweep
/// per output (u and the P components of θ̂̇) over `(x, θ̂)`. It is the linearisation of the
/// unprojected law (Γ = the user's γ): `set_bounds`' projection (a frozen component's γ_j = 0)
/// and clamp are not in it, so it describes the loop while θ̂ is inside the box, off its faces.
pub struct AdaptiveLin {
    u: Id,
    p: usize,
    z: Vec<Id>,
    du_dx: Jacobian,
    du_dq: Jacobian,
    dr_dx: Jacobian,
    dr_dq: Jacobian,
}

impl AdaptiveLin {
    /// Derives the Jacobians of u and θ̂̇ = Γτ_n in the states `x` and the estimates.
    pub fn derive(g: &mut Graph, x: &[Sym], law: &AdaptiveLaw) -> AdaptiveLin {
        let (n, p) = (x.len(), law.syms.theta_hat.len());
        let mut outs = vec![law.u];
        outs.extend(&law.theta_hat_dot);
        let mut wrt = x.to_vec();
        wrt.extend(&law.syms.theta_hat);
        let all = Jacobian::of(g, &outs, &wrt);
        AdaptiveLin {
            u: law.u,
            p,
            z: law.z.clone(),
            du_dx: all.block(0..1, 0..n),
            du_dq: all.block(0..1, n..n + p),
            dr_dx: all.block(1..1 + p, 0..n),
            dr_dq: all.block(1..1 + p, n..n + p),
        }
    }

    /// `reference_state` and `impl Linearization` for `ctrl`; `bind` are the bindings of the
    /// controller's law (θ̂ as `theta_hat`, Γ as `gamma`, both references), which `prelude`
    /// binds to the controller's own `theta_hat` and `gamma`.
    pub fn emit(
        &self,
        m: &Model,
        bind: &Bindings,
        ctrl: &syn::Ident,
        prelude: &TokenStream,
    ) -> TokenStream {
        let (n, p) = (m.states.len(), self.p);
        let fl = float_ty(m.float);
        let (f, nan, zero) = (fl.tokens(), fl.literal(f64::NAN), fl.literal(0.0));
        let lit = Literal::usize_unsuffixed;
        let (nn, nr, pp) = (lit(n), lit(n + 1), lit(p));
        let mut roots = vec![self.u];
        let jacs = [&self.du_dx, &self.du_dq, &self.dr_dx, &self.dr_dq];
        for j in jacs {
            roots.extend(&j.ids);
        }
        let prog = body(&m.graph, &roots, bind, m.float);
        let mut lens = vec![1];
        lens.extend(jacs.iter().map(|j| j.ids.len()));
        let parts = split(&prog.outputs, &lens);
        let u_out = &parts[0][0];
        let du_dx = &self.du_dx.rows(parts[1], &nan)[0];
        let du_dq = &self.du_dq.rows(parts[2], &nan)[0];
        let dr_dx = self.dr_dx.tokens(parts[3], &nan);
        let dr_dq = self.dr_dq.tokens(parts[4], &nan);
        let stmts = &prog.stmts;
        let rest = body(
            &m.graph,
            &[self.z.as_slice(), &[self.u]].concat(),
            bind,
            m.float,
        );
        let (rest_stmts, rest_z, rest_u) = (&rest.stmts, &rest.outputs[..n], &rest.outputs[n]);

        let (x, yd, dt, q) = (local("x"), local("yd"), local("dt"), local("q"));
        let (xs, i, j, z, u, out) = (
            local("xs"),
            local("i"),
            local("j"),
            local("z"),
            local("u"),
            local("out"),
        );
        let (dudx, dudq, drdx, drdq) = (
            local("du_dx"),
            local("du_dq"),
            local("dr_dx"),
            local("dr_dq"),
        );
        let (lo, hi) = (local("lo"), local("hi"));
        let allow = allow_lints();
        quote! {
            #allow
            impl #ctrl {
                /// `u` and `∂u/∂x`, `∂u/∂θ̂`, `∂θ̂̇/∂x`, `∂θ̂̇/∂θ̂` (θ̂̇ = Γτ_n) at the current θ̂,
                /// with Γ = [`gamma`](Self::gamma) (the unprojected law; DAG-derived).
                #[allow(clippy::type_complexity)]
                fn law_jacobians(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> (#f, [#f; #nn], [#f; #pp], [[#f; #nn]; #pp], [[#f; #pp]; #pp]) {
                    #prelude
                    #stmts
                    (#u_out, #du_dx, #du_dq, #dr_dx, #dr_dq)
                }

                /// The errors z and the control u of the unprojected law at the current θ̂.
                #[inline]
                fn unprojected_law(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([#f; #nn], #f) {
                    #prelude
                    #rest_stmts
                    ([#(#rest_z),*], #rest_u)
                }

                /// The state on the reference at the current estimate θ̂ and the input that
                /// holds it: `x₁ = yd₀`, `x_{i+1} = α_i(x₁..x_i, θ̂, yd)` (every `z_i = 0`, so
                /// τ_n = 0 and θ̂ is at rest), `u* = α_n`. With `yd` held constant it is an
                /// equilibrium of the closed loop with the plant [`plant`](Self::plant) when θ̂
                /// equals its values of the unknown fields (as after [`Self::new`] and
                /// [`Self::reset`]), and whenever the regressors there do not see the
                /// difference (`w_iᵀ(θ − θ̂) = 0` for all i); otherwise the plant drifts off it.
                #[must_use]
                pub fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], #f) {
                    let mut #xs = [#zero; #nn];
                    #xs[0] = #yd[0];
                    for #i in 1..#nn {
                        let (#z, _) = self.unprojected_law(&#xs, #yd);
                        #xs[#i] = -#z[#i];
                    }
                    let (_, #u) = self.unprojected_law(&#xs, #yd);
                    (#xs, #u)
                }
            }

            /// The linearisation with the estimate θ̂ as the internal state (`Q = P`, `q = θ̂` in
            /// the order of `unknown(..)`) and the update of [`step`](Self::step),
            /// `θ̂ ← θ̂ + dt·Γτ_n(x, θ̂, yd)`. `A`, `B` are the model's with the plant's values of
            /// the unknown fields. It is the linearisation of the unprojected law: with
            /// [`set_bounds`](Self::set_bounds) in force it holds while θ̂ is inside the box,
            /// not on a face (where the projection freezes components and `step` clamps).
            #allow
            impl ::smc_runtime::Linearization<#nn, #nr, 1, #pp> for #ctrl {
                type Float = #f;
                fn linearize(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #dt: #f) -> ::smc_runtime::Linearized<#f, #nn, 1, #pp> {
                    let (#u, #dudx, #dudq, #drdx, #drdq) = self.law_jacobians(#x, #yd);
                    let (a, b) = self.plant.jacobians(#x, #u);
                    let mut #out = ::smc_runtime::Linearized::zero();
                    #out.u = [#u];
                    #out.a = a;
                    #out.b = b;
                    #out.du_dx = [#dudx];
                    #out.du_dq = [#dudq];
                    // θ̂⁺ = θ̂ + dt·Γτ_n(x, θ̂, yd)
                    for #i in 0..#pp {
                        for #j in 0..#nn {
                            #out.dq_dx[#i][#j] = #dt * #drdx[#i][#j];
                        }
                        for #j in 0..#pp {
                            #out.dq_dq[#i][#j] = #dt * #drdq[#i][#j];
                        }
                        #out.dq_dq[#i][#i] += 1.0;
                    }
                    #out
                }
                fn internal_rates(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> ([[#f; #nn]; #pp], [[#f; #pp]; #pp]) {
                    let (_, _, _, #drdx, #drdq) = self.law_jacobians(#x, #yd);
                    (#drdx, #drdq)
                }
                fn internal_state(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> [#f; #pp] {
                    let _ = (#x, #yd);
                    self.theta_hat
                }
                /// Sets θ̂ (clamped into the bounds of `set_bounds`, as `step` leaves it).
                fn set_internal_state(&mut self, #q: &[#f; #pp]) {
                    if !#q.iter().all(|v| v.is_finite()) {
                        return;
                    }
                    self.theta_hat = *#q;
                    let (#lo, #hi) = self.bounds();
                    self.set_bounds(#lo, #hi);
                }
                fn reference_state(&self, #yd: &[#f; #nr]) -> ([#f; #nn], [#f; 1]) {
                    let (#xs, #u) = #ctrl::reference_state(self, #yd);
                    (#xs, [#u])
                }
            }
        }
    }
}
