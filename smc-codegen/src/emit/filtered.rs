//! `PBackstepping` for `method = dsc` and `method = command_filter`: a stateful controller
//! owning one runtime filter per virtual control.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{Id, Sym, definitions, fresh_name};

use super::{Bindings, allow_lints, body, float_ty, local, mirrored_derives};
use crate::design::filtered::{Filtered, FilteredLaw, Method};
use crate::model::Model;

/// Readable derivation text, as definitions that `smc_symbolic::math` reads back: the
/// errors, virtual controls, u (under the input's name), V, and V̇ along the model under u
/// with the filter states moving as the design says.
pub fn derivation(m: &mut Model, f: &Filtered) -> String {
    let n = f.running.z.len();
    let uname = m.inputs[0].ident.to_string();
    let cf = f.method == Method::CommandFilter;
    let mut arrays: Vec<(&str, &[Sym])> = vec![
        ("yd", &f.yd),
        ("gains", &f.k),
        ("xc", &f.syms.xc),
        ("rate", &f.syms.rate),
    ];
    if cf {
        arrays.push(("xi", &f.syms.xi));
    }
    let mut text = super::given(m, &arrays, &[]);
    text.push_str(match f.method {
        Method::Dsc => {
            "// dynamic surface control (Swaroop et al. 2000): xc = [x₂ᶜ, …] are first-order filters of \
             α₁, …, rate = [τ₂⁻¹, …] their reciprocal time constants: ẋ_{i+1}ᶜ = τ_{i+1}⁻¹·(α_i − x_{i+1}ᶜ)\n"
        }
        Method::CommandFilter => {
            "// command-filtered backstepping (Farrell et al. 2009): (xc, rate) = command filters \
             of α₁, … and their rates ẋ_{i+1}ᶜ; xi = [ξ₁, …, ξ_n] with ξ̇_i = −k_i·ξ_i + g_i·ξ_{i+1} + \
             g_i·(x_{i+1}ᶜ − α_i) and ξ̇_n = −k_n·ξ_n + g_n·(u − u⁰), u the input applied (after any \
             limit), u⁰ the law's; V̇ holds whatever input is applied\n"
        }
    });
    let g = &mut m.graph;
    let law = &f.running;
    let sub = smc_symbolic::subscript;
    let mut roots: Vec<(String, Id)> = Vec::new();
    for i in 0..n {
        roots.push((format!("z{}", sub(i + 1)), law.z[i]));
        if cf && i + 1 < n {
            roots.push((format!("v{}", sub(i + 1)), law.v[i]));
        }
        if i + 1 < n {
            roots.push((format!("α{}", sub(i + 1)), law.alpha[i]));
        }
    }
    roots.push((uname, law.u));
    roots.push((fresh_name(g, "V"), law.v_fn));
    // Under the law: the certificate the macro checked.
    let vdot = crate::design::filtered::claimed_v_dot(g, f);
    roots.push((fresh_name(g, "V̇"), vdot));
    text.push_str(&definitions(g, &roots));
    text
}

/// The outputs of the law's program in `step`: `u`, the virtual controls `α_1..α_{n−1}` (the
/// filters' inputs) and the input gains `g_1..g_n` (checked at run time). Its op count is `OPS`.
pub fn step_roots(l: &FilteredLaw) -> Vec<Id> {
    let mut r = vec![l.u];
    r.extend(&l.alpha);
    r.extend(&l.g);
    r
}

/// Generates the filtered controller (the plant items are emitted by the caller).
pub fn expand(m: &mut Model, f: &Filtered) -> TokenStream {
    let derivation_text = derivation(m, f);
    let xsyms: Vec<_> = m.states.iter().map(|s| s.sym).collect();
    let linear = super::linearization::FilteredLin::derive(&mut m.graph, &xsyms, f);
    let m = &*m;
    let g = &m.graph;
    let n = m.states.len();
    let plant = &m.item.ident;
    let vis = &m.item.vis;
    let ctrl = format_ident!("{}Backstepping", plant);
    let fl = float_ty(m.float);
    let ft = fl.tokens();
    let nn = Literal::usize_unsuffixed(n);
    let n1 = Literal::usize_unsuffixed(n + 1);
    let nm1 = Literal::usize_unsuffixed(n - 1);
    let zero = fl.literal(0.0);
    let (x, yd, u, dt) = (local("x"), local("yd"), local("u"), local("dt"));
    let (gains, xc, rate, xi) = (local("gains"), local("xc"), local("rate"), local("xi"));
    let filters_v = local("filters");
    let (iv, tau, st, start_v) = (local("i"), local("tau"), local("st"), local("start"));
    let yd_names: Vec<syn::Ident> = (0..=n).map(|i| local(&format!("yd{i}"))).collect();
    let k_names: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("k{i}"))).collect();
    let xc_names: Vec<syn::Ident> = (2..=n).map(|i| local(&format!("xc{i}"))).collect();
    let rate_names: Vec<syn::Ident> = (2..=n).map(|i| local(&format!("rate{i}"))).collect();
    let xi_names: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("xi{i}"))).collect();

    let mut b = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut b);
    b.array(&yd, &f.yd, &yd_names);
    b.array(&gains, &f.k, &k_names);
    b.array_by_value(&xc, &f.syms.xc, &xc_names);
    b.array_by_value(&rate, &f.syms.rate, &rate_names);
    if f.method == Method::CommandFilter {
        b.array_by_value(&xi, &f.syms.xi, &xi_names);
    }
    super::plant::bind_params(m, &mut b, &quote!(self.plant));

    let prog = |law: &FilteredLaw, roots: &dyn Fn(&FilteredLaw) -> Vec<Id>| {
        body(g, &roots(law), &b, m.float)
    };
    let run = prog(&f.running, &step_roots);
    let start = prog(&f.start, &step_roots);
    let ops = Literal::usize_unsuffixed(run.ops);
    let errs = prog(&f.running, &|l| l.z.clone());
    let comp = prog(&f.running, &|l| l.v.clone());
    let lyap = prog(&f.running, &|l| vec![l.v_fn]);
    let ldot = prog(&f.running, &|l| vec![l.v_dot]);

    let (filter_ty, filter_doc, read_state, xi_field, xi_init, xi_reset) = match f.method {
        Method::Dsc => (
            quote!(::smc_runtime::filter::FirstOrderFilter<#ft>),
            " First-order filters `τ ẋ_c + x_c = α` (one per virtual control, x_2..x_n), discretised exactly at each step's `dt` (`smc_runtime::filter::FirstOrderFilter`).",
            quote! {
                let mut #xc = [#zero; #nm1];
                let mut #rate = [#zero; #nm1];
                for #iv in 0..#nm1 {
                    #xc[#iv] = #filters_v[#iv].output();
                    let #tau = #filters_v[#iv].time_constant();
                    // τ ≤ 0 is a pass-through filter: no derivative information.
                    #rate[#iv] = if #tau > #zero { 1.0 / #tau } else { #zero };
                }
            },
            quote!(),
            quote!(),
            quote!(),
        ),
        Method::CommandFilter => (
            quote!(::smc_runtime::filter::CommandFilter<#ft>),
            " Second-order command filters (one per virtual control, x_2..x_n), with optional magnitude and rate limits (`smc_runtime::filter::CommandFilter`).",
            quote! {
                let mut #xc = [#zero; #nm1];
                let mut #rate = [#zero; #nm1];
                for #iv in 0..#nm1 {
                    let #st = #filters_v[#iv].state();
                    #xc[#iv] = #st.value;
                    #rate[#iv] = #st.derivative;
                }
            },
            quote!(xi: [#ft; #nn],),
            quote!(xi: [#zero; #nn],),
            quote!(self.xi = [#zero; #nn];),
        ),
    };

    // The design parameters the certificate needs finite and positive: the gains, then each
    // filter's τ (DSC) or ω_n and ζ (command filter), numbered as `ControlError::InvalidGain`
    // documents.
    let (bad, wn, ze) = (local("bad"), local("wn"), local("ze"));
    let invalid = |index: TokenStream| {
        quote! {
            self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidGain { index: #index });
            return self.last;
        }
    };
    let gains_bad = invalid(quote!(#bad + 1));
    // Unrolled, one branch on the good path; the loop finds which parameter only off it.
    let fidx: Vec<Literal> = (0..n - 1).map(Literal::usize_unsuffixed).collect();
    let filter_check = match f.method {
        Method::Dsc => {
            let tau_bad = invalid(quote!(#nn + #iv + 1));
            quote! {
                if !(#(::smc_runtime::Float::is_finite_positive(self.filters[#fidx].time_constant()))&*) {
                    for #iv in 0..#nm1 {
                        let #tau = self.filters[#iv].time_constant();
                        if !::smc_runtime::Float::is_finite_positive(#tau) {
                            #tau_bad
                        }
                    }
                }
            }
        }
        Method::CommandFilter => {
            let wn_bad = invalid(quote!(#nn + 2 * #iv + 1));
            let ze_bad = invalid(quote!(#nn + 2 * #iv + 2));
            quote! {
                if !(#(::smc_runtime::Float::is_finite_positive(self.filters[#fidx].parameters().0)
                    & ::smc_runtime::Float::is_finite_positive(self.filters[#fidx].parameters().1))&*) {
                    for #iv in 0..#nm1 {
                        let (#wn, #ze) = self.filters[#iv].parameters();
                        if !::smc_runtime::Float::is_finite_positive(#wn) {
                            #wn_bad
                        }
                        if !::smc_runtime::Float::is_finite_positive(#ze) {
                            #ze_bad
                        }
                    }
                }
            }
        }
    };
    let gains_test = super::gain_test(&quote!(self.gains), n, &bad, &gains_bad);
    let check_params = quote! {
        #gains_test
        #filter_check
    };
    let (r_s, r_o) = (&run.stmts, &run.outputs);
    let (s_s, s_o) = (&start.stmts, &start.outputs);
    let r_u = &r_o[0];
    let r_alpha = &r_o[1..n];
    let r_g = &r_o[n..];
    let s_u = &s_o[0];
    let s_alpha = &s_o[1..n];
    let alpha_locals: Vec<syn::Ident> = (1..n).map(|i| local(&format!("alpha{i}"))).collect();
    let g_locals: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("g{i}"))).collect();
    let gain_index: Vec<Literal> = (1..=n).map(Literal::usize_unsuffixed).collect();
    let eps = {
        let ft = float_ty(m.float).tokens();
        quote!(<#ft>::EPSILON)
    };
    let idx: Vec<Literal> = (0..n - 1).map(Literal::usize_unsuffixed).collect();
    let bind_gains = quote!(let #gains = &self.gains;);
    let applied = local("u_applied");
    let xi_update = if f.method == Method::CommandFilter {
        // Implicit Euler on the upper-triangular ξ system, from ξ_n (driven by the actuator's
        // deficit u − u⁰) down to ξ_1: unconditionally stable for any dt.
        let ln = Literal::usize_unsuffixed(n - 1);
        let gn = &g_locals[n - 1];
        let top = quote! {
            self.xi[#ln] = (self.xi[#ln] + #dt * #gn * (#applied - #u)) / (1.0 + #dt * self.gains[#ln]);
        };
        let rev: Vec<usize> = (0..n - 1).rev().collect();
        let stmts: Vec<TokenStream> = rev
            .iter()
            .map(|&i| {
                let li = Literal::usize_unsuffixed(i);
                let a = &alpha_locals[i];
                let gi = &g_locals[i];
                let next = {
                    let ln = Literal::usize_unsuffixed(i + 1);
                    quote!(self.xi[#ln])
                };
                quote! {
                    self.xi[#li] = (self.xi[#li] + #dt * #gi * (#next + (#xc[#li] - #a))) / (1.0 + #dt * self.gains[#li]);
                }
            })
            .collect();
        quote!(#top #(#stmts)*)
    } else {
        quote!()
    };
    let xi_local = if f.method == Method::CommandFilter {
        quote!(let #xi = self.xi;)
    } else {
        quote!()
    };
    let derives = mirrored_derives(m);
    let allow = allow_lints();
    let derivation_lit = Literal::string(&derivation_text);
    let derivation_doc = format!(" ```text\n{derivation_text} ```");
    let (method_name, cite, bound) = match f.method {
        Method::Dsc => (
            "dynamic surface control",
            "Swaroop, Hedrick, Yip & Gerdes, IEEE TAC 45(10), 2000",
            "V = ½ Σ z_i² decreases wherever ‖z‖ > ‖(g_i (x_{i+1,c} − α_i))‖ / min k_i: the filter lag \
             (of order τ·|α̇|) sets the size of the ball the tracking errors settle in",
        ),
        Method::CommandFilter => (
            "command-filtered backstepping",
            "Farrell, Polycarpou, Sharma & Dong, IEEE TAC 54(6), 2009",
            "V = ½ Σ v_i² of the compensated errors v_i = z_i − ξ_i obeys V̇ = −Σ k_i v_i² exactly; \
             the tracking errors differ by ξ, driven by the filter errors: \
             |ξ_i| ≤ sup|g_i|·(|ξ_{i+1}| + |x_{i+1,c} − α_i|)/k_i",
        ),
    };
    let q_doc = match f.method {
        Method::Dsc => format!("q = [x_{{2,c}}..x_{{{n},c}}] (Q = {})", n - 1),
        Method::CommandFilter => format!(
            "q = [x_{{2,c}}..x_{{{n},c}}, ẋ_{{2,c}}..ẋ_{{{n},c}}, ξ_1..ξ_{n}] (Q = {})",
            3 * (n - 1) + 1
        ),
    };
    let ctrl_doc = format!(
        " Backstepping controller for [`{plant}`] by {method_name} ({cite}), derived at compile time by \
         `#[backstepping(method = ..)]`.\n\n No analytic α̇: each virtual control passes a filter whose output and \
         derivative replace it at the next level, so the law costs O(n) operations. The filters' \
         derivatives are themselves differentiators of the virtual controls (bandwidth 1/τ or ω_n per \
         level), so fast filters pass measurement noise to the control, growing with the order: the \
         analytic law evaluates α̇ from the model and differentiates no signal. Only `yd[0]` and `yd[1]` (the reference and its rate) are read; `yd` keeps the \
         analytic layout of {} entries so the variants are interchangeable. {bound}.\n\n \
         `smc_runtime::Linearization` (for `smc_sim::sampled`) sees the internal states {q_doc}.\n\n The derivation:\n\n{derivation_doc}",
        n + 1
    );
    let (e_s, e_o) = (&errs.stmts, &errs.outputs);
    let (c_s, c_o) = (&comp.stmts, &comp.outputs);
    let (l_s, l_o) = (&lyap.stmts, &lyap.outputs[0]);
    let (d_s, d_o) = (&ldot.stmts, &ldot.outputs[0]);
    let x_ty = quote!(&[#ft; #nn]);
    let yd_ty = quote!(&[#ft; #n1]);
    let (finite, q) = (local("finite"), local("q"));
    // Only yd[0] and yd[1] are read: a NaN in an unused entry is no fault.
    let check_inputs = quote! {
        let mut #finite = #yd[0].is_finite() && #yd[1].is_finite();
        for #q in #x.iter() {
            #finite &= #q.is_finite();
        }
    };
    let _ = (&u, &xi_field);

    let impls = super::trait_impls(&quote!(), &quote!(#ctrl), n, n + 1, m.float, &ft);
    let prelude = quote! {
        #bind_gains
        let #filters_v = self.filters_now(#x, #yd);
        #read_state
        #xi_local
    };
    let linear = linear.emit(m, &b, &ctrl, &prelude);
    quote! {
        #[doc = #ctrl_doc]
        #derives
        #vis struct #ctrl {
            /// The nominal plant the law was derived for (its parameters are read at run time).
            pub plant: #plant,
            /// Gains k_1..k_n (finite and > 0; [`Self::step`] refuses others with
            /// `InvalidGain`).
            pub gains: [#ft; #nn],
            #[doc = #filter_doc]
            pub filters: [#filter_ty; #nm1],
            /// An input gain g_i with |g_i(x)| at or below this counts as vanishing (default:
            /// the float's ε; set it in the units of your g_i, or 0 for exact zeros only).
            pub min_gain: #ft,
            /// Magnitude and rate limits on the input [`Self::step`] returns (none by default).
            pub input_limit: ::smc_runtime::InputLimit<#ft>,
            #xi_field
            started: bool,
            last: #ft,
            fault: ::core::option::Option<::smc_runtime::ControlError>,
        }

        #allow

        impl #ctrl {
            /// Operations (+ − × ÷, negations, calls) of the law in [`Self::step`] after
            /// common-subexpression elimination (the filters' updates come on top).
            pub const OPS: usize = #ops;
            /// The derived errors, virtual controls, u, V and V̇, in readable math.
            pub const DERIVATION: &'static str = #derivation_lit;

            /// A controller for `plant` with gains k_1..k_n and one filter per virtual control.
            /// The filters start at rest at the virtual controls (clamped by any magnitude
            /// limit) at the first [`Self::step`]; [`Self::control`] and the other readers see
            /// that start before it.
            ///
            /// The certificate needs every k_i and every filter parameter (τ of a first-order
            /// filter; ω_n and ζ of a command filter) finite and positive. `new` takes any
            /// values; [`Self::control`] computes the formula with them (no certificate when a
            /// gain is not positive), while [`Self::step`] refuses them, holding its output,
            /// with [`ControlError::InvalidGain { index }`](::smc_runtime::ControlError):
            /// index i (1-based) is `gains[i − 1]` = k_i; then, for filter j = 1..n−1, n + j
            /// is its τ (DSC), or n + 2j − 1 its ω_n and n + 2j its ζ (command filter).
            #[must_use]
            #[inline]
            pub fn new(plant: #plant, gains: [#ft; #nn], filters: [#filter_ty; #nm1]) -> Self {
                Self { plant, gains, filters, min_gain: #eps, input_limit: ::smc_runtime::InputLimit::none(), #xi_init started: false, last: #zero, fault: ::core::option::Option::None }
            }

            /// The control the law gives now, from the filters' current states (before the
            /// first step: the states they will start from). Where an input gain g_i(x)
            /// vanishes it divides by zero (±∞ or NaN).
            #[must_use]
            #[inline]
            pub fn control(&self, #x: #x_ty, #yd: #yd_ty) -> #ft {
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #r_s
                #r_u
            }

            /// The filters as the law sees them now: their states, or before the first step the
            /// states they will start from (at rest at the virtual controls, clamped by any
            /// magnitude limit of a command filter).
            #[inline]
            fn filters_now(&self, #x: #x_ty, #yd: #yd_ty) -> [#filter_ty; #nm1] {
                if self.started {
                    return self.filters;
                }
                #bind_gains
                #s_s
                let #start_v: [#ft; #nm1] = [#(#s_alpha),*];
                let _ = #s_u;
                let mut #filters_v = self.filters;
                for #iv in 0..#nm1 {
                    let _ = #filters_v[#iv].step(#start_v[#iv], 0.0);
                }
                #filters_v
            }

            /// One sample: the law from the filters' states at this sample, then the filters
            /// (and ξ) advanced by `dt` with the virtual controls held. On a design parameter
            /// that is not finite and positive (`InvalidGain`, see [`Self::new`]; checked
            /// first), non-finite `x`,
            /// `yd[0]` or `yd[1]`, a vanishing input gain or overflow, the last good control is
            /// held, nothing is advanced, and the reason is kept in [`Self::fault`]. A `dt`
            /// that is not a finite positive number gives the control of this sample but
            /// advances nothing (`InvalidStep`). The value returned is the law's `u⁰` through
            /// [`input_limit`](Self::input_limit) (magnitude, then rate); the command filter's
            /// ξ_n integrates the difference `u − u⁰`, so its certificate survives the limit.
            #[inline]
            pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, #dt: #ft) -> #ft {
                #check_params
                #check_inputs
                if !#finite {
                    self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteInput);
                    return self.last;
                }
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #r_s
                let #u: #ft = #r_u;
                #( let #alpha_locals: #ft = #r_alpha; )*
                #( let #g_locals: #ft = #r_g; )*
                #(
                    if !(#g_locals > self.min_gain || #g_locals < -self.min_gain) {
                        self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::SingularGain { index: #gain_index });
                        return self.last;
                    }
                )*
                if !(#u.is_finite() #( && #alpha_locals.is_finite() )*) {
                    self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteOutput);
                    return self.last;
                }
                let #applied: #ft = self.input_limit.apply(#u, #dt);
                self.filters = #filters_v;
                self.started = true;
                self.last = #applied;
                if !(#dt > 0.0 && #dt.is_finite()) {
                    self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidStep);
                    return #applied;
                }
                #xi_update
                #( let _ = self.filters[#idx].step(#alpha_locals, #dt); )*
                self.fault = ::core::option::Option::None;
                #applied
            }

            /// Why the last [`Self::step`] held its output or advanced nothing, if it did
            /// (`SingularGain { index: i }` for a vanishing g_i, `InvalidStep` for an unusable
            /// `dt`, `InvalidGain { index }` for a design parameter that is not finite and
            /// positive).
            #[must_use]
            pub fn fault(&self) -> ::core::option::Option<::smc_runtime::ControlError> {
                self.fault
            }

            /// Forgets the filters' states, ξ, the held output and the fault.
            pub fn reset(&mut self) {
                for #iv in 0..#nm1 {
                    self.filters[#iv].reset();
                }
                #xi_reset
                self.input_limit.reset();
                self.started = false;
                self.last = #zero;
                self.fault = ::core::option::Option::None;
            }

            /// Tracking errors z_i = x_i − x_{i,c} (x_{1,c} = yd_0).
            #[must_use]
            #[inline]
            pub fn errors(&self, #x: #x_ty, #yd: #yd_ty) -> [#ft; #nn] {
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #e_s
                [#(#e_o),*]
            }

            /// Compensated errors v_i = z_i − ξ_i (equal to z_i for dynamic surface control).
            #[must_use]
            #[inline]
            pub fn compensated_errors(&self, #x: #x_ty, #yd: #yd_ty) -> [#ft; #nn] {
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #c_s
                [#(#c_o),*]
            }

            /// The filters' outputs x_{2,c}..x_{n,c} (meaningful after the first [`Self::step`]).
            #[must_use]
            #[inline]
            pub fn filter_outputs(&self) -> [#ft; #nm1] {
                let #filters_v = self.filters;
                #read_state
                let _ = #rate;
                #xc
            }

            /// `V` (see the type's documentation).
            #[must_use]
            #[inline]
            pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty) -> #ft {
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #l_s
                #l_o
            }

            /// `V̇` along the model with input `u`, the filter states moving as the design says.
            #[must_use]
            #[inline]
            pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: #ft) -> #ft {
                #bind_gains
                let #filters_v = self.filters_now(#x, #yd);
                #read_state
                #xi_local
                #d_s
                #d_o
            }
        }

        #impls
        #linear
    }
}
