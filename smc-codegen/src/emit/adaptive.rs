//! `PBackstepping` for `#[backstepping(unknown(..))]`: adaptive backstepping with tuning
//! functions, whose internal state is the estimate θ̂ of the unknown fields.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{FxHashMap, Id, Sym, definitions, fresh_name, subscript};

use super::{Bindings, allow_lints, body, float_ty, local, mirrored_derives};
use crate::design::adaptive::{AdaptiveLaw, LinearlyParametrized};
use crate::model::Model;

/// Readable derivation text, as definitions `smc_symbolic::math` reads back: z_i, α_i, w_i
/// and τ_i per unknown, u, θ̂̇, V and V̇ (the certified `−Σ k_i z_i²`).
pub fn derivation(m: &mut Model, law: &AdaptiveLaw) -> String {
    let n = law.z.len();
    let uname = m.inputs[0].ident.to_string();
    let s = &law.syms;
    let theta: Vec<Sym> = m.unknowns.iter().map(|u| u.sym).collect();
    let mut text = super::given(
        m,
        &[
            ("yd", &s.yd),
            ("gains", &s.k),
            ("gamma", &s.gamma),
            ("theta_hat", &s.theta_hat),
            ("theta", &theta),
        ],
        &[],
    );
    text.push_str(
        "// adaptive backstepping with tuning functions (KKK 1995, Table 4.1): theta_hat = θ̂ \
         estimates the unknowns theta = θ, Γ = diag(gamma), w_i[·] the regressors, τ_i[·] the \
         tuning functions; u = α_n at θ̂, θ̂̇ = Γτ_n; V̇ is along the plant with the true θ under u \
         and θ̂̇, for every θ and θ̂ (checked when the macro ran)\n",
    );
    let unknowns: Vec<String> = m.unknowns.iter().map(|u| u.ident.to_string()).collect();
    let g = &mut m.graph;
    let mut roots: Vec<(String, Id)> = Vec::new();
    for i in 0..n {
        roots.push((format!("z{}", subscript(i + 1)), law.z[i]));
        if i > 0 {
            // α_i free of x_{i+1}, as for the analytic law.
            let a = super::backstepping::free_of(g, law.alpha[i - 1], &[m.states[i].sym])
                .unwrap_or_else(|| super::backstepping::readable(g, law.alpha[i - 1]));
            roots.push((format!("α{}", subscript(i)), a));
        }
        for (j, name) in unknowns.iter().enumerate() {
            roots.push((format!("w{}[{name}]", subscript(i + 1)), law.w[i][j]));
            roots.push((format!("τ{}[{name}]", subscript(i + 1)), law.tau[i][j]));
        }
    }
    roots.push((uname, law.u));
    for (j, name) in unknowns.iter().enumerate() {
        roots.push((format!("θ̂̇[{name}]"), law.theta_hat_dot[j]));
    }
    // V as the user reads it: weighted by the same γ as the update law; V̇ as certified.
    let mut same = FxHashMap::default();
    for (&w, &gm) in s.weight.iter().zip(&s.gamma) {
        same.insert(g.sym_node(w), g.sym_node(gm));
    }
    let v = g.substitute(law.v, &same);
    roots.push((fresh_name(g, "V"), v));
    let vdot = crate::design::backstepping::claimed_v_dot(g, &s.k, &law.z);
    roots.push((fresh_name(g, "V̇"), vdot));
    text.push_str(&definitions(g, &roots));
    text
}

/// Generates everything but the user's struct.
pub fn expand(m: &mut Model, lp: &LinearlyParametrized, law: &AdaptiveLaw) -> TokenStream {
    let unknowns: Vec<String> = m.unknowns.iter().map(|u| u.ident.to_string()).collect();
    let derivation_text = derivation(m, law);
    let xsyms: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
    let linear = super::linearization::AdaptiveLin::derive(&mut m.graph, &xsyms, law);
    let m = &*m;
    let g = &m.graph;
    let p = &lp.plant;
    let s = &law.syms;
    let n = m.states.len();
    let np = unknowns.len();
    let plant = &m.item.ident;
    let vis = &m.item.vis;
    let ctrl = format_ident!("{}Backstepping", plant);
    let fl = float_ty(m.float);
    let f = fl.tokens();
    let (zero, inf, neg_inf) = (
        fl.literal(0.0),
        fl.literal(f64::INFINITY),
        fl.literal(f64::NEG_INFINITY),
    );
    let nn = Literal::usize_unsuffixed(n);
    let n1 = Literal::usize_unsuffixed(n + 1);
    let nm1 = Literal::usize_unsuffixed(n - 1);
    let pp = Literal::usize_unsuffixed(np);

    let (x, yd, u, dt) = (local("x"), local("yd"), local("u"), local("dt"));
    let (gains, gamma, weight, theta_hat, theta, rate) = (
        local("gains"),
        local("gamma"),
        local("weight"),
        local("theta_hat"),
        local("theta"),
        local("rate"),
    );
    let names = |head: &str, count: usize, from: usize| -> Vec<syn::Ident> {
        (from..from + count)
            .map(|i| local(&format!("{head}{i}")))
            .collect()
    };
    let mut b = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut b);
    b.array(&yd, &s.yd, &names("yd", n + 1, 0));
    b.array(&gains, &s.k, &names("k", n, 1));
    super::plant::bind_params(m, &mut b, &quote!(self.plant));
    b.array(&theta_hat, &s.theta_hat, &names("theta_hat", np, 1));
    b.array(&gamma, &s.gamma, &names("gamma", np, 1));
    b.array(&weight, &s.weight, &names("weight", np, 1));
    b.array(&theta, &lp.theta, &names("theta", np, 1));
    b.array(&rate, &s.theta_hat_dot, &names("rate", np, 1));

    // The law: u, θ̂̇ = Γτ_n and τ_n (the projection reads the signs of τ_n).
    let mut law_roots = vec![law.u];
    law_roots.extend(&law.theta_hat_dot);
    law_roots.extend(law.tau[n - 1].iter());
    let law_body = body(g, &law_roots, &b, m.float);
    let ops = Literal::usize_unsuffixed(law_body.ops);
    let errors = body(g, &law.z, &b, m.float);
    let virtuals = body(g, &law.alpha, &b, m.float);
    let lyap = body(g, &[law.v], &b, m.float);
    let lyap_dot = body(g, &[law.v_dot], &b, m.float);
    let gains_body = body(g, &p.g, &b, m.float);
    // Constant input gains need no run-time check (a zero one was refused by the macro).
    let varying: Vec<usize> = (0..n).filter(|&i| g.as_num(p.g[i]).is_none()).collect();
    let gain_index: Vec<Literal> = varying
        .iter()
        .map(|&i| Literal::usize_unsuffixed(i + 1))
        .collect();
    let gain_slot: Vec<Literal> = varying
        .iter()
        .map(|&i| Literal::usize_unsuffixed(i))
        .collect();

    let (l_stmts, l_out) = (&law_body.stmts, &law_body.outputs);
    let l_u = &l_out[0];
    let l_rate = &l_out[1..=np];
    let l_tau = &l_out[np + 1..];
    let (e_stmts, e_out) = (&errors.stmts, &errors.outputs);
    let (v_stmts, v_out) = (&virtuals.stmts, &virtuals.outputs);
    let (ly_stmts, ly_out) = (&lyap.stmts, &lyap.outputs[0]);
    let (ld_stmts, ld_out) = (&lyap_dot.stmts, &lyap_dot.outputs[0]);
    let (g_stmts, g_out) = (&gains_body.stmts, &gains_body.outputs);
    let nominal: Vec<&syn::Ident> = m.unknowns.iter().map(|u| &u.ident).collect();

    let derives = mirrored_derives(m);
    let allow = allow_lints();
    let derivation_lit = Literal::string(&derivation_text);
    let derivation_doc = format!(" ```text\n{derivation_text} ```");
    let unknown_list = unknowns
        .iter()
        .map(|u| format!("`{u}`"))
        .collect::<Vec<_>>()
        .join(", ");
    let ctrl_doc = format!(
        " Adaptive backstepping controller for [`{plant}`] with tuning functions (Krstić, \
         Kanellakopoulos & Kokotović 1995, §4.2, Table 4.1), derived at compile time by \
         `#[backstepping(unknown(..))]`. It estimates the unknown fields {unknown_list} online: \
         [`theta_hat`](Self::theta_hat) starts at the plant's values and moves at θ̂̇ = Γτ_n \
         ([`adaptation`](Self::adaptation)) on every [`step`](Self::step).\n\n \
         ```text\n ẋ_i = f_i + φ_iᵀθ + g_i x_{{i+1}},  z_1 = x_1 − yd_0,  z_{{i+1}} = x_{{i+1}} − α_i,\n \
         w_i = φ_i − Σ_{{k<i}} ∂α_{{i−1}}/∂x_k φ_k,  τ_i = τ_{{i−1}} + w_i z_i,\n \
         α_i = (−k_i z_i − g_{{i−1}} z_{{i−1}} − f_i − w_iᵀθ̂ + Σ_k ∂α_{{i−1}}/∂x_k (f_k + g_k x_{{k+1}})\n \
         \u{20}     + Σ_j ∂α_{{i−1}}/∂yd_j yd_{{j+1}} + ∂α_{{i−1}}/∂θ̂ Γτ_i + Σ_{{k=2}}^{{i−1}} z_k ∂α_{{k−1}}/∂θ̂ Γw_i) / g_i,\n \
         u = α_n,  θ̂̇ = Γτ_n,  V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j,  V̇ = −Σ k_i z_i²\n ```\n\n \
         `yd[k]` is the k-th time derivative of the reference ({} entries); `gains` are k_1..k_{n} > 0 \
         and `gamma` γ_1..γ_{np} > 0 (Γ = diag γ), all changeable at run time. The certificate \
         V̇ + Σ k_i z_i² ≡ 0 (for every θ and θ̂, with θ̂̇ = Γτ_n) was checked when the macro ran. \
         `smc_runtime::Linearization` gives `smc_sim::sampled` the exact Jacobians of the loop with \
         θ̂ as its internal state (Q = {np}, `q = θ̂` in the order of `unknown(..)`, updated as \
         [`step`](Self::step) does, θ̂ + dt·Γτ_n): those of the unprojected law, valid while θ̂ is \
         inside the bounds of [`set_bounds`](Self::set_bounds). An estimate whose regressors vanish \
         at the operating point (a friction at rest) is a neutral mode there (the sampled loop has \
         the eigenvalue 1 at every dt): the loop is stable but not asymptotically, and \
         `smc_sim::sampled::max_stable_period` says 0. \
         The derivation:\n\n{derivation_doc}",
        n + 1
    );
    let x_ty = quote!(&[#f; #nn]);
    let yd_ty = quote!(&[#f; #n1]);
    let p_ty = quote!([#f; #pp]);
    let (finite, v, j) = (local("finite"), local("v"), local("j"));
    let (tau, frozen, on, any, changed, out, th) = (
        local("tau"),
        local("frozen"),
        local("on"),
        local("any"),
        local("changed"),
        local("out"),
        local("th"),
    );
    let (lo, hi, gk, res) = (local("lo"), local("hi"), local("gk"), local("res"));
    let (apply, settled, next) = (local("apply"), local("settled"), local("next"));
    let (evaluated, first) = (local("evaluated"), local("first"));
    let eps = quote!(<#f>::EPSILON);
    let bind_common = quote! {
        let #gains = &self.gains;
        let #theta_hat = &self.theta_hat;
    };
    // Constant input gains need no run-time check.
    let gain_check = if varying.is_empty() {
        quote!()
    } else {
        quote! {
            let #gk = self.input_gains(#x);
            #(
                if !(#gk[#gain_slot] > self.min_gain || #gk[#gain_slot] < -self.min_gain) {
                    return ::core::result::Result::Err(::smc_runtime::ControlError::SingularGain { index: #gain_index });
                }
            )*
        }
    };
    let bad = local("bad");
    let gains_test = super::gain_test(
        &quote!(self.gains),
        n,
        &bad,
        &quote!(return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #bad + 1 });),
    );
    let gamma_test = super::gain_test(
        &quote!(self.gamma),
        m.unknowns.len(),
        &bad,
        &quote!(return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #nn + #bad + 1 });),
    );
    let check_inputs = quote! {
        #gains_test
        #gamma_test
        let mut #finite = true;
        for #v in #x.iter().chain(#yd.iter()) {
            #finite &= #v.is_finite();
        }
        if !#finite {
            return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteInput);
        }
        #gain_check
    };
    let clamp = |value: TokenStream, lo: TokenStream, hi: TokenStream| {
        quote! {{
            // max(lo) then min(hi): with lo > hi the component is held at hi, as documented.
            let #th = #value;
            let #th = if #th < #lo { #lo } else { #th };
            if #th > #hi { #hi } else { #th }
        }}
    };
    let clamp_theta = clamp(
        quote!(self.theta_hat[#j]),
        quote!(self.lower[#j]),
        quote!(self.upper[#j]),
    );

    let plant_doc = format!(
        " The plant the law was derived for. Its known fields are read at run time; its unknown \
         fields ({unknown_list}) are only the estimate's starting point (see [`Self::reset`]) and the \
         θ of the `LyapunovCertificate` impl."
    );
    let trait_doc = format!(
        " The certificate with θ = the plant's values of the unknown fields (the nominal model, as \
         for every generated controller); [`{ctrl}::lyapunov`] and [`{ctrl}::lyapunov_dot`] take the \
         true θ."
    );
    let plant_items = super::plant::plant_items(m, "backstepping");
    let e = local("e");
    let bind_unprojected = quote! {
        let #gamma = &self.gamma;
        #bind_common
    };
    let linear = linear.emit(m, &b, &ctrl, &bind_unprojected);
    quote! {
        #plant_items

        #[doc = #ctrl_doc]
        #derives
        #vis struct #ctrl {
            #[doc = #plant_doc]
            pub plant: #plant,
            /// Gains k_1..k_n (finite and > 0 for the certificate to prove stability; the
            /// checked calls and [`Self::step`] refuse others with `InvalidGain`).
            pub gains: [#f; #nn],
            /// Adaptation gains γ_1..γ_P, Γ = diag γ (finite and > 0, refused like the gains).
            pub gamma: #p_ty,
            /// The estimate θ̂ of the unknown fields, in the order of `unknown(..)`.
            pub theta_hat: #p_ty,
            /// An input gain with |g_i(x)| at or below this counts as vanishing in the checked
            /// calls and [`Self::step`] (default: the float's ε).
            pub min_gain: #f,
            lower: #p_ty,
            upper: #p_ty,
            last: #f,
            fault: ::core::option::Option<::smc_runtime::ControlError>,
        }

        #allow
        impl #ctrl {
            /// Operations (+ − × ÷, negations, calls) of one evaluation of the law — u and
            /// θ̂̇ = Γτ_n together, after common-subexpression elimination — which is what
            /// [`Self::step`] evaluates (plus the input-gain checks, and up to 2P more
            /// evaluations while θ̂ sits on a face of [`Self::set_bounds`]).
            pub const OPS: usize = #ops;
            /// The derived z_i, w_i, τ_i, α_i, u, θ̂̇, V and V̇, in readable math.
            pub const DERIVATION: &'static str = #derivation_lit;

            /// A controller for `plant` with gains k_1..k_n and adaptation gains γ_1..γ_P;
            /// θ̂ starts at the plant's values of the unknown fields.
            ///
            /// The certificate (V with the ½ Σ θ̃_j²/γ_j term, V̇ = −Σ k_i z_i²) needs every k_i
            /// and γ_j finite and positive. `new` takes any values; [`Self::control`] and
            /// [`Self::adaptation`] compute the formulas with them (no certificate when a gain
            /// is not positive), while the checked calls and [`Self::step`] refuse them with
            /// [`ControlError::InvalidGain { index }`](::smc_runtime::ControlError): index i
            /// (1-based) is `gains[i − 1]` = k_i, n + j is γ_j.
            #[must_use]
            #[inline]
            pub const fn new(plant: #plant, gains: [#f; #nn], gamma: #p_ty) -> Self {
                let theta_hat = [#(plant.#nominal),*];
                Self {
                    plant,
                    gains,
                    gamma,
                    theta_hat,
                    min_gain: #eps,
                    lower: [#neg_inf; #pp],
                    upper: [#inf; #pp],
                    last: #zero,
                    fault: ::core::option::Option::None,
                }
            }

            /// Keeps θ̂ in the box `lo ≤ θ̂ ≤ hi` (parameter projection). θ̂ is moved into the
            /// box now and clamped to it on each [`Self::step`]. A component on a face whose
            /// update points out of the box is frozen: its γ_j is taken as 0 in the law itself
            /// (control, errors and update alike), the set of frozen components being the one
            /// whose own law makes exactly them point out (a fixed point, found in at most P
            /// re-evaluations), or else the largest set whose members all still point out. The
            /// law evaluated with the frozen gains satisfies
            /// `V̇ = −Σ k_i z_i² + Σ_frozen (θ_j − θ̂_j) τ_{n,j}` (checked as an identity when the
            /// macro ran), so V̇ ≤ −Σ k_i z_i² whenever θ is in the box. Where no fixed point
            /// exists (rare) a free component on a face may point out; `step` clamps it. The
            /// errors z_i, and so V, depend on which components are frozen: they jump when the
            /// set changes. While θ̂ is inside the box the law is the unbounded one; on a face it
            /// costs up to 2P + 1 evaluations of the law. A component with `lo_j > hi_j` is held
            /// at `hi_j`.
            pub fn set_bounds(&mut self, #lo: #p_ty, #hi: #p_ty) {
                self.lower = #lo;
                self.upper = #hi;
                for #j in 0..#pp {
                    self.theta_hat[#j] = #clamp_theta;
                }
            }

            /// Removes the bounds of [`Self::set_bounds`].
            pub fn clear_bounds(&mut self) {
                self.lower = [#neg_inf; #pp];
                self.upper = [#inf; #pp];
            }

            /// The bounds `(lo, hi)` of [`Self::set_bounds`] (±∞ when none are set).
            #[must_use]
            pub fn bounds(&self) -> (#p_ty, #p_ty) {
                (self.lower, self.upper)
            }

            #[doc(hidden)]
            fn __smc_law(&self, #x: #x_ty, #yd: #yd_ty, #gamma: &#p_ty) -> (#f, #p_ty, #p_ty) {
                #bind_common
                #l_stmts
                (#l_u, [#(#l_rate),*], [#(#l_tau),*])
            }

            /// Which components of θ̂ are on a face of the box, `None` when none is (always
            /// without bounds).
            #[doc(hidden)]
            #[inline]
            fn __smc_on_faces(&self) -> ::core::option::Option<[bool; #pp]> {
                let mut #on = [false; #pp];
                let mut #any = false;
                for #j in 0..#pp {
                    #on[#j] = self.theta_hat[#j] >= self.upper[#j] || self.theta_hat[#j] <= self.lower[#j];
                    #any |= #on[#j];
                }
                if #any { ::core::option::Option::Some(#on) } else { ::core::option::Option::None }
            }

            /// The projection for the components `on` a face, given the law at γ (`first`):
            /// the effective adaptation gains (γ with the frozen components at 0) and the law
            /// evaluated at them — the last evaluation of the search when it was for the final
            /// set, so that the law is not evaluated once more for the result.
            #[doc(hidden)]
            fn __smc_freeze(&self, #x: #x_ty, #yd: #yd_ty, #on: &[bool; #pp], #first: (#f, #p_ty, #p_ty)) -> (#p_ty, (#f, #p_ty, #p_ty)) {
                // Points out of the box: on the upper bound moving up, or on the lower moving down.
                let #out = |#j: usize, #tau: &#p_ty| -> bool {
                    let #v = self.gamma[#j] * #tau[#j];
                    (self.theta_hat[#j] >= self.upper[#j] && #v > #zero)
                        || (self.theta_hat[#j] <= self.lower[#j] && #v < #zero)
                };
                // Effective gains with the frozen components at 0.
                let #apply = |#frozen: &[bool; #pp]| -> #p_ty {
                    let mut #gamma = self.gamma;
                    for #j in 0..#pp {
                        if #frozen[#j] {
                            #gamma[#j] = #zero;
                        }
                    }
                    #gamma
                };
                let mut #frozen = [false; #pp];
                for #j in 0..#pp {
                    #frozen[#j] = #on[#j] && #out(#j, &#first.2);
                }
                if !#frozen.iter().any(|#v| *#v) {
                    return (self.gamma, #first);
                }
                // The set the law in `#res` was evaluated for.
                let mut #res = #first;
                let mut #evaluated = [false; #pp];
                // 1. The frozen set is the set of components on a face whose update, with the
                //    law evaluated for that set, points out: iterate to that fixed point.
                let mut #settled = false;
                for _ in 0..#pp {
                    #res = self.__smc_law(#x, #yd, &#apply(&#frozen));
                    #evaluated = #frozen;
                    let mut #next = [false; #pp];
                    for #j in 0..#pp {
                        #next[#j] = #on[#j] && #out(#j, &#res.2);
                    }
                    if #next == #frozen {
                        #settled = true;
                        break;
                    }
                    #frozen = #next;
                }
                // 2. Without a fixed point, keep only frozen components that still point out
                //    (what V̇ ≤ −Σ k z² needs; `step` clamps the others). Each pass unfreezes at
                //    least one component or ends the search.
                if !#settled {
                    for _ in 0..#pp {
                        #res = self.__smc_law(#x, #yd, &#apply(&#frozen));
                        #evaluated = #frozen;
                        let mut #changed = false;
                        for #j in 0..#pp {
                            if #frozen[#j] && !#out(#j, &#res.2) {
                                #frozen[#j] = false;
                                #changed = true;
                            }
                        }
                        if !#changed {
                            break;
                        }
                    }
                }
                let #gamma = #apply(&#frozen);
                if #evaluated != #frozen {
                    #res = self.__smc_law(#x, #yd, &#gamma);
                }
                (#gamma, #res)
            }

            /// The effective adaptation gains: γ, with the components frozen by the
            /// projection set to 0.
            #[doc(hidden)]
            #[inline]
            fn __smc_gamma(&self, #x: #x_ty, #yd: #yd_ty) -> #p_ty {
                match self.__smc_on_faces() {
                    ::core::option::Option::None => self.gamma,
                    ::core::option::Option::Some(#on) => {
                        self.__smc_freeze(#x, #yd, &#on, self.__smc_law(#x, #yd, &self.gamma)).0
                    }
                }
            }

            /// The effective adaptation gains of the projection and the law (u, θ̂̇, τ_n) at them.
            #[doc(hidden)]
            #[inline]
            fn __smc_projected(&self, #x: #x_ty, #yd: #yd_ty) -> (#p_ty, (#f, #p_ty, #p_ty)) {
                let #first = self.__smc_law(#x, #yd, &self.gamma);
                match self.__smc_on_faces() {
                    ::core::option::Option::None => (self.gamma, #first),
                    ::core::option::Option::Some(#on) => self.__smc_freeze(#x, #yd, &#on, #first),
                }
            }

            /// The control `u = α_n(x, yd, θ̂)` at the current estimate.
            ///
            /// Where an input gain `g_i(x)` vanishes the law divides by zero and returns ±∞ or
            /// NaN, as IEEE 754 division does; non-finite input propagates. Use
            /// [`Self::control_checked`] to be told instead.
            #[inline]
            #[must_use]
            pub fn control(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
                self.__smc_projected(#x, #yd).1.0
            }

            /// The update law θ̂̇ = Γτ_n(x, yd, θ̂) at the current estimate (with the projection's
            /// frozen components at 0 when [`Self::set_bounds`] is in force).
            #[inline]
            #[must_use]
            pub fn adaptation(&self, #x: #x_ty, #yd: #yd_ty) -> #p_ty {
                self.__smc_projected(#x, #yd).1.1
            }

            /// [`Self::control`] and [`Self::adaptation`] together, or why they cannot be
            /// computed: a gain k_i or γ_j that is not finite and positive
            /// (`InvalidGain { index }`, index i or n + j; checked first), non-finite `x` or
            /// `yd` (`NonFiniteInput`), an input gain with |g_i(x)| ≤
            /// [`min_gain`](Self::min_gain) (`SingularGain { index: i }`), or a result that
            /// overflowed (`NonFiniteOutput`).
            #[inline]
            pub fn law_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<(#f, #p_ty), ::smc_runtime::ControlError> {
                #check_inputs
                let #res = self.__smc_projected(#x, #yd).1;
                let mut #finite = #res.0.is_finite();
                for #v in #res.1.iter() {
                    #finite &= #v.is_finite();
                }
                if #finite {
                    ::core::result::Result::Ok((#res.0, #res.1))
                } else {
                    ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteOutput)
                }
            }

            /// [`Self::control`], or why it cannot be computed (see [`Self::law_checked`]).
            #[inline]
            pub fn control_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<#f, ::smc_runtime::ControlError> {
                self.law_checked(#x, #yd).map(|#res| #res.0)
            }

            /// [`Self::adaptation`], or why it cannot be computed (see [`Self::law_checked`]).
            #[inline]
            pub fn adaptation_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<#p_ty, ::smc_runtime::ControlError> {
                self.law_checked(#x, #yd).map(|#res| #res.1)
            }

            /// One sample: the control of the sample ([`Self::law_checked`]), then θ̂ advanced
            /// over `dt` by forward Euler, `θ̂ ← θ̂ + dt·θ̂̇`, and clamped to the bounds of
            /// [`Self::set_bounds`]. On an error the last good control is held (0 before the
            /// first), θ̂ is not advanced and the error is kept in [`Self::fault`]; with a `dt`
            /// that is not finite and positive the control is returned, θ̂ is not advanced
            /// and the fault is `InvalidStep`.
            #[inline]
            pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, #dt: #f) -> #f {
                match self.law_checked(#x, #yd) {
                    ::core::result::Result::Ok((#u, #rate)) => {
                        self.last = #u;
                        if #dt.is_finite() && #dt > #zero {
                            for #j in 0..#pp {
                                self.theta_hat[#j] += #dt * #rate[#j];
                                self.theta_hat[#j] = #clamp_theta;
                            }
                            self.fault = ::core::option::Option::None;
                        } else {
                            self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidStep);
                        }
                        #u
                    }
                    ::core::result::Result::Err(#e) => {
                        self.fault = ::core::option::Option::Some(#e);
                        self.last
                    }
                }
            }

            /// Why the last [`Self::step`] held its output or did not adapt, if it did.
            #[must_use]
            pub fn fault(&self) -> ::core::option::Option<::smc_runtime::ControlError> {
                self.fault
            }

            /// θ̂ back to the plant's values of the unknown fields (inside the bounds, if any),
            /// and forgets the held output and the fault. Gains and bounds are kept.
            pub fn reset(&mut self) {
                self.theta_hat = [#(self.plant.#nominal),*];
                for #j in 0..#pp {
                    self.theta_hat[#j] = #clamp_theta;
                }
                self.last = #zero;
                self.fault = ::core::option::Option::None;
            }

            /// Tracking errors z_1..z_n (at the current θ̂).
            #[must_use]
            #[inline]
            pub fn errors(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nn] {
                let #gamma = &self.__smc_gamma(#x, #yd);
                #bind_common
                #e_stmts
                [#(#e_out),*]
            }

            /// Virtual controls α_1..α_{n−1} (at the current θ̂).
            #[must_use]
            #[inline]
            pub fn virtual_controls(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nm1] {
                let #gamma = &self.__smc_gamma(#x, #yd);
                #bind_common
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

            /// `V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j` for the true parameters `theta` (in the
            /// order of `unknown(..)`).
            #[must_use]
            #[inline]
            pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty, #theta: &#p_ty) -> #f {
                let #gamma = &self.__smc_gamma(#x, #yd);
                let #weight = &self.gamma;
                #bind_common
                #ly_stmts
                #ly_out
            }

            /// `V̇` along the plant with the true parameters `theta`, input `u` and θ̂ moving at
            /// [`Self::adaptation`]`(x, yd)`: equal to −Σ k_i z_i² when `u = control(x, yd)`, for
            /// any θ and θ̂ (at most that when the projection has frozen a component and θ is
            /// inside the bounds).
            #[must_use]
            #[inline]
            pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: #f, #theta: &#p_ty) -> #f {
                let (#gamma, (_, #rate, _)) = self.__smc_projected(#x, #yd);
                let (#gamma, #rate) = (&#gamma, &#rate);
                let #weight = &self.gamma;
                #bind_common
                #ld_stmts
                #ld_out
            }

            /// The plant's values of the unknown fields (the "nominal" θ of the runtime
            /// traits).
            #[doc(hidden)]
            fn __smc_nominal(&self) -> #p_ty {
                [#(self.plant.#nominal),*]
            }
        }

        impl ::smc_runtime::Controller<#nn, #n1> for #ctrl {
            type Float = #f;
            type Input = #f;
            #[inline]
            fn step(&mut self, #x: &[#f; #nn], #yd: &[#f; #n1], #dt: #f) -> #f {
                <#ctrl>::step(self, #x, #yd, #dt)
            }
            #[inline]
            fn reset(&mut self) {
                <#ctrl>::reset(self);
            }
        }

        #[doc = #trait_doc]
        impl ::smc_runtime::LyapunovCertificate<#nn, #n1> for #ctrl {
            type Float = #f;
            type Input = #f;
            #[inline]
            fn lyapunov(&self, #x: &[#f; #nn], #yd: &[#f; #n1]) -> #f {
                <#ctrl>::lyapunov(self, #x, #yd, &self.__smc_nominal())
            }
            #[inline]
            fn lyapunov_dot(&self, #x: &[#f; #nn], #yd: &[#f; #n1], #u: #f) -> #f {
                <#ctrl>::lyapunov_dot(self, #x, #yd, #u, &self.__smc_nominal())
            }
        }

        #linear
    }
}
