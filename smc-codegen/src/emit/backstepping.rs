//! The items `#[backstepping]` generates: `P::dynamics`, `impl Plant for P`, and
//! `PBackstepping` with the contract's methods.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{Graph, Id, definitions, fresh_name, subscript};

use super::{Bindings, allow_lints, body, float_ty, local, mirrored_derives};
use crate::design::backstepping::{Law, StrictFeedback};
use crate::model::Model;

/// `e` or its form with sums flattened, whichever prints shorter (`x2 − z₂` may read
/// `yd₁ − k₁·z₁`). Flattening pays off for small expressions only (and a tree print of a
/// large DAG grows exponentially), so it is tried on small ones and compared by their printed
/// length.
pub(crate) fn readable(g: &mut Graph, e: Id) -> Id {
    if !smc_symbolic::has_at_most_nodes(g, e, 64) {
        return e;
    }
    let flat = g.flatten_sums(e);
    let len = |g: &Graph, x: Id| smc_symbolic::inline(g, x).chars().count();
    if len(g, flat) < len(g, e) { flat } else { e }
}

/// The forms of α_i and α̇_i (0-based `i < n − 1`) the text prints: α_i with x_{i+1} set to
/// 0 (the law's DAG reads `x_{i+1} − z_{i+1}`, in which x_{i+1} cancels only on paper, so
/// `α₁ = iq − …` would seem to depend on the next state), and α̇_i as the Lie derivative of
/// that form along the model with the reference shifted (`yd_j → yd_{j+1}`), free of the
/// `ẋ_{i+1} − ż_{i+1}` that cancels in the law's. Either falls back to the law's node where
/// it cannot be formed (α̇ through a discontinuous function) or is not smaller to print.
pub(crate) fn virtual_control_forms(m: &mut Model, law: &Law, i: usize) -> (Id, Id) {
    let next = [m.states[i + 1].sym];
    free_forms(m, law.alpha[i], law.alpha_dot[i], &next, &[&law.yd])
}

/// Virtual controls of more nodes than this keep the law's form in the text.
const FREE_FORM_NODES: usize = 256;

/// The readable form of `alpha` with the states `next` set to 0 (the law's node reads
/// `x_{i+1} − z_{i+1}`, in which they cancel only on paper), or `None` for a law of more than
/// [`FREE_FORM_NODES`] nodes (a 2000-term plant), whose second form would cost time and text
/// and read no better.
pub(crate) fn free_of(g: &mut Graph, alpha: Id, next: &[smc_symbolic::Sym]) -> Option<Id> {
    if !smc_symbolic::has_at_most_nodes(g, alpha, FREE_FORM_NODES) {
        return None;
    }
    let zero = g.zero();
    let mut map = smc_symbolic::FxHashMap::default();
    for &s in next {
        map.insert(g.sym_node(s), zero);
    }
    let free = g.substitute(alpha, &map);
    Some(readable(g, free))
}

/// [`virtual_control_forms`] for a virtual control `alpha` free of the states `next` (which
/// its law's node reads and cancels: the next state, or the whole next block), `alpha_dot`
/// the law's α̇, and the references `yd`, each a list `[y, ẏ, …]` shifted along itself.
pub(crate) fn free_forms(
    m: &mut Model,
    alpha: Id,
    alpha_dot: Id,
    next: &[smc_symbolic::Sym],
    yd: &[&[smc_symbolic::Sym]],
) -> (Id, Id) {
    let g = &mut m.graph;
    let Some(alpha) = free_of(g, alpha, next) else {
        return (readable(g, alpha), readable(g, alpha_dot));
    };
    let mut field = smc_symbolic::VectorField::new(smc_symbolic::Rate::Zero);
    for (x, &d) in m.states.iter().zip(&m.der) {
        field.set_expr(x.sym, d);
    }
    for list in yd {
        for w in list.windows(2) {
            let next = g.sym_node(w[1]);
            field.set_expr(w[0], next);
        }
        if let Some(&last) = list.last() {
            field.set(last, smc_symbolic::Rate::Unknown);
        }
    }
    for u in &m.inputs {
        field.set(u.sym, smc_symbolic::Rate::Unknown);
    }
    let fallback = readable(g, alpha_dot);
    let alpha_dot = match smc_symbolic::Lie::new(field).apply(g, alpha) {
        Ok(d) => {
            let d = readable(g, d);
            let len = |g: &Graph, x: Id| smc_symbolic::inline(g, x).chars().count();
            let small = smc_symbolic::has_at_most_nodes(g, d, 256);
            if small && len(g, d) <= len(g, fallback).max(1) * 2 {
                d
            } else {
                fallback
            }
        }
        Err(_) => fallback,
    };
    (alpha, alpha_dot)
}

/// Readable derivation text: `z_i`, `α_i`, `α̇_i`, u (under the input's name), V and V̇
/// along the model under u, as definitions that `smc_symbolic::math` reads back. Each α is
/// printed in the shorter of its computed form and its form with sums flattened (`w − z2`
/// may read `yd₁ − k₁·z₁`).
pub fn derivation(m: &mut Model, law: &Law) -> String {
    let n = law.z.len();
    let uname = m.inputs[0].ident.to_string();
    let mut arrays: Vec<(&str, &[smc_symbolic::Sym])> = vec![("yd", &law.yd), ("gains", &law.k)];
    if let Some(wt) = &law.weights {
        arrays.push(("weights", &wt.c));
        arrays.push(("ratios", &wt.w));
    }
    let mut text = super::given(m, &arrays, &[]);
    text.push_str(
        "// backstepping (Krstić, Kanellakopoulos & Kokotović 1995): z₁ = x₁ − yd₀, \
         z_{i+1} = x_{i+1} − α_i, u = α_n; V̇ is along the model under u\n",
    );
    if law.weights.is_some() {
        text.push_str(
            "// weighted: V = ½ Σ c_i z_i² with ratios w_i = c_(i−1)/c_i in the cross terms \
             (w_i·g_(i−1)·z_(i−1)); unit weights give the canonical law\n",
        );
    }
    let forms: Vec<(Id, Id)> = (0..n.saturating_sub(1))
        .map(|i| virtual_control_forms(m, law, i))
        .collect();
    let g = &mut m.graph;
    let mut roots: Vec<(String, Id)> = Vec::new();
    for i in 0..n {
        roots.push((format!("z{}", subscript(i + 1)), law.z[i]));
        if i + 1 < n {
            roots.push((format!("α{}", subscript(i + 1)), forms[i].0));
            roots.push((format!("α̇{}", subscript(i + 1)), forms[i].1));
        }
    }
    roots.push((uname, law.u));
    roots.push((fresh_name(g, "V"), law.v));
    // Under the law V̇ = −Σ c_i k_i z_i² (the certificate the macro checked); `lyapunov_dot` at
    // u = control(x, yd) computes the same number from the model.
    let vdot = match &law.weights {
        Some(wt) => crate::design::backstepping::claimed_weighted_v_dot(g, &law.k, wt, &law.z),
        None => crate::design::backstepping::claimed_v_dot(g, &law.k, &law.z),
    };
    roots.push((fresh_name(g, "V̇"), vdot));
    text.push_str(&definitions(g, &roots));
    text
}

/// The input gains `control_checked` tests at run time: the non-constant ones (a constant
/// zero gain was refused by the macro), 0-based.
pub fn varying_gains(g: &Graph, p: &StrictFeedback) -> Vec<usize> {
    (0..p.g.len())
        .filter(|&i| g.as_num(p.g[i]).is_none())
        .collect()
}

/// Generates everything but the user's struct.
pub fn expand(m: &mut Model, p: &StrictFeedback, law: &Law) -> TokenStream {
    let derivation_text = derivation(m, law);
    // α_i = x_{i+1} − z_{i+1} cancels x_{i+1} numerically; with sums flattened the cancellation
    // is symbolic (α₁ = yd₁ − k₁ z₁), so use that form where it costs no more operations.
    let alpha_emit: Vec<Id> = {
        let g = &mut m.graph;
        let flat: Vec<Id> = law
            .alpha
            .iter()
            .map(|&a| {
                if smc_symbolic::has_at_most_nodes(g, a, 200) {
                    g.flatten_sums(a)
                } else {
                    a
                }
            })
            .collect();
        let ops = |g: &Graph, roots: &[Id]| smc_symbolic::Program::build(g, roots).ops();
        if ops(g, &flat) <= ops(g, &law.alpha) {
            flat
        } else {
            law.alpha.clone()
        }
    };
    let xsyms: Vec<_> = m.states.iter().map(|s| s.sym).collect();
    let linear = super::linearization::Analytic::derive(&mut m.graph, &xsyms, &[law.u]);
    let m = &*m;
    let g = &m.graph;
    let n = m.states.len();
    let plant = &m.item.ident;
    let vis = &m.item.vis;
    let ctrl = format_ident!("{}Backstepping", plant);
    let f = float_ty(m.float).tokens();
    let nn = Literal::usize_unsuffixed(n);
    let n1 = Literal::usize_unsuffixed(n + 1);
    let nm1 = Literal::usize_unsuffixed(n - 1);

    let x = local("x");
    let yd = local("yd");
    let u = local("u");
    let yd_names: Vec<syn::Ident> = (0..=n).map(|i| local(&format!("yd{i}"))).collect();
    let k_names: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("k{i}"))).collect();
    let gains_expr = quote!(&self.gains);
    let gains_local = local("gains");
    let (weights_local, ratios_local) = (local("weights"), local("ratios"));
    let c_names: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("c{i}"))).collect();
    let w_names: Vec<syn::Ident> = (2..=n).map(|i| local(&format!("w{i}"))).collect();

    // Symbols of the controller's functions: parameters through `self.plant.`.
    let mut ctl = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut ctl);
    ctl.array(&yd, &law.yd, &yd_names);
    ctl.array(&gains_local, &law.k, &k_names);
    if let Some(wt) = &law.weights {
        ctl.array(&weights_local, &wt.c, &c_names);
        ctl.array(&ratios_local, &wt.w, &w_names);
    }
    super::plant::bind_params(m, &mut ctl, &quote!(self.plant));

    let plant_items = super::plant::plant_items(m, "backstepping");
    let control = body(g, &[law.u], &ctl, m.float);
    let varying = varying_gains(g, p);
    let mut checked_roots: Vec<Id> = varying.iter().map(|&i| p.g[i]).collect();
    checked_roots.push(law.u);
    let checked = body(g, &checked_roots, &ctl, m.float);
    let errors = body(g, &law.z, &ctl, m.float);
    let virtuals = body(g, &alpha_emit, &ctl, m.float);
    let lyap = body(g, &[law.v], &ctl, m.float);
    let lyap_dot = body(g, &[law.v_dot], &ctl, m.float);
    let gains_body = body(g, &p.g, &ctl, m.float);

    let ops = Literal::usize_unsuffixed(control.ops);
    let derivation_doc = format!(" ```text\n{derivation_text} ```");
    let derivation_lit = Literal::string(&derivation_text);
    let (c_stmts, c_out) = (&control.stmts, &control.outputs[0]);
    let (ck_stmts, ck_out) = (&checked.stmts, &checked.outputs);
    let ck_gains = &ck_out[..varying.len()];
    let ck_u = &ck_out[varying.len()];
    let gain_index: Vec<Literal> = varying
        .iter()
        .map(|&i| Literal::usize_unsuffixed(i + 1))
        .collect();
    let (e_stmts, e_out) = (&errors.stmts, &errors.outputs);
    let (v_stmts, v_out) = (&virtuals.stmts, &virtuals.outputs);
    let (l_stmts, l_out) = (&lyap.stmts, &lyap.outputs[0]);
    let (ld_stmts, ld_out) = (&lyap_dot.stmts, &lyap_dot.outputs[0]);
    let (g_stmts, g_out) = (&gains_body.stmts, &gains_body.outputs);
    let gsyms: Vec<syn::Ident> = varying
        .iter()
        .map(|i| local(&format!("g{}", i + 1)))
        .collect();
    let eps = {
        let ft = float_ty(m.float).tokens();
        quote!(<#ft>::EPSILON)
    };
    let derives = mirrored_derives(m);
    let allow = allow_lints();
    let bind_gains = quote! {
        let #gains_local = #gains_expr;
        let #weights_local = &self.weights;
        let #ratios_local = &self.ratios;
    };
    let ctrl_doc = format!(
        " Backstepping controller for [`{plant}`], derived at compile time by `#[backstepping]`.\n\n\
         The canonical law (Krstić, Kanellakopoulos & Kokotović 1995, with the cross term):\n\n \
         ```text\n z_1 = x_1 − yd_0,  α_i = (−k_i z_i − g_{{i−1}} z_{{i−1}} − f_i + α̇_{{i−1}}) / g_i,\n \
         z_{{i+1}} = x_{{i+1}} − α_i,  u = α_n,  V = ½ Σ z_i²,  V̇ = −Σ k_i z_i²\n ```\n\n \
         `yd[k]` is the k-th time derivative of the reference (`yd` has {} entries); `gains` are \
         k_1..k_{n} > 0 and may be changed at run time. [`with_weights`](Self::with_weights) \
         generalises V to ½ Σ c_i z_i² and the cross term to (c_{{i−1}}/c_i) g_{{i−1}} z_{{i−1}} \
         (V̇ = −Σ c_i k_i z_i²; unit weights by default give the law above), which places the \
         error system's poles (`smc_sim::sampled::design`). The certificate V̇ + Σ c_i k_i z_i² ≡ 0 \
         was checked for all weights when the macro ran. `smc_runtime::Linearization` (no internal \
         state, Q = 0) gives `smc_sim::sampled` the exact A, B and ∂u/∂x. The derivation:\n\n{derivation_doc}",
        n + 1
    );
    let x_ty = quote!(&[#f; #nn]);
    let (finite, v, u_out) = (local("finite"), local("v"), local("u_out"));
    let bad = local("bad");
    let gain_test = super::gain_test(
        &quote!(self.gains),
        n,
        &bad,
        &quote!(return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #bad + 1 });),
    );
    // The weights c_i of V are design parameters n + i (as in the C export).
    let weight_test = super::gain_test(
        &quote!(self.weights),
        n,
        &bad,
        &quote!(return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #nn + #bad + 1 });),
    );
    let gain_test = quote!(#gain_test #weight_test);
    let yd_ty = quote!(&[#f; #n1]);

    let impls = super::trait_impls(&quote!(), &quote!(#ctrl), n, n + 1, m.float, &f);
    let layout = super::linearization::Stateless {
        nyd: n + 1,
        outputs: &[0],
        input_limit: true,
    };
    let linear = linear.emit(m, &ctl, &ctrl, &bind_gains, &layout);
    quote! {
        #plant_items

        #[doc = #ctrl_doc]
        #derives
        #vis struct #ctrl {
            /// The nominal plant the law was derived for (its parameters are read at run time).
            pub plant: #plant,
            /// Gains k_1..k_n (finite and > 0 for the certificate to prove stability;
            /// [`Self::control_checked`] and [`Self::step`] refuse others with `InvalidGain`).
            pub gains: [#f; #nn],
            /// An input gain with |g_i(x)| at or below this counts as vanishing in
            /// [`Self::control_checked`] and [`Self::step`] (default: the float's ε, for
            /// dimensionless gains such as `cos x₁` that round to 6·10⁻¹⁷ instead of 0; set it
            /// in the units of your g_i, or to 0 to refuse exact zeros only).
            pub min_gain: #f,
            /// Magnitude and rate limits on the input [`Self::step`] returns (none by default).
            /// While one is active V̇ = −Σ c_i k_i z_i² + c_n z_n g_n (u − u⁰) (see
            /// `smc_runtime::InputLimit`).
            pub input_limit: ::smc_runtime::InputLimit<#f>,
            /// Weights c_1..c_n of V = ½ Σ c_i z_i² (see [`Self::with_weights`]).
            weights: [#f; #nn],
            /// Their ratios w_i = c_{i−1}/c_i, i = 2..n, which the law reads.
            ratios: [#f; #nm1],
            last: #f,
            fault: ::core::option::Option<::smc_runtime::ControlError>,
        }

        #allow

        impl #ctrl {
            /// Operations (+ − × ÷, negations, calls) performed by [`Self::control`], after
            /// common-subexpression elimination.
            pub const OPS: usize = #ops;
            /// The derived z_i, α_i, α̇_i, u, V and V̇, in readable math.
            pub const DERIVATION: &'static str = #derivation_lit;

            /// A controller for `plant` with gains k_1..k_n.
            ///
            /// The certificate V̇ = −Σ c_i k_i z_i² needs every k_i finite and positive. `new`
            /// takes any values; [`Self::control`] computes the formula with them (no
            /// certificate when a gain is not positive), while [`Self::control_checked`] and
            /// [`Self::step`] refuse them with
            /// [`ControlError::InvalidGain { index }`](::smc_runtime::ControlError), index i
            /// (1-based) for `gains[i − 1]` = k_i, and index n + i for a weight c_i of
            /// [`Self::with_weights`].
            #[must_use]
            #[inline]
            pub const fn new(plant: #plant, gains: [#f; #nn]) -> Self {
                Self { plant, gains, min_gain: #eps, input_limit: ::smc_runtime::InputLimit::none(), weights: [1.0; #nn], ratios: [1.0; #nm1], last: 0.0, fault: ::core::option::Option::None }
            }

            /// The same controller with the weighted Lyapunov function V = ½ Σ c_i z_i²:
            /// the law's cross term becomes (c_{i−1}/c_i)·g_{i−1}·z_{i−1}, and
            /// V̇ = −Σ c_i k_i z_i² exactly (checked symbolically for all weights when the
            /// macro ran). The error system ż_i = −k_i z_i + g_i z_{i+1} − (c_{i−1}/c_i) g_{i−1} z_{i−1}
            /// has off-diagonal products −(c_i/c_{i+1}) g_i², so weights with c_{i+1}/c_i ≫ g_i²
            /// put its poles near −k_i however large the plant's g_i are. The certificate
            /// needs every c_i finite and positive: others are kept as given, and
            /// [`Self::control_checked`] and [`Self::step`] refuse them with
            /// [`ControlError::InvalidGain { index: n + i }`](::smc_runtime::ControlError)
            /// (as they refuse a gain k_i with index i).
            #[must_use]
            pub fn with_weights(mut self, c: [#f; #nn]) -> Self {
                let mut ratios = [1.0; #nm1];
                for (r, pair) in ratios.iter_mut().zip(c.windows(2)) {
                    if let [prev, this] = pair {
                        *r = *prev / *this;
                    }
                }
                self.weights = c;
                self.ratios = ratios;
                self
            }

            /// The weights c_1..c_n of V (all 1 unless [`Self::with_weights`] set them).
            #[must_use]
            pub fn weights(&self) -> [#f; #nn] {
                self.weights
            }

            /// The control `u = α_n(x, yd)`.
            ///
            /// Where an input gain `g_i(x)` vanishes the law divides by zero and returns ±∞ or
            /// NaN, as IEEE 754 division does; non-finite input propagates. Gains k_i that are
            /// not finite and positive are used as given (no certificate when a gain is not
            /// positive). Use [`Self::control_checked`] to be told instead.
            #[inline]
            #[must_use]
            pub fn control(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
                #bind_gains
                #c_stmts
                #c_out
            }

            /// [`Self::control`], or why it cannot be computed: a gain k_i or weight c_i that
            /// is not finite and positive ([`ControlError::InvalidGain`](::smc_runtime::ControlError)
            /// with index i, n + i; checked first), non-finite `x` or `yd` (`NonFiniteInput`), an input gain
            /// with |g_i(x)| ≤ [`min_gain`](Self::min_gain) (`SingularGain { index: i }`), or
            /// a result that overflowed (`NonFiniteOutput`).
            #[inline]
            pub fn control_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<#f, ::smc_runtime::ControlError> {
                #gain_test
                let mut #finite = true;
                for #v in #x.iter().chain(#yd.iter()) {
                    #finite &= #v.is_finite();
                }
                if !#finite {
                    return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteInput);
                }
                #bind_gains
                #ck_stmts
                #(
                    let #gsyms: #f = #ck_gains;
                    if !(#gsyms > self.min_gain || #gsyms < -self.min_gain) {
                        return ::core::result::Result::Err(::smc_runtime::ControlError::SingularGain { index: #gain_index });
                    }
                )*
                let #u_out: #f = #ck_u;
                if #u_out.is_finite() {
                    ::core::result::Result::Ok(#u_out)
                } else {
                    ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteOutput)
                }
            }

            /// One sample: [`Self::control_checked`] through [`input_limit`](Self::input_limit)
            /// (magnitude, then rate over `dt`); on an error the last good control is held
            /// (0 before the first) and the error is kept in [`Self::fault`]. The law itself
            /// has no internal state.
            #[inline]
            pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, dt: #f) -> #f {
                match self.control_checked(#x, #yd) {
                    ::core::result::Result::Ok(u) => {
                        let u = self.input_limit.apply(u, dt);
                        self.last = u;
                        self.fault = ::core::option::Option::None;
                        u
                    }
                    ::core::result::Result::Err(e) => {
                        self.fault = ::core::option::Option::Some(e);
                        self.last
                    }
                }
            }

            /// Why the last [`Self::step`] held its output, if it did.
            #[must_use]
            pub fn fault(&self) -> ::core::option::Option<::smc_runtime::ControlError> {
                self.fault
            }

            /// Forgets the held output, the input limit's last value and the fault.
            pub fn reset(&mut self) {
                self.input_limit.reset();
                self.last = 0.0;
                self.fault = ::core::option::Option::None;
            }

            /// Tracking errors z_1..z_n.
            #[must_use]
            #[inline]
            pub fn errors(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nn] {
                #bind_gains
                #e_stmts
                [#(#e_out),*]
            }

            /// Virtual controls α_1..α_{n−1}.
            #[must_use]
            #[inline]
            pub fn virtual_controls(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nm1] {
                #bind_gains
                #v_stmts
                [#(#v_out),*]
            }

            /// Input gains g_1(x)..g_n(x) of the strict-feedback form; the law divides by each.
            #[must_use]
            #[inline]
            pub fn input_gains(&self, #x: #x_ty) -> [#f; #nn] {
                #g_stmts
                [#(#g_out),*]
            }

            /// `V = ½ Σ c_i z_i²` (c_i = 1 unless [`Self::with_weights`] set them).
            #[must_use]
            #[inline]
            pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
                #bind_gains
                #l_stmts
                #l_out
            }

            /// `V̇ = Σ c_i z_i ż_i` along the model with input `u` (equal to −Σ c_i k_i z_i²
            /// when `u = control(x, yd)`).
            #[must_use]
            #[inline]
            pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: #f) -> #f {
                #bind_gains
                #ld_stmts
                #ld_out
            }
        }

        #impls
        #linear
    }
}
