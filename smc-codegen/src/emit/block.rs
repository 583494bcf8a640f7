//! `PBackstepping` for a block strict-feedback plant with M inputs: `control` returns
//! `[F; M]`, the reference is laid out output by output, and the checked variant refuses an
//! input matrix G_i that is singular or ill-conditioned at the state, naming the block.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{Graph, Id, Sym, definitions, fresh_name, subscript};

use super::{Bindings, allow_lints, body, float_ty, local, mirrored_derives};
use crate::design::block::{BlockLaw, BlockStrictFeedback};
use crate::model::Model;

/// Readable derivation text (read back by `smc_symbolic::math`): the blocks, z, α, α̇, det G_i,
/// u, V and V̇ (the certified `−Σ k_i z_i²` under u).
pub fn derivation(m: &mut Model, p: &BlockStrictFeedback, law: &BlockLaw) -> String {
    let (mm, nb) = (p.m, p.x.len());
    let yd: Vec<Sym> = law.yd.iter().flatten().copied().collect();
    let mut text = super::given(m, &[("yd", &yd), ("gains", &law.k)], &[]);
    let g = &mut m.graph;
    let blocks: Vec<String> =
        p.x.iter()
            .map(|b| {
                let names: Vec<&str> = b.iter().map(|&s| g.sym_name(s)).collect();
                format!("[{}]", names.join(", "))
            })
            .collect();
    let inputs: Vec<String> = p.u.iter().map(|&s| g.sym_name(s).to_string()).collect();
    text.push_str(&format!(
        "// block backstepping, {nb} blocks of {mm}: {} with inputs [{}]; z state by state \
         (z₁ = x₁ − yd₀ per output), α_k the virtual control of state {mm} + k, \
         u = G_B⁻¹(−K_B z_B − G_(B−1)ᵀ z_(B−1) − f_B + α̇_(B−1)); the law divides by each det G_i; \
         V̇ is along the model under u\n",
        blocks.join(" "),
        inputs.join(", ")
    ));
    // α_k free of the block of the state it is the virtual control of (state mm + k), which
    // the law's node reads and cancels; α̇_k as the Lie derivative of that form (as for a
    // single input).
    let yd_lists: Vec<&[Sym]> = law.yd.iter().map(Vec::as_slice).collect();
    let forms: Vec<(Id, Id)> = (0..law.alpha.len())
        .map(|i| {
            let block = (mm + i) / mm;
            let next: Vec<Sym> = m.states[block * mm..(block + 1) * mm]
                .iter()
                .map(|s| s.sym)
                .collect();
            super::backstepping::free_forms(m, law.alpha[i], law.alpha_dot[i], &next, &yd_lists)
        })
        .collect();
    let g = &mut m.graph;
    let mut roots: Vec<(String, Id)> = Vec::new();
    for (i, &z) in law.z.iter().enumerate() {
        roots.push((format!("z{}", subscript(i + 1)), z));
    }
    for (i, &(a, ad)) in forms.iter().enumerate() {
        roots.push((format!("α{}", subscript(i + 1)), a));
        roots.push((format!("α̇{}", subscript(i + 1)), ad));
    }
    for (b, &d) in law.det.iter().enumerate() {
        roots.push((format!("detG{}", subscript(b + 1)), d));
    }
    for (u, &e) in inputs.iter().zip(&law.u) {
        roots.push((u.clone(), e));
    }
    roots.push((fresh_name(g, "V"), law.v));
    let vdot = crate::design::backstepping::claimed_v_dot(g, &law.k, &law.z);
    roots.push((fresh_name(g, "V̇"), vdot));
    text.push_str(&definitions(g, &roots));
    text
}

/// The blocks whose input matrix `control_checked` tests at run time (those whose `G_i`
/// depends on the state or the parameters; a constant singular one was refused by the
/// macro), and the roots it evaluates: their entries row by row, block by block, then `u`.
/// Shared by the Rust and C emissions, so both compute the same program.
pub fn checked_blocks(g: &Graph, p: &BlockStrictFeedback, law: &BlockLaw) -> (Vec<usize>, Vec<Id>) {
    let varying: Vec<usize> = (0..p.x.len())
        .filter(|&i| g.as_num(law.det[i]).is_none())
        .collect();
    let mut roots: Vec<Id> = varying
        .iter()
        .flat_map(|&i| p.g[i].iter().flatten().copied())
        .collect();
    roots.extend(&law.u);
    (varying, roots)
}

/// Generates everything but the user's struct.
pub fn expand(m: &mut Model, p: &BlockStrictFeedback, law: &BlockLaw) -> TokenStream {
    let derivation_text = derivation(m, p, law);
    let xsyms: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
    let linear = super::linearization::Analytic::derive(&mut m.graph, &xsyms, &law.u);
    let m = &*m;
    let g = &m.graph;
    let n = m.states.len();
    let mm = p.m;
    let nb = p.x.len();
    let nyd = mm * (nb + 1);
    let plant = &m.item.ident;
    let vis = &m.item.vis;
    let ctrl = format_ident!("{}Backstepping", plant);
    let fl = float_ty(m.float);
    let f = fl.tokens();
    let (nn, nml, nydl, nvl, nbl) = (
        Literal::usize_unsuffixed(n),
        Literal::usize_unsuffixed(mm),
        Literal::usize_unsuffixed(nyd),
        Literal::usize_unsuffixed(n - mm),
        Literal::usize_unsuffixed(nb),
    );
    let (x, yd, u) = (local("x"), local("yd"), local("u"));
    let yd_names: Vec<syn::Ident> = (0..nyd).map(|i| local(&format!("yd{i}"))).collect();
    let k_names: Vec<syn::Ident> = (1..=n).map(|i| local(&format!("k{i}"))).collect();
    let gains_local = local("gains");
    let mut b = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut b);
    let yd_flat: Vec<_> = law.yd.iter().flatten().copied().collect();
    b.array(&yd, &yd_flat, &yd_names);
    b.array(&gains_local, &law.k, &k_names);
    super::plant::bind_params(m, &mut b, &quote!(self.plant));

    let plant_items = super::plant::plant_items(m, "backstepping");
    let control = body(g, &law.u, &b, m.float);
    let (varying, checked_roots) = checked_blocks(g, p, law);
    let checked = body(g, &checked_roots, &b, m.float);
    let errors = body(g, &law.z, &b, m.float);
    let virtuals = body(g, &law.alpha, &b, m.float);
    let all_g: Vec<Id> = p.g.iter().flatten().flatten().copied().collect();
    let matrices = body(g, &all_g, &b, m.float);
    let lyap = body(g, &[law.v], &b, m.float);
    let lyap_dot = body(g, &[law.v_dot], &b, m.float);

    let ops = Literal::usize_unsuffixed(control.ops);
    let derivation_doc = format!(" ```text\n{derivation_text} ```");
    let derivation_lit = Literal::string(&derivation_text);
    let (c_s, c_o) = (&control.stmts, &control.outputs);
    let (ck_s, ck_o) = (&checked.stmts, &checked.outputs);
    let per = mm * mm;
    let ck_checks: Vec<TokenStream> = varying
        .iter()
        .enumerate()
        .map(|(slot, &i)| {
            let entries = &ck_o[slot * per..(slot + 1) * per];
            let rows: Vec<TokenStream> = (0..mm)
                .map(|r| {
                    let row = &entries[r * mm..(r + 1) * mm];
                    quote!([#(#row),*])
                })
                .collect();
            let index = Literal::usize_unsuffixed(i + 1);
            let gm = local(&format!("g{}", i + 1));
            quote! {
                let #gm: [[#f; #nml]; #nml] = [#(#rows),*];
                if !(::smc_runtime::__private::hadamard_ratio_arrays(&#gm) >= self.min_conditioning) {
                    return ::core::result::Result::Err(::smc_runtime::ControlError::SingularGain { index: #index });
                }
            }
        })
        .collect();
    let ck_u = &ck_o[varying.len() * per..];
    let (e_s, e_o) = (&errors.stmts, &errors.outputs);
    let (v_s, v_o) = (&virtuals.stmts, &virtuals.outputs);
    let (g_s, g_o) = (&matrices.stmts, &matrices.outputs);
    let g_blocks: Vec<TokenStream> = (0..nb)
        .map(|i| {
            let rows: Vec<TokenStream> = (0..mm)
                .map(|r| {
                    let row = &g_o[i * per + r * mm..i * per + (r + 1) * mm];
                    quote!([#(#row),*])
                })
                .collect();
            quote!([#(#rows),*])
        })
        .collect();
    let (l_s, l_o) = (&lyap.stmts, &lyap.outputs[0]);
    let (ld_s, ld_o) = (&lyap_dot.stmts, &lyap_dot.outputs[0]);
    let derives = mirrored_derives(m);
    let allow = allow_lints();
    let bind_gains = quote!(let #gains_local = &self.gains;);
    let layout: Vec<String> = m.states[..mm]
        .iter()
        .enumerate()
        .map(|(j, s)| {
            format!(
                "`yd[{}..={}]` = {}_d and its {nb} derivatives",
                j * (nb + 1),
                j * (nb + 1) + nb,
                s.ident
            )
        })
        .collect();
    let ctrl_doc = format!(
        " Multi-input backstepping controller for [`{plant}`] (block strict-feedback form, {nb} blocks of {mm}), \
         derived at compile time by `#[backstepping]`.\n\n The law (Krstić, Kanellakopoulos & Kokotović 1995, \
         §6.1 in vector form, with the cross term):\n\n ```text\n z_1 = x_1 − yd_0,  α_i = G_i⁻¹ (−K_i z_i − \
         G_{{i−1}}ᵀ z_{{i−1}} − f_i + α̇_{{i−1}}),  z_{{i+1}} = x_{{i+1}} − α_i,\n u = α_B,  V = ½ Σ |z_i|²,  V̇ = \
         −Σ z_iᵀ K_i z_i\n ```\n\n `gains` are k_1..k_{n} in state order (K_i = diag of block i's), `yd` is laid \
         out output by output: {}. Where an input matrix G_i is singular the law divides by det G_i = 0 (±∞ or \
         NaN); [`Self::control_checked`] refuses a G_i whose Hadamard ratio |det G_i|/Π‖rows‖ is below \
         [`min_conditioning`](Self::min_conditioning) and names the block. The certificate V̇ + Σ z_iᵀ K_i z_i ≡ 0 \
         was checked when the macro ran. `smc_runtime::Linearization` (no internal state, Q = 0; M inputs) \
         gives `smc_sim::sampled` the exact A, B and ∂u/∂x ([`Self::control_jacobian`]), at the state on \
         the reference of [`Self::reference_state`] or anywhere else. The derivation:\n\n{derivation_doc}",
        layout.join(", ")
    );
    let x_ty = quote!(&[#f; #nn]);
    let yd_ty = quote!(&[#f; #nydl]);
    let u_ty = quote!([#f; #nml]);
    let (finite, q, uo) = (local("finite"), local("q"), local("u_out"));
    let bad = local("bad");
    let gain_test = super::gain_test(
        &quote!(self.gains),
        n,
        &bad,
        &quote!(return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #bad + 1 });),
    );
    let zero = fl.literal(0.0);
    let impls = super::trait_impls_by_ref(&quote!(), &quote!(#ctrl), n, nyd, m.float, &u_ty);
    let outputs: Vec<usize> = (0..mm).map(|j| j * (nb + 1)).collect();
    let layout = super::linearization::Stateless {
        nyd,
        outputs: &outputs,
        input_limit: false,
    };
    let linear = linear.emit(m, &b, &ctrl, &bind_gains, &layout);
    quote! {
        #plant_items

        #[doc = #ctrl_doc]
        #derives
        #vis struct #ctrl {
            /// The nominal plant the law was derived for (its parameters are read at run time).
            pub plant: #plant,
            /// Gains k_1..k_N in state order (finite and > 0 for the certificate to prove
            /// stability; [`Self::control_checked`] and [`Self::step`] refuse others with
            /// `InvalidGain`).
            pub gains: [#f; #nn],
            /// An input matrix G_i whose Hadamard ratio |det G_i|/Π‖rows of G_i‖ is below this
            /// counts as singular in [`Self::control_checked`] and [`Self::step`] (default √ε;
            /// the ratio is 1 for orthogonal rows and does not depend on the rows' units). The
            /// default only refuses what cannot be divided by: near a singular configuration the
            /// ratio falls like the distance to it (a ZYX attitude block: ≈ cos θ, so √ε lets
            /// θ come within 1.5e-8 rad of ±90° and the torques grow like 1/cos θ) — set it to
            /// what your actuators can follow (e.g. 0.05 refuses |θ| beyond ≈ 87°).
            pub min_conditioning: #f,
            last: #u_ty,
            fault: ::core::option::Option<::smc_runtime::ControlError>,
        }

        #allow

        impl #ctrl {
            /// Operations (+ − × ÷, negations, calls) performed by [`Self::control`], after
            /// common-subexpression elimination.
            pub const OPS: usize = #ops;
            /// The derived z, α, α̇, det G_i, u, V and V̇, as definitions `smc_symbolic::math` reads back.
            pub const DERIVATION: &'static str = #derivation_lit;

            /// A controller for `plant` with gains k_1..k_N (state order).
            ///
            /// The certificate V̇ = −Σ z_iᵀ K_i z_i needs every k_i finite and positive. `new`
            /// takes any values; [`Self::control`] computes the formula with them (no
            /// certificate when a gain is not positive), while [`Self::control_checked`] and
            /// [`Self::step`] refuse them with
            /// [`ControlError::InvalidGain { index: i }`](::smc_runtime::ControlError), i the
            /// 1-based position in `gains`.
            #[must_use]
            #[inline]
            pub fn new(plant: #plant, gains: [#f; #nn]) -> Self {
                Self {
                    plant,
                    gains,
                    min_conditioning: ::smc_runtime::__private::default_min_ratio(),
                    last: [#zero; #nml],
                    fault: ::core::option::Option::None,
                }
            }

            /// The control `u = α_B(x, yd)`. Where an input matrix is singular it divides by
            /// zero (±∞ or NaN, as IEEE 754 does); [`Self::control_checked`] says so instead.
            #[inline]
            #[must_use]
            pub fn control(&self, #x: #x_ty, #yd: #yd_ty) -> #u_ty {
                #bind_gains
                #c_s
                [#(#c_o),*]
            }

            /// [`Self::control`], or why it cannot be computed: a gain that is not finite and
            /// positive (`InvalidGain { index: i }`, checked first), non-finite `x` or `yd`
            /// (`NonFiniteInput`), an input matrix G_i singular or ill-conditioned at this
            /// state (`SingularGain { index: i }`, i the block), or overflow (`NonFiniteOutput`).
            #[inline]
            pub fn control_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<#u_ty, ::smc_runtime::ControlError> {
                #gain_test
                let mut #finite = true;
                for #q in #x.iter().chain(#yd.iter()) {
                    #finite &= #q.is_finite();
                }
                if !#finite {
                    return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteInput);
                }
                #bind_gains
                #ck_s
                #(#ck_checks)*
                let #uo: #u_ty = [#(#ck_u),*];
                for #q in #uo.iter() {
                    if !#q.is_finite() {
                        return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteOutput);
                    }
                }
                ::core::result::Result::Ok(#uo)
            }

            /// One sample: [`Self::control_checked`]; on an error the last good control is held
            /// (0 before the first) and the error is kept in [`Self::fault`]. `dt` is unused:
            /// the law has no internal state.
            #[inline]
            pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, dt: #f) -> #u_ty {
                let _ = dt;
                match self.control_checked(#x, #yd) {
                    ::core::result::Result::Ok(#u) => {
                        self.last = #u;
                        self.fault = ::core::option::Option::None;
                        #u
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

            /// Forgets the held output and the fault.
            pub fn reset(&mut self) {
                self.last = [#zero; #nml];
                self.fault = ::core::option::Option::None;
            }

            /// Tracking errors z_1..z_N in state order.
            #[must_use]
            #[inline]
            pub fn errors(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nn] {
                #bind_gains
                #e_s
                [#(#e_o),*]
            }

            /// Virtual controls α_1..α_{N−M}: the values blocks 2..B are steered to.
            #[must_use]
            #[inline]
            pub fn virtual_controls(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #nvl] {
                #bind_gains
                #v_s
                [#(#v_o),*]
            }

            /// The input matrices G_1(x)..G_B(x) of the block strict-feedback form (`[i][r][c]`
            /// = ∂ẋ_(block i, row r)/∂x_(block i+1, column c), the inputs for the last block).
            #[must_use]
            #[inline]
            pub fn input_matrices(&self, #x: #x_ty) -> [[[#f; #nml]; #nml]; #nbl] {
                #g_s
                [#(#g_blocks),*]
            }

            /// `V = ½ Σ |z_i|²`.
            #[must_use]
            #[inline]
            pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
                #bind_gains
                #l_s
                #l_o
            }

            /// `V̇ = Σ z_iᵀ ż_i` along the model with input `u` (equal to −Σ z_iᵀ K_i z_i when
            /// `u = control(x, yd)`).
            #[must_use]
            #[inline]
            pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: &#u_ty) -> #f {
                let #u = *#u;
                #bind_gains
                #ld_s
                #ld_o
            }
        }

        #impls
        #linear
    }
}
