//! The items `#[sliding_mode]` generates: `P::dynamics`, `impl Plant for P`, and
//! `PSlidingMode<R>` with the contract's methods.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{Graph, Id, Num, Sym, definitions, fresh_name, subscript};

use super::{Bindings, allow_lints, body, float_ty, local, mirrored_derives};
use crate::design::sliding_mode::{Reaching, SmcLaw, Surface};
use crate::design::zero_dynamics::NormalForm;
use crate::model::Model;

/// Readable derivation text, as definitions that `smc_symbolic::math` reads back: per output
/// its Lie derivatives, the surface, `ṡ = ṡ|u=0 + Σ (∂ṡ/∂u_k)·u_k`; with one input the
/// equivalent control and the law `u = u_eq + …` under the input's name (the reaching term
/// `v` given), then V and V̇ (under that law; with several inputs, for the inputs given).
pub fn derivation(m: &mut Model, law: &SmcLaw, reaching: Reaching) -> String {
    let n = m.states.len();
    let inputs: Vec<String> = m.inputs.iter().map(|u| u.ident.to_string()).collect();
    let mm = law.outputs.len();
    let single = mm == 1;
    let integral = law.surface == Surface::Integral;
    let nst = law.surface == Surface::NonsingularTerminal;
    let g = &mut m.graph;
    // What the run time supplies: the reaching term (one input) or the inputs (several),
    // and for the integral surface its state σ.
    let v = g.sym(&fresh_name(g, "v"));
    let tag = |j: usize| {
        if single {
            String::new()
        } else {
            subscript(j + 1)
        }
    };
    let sigma: Vec<Sym> = if integral {
        (0..mm)
            .map(|j| g.sym(&fresh_name(g, &format!("σ{}", tag(j)))))
            .collect()
    } else {
        Vec::new()
    };
    let yd: Vec<Sym> = law.yd.iter().flatten().copied().collect();
    let c: Vec<Sym> = law.c.iter().flatten().copied().collect();
    let usyms: Vec<Sym> = m.inputs.iter().map(|u| u.sym).collect();
    let mut arrays: Vec<(&str, &[Sym])> = Vec::new();
    if !single {
        arrays.push(("u", &usyms));
    }
    arrays.push(("yd", &yd));
    arrays.push(("c", &c));
    if integral && !single {
        arrays.push(("sigma", &sigma));
    }
    let mut scalars: Vec<(&str, Sym)> = Vec::new();
    if let Some(p) = law.param {
        scalars.push((if integral { "lambda" } else { "exponent" }, p));
    }
    if integral && single {
        scalars.push(("sigma", sigma[0]));
    }
    if single {
        scalars.push(("v", v));
    }
    let mut text = super::given(m, &arrays, &scalars);
    let g = &mut m.graph;
    let rs: Vec<String> = law.outputs.iter().map(|o| o.r.to_string()).collect();
    text.push_str(&format!("// relative degree {} (n = {n})\n", rs.join(", ")));
    let states: Vec<String> = m.states.iter().map(|x| x.ident.to_string()).collect();
    text.push_str(&zero_dynamics_summary(law, &states, &inputs));
    let (vname, sname) = (g.sym_name(v).to_string(), if integral { "σ" } else { "s" });
    text.push_str(&match (single, integral) {
        (true, false) => format!(
            "// {vname} = v({sname}): the reaching law's output (smc_runtime::reaching), {}\n",
            if reaching == Reaching::InputUnits { "in input units" } else { "in ṡ units" }
        ),
        (true, true) => format!(
            "// σ = s − s(x(0)) + λ·∫ s dt is the controller's state; {vname} = v(σ): the reaching law's output, {}\n",
            if reaching == Reaching::InputUnits { "in input units" } else { "in ṡ units" }
        ),
        (false, _) => "// the law solves B·u = −ṡ|u=0 + v(s) at run time (B_jk = ∂ṡⱼ/∂u_k, v_j from reaching[j]; \
                       the integral surface adds −λ·s); V̇ is along the model for the inputs u given\n"
            .to_string(),
    });
    if nst {
        text.push_str(
            "// ṡ = ė + w·ë with w = (γ/β)·|ė|^(γ−1) ≥ 0, which vanishes at ė = 0; the law divides by ∂ë/∂u\n",
        );
    }
    if law.surface == Surface::Terminal {
        text.push_str("// at e = ė = 0 the code takes the limit u_eq = −ë|u=0/(∂ṡ/∂u) (0·∞ in floating point)\n");
    }
    let mut roots: Vec<(String, Id)> = Vec::new();
    let named = |g: &Graph, base: &str, j: usize| {
        if single {
            fresh_name(g, base)
        } else {
            format!("{base}{}", tag(j))
        }
    };
    let mut sdot_names = Vec::new();
    for (j, out) in law.outputs.iter().enumerate() {
        let y = named(g, "y", j);
        roots.push((y.clone(), out.h));
        for i in 1..out.r {
            roots.push((format!("{y}⁽{}⁾", crate::superscript(i)), out.lf[i]));
        }
        let s = named(g, "s", j);
        roots.push((s.clone(), law.s[j]));
        let sdot = named(g, "ṡ", j);
        roots.push((format!("{sdot}|u=0"), law.a[j]));
        for (k, &b) in out.b.iter().enumerate() {
            let name = if nst {
                format!("∂ë/∂{}", inputs[k])
            } else {
                format!("∂{sdot}/∂{}", inputs[k])
            };
            roots.push((name, b));
        }
        sdot_names.push(sdot);
    }
    let gain = law.outputs[0].b[0];
    if let Some(u_eq) = law.u_eq {
        roots.push((fresh_name(g, if integral { "u₀" } else { "u_eq" }), u_eq));
        let vn = g.sym_node(v);
        let reach = match reaching {
            Reaching::InputUnits => {
                let sg = g.signum(gain);
                g.mul(sg, vn)
            }
            Reaching::Normalized => g.div(vn, gain),
        };
        roots.push((inputs[0].clone(), g.add(u_eq, reach)));
    }
    for (j, name) in sdot_names.iter().enumerate() {
        roots.push((name.clone(), law.s_dot[j]));
    }
    // V = ½ Σ s_j² (σ_j), V̇ = Σ s_j ṡ_j (σ_j (ṡ_j + λ s_j)).
    let half = Num::Rat(smc_symbolic::Rat::HALF);
    let mut vt = Vec::new();
    let mut vdt = Vec::new();
    for j in 0..mm {
        let (sj, rate) = if integral {
            let lambda = g.sym_node(law.param.expect("λ"));
            let ls = g.mul(lambda, law.s[j]);
            (g.sym_node(sigma[j]), g.add(law.s_dot[j], ls))
        } else {
            (law.s[j], law.s_dot[j])
        };
        vt.push((g.powi(sj, 2), half));
        vdt.push(g.mul(sj, rate));
    }
    let vv = g.add_terms(Num::ZERO, &vt);
    roots.push((fresh_name(g, "V"), vv));
    let vd = g.sum(&vdt);
    roots.push((fresh_name(g, "V̇"), vd));
    // The zero dynamics in closed form: the solved states and u on Z, then η̇.
    let nf = law
        .zero_dynamics
        .as_ref()
        .and_then(|z| z.normal_form.as_ref());
    if let Some(nf) = nf {
        for &(k, e) in &nf.solved {
            roots.push((format!("{}|Z", states[k]), e));
        }
        roots.push((format!("{}|Z", inputs[0]), nf.u));
        for (k, &e) in nf.eta_dot.iter().enumerate() {
            roots.push((format!("η̇{}", subscript(k + 1)), e));
        }
    }
    text.push_str(&definitions(g, &roots));
    if let Some(nf) = nf {
        text.push_str(&closed_form_verdict(g, nf));
    }
    text
}

/// The comment lines that say what the derivation found about the internal dynamics.
fn zero_dynamics_summary(law: &SmcLaw, states: &[String], inputs: &[String]) -> String {
    if law.internal == 0 {
        return String::new();
    }
    let d = law.internal;
    let Some(zd) = &law.zero_dynamics else {
        return if law.outputs.len() > 1 {
            format!(
                "// internal dynamics of dimension {d} are not governed by the surfaces and are not analysed for \
                 several inputs: check that they are stable at your operating point\n"
            )
        } else {
            format!(
                "// internal dynamics of dimension {d} are not governed by the surface; the model cannot be \
                 differentiated once more, so they are not analysed: check that they are stable\n"
            )
        };
    };
    let head = format!(
        "// zero dynamics (Isidori 1995 §4.3): dimension {d} = n − r, the motion on Z = {{y⁽ⁱ⁾ = yd_i, i < r}} \
         under u = u_eq, which the surface does not govern"
    );
    match &zd.normal_form {
        Some(nf) => {
            let eta: Vec<&str> = nf.eta.iter().map(|&k| states[k].as_str()).collect();
            let fixed: Vec<String> = nf
                .solved
                .iter()
                .map(|&(k, _)| format!("{}|Z", states[k]))
                .collect();
            let rates: Vec<String> = eta
                .iter()
                .enumerate()
                .map(|(k, e)| format!("η̇{} = d{e}/dt", subscript(k + 1)))
                .collect();
            format!(
                "{head}; in closed form in η = [{}] at the end: {} and {}|Z on Z, {}\n",
                eta.join(", "),
                fixed.join(", "),
                inputs[0],
                rates.join(", ")
            )
        }
        None => format!(
            "{head}; no closed form (the output chain is not linear in {} of the states): \
             zero_dynamics_jacobian(&x, &yd) restricts the closed loop's Jacobian to Z's tangent space, \
             smc_sim::zero_dynamics::analyse(&ctrl, &x, &yd) gives its eigenvalues and a verdict\n",
            law.outputs[0].r
        ),
    }
}

/// The `# Zero dynamics` section of the controller's documentation: what the derivation
/// found, and a warning that cannot be missed where the internal dynamics may be unstable.
fn zero_dynamics_doc(m: &Model, law: &SmcLaw) -> String {
    if law.internal == 0 {
        return String::new();
    }
    let states: Vec<String> = m.states.iter().map(|x| x.ident.to_string()).collect();
    let inputs: Vec<String> = m.inputs.iter().map(|u| u.ident.to_string()).collect();
    let plain = |t: String| t.trim_start_matches("// ").trim_end().to_string();
    let summary = plain(zero_dynamics_summary(law, &states, &inputs));
    let nf = law
        .zero_dynamics
        .as_ref()
        .and_then(|z| z.normal_form.as_ref());
    let verdict = nf.map(|nf| plain(closed_form_verdict(&m.graph, nf)));
    let warning = if verdict.as_deref().is_some_and(|v| v.contains("UNSTABLE")) {
        "**Warning: the zero dynamics are unstable for every parameter value.** The surface holds the \
         output on its reference while the internal state diverges: choose another output (one \
         whose zero dynamics are stable), or govern the internal state by other means."
    } else if law.zero_dynamics.is_some() {
        "**Warning:** the surface does not govern these dimensions. If they are unstable at your \
         operating point the output tracks while the internal state diverges: call \
         `smc_sim::zero_dynamics::analyse(&ctrl, &x, &yd)` (its result is `#[must_use]`) on the \
         operating points you run at."
    } else {
        "**Warning:** the surface does not govern these dimensions and smc could not analyse them: \
         check their stability before relying on the loop."
    };
    let mut out = format!("\n\n # Zero dynamics\n\n {summary}.");
    if let Some(v) = verdict {
        out.push_str(&format!("\n\n {v}."));
    }
    out.push_str(&format!("\n\n {warning}\n\n"));
    out
}

/// The closing comment of a closed-form zero dynamics: its Jacobian and verdict where they
/// are the same for every state, reference and parameter value.
fn closed_form_verdict(g: &Graph, nf: &NormalForm) -> String {
    let Some(j) = nf.constant_jacobian(g) else {
        return "// ∂η̇/∂η depends on the operating point and the parameters: zero_dynamics_jacobian(&x, &yd) \
                evaluates it, smc_sim::zero_dynamics::analyse(&ctrl, &x, &yd) gives its eigenvalues and a verdict\n"
            .to_string();
    };
    let rows: Vec<String> = j
        .iter()
        .map(|r| {
            let e: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
            format!("[{}]", e.join(", "))
        })
        .collect();
    let matrix = format!("[{}]", rows.join(", "));
    let verdict = match constant_verdict(&j) {
        Some(v) => v,
        None => "its eigenvalues: smc_sim::zero_dynamics::analyse".to_string(),
    };
    format!("// ∂η̇/∂η = {matrix} at every state, reference and parameter value: {verdict}\n")
}

/// The verdict on a constant triangular Jacobian (eigenvalues on its diagonal): `None` for
/// one that is not triangular.
fn constant_verdict(j: &[Vec<f64>]) -> Option<String> {
    let z = j.len();
    let upper = (0..z).all(|a| (0..a).all(|b| j[a][b] == 0.0));
    let lower = (0..z).all(|a| (a + 1..z).all(|b| j[a][b] == 0.0));
    if !(upper || lower) {
        return None;
    }
    let eig: Vec<f64> = (0..z).map(|a| j[a][a]).collect();
    let list: Vec<String> = eig.iter().map(|v| format!("{v}")).collect();
    let list = list.join(", ");
    if eig.iter().any(|&e| e > 0.0) {
        return Some(format!(
            "eigenvalues {list}: UNSTABLE zero dynamics, the internal state diverges while y tracks"
        ));
    }
    if eig.iter().all(|&e| e < 0.0) {
        return Some(format!(
            "eigenvalues {list}: asymptotically stable (minimum phase)"
        ));
    }
    // Eigenvalue 0 (k times): a Jordan block, a chain of integrators that drifts, exactly when
    // its eigenvectors are fewer than k, i.e. rank J > z − k.
    let k = eig.iter().filter(|&&e| e == 0.0).count();
    Some(if rank(j) > z - k {
        format!(
            "eigenvalues {list} with a Jordan block: a chain of integrators, UNSTABLE — the internal state \
             drifts (grows linearly in time) while y tracks"
        )
    } else {
        format!(
            "eigenvalues {list}: marginal, the internal state keeps any offset it is given (not asymptotically stable)"
        )
    })
}

/// The rank of a small matrix of exact constants, by Gaussian elimination with partial
/// pivoting.
fn rank(j: &[Vec<f64>]) -> usize {
    let mut a: Vec<Vec<f64>> = j.to_vec();
    let (rows, cols) = (a.len(), a.first().map_or(0, Vec::len));
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-12 * scale.max(1.0);
    let mut r = 0;
    for c in 0..cols {
        let Some(p) = (r..rows).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs())) else {
            break;
        };
        if a[p][c].abs() <= tol {
            continue;
        }
        a.swap(r, p);
        for i in r + 1..rows {
            let f = a[i][c] / a[r][c];
            for cc in c..cols {
                a[i][cc] -= f * a[r][cc];
            }
        }
        r += 1;
    }
    r
}

/// Generates everything but the user's struct.
pub fn expand(m: &mut Model, law: &SmcLaw, reaching: Reaching) -> TokenStream {
    let derivation_text = derivation(m, law, reaching);
    let xsyms: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
    let linear = super::linearization::SlidingLin::derive(&mut m.graph, &xsyms, law);
    let linear_mimo = super::linearization::SlidingMimoLin::derive(&mut m.graph, &xsyms, law);
    let m = &*m;
    let g = &m.graph;
    let n = m.states.len();
    let mm = law.outputs.len();
    let plant = &m.item.ident;
    let vis = &m.item.vis;
    let ctrl = format_ident!("{}SlidingMode", plant);
    let fl = float_ty(m.float);
    let f = fl.tokens();
    let nn = Literal::usize_unsuffixed(n);
    let nc: usize = law.c.iter().map(Vec::len).sum();
    let nyd: usize = law.yd.iter().map(Vec::len).sum();
    let ncl = Literal::usize_unsuffixed(nc);
    let nydl = Literal::usize_unsuffixed(nyd);
    let r = law.outputs[0].r;

    let (yd, dt, c) = (local("yd"), local("dt"), local("c"));
    let mut b = Bindings::default();
    super::plant::bind_states_and_inputs(m, &mut b);
    let yd_syms: Vec<Sym> = law.yd.iter().flatten().copied().collect();
    let yd_names: Vec<syn::Ident> = (0..nyd).map(|i| local(&format!("yd{i}"))).collect();
    b.array(&yd, &yd_syms, &yd_names);
    let c_syms: Vec<Sym> = law.c.iter().flatten().copied().collect();
    let c_names: Vec<syn::Ident> = (0..nc).map(|i| local(&format!("c{i}"))).collect();
    b.array(&c, &c_syms, &c_names);
    let param_field = match law.surface {
        Surface::Terminal | Surface::NonsingularTerminal => Some(format_ident!("exponent")),
        Surface::Integral => Some(format_ident!("lambda")),
        Surface::Linear => None,
    };
    if let (Some(p), Some(fld)) = (law.param, &param_field) {
        b.expr(p, quote!(self.#fld));
    }
    super::plant::bind_params(m, &mut b, &quote!(self.plant));
    let bind_c = quote!(let #c = &self.c;);

    let plant_items = super::plant::plant_items(m, "sliding_mode");
    let derives = mirrored_derives(m);
    let allow = allow_lints();
    let derivation_lit = Literal::string(&derivation_text);
    let derivation_doc = format!(" ```text\n{derivation_text} ```");
    let ut = super::plant::input_type(m);
    let x_ty = quote!(&[#f; #nn]);
    let yd_ty = quote!(&[#f; #nydl]);
    let mml = Literal::usize_unsuffixed(mm);
    let integral = law.surface == Surface::Integral;
    let internal = Literal::usize_unsuffixed(law.internal);
    let rel = Literal::usize_unsuffixed(r);
    let zero = fl.literal(0.0);
    let eps = {
        let ft = float_ty(m.float).tokens();
        quote!(<#ft>::EPSILON)
    };
    let (tol_field, tol_init) = if mm == 1 {
        (
            quote!(
                /// An input gain with |∂ṡ/∂u| at or below this counts as vanishing (default: the
                /// float's ε; set it in the gain's units, or 0 to refuse exact zeros only).
                pub min_gain: #f,
            ),
            quote!(min_gain: #eps,),
        )
    } else {
        (
            quote!(
                /// The decoupling matrix is refused when its Hadamard ratio |det B|/Π‖B_j‖ is
                /// below this (default √ε; see `smc_runtime::decoupling`). The default only refuses
                /// what cannot be divided by; near a singular configuration the ratio falls like
                /// the distance to it and u_eq grows like its inverse, so set a threshold your
                /// actuators can follow.
                pub min_conditioning: #f,
            ),
            quote!(min_conditioning: ::smc_runtime::__private::default_min_ratio(),),
        )
    };

    // Fields and builders of the variant.
    let (param_fields, param_init, param_builders) = match law.surface {
        Surface::Linear => (quote!(), quote!(), quote!()),
        Surface::Terminal | Surface::NonsingularTerminal => {
            let (default, range, name) = if law.surface == Surface::Terminal {
                (0.6, "0 < γ < 1", "terminal: s = ė + β·|e|^γ·sign(e)")
            } else {
                (
                    5.0 / 3.0,
                    "1 < γ < 2",
                    "non-singular terminal: s = e + |ė|^γ·sign(ė)/β",
                )
            };
            let d = fl.literal(default);
            let doc = format!(" Exponent γ of the {name} ({range}; default {default:.4}).");
            (
                quote!(#[doc = #doc] pub exponent: #f,),
                quote!(exponent: #d,),
                quote!(
                    /// Sets the exponent γ (see the field).
                    #[must_use]
                    #[inline]
                    pub fn with_exponent(mut self, gamma: #f) -> Self {
                        self.exponent = gamma;
                        self
                    }
                ),
            )
        }
        Surface::Integral => {
            let one = fl.literal(1.0);
            (
                quote!(
                    /// λ of the nominal loop: the nominal control `u₀` makes `ṡ₀ = −λ s₀`
                    /// (default 1, in 1/s).
                    pub lambda: #f,
                    integral: [#f; #mml],
                    s0_start: [#f; #mml],
                    started: bool,
                ),
                quote!(lambda: #one, integral: [#zero; #mml], s0_start: [#zero; #mml], started: false,),
                quote!(
                    /// Sets λ (see the field).
                    #[must_use]
                    #[inline]
                    pub fn with_lambda(mut self, lambda: #f) -> Self {
                        self.lambda = lambda;
                        self
                    }
                ),
            )
        }
    };
    let reset_integral = if integral {
        quote!(self.integral = [#zero; #mml]; self.s0_start = [#zero; #mml]; self.started = false;)
    } else {
        quote!()
    };

    let bound = match law.surface {
        Surface::Linear | Surface::Integral => {
            "With a matched disturbance |d| ≤ D (in ṡ units for `reaching = normalized`, in input \
             units otherwise, where ṡ gains |b| ≥ b_min) and a reaching gain K > D, the surface is \
             reached within |s(0)|/(K − D) (normalized) or |s(0)|/(b_min (K − D)) (input units)."
        }
        Surface::Terminal => {
            "The reaching bound of the linear surface holds for s (ṡ = ṡ|u=0 + b u); on s = 0 the \
             error reaches zero in finite time. At e = 0 with ė ≠ 0 the equivalent control is \
             singular (|e|^(γ−1)): the checked variant reports it; at e = ė = 0 it takes its limit."
        }
        Surface::NonsingularTerminal => {
            "ṡ = ė + w·ë with w = (γ/β)|ė|^(γ−1) ≥ 0: the reaching rate carries w, which vanishes \
             at ė = 0 (Feng, Yu & Man 2002 show s = 0 is still reached in finite time); the \
             equivalent control has no singularity."
        }
    };
    let zd_doc = zero_dynamics_doc(m, law);
    let ctrl_doc = format!(
        " Sliding-mode controller for [`{plant}`], derived at compile time by `#[sliding_mode]`\n \
         (surface: {}; reaching term {}).\n\n \
         `c` holds the surface coefficients ({}), `yd` the reference and its derivatives ({}), \
         `reaching` the runtime reaching law(s) from `smc_runtime::reaching`. {bound}{zd_doc} The derivation:\n\n{derivation_doc}",
        law.surface.name(),
        if reaching == Reaching::InputUnits {
            "in input units, oriented by sign(b)"
        } else {
            "normalized by the input gain"
        },
        layout_c(law),
        layout_yd(law),
    );

    let body_tokens = if mm == 1 {
        siso(m, law, reaching, &b, &bind_c, &ctrl, &x_ty, &yd_ty)
    } else {
        mimo(m, law, &b, &bind_c, &x_ty, &yd_ty)
    };
    let (reach_ty, reach_bound) = if mm == 1 {
        (quote!(R), quote!(R: ::smc_runtime::ReachingLaw<#f>))
    } else {
        (quote!([R; #mml]), quote!(R: ::smc_runtime::ReachingLaw<#f>))
    };
    let last_init = if mm == 1 {
        quote!(#zero)
    } else {
        quote!([#zero; #mml])
    };
    let (zd_method, zd_impl) = zero_dynamics_items(m, law, &b, &ctrl, &x_ty, &yd_ty, nyd);
    let (gain_methods, gain_doc) = gain_checks(law, mm);
    let ops = Literal::usize_unsuffixed(step_ops(g, law, &b, m));
    let _ = &dt;

    let impls = super::trait_impls(
        &quote!(<#reach_bound>),
        &quote!(#ctrl<R>),
        n,
        nyd,
        m.float,
        &ut,
    );
    let linear =
        linear.map(|l| l.emit(m, &b, &ctrl, &bind_c, reaching == Reaching::Normalized, nyd));
    let linear_mimo = linear_mimo.map(|l| l.emit(m, &b, &ctrl, &bind_c, nyd));
    quote! {
        #plant_items
        #linear
        #linear_mimo

        #[doc = #ctrl_doc]
        #derives
        #vis struct #ctrl<R> {
            /// The nominal plant the law was derived for (its parameters are read at run time).
            pub plant: #plant,
            /// Surface coefficients (see the type's documentation for the layout).
            pub c: [#f; #ncl],
            /// The reaching law(s).
            pub reaching: #reach_ty,
            #param_fields
            #tol_field
            last: #ut,
            fault: ::core::option::Option<::smc_runtime::ControlError>,
        }

        #allow

        impl<#reach_bound> #ctrl<R> {
            /// Operations (+ − × ÷, negations, calls) of the symbolic part of [`Self::step`]
            /// (surface, equivalent control, input gain), after common-subexpression elimination;
            /// the reaching law and the run-time solve of a decoupling matrix come on top.
            pub const OPS: usize = #ops;
            /// The derived output derivatives, surface, equivalent control, V and V̇.
            pub const DERIVATION: &'static str = #derivation_lit;
            /// The relative degree of the (first) output.
            pub const RELATIVE_DEGREE: usize = #rel;
            /// Dimension of the internal dynamics the surface does not govern (n − Σ r_j); with
            /// one input they are analysed (the type's `# Zero dynamics` section,
            /// `zero_dynamics_jacobian`).
            pub const INTERNAL_DYNAMICS: usize = #internal;

            /// A controller for `plant` with surface coefficients `c` and reaching law(s).
            ///
            #[doc = #gain_doc]
            #[must_use]
            #[inline]
            pub fn new(plant: #plant, c: [#f; #ncl], reaching: #reach_ty) -> Self {
                Self { plant, c, reaching, #param_init #tol_init last: #last_init, fault: ::core::option::Option::None }
            }

            #param_builders

            /// Why the last [`Self::step`] held its output, if it did.
            #[must_use]
            pub fn fault(&self) -> ::core::option::Option<::smc_runtime::ControlError> {
                self.fault
            }

            /// Forgets the reaching law's state, the held output, the fault and (integral
            /// surface) the integral.
            pub fn reset(&mut self) {
                self.last = #last_init;
                self.fault = ::core::option::Option::None;
                #reset_integral
                self.reset_reaching();
            }

            #gain_methods

            #body_tokens

            #zd_method
        }

        #impls
        #zd_impl
    }
}

/// `zero_dynamics_jacobian` and the [`ZeroDynamics`](smc_runtime::zero_dynamics) impl, for
/// one input of relative degree below n: in η from the closed form where there is one,
/// otherwise the closed loop's Jacobian restricted to Z's tangent space at run time.
#[allow(clippy::too_many_arguments)]
fn zero_dynamics_items(
    m: &Model,
    law: &SmcLaw,
    b: &Bindings,
    ctrl: &syn::Ident,
    x_ty: &TokenStream,
    yd_ty: &TokenStream,
    nyd: usize,
) -> (TokenStream, TokenStream) {
    let Some(zd) = &law.zero_dynamics else {
        return (quote!(), quote!());
    };
    let g = &m.graph;
    let f = float_ty(m.float).tokens();
    let (x, yd) = (local("x"), local("yd"));
    let (n, r, z) = (m.states.len(), law.outputs[0].r, zd.dim);
    let (nl, rl, zl, ydl) = (
        Literal::usize_unsuffixed(n),
        Literal::usize_unsuffixed(r),
        Literal::usize_unsuffixed(z),
        Literal::usize_unsuffixed(nyd),
    );
    let rows = |outs: &[TokenStream], width: usize| -> Vec<TokenStream> {
        outs.chunks(width).map(|row| quote!([#(#row),*])).collect()
    };
    let states: Vec<String> = m.states.iter().map(|s| s.ident.to_string()).collect();
    let (compute, basis_doc) = match &zd.normal_form {
        Some(nf) => {
            let flat: Vec<Id> = nf.jacobian.iter().flatten().copied().collect();
            let bd = body(g, &flat, b, m.float);
            let (st, q) = (&bd.stmts, rows(&bd.outputs, z));
            let eta: Vec<&str> = nf.eta.iter().map(|&k| states[k].as_str()).collect();
            (
                quote!(#st [#(#q),*]),
                format!(
                    " `∂η̇/∂η` in the coordinates η = [{}] of the closed form in [`Self::DERIVATION`]: \
                     the η entries of `x` are read and the other states are taken on Z.",
                    eta.join(", ")
                ),
            )
        }
        None => {
            let mut flat: Vec<Id> = zd.jacobian.iter().flatten().copied().collect();
            flat.extend(zd.dphi.iter().flatten());
            let bd = body(g, &flat, b, m.float);
            let st = &bd.stmts;
            let jr = rows(&bd.outputs[..n * n], n);
            let pr = rows(&bd.outputs[n * n..], n);
            let (jv, pv) = (local("j"), local("dphi"));
            (
                quote! {
                    #st
                    let #jv: [[#f; #nl]; #nl] = [#(#jr),*];
                    let #pv: [[#f; #nl]; #rl] = [#(#pr),*];
                    ::smc_runtime::__private::restrict_to_kernel::<#f, #nl, #rl, #zl>(&#jv, &#pv)
                },
                " The closed loop's Jacobian `∂(f + g·u*)/∂x` restricted to Z's tangent space \
                 `ker ∂(h, …, L_f^{r−1} h)/∂x`, in the orthonormal basis \
                 `smc_runtime::zero_dynamics::restrict_to_kernel` builds; `x` should lie on Z."
                    .to_string(),
            )
        }
    };
    let doc = format!(
        " The linearised zero dynamics at `x` with the reference `yd` held (a {z}×{z} matrix): the motion \
         on Z = {{y⁽ⁱ⁾ = yd_i, i < {r}}} under u = u_eq that the surface does not govern.{basis_doc} \
         Its eigenvalues (`smc_sim::zero_dynamics::analyse`) say whether the internal state is stable \
         at that operating point: with one in the right half-plane, or a Jordan block on the imaginary \
         axis, the output tracks while the internal state diverges. The linearisation compares \
         neighbouring motions: where the zero dynamics have no equilibrium at the point (η̇ ≠ 0 \
         in the `DERIVATION`), the internal state moves even when it is stable."
    );
    let method = quote! {
        #[doc = #doc]
        #[must_use]
        #[inline]
        pub fn zero_dynamics_jacobian(&self, #x: #x_ty, #yd: #yd_ty) -> [[#f; #zl]; #zl] {
            #compute
        }
    };
    let imp = quote! {
        impl<R: ::smc_runtime::ReachingLaw<#f>> ::smc_runtime::zero_dynamics::ZeroDynamics<#nl, #ydl, #zl> for #ctrl<R> {
            type Float = #f;
            #[inline]
            fn zero_dynamics_jacobian(&self, #x: #x_ty, #yd: #yd_ty) -> [[#f; #zl]; #zl] {
                <#ctrl<R>>::zero_dynamics_jacobian(self, #x, #yd)
            }
        }
    };
    (method, imp)
}

/// The private `__smc_invalid_surface` / `__smc_invalid_gain` methods (the design-parameter
/// tests of the checked calls and `step`, numbered as `ControlError::InvalidGain` documents)
/// and the paragraph of `new`'s documentation that says what they refuse.
fn gain_checks(law: &SmcLaw, mm: usize) -> (TokenStream, String) {
    let nc: usize = law.c.iter().map(Vec::len).sum();
    let bad = local("bad");
    let mut hurwitz = TokenStream::new();
    let mut off = 0;
    let mut hurwitz_doc = String::new();
    for cs in &law.c {
        if cs.len() >= 3 && matches!(law.surface, Surface::Linear | Surface::Integral) {
            let idx: Vec<Literal> = (off..off + cs.len())
                .map(Literal::usize_unsuffixed)
                .collect();
            let first = Literal::usize_unsuffixed(off + 1);
            hurwitz.extend(quote! {
                if !::smc_runtime::surface::is_hurwitz(&[#(self.c[#idx]),*]) {
                    return ::core::option::Option::Some(#first);
                }
            });
            hurwitz_doc = " (positive coefficients of order ≥ 3 must also make the polynomial Hurwitz, checked by Routh–Hurwitz; if not, the index is that of the output's c_0)"
                .to_string();
        }
        off += cs.len();
    }
    let ncl = Literal::usize_unsuffixed(nc);
    let c_test = super::gain_test(
        &quote!(self.c),
        nc,
        &bad,
        &quote!(return ::core::option::Option::Some(#bad + 1);),
    );
    let (param, param_doc) = match law.surface {
        Surface::Linear => (quote!(), String::new()),
        Surface::Terminal => (
            quote! {
                if !(self.exponent > 0.0 && self.exponent < 1.0) {
                    return ::core::option::Option::Some(#ncl + 1);
                }
            },
            format!(", {} the exponent γ (0 < γ < 1)", nc + 1),
        ),
        Surface::NonsingularTerminal => (
            quote! {
                if !(self.exponent > 1.0 && self.exponent < 2.0) {
                    return ::core::option::Option::Some(#ncl + 1);
                }
            },
            format!(", {} the exponent γ (1 < γ < 2)", nc + 1),
        ),
        Surface::Integral => (
            quote! {
                if !::smc_runtime::Float::is_finite_positive(self.lambda) {
                    return ::core::option::Option::Some(#ncl + 1);
                }
            },
            format!(", {} λ", nc + 1),
        ),
    };
    let base = nc + usize::from(law.surface != Surface::Linear);
    let basel = Literal::usize_unsuffixed(base);
    let (reaching, reaching_doc) = if mm == 1 {
        (
            quote! {
                if ::smc_runtime::ReachingLaw::invalid_gain(&self.reaching).is_some() {
                    return ::core::option::Option::Some(#basel + 1);
                }
            },
            format!(
                ", {} the reaching law (a gain its `ReachingLaw::invalid_gain` names)",
                base + 1
            ),
        )
    } else {
        let j = local("j");
        let mml = Literal::usize_unsuffixed(mm);
        (
            quote! {
                for #j in 0..#mml {
                    if ::smc_runtime::ReachingLaw::invalid_gain(&self.reaching[#j]).is_some() {
                        return ::core::option::Option::Some(#basel + #j + 1);
                    }
                }
            },
            format!(
                ", {}..={} the reaching laws `reaching[0..{mm}]` (a gain their `ReachingLaw::invalid_gain` names)",
                base + 1,
                base + mm
            ),
        )
    };
    let what = match law.surface {
        Surface::Terminal | Surface::NonsingularTerminal => "β",
        _ => "surface coefficient",
    };
    let doc = format!(
        " The certificate needs every {what} in `c` finite and positive{hurwitz_doc}, the surface's parameter in its range and the reaching gains its reaching condition assumes. `new` takes any values; the unchecked calls compute the formulas with them (no certificate when a gain is not positive), while `equivalent_control_checked` (surface parameters) and `step` (all) refuse them, `step` holding its output, with `ControlError::InvalidGain {{ index }}`: index i (1-based) is `c[i − 1]`{param_doc}{reaching_doc}."
    );
    let methods = quote! {
        /// The first surface parameter the certificate cannot use (1-based, see `new`).
        #[inline]
        fn __smc_invalid_surface(&self) -> ::core::option::Option<usize> {
            #c_test
            #hurwitz
            #param
            ::core::option::Option::None
        }

        /// The first design parameter the certificate cannot use (1-based, see `new`).
        #[inline]
        fn __smc_invalid_gain(&self) -> ::core::option::Option<usize> {
            if let ::core::option::Option::Some(#bad) = self.__smc_invalid_surface() {
                return ::core::option::Option::Some(#bad);
            }
            #reaching
            ::core::option::Option::None
        }
    };
    (methods, doc)
}

pub(crate) fn layout_c(law: &SmcLaw) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    for (j, cs) in law.c.iter().enumerate() {
        for i in 0..cs.len() {
            let what = match law.surface {
                Surface::Terminal | Surface::NonsingularTerminal => "β".to_string(),
                _ => format!("c_{i}"),
            };
            let of = if law.c.len() > 1 {
                format!(" of output {}", j + 1)
            } else {
                String::new()
            };
            parts.push(format!("`c[{k}]` = {what}{of}"));
            k += 1;
        }
    }
    if parts.is_empty() {
        "none: relative degree 1".to_string()
    } else {
        parts.join(", ")
    }
}

pub(crate) fn layout_yd(law: &SmcLaw) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    for (j, ys) in law.yd.iter().enumerate() {
        let of = if law.yd.len() > 1 {
            format!(" of output {}", j + 1)
        } else {
            String::new()
        };
        parts.push(format!(
            "`yd[{k}..={}]` = y_d, ẏ_d, … up to the {}-th derivative{of}",
            k + ys.len() - 1,
            ys.len() - 1
        ));
        k += ys.len();
    }
    parts.join("; ")
}

/// The outputs of the law's program in `step`, whose op count is `OPS`: with one input `s`,
/// `u_eq`, the input gain `b` and (terminal surface) `(e, ė, u_eq at e = ė = 0)`; with several,
/// the surfaces `s_j`, `a_j` and the decoupling matrix row by row.
pub fn step_roots(law: &SmcLaw) -> Vec<Id> {
    if law.outputs.len() == 1 {
        let mut roots = vec![law.s[0], law.u_eq.expect("one output"), law.outputs[0].b[0]];
        if let Some((e0, e1, u0)) = law.terminal_origin {
            roots.extend([e0, e1, u0]);
        }
        roots
    } else {
        let mut roots = law.s.clone();
        roots.extend(&law.a);
        roots.extend(law.bmat.iter().flatten());
        roots
    }
}

fn step_ops(g: &Graph, law: &SmcLaw, b: &Bindings, m: &Model) -> usize {
    body(g, &step_roots(law), b, m.float).ops
}

#[allow(clippy::too_many_arguments)]
fn siso(
    m: &Model,
    law: &SmcLaw,
    reaching: Reaching,
    b: &Bindings,
    bind_c: &TokenStream,
    _ctrl: &syn::Ident,
    x_ty: &TokenStream,
    yd_ty: &TokenStream,
) -> TokenStream {
    let g = &m.graph;
    let f = float_ty(m.float).tokens();
    let (x, yd, u, dt) = (local("x"), local("yd"), local("u"), local("dt"));
    let bad = local("bad");
    let (s, ueq, gain, v, sig) = (
        local("s"),
        local("u_eq"),
        local("b"),
        local("v"),
        local("sigma"),
    );
    let integral = law.surface == Surface::Integral;
    let u_eq = law.u_eq.expect("one output");
    let bnode = law.outputs[0].b[0];
    let surf = body(g, &[law.s[0]], b, m.float);
    // Terminal surface: the value at e = ė = 0 (see SmcLaw::terminal_origin) rides along.
    let origin: Vec<Id> = law
        .terminal_origin
        .map(|(e0, e1, u0)| vec![e0, e1, u0])
        .unwrap_or_default();
    let with_origin = |roots: &[Id]| -> Vec<Id> {
        let mut r = roots.to_vec();
        r.extend(&origin);
        r
    };
    let eqc = body(g, &with_origin(&[u_eq, bnode]), b, m.float);
    let step = body(g, &step_roots(law), b, m.float);
    let pick = |outs: &[TokenStream], at: usize| -> TokenStream {
        let u = &outs[at];
        if origin.is_empty() {
            quote!(#u)
        } else {
            let (e0, e1, u0) = (
                &outs[outs.len() - 3],
                &outs[outs.len() - 2],
                &outs[outs.len() - 1],
            );
            quote!(if #e0 == 0.0 && #e1 == 0.0 { #u0 } else { #u })
        }
    };
    let eq_pick = pick(&eqc.outputs, 0);
    let gain_doc = if law.surface == Surface::NonsingularTerminal {
        " The input gain b(x) = L_g L_f h of ë = ë|_(u=0) + b·u, which the law divides by. \
         The surface sees it through ṡ = ė + w·ë: ∂ṡ/∂u = w·b with w = (γ/β)|ė − ẏ_d|^(γ−1) \
         ≥ 0, which vanishes at ė = 0."
    } else {
        " The input gain of the surface, b(x) = ∂ṡ/∂u = L_g L_f^(r−1) h: ṡ = ṡ|_(u=0) + b·u."
    };
    let st_pick = pick(&step.outputs, 1);
    // input_gain() is L_g L_f^(r−1) h, which the law divides by: ∂ṡ/∂u except for the
    // non-singular terminal surface, where ∂ṡ/∂u = w·b also depends on the reference.
    let gainb = body(g, &[bnode], b, m.float);
    let ldot = body(g, &[law.s[0], law.s_dot[0]], b, m.float);
    let (surf_s, surf_o) = (&surf.stmts, &surf.outputs[0]);
    let (eq_s, eq_b) = (&eqc.stmts, &eqc.outputs[1]);
    let (st_s, st_o) = (&step.stmts, &step.outputs);
    let (st_sv, st_b) = (&st_o[0], &st_o[2]);
    let (g_s, g_o) = (&gainb.stmts, &gainb.outputs[0]);
    let (ld_s, ld_sv, ld_sd) = (&ldot.stmts, &ldot.outputs[0], &ldot.outputs[1]);
    let (finite, q) = (local("finite"), local("q"));
    let check_inputs = quote! {
        let mut #finite = true;
        for #q in #x.iter().chain(#yd.iter()) {
            #finite &= #q.is_finite();
        }
    };
    let combine = match reaching {
        Reaching::InputUnits => quote!(#ueq + ::smc_runtime::__private::orientation(#gain) * #v),
        Reaching::Normalized => quote!(#ueq + #v / #gain),
    };
    let sigma_of = |s0: &TokenStream| -> TokenStream {
        if integral {
            quote!(if self.started { #s0 - self.s0_start[0] + self.lambda * self.integral[0] } else { 0.0 })
        } else {
            quote!(#s0)
        }
    };
    let surface_value = sigma_of(&quote!(#s));
    let step_sigma = if integral {
        quote! {
            if !self.started {
                self.s0_start[0] = #s;
                self.integral[0] = 0.0;
                self.started = true;
            }
            let #sig: #f = #s - self.s0_start[0] + self.lambda * self.integral[0];
        }
    } else {
        quote!(let #sig: #f = #s;)
    };
    let advance_integral = if integral {
        quote!(self.integral[0] += #s * #dt;)
    } else {
        quote!()
    };
    let sdot_expr = if integral {
        quote!(#ld_sd + self.lambda * #s)
    } else {
        quote!(#ld_sd)
    };
    let sname = if integral {
        "σ = s₀ − s₀(x(0)) + λ ∫ s₀ dt, with the integral the steps so far accumulated (0 \
         before the first step; after `step(x_k, ..)` it includes s₀(x_k)·dt, so it is σ for the \
         next sample)"
    } else {
        "s"
    };
    let surface_doc = format!(" The sliding variable {sname}.");
    let eq_doc = if integral {
        " The nominal control u₀ (ṡ₀ = −λ s₀ on the model), the equivalent control of σ."
    } else {
        " The equivalent control u_eq: ṡ = 0 on the nominal model."
    };
    let first_order = "Where the input gain b(x) vanishes it divides by zero (±∞ or NaN, as IEEE 754 does); use the checked variant to be told.";
    quote! {
        #[doc = #surface_doc]
        #[must_use]
        #[inline]
        pub fn surface(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
            #bind_c
            #surf_s
            let #s: #f = #surf_o;
            #surface_value
        }

        #[doc = #eq_doc]
        #[doc = #first_order]
        #[must_use]
        #[inline]
        pub fn equivalent_control(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
            #bind_c
            #eq_s
            #eq_pick
        }

        /// [`Self::equivalent_control`], or why it cannot be computed: a surface parameter
        /// the certificate cannot use (`InvalidGain`, see [`Self::new`]), non-finite input,
        /// a vanishing input gain (`SingularGain { index: 1 }`), or overflow.
        #[inline]
        pub fn equivalent_control_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<#f, ::smc_runtime::ControlError> {
            if let ::core::option::Option::Some(#bad) = self.__smc_invalid_surface() {
                return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #bad });
            }
            #check_inputs
            if !#finite {
                return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteInput);
            }
            #bind_c
            #eq_s
            let #gain: #f = #eq_b;
            if !(#gain > self.min_gain || #gain < -self.min_gain) {
                return ::core::result::Result::Err(::smc_runtime::ControlError::SingularGain { index: 1 });
            }
            let #ueq: #f = #eq_pick;
            if #ueq.is_finite() {
                ::core::result::Result::Ok(#ueq)
            } else {
                ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteOutput)
            }
        }

        #[doc = #gain_doc]
        #[must_use]
        #[inline]
        pub fn input_gain(&self, #x: #x_ty) -> #f {
            #g_s
            #g_o
        }

        /// One sample: u = u_eq + (reaching term), the reaching law advanced by `dt`. On a
        /// design parameter the certificate cannot use (`InvalidGain`, see [`Self::new`];
        /// checked first), non-finite input, a vanishing input gain or overflow, the last good input is held
        /// (0 before the first), the reaching law is not advanced and the reason is kept in
        /// [`Self::fault`]. A `dt` that is not a finite positive number gives this sample's
        /// control but advances nothing (`InvalidStep`).
        #[inline]
        pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, #dt: #f) -> #f {
            if let ::core::option::Option::Some(#bad) = self.__smc_invalid_gain() {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidGain { index: #bad });
                return self.last;
            }
            #check_inputs
            if !#finite {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteInput);
                return self.last;
            }
            #bind_c
            #st_s
            let #s: #f = #st_sv;
            let #ueq: #f = #st_pick;
            let #gain: #f = #st_b;
            if !(#gain > self.min_gain || #gain < -self.min_gain) {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::SingularGain { index: 1 });
                return self.last;
            }
            #step_sigma
            if !(#sig.is_finite() && #ueq.is_finite()) {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteOutput);
                return self.last;
            }
            let #v: #f = ::smc_runtime::ReachingLaw::step(&mut self.reaching, #sig, #dt);
            let #u: #f = #combine;
            if !#u.is_finite() {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteOutput);
                return self.last;
            }
            self.last = #u;
            // An unusable dt: the reaching law advanced nothing (see smc_runtime::reaching);
            // neither does the integral.
            if !(#dt > 0.0 && #dt.is_finite()) {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidStep);
                return #u;
            }
            #advance_integral
            self.fault = ::core::option::Option::None;
            #u
        }

        fn reset_reaching(&mut self) {
            ::smc_runtime::ReachingLaw::reset(&mut self.reaching);
        }

        /// V = ½ s² (½ σ² for the integral surface).
        #[must_use]
        #[inline]
        pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
            let #s = self.surface(#x, #yd);
            0.5 * #s * #s
        }

        /// V̇ = s·ṡ along the model with input `u` (σ·σ̇, σ̇ = ṡ₀ + λ s₀, for the integral
        /// surface).
        #[must_use]
        #[inline]
        pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: #f) -> #f {
            #bind_c
            #ld_s
            let #s: #f = #ld_sv;
            let #sig: #f = #surface_value;
            #sig * (#sdot_expr)
        }
    }
}

fn mimo(
    m: &Model,
    law: &SmcLaw,
    b: &Bindings,
    bind_c: &TokenStream,
    x_ty: &TokenStream,
    yd_ty: &TokenStream,
) -> TokenStream {
    let g = &m.graph;
    let f = float_ty(m.float).tokens();
    let mm = law.outputs.len();
    let bad = local("bad");
    let mml = Literal::usize_unsuffixed(mm);
    let (x, yd, u, dt) = (local("x"), local("yd"), local("u"), local("dt"));
    let (s, a, bm, rhs, sig, sol) = (
        local("s"),
        local("a"),
        local("bm"),
        local("rhs"),
        local("sigma"),
        local("sol"),
    );
    let integral = law.surface == Surface::Integral;
    let flat_b: Vec<Id> = law.bmat.iter().flatten().copied().collect();
    let step = body(g, &step_roots(law), b, m.float);
    let (st_s, st_o) = (&step.stmts, &step.outputs);
    let s_out = &st_o[..mm];
    let a_out = &st_o[mm..2 * mm];
    let b_rows: Vec<TokenStream> = (0..mm)
        .map(|j| {
            let row = &st_o[2 * mm + j * mm..2 * mm + (j + 1) * mm];
            quote!([#(#row),*])
        })
        .collect();
    let surf = body(g, &law.s, b, m.float);
    let (sf_s, sf_o) = (&surf.stmts, &surf.outputs);
    let gb = body(g, &flat_b, b, m.float);
    let (gb_s, gb_o) = (&gb.stmts, &gb.outputs);
    let gb_rows: Vec<TokenStream> = (0..mm)
        .map(|j| {
            let row = &gb_o[j * mm..(j + 1) * mm];
            quote!([#(#row),*])
        })
        .collect();
    let mut ld_roots = law.s.clone();
    ld_roots.extend(&law.s_dot);
    let ld = body(g, &ld_roots, b, m.float);
    let (ld_s, ld_o) = (&ld.stmts, &ld.outputs);
    let ld_sv = &ld_o[..mm];
    let ld_sd = &ld_o[mm..];
    let zero = float_ty(m.float).literal(0.0);
    let (finite, q, j) = (local("finite"), local("q"), local("j"));
    let (acc, sd, err) = (local("acc"), local("sd"), local("err"));
    let check_inputs = quote! {
        let mut #finite = true;
        for #q in #x.iter().chain(#yd.iter()) {
            #finite &= #q.is_finite();
        }
    };
    let sigma_from = if integral {
        quote! {
            let mut #sig = [#zero; #mml];
            if self.started {
                for #j in 0..#mml {
                    #sig[#j] = #s[#j] - self.s0_start[#j] + self.lambda * self.integral[#j];
                }
            }
        }
    } else {
        quote!(let #sig = #s;)
    };
    let nominal = if integral {
        quote!(- self.lambda * #s[#j])
    } else {
        quote!()
    };
    let start_integral = if integral {
        quote! {
            if !self.started {
                self.s0_start = #s;
                self.integral = [#zero; #mml];
                self.started = true;
            }
        }
    } else {
        quote!()
    };
    let advance = if integral {
        quote!(for #j in 0..#mml { self.integral[#j] += #s[#j] * #dt; })
    } else {
        quote!()
    };
    let sdot_extra = if integral {
        quote!(+ self.lambda * #s[#j])
    } else {
        quote!()
    };
    quote! {
        /// The sliding variables s_j (σ_j for the integral surface, 0 before the first step).
        #[must_use]
        #[inline]
        pub fn surface(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #mml] {
            #bind_c
            #sf_s
            let #s: [#f; #mml] = [#(#sf_o),*];
            #sigma_from
            #sig
        }

        /// The decoupling matrix B(x), `B[j][k] = ∂ṡ_j/∂u_k`.
        #[must_use]
        #[inline]
        pub fn decoupling_matrix(&self, #x: #x_ty) -> [[#f; #mml]; #mml] {
            #gb_s
            [#(#gb_rows),*]
        }

        /// The equivalent (integral surface: nominal) control, B u = −ṡ|u=0 (− λ s₀),
        /// solved at run time; `Err(InvalidGain)` for a surface parameter the certificate
        /// cannot use (see [`Self::new`]), `Err(SingularGain)` where B is singular or its Hadamard ratio
        /// |det B|/Π‖B_j‖ is below `min_conditioning` (default √ε).
        #[inline]
        pub fn equivalent_control_checked(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<[#f; #mml], ::smc_runtime::ControlError> {
            if let ::core::option::Option::Some(#bad) = self.__smc_invalid_surface() {
                return ::core::result::Result::Err(::smc_runtime::ControlError::InvalidGain { index: #bad });
            }
            self.__smc_equivalent_control(#x, #yd)
        }

        /// [`Self::equivalent_control_checked`] without the design-parameter test.
        #[inline]
        fn __smc_equivalent_control(&self, #x: #x_ty, #yd: #yd_ty) -> ::core::result::Result<[#f; #mml], ::smc_runtime::ControlError> {
            #check_inputs
            if !#finite {
                return ::core::result::Result::Err(::smc_runtime::ControlError::NonFiniteInput);
            }
            #bind_c
            #st_s
            let #s: [#f; #mml] = [#(#s_out),*];
            let #a: [#f; #mml] = [#(#a_out),*];
            let #bm: [[#f; #mml]; #mml] = [#(#b_rows),*];
            let mut #rhs = [#zero; #mml];
            for #j in 0..#mml {
                #rhs[#j] = -#a[#j] #nominal;
            }
            let _ = #s;
            ::smc_runtime::__private::solve_arrays(&#bm, &#rhs, self.min_conditioning)
        }

        /// [`Self::equivalent_control_checked`], NaN where it fails.
        #[must_use]
        #[inline]
        pub fn equivalent_control(&self, #x: #x_ty, #yd: #yd_ty) -> [#f; #mml] {
            match self.__smc_equivalent_control(#x, #yd) {
                ::core::result::Result::Ok(#u) => #u,
                ::core::result::Result::Err(_) => [<#f>::NAN; #mml],
            }
        }

        /// One sample: B u = −ṡ|u=0 (− λ s₀) + v(s), with v_j from `reaching[j]` advanced by
        /// `dt` (the reaching term is normalized: ṡ = v on the nominal model). On a design
        /// parameter the certificate cannot use (`InvalidGain`, see [`Self::new`]; checked
        /// first), non-finite input, a singular or ill-conditioned B, or overflow, the last good input is held,
        /// the reaching laws are not advanced, and the reason is kept in [`Self::fault`]. The
        /// held input is 0 before the first good sample, so a plant started exactly where B is
        /// singular and that does not move under u = 0 stays there: start elsewhere, or
        /// supply an open-loop input until [`Self::fault`] clears.
        #[inline]
        pub fn step(&mut self, #x: #x_ty, #yd: #yd_ty, #dt: #f) -> [#f; #mml] {
            if let ::core::option::Option::Some(#bad) = self.__smc_invalid_gain() {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidGain { index: #bad });
                return self.last;
            }
            #check_inputs
            if !#finite {
                self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::NonFiniteInput);
                return self.last;
            }
            #bind_c
            #st_s
            let #s: [#f; #mml] = [#(#s_out),*];
            let #a: [#f; #mml] = [#(#a_out),*];
            let #bm: [[#f; #mml]; #mml] = [#(#b_rows),*];
            let mut #rhs = [#zero; #mml];
            for #j in 0..#mml {
                #rhs[#j] = -#a[#j] #nominal;
            }
            // Probe B before advancing any reaching law.
            if let ::core::result::Result::Err(#err) = ::smc_runtime::__private::solve_arrays(&#bm, &#rhs, self.min_conditioning) {
                self.fault = ::core::option::Option::Some(#err);
                return self.last;
            }
            #start_integral
            #sigma_from
            for #j in 0..#mml {
                #rhs[#j] += ::smc_runtime::ReachingLaw::step(&mut self.reaching[#j], #sig[#j], #dt);
            }
            match ::smc_runtime::__private::solve_arrays(&#bm, &#rhs, self.min_conditioning) {
                ::core::result::Result::Ok(#sol) => {
                    self.last = #sol;
                    if !(#dt > 0.0 && #dt.is_finite()) {
                        self.fault = ::core::option::Option::Some(::smc_runtime::ControlError::InvalidStep);
                        return #sol;
                    }
                    #advance
                    self.fault = ::core::option::Option::None;
                    #sol
                }
                ::core::result::Result::Err(#err) => {
                    self.fault = ::core::option::Option::Some(#err);
                    self.last
                }
            }
        }

        fn reset_reaching(&mut self) {
            for #j in 0..#mml {
                ::smc_runtime::ReachingLaw::reset(&mut self.reaching[#j]);
            }
        }

        /// V = ½ Σ s_j².
        #[must_use]
        #[inline]
        pub fn lyapunov(&self, #x: #x_ty, #yd: #yd_ty) -> #f {
            let #s = self.surface(#x, #yd);
            let mut #acc: #f = 0.0;
            for #j in 0..#mml {
                #acc += 0.5 * #s[#j] * #s[#j];
            }
            #acc
        }

        /// V̇ = Σ s_j ṡ_j along the model with input `u`.
        #[must_use]
        #[inline]
        pub fn lyapunov_dot(&self, #x: #x_ty, #yd: #yd_ty, #u: [#f; #mml]) -> #f {
            #bind_c
            #ld_s
            let #s: [#f; #mml] = [#(#ld_sv),*];
            let #sd: [#f; #mml] = [#(#ld_sd),*];
            #sigma_from
            let mut #acc: #f = 0.0;
            for #j in 0..#mml {
                #acc += #sig[#j] * (#sd[#j] #sdot_extra);
            }
            #acc
        }
    }
}
