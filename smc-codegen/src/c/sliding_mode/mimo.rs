//! C export of multi-input sliding mode: the `step` of `PSlidingMode<R>` with several inputs
//! (see `mimo` in [`crate::emit::sliding_mode`]), which solves the decoupling matrix at run
//! time,
//!
//! ```text
//! B(x) u = −a(x) (− λ s₀ for the integral surface) + v(σ),   v_j = reaching[j](σ_j)
//! ```
//!
//! with `ṡ = a + B u` (Isidori, *Nonlinear Control Systems*, 3rd ed. 1995, §5.1), by the C
//! port of `smc_runtime::decoupling::solve_arrays` ([`Piece::Solve`]): once with `v = 0` (the
//! probe: a singular or ill-conditioned `B` is reported before any reaching law advances), then
//! with the reaching terms. The programs are the Rust ones ([`step_roots`]), so the op count of
//! `eval_step` is `OPS`; the statements around them follow the Rust `step` one for one, so the
//! results and the error codes are the Rust ones.
//!
//! Every output uses the law the plant file names (the Rust controller's `reaching: [R; M]`
//! holds one law type), each with its own gains, `reaching[j]` for output `j + 1`.

use super::super::runtime::{Piece, ReachingLaw, reaching_type};
use super::super::{Unit, all_finite, elements};
use super::{law_defaults, reach_call};
use crate::design::sliding_mode::{SmcLaw, Surface};
use crate::emit::sliding_mode::{layout_c, layout_yd, step_roots};
use crate::model::Model;

/// Writes the gains (and, for a stateful law or the integral surface, state) structs,
/// `control`, `control_checked`, `lyapunov`, `lyapunov_dot` (and `init`, `step`).
pub(super) fn write(u: &mut Unit, m: &Model, law: &SmcLaw, rl: ReachingLaw) {
    let w = Mimo::new(u, m, law, rl);
    w.about(u, m);
    w.gains(u);
    w.state(u);
    w.programs(u, m);
    let laws: Vec<String> = (0..law.outputs.len())
        .map(|j| format!("g->reaching[{j}]"))
        .collect();
    super::write_invalid_gain(u, law, rl, &laws);
    if w.stateful {
        w.stateful_functions(u);
    } else {
        w.stateless_functions(u);
    }
    w.certificate(u);
}

/// What every piece of the export reads.
struct Mimo<'a> {
    law: &'a SmcLaw,
    rl: ReachingLaw,
    /// Prefix, its upper case, the scalar type.
    pre: String,
    up: String,
    ty: &'static str,
    /// Outputs (= inputs).
    mm: usize,
    /// Outputs of `eval_step`: s (M), a (M), B row by row (M²).
    k: usize,
    integral: bool,
    stateful: bool,
    /// `isfinite(x[0]) && … && isfinite(yd[R − 1])`.
    finite: String,
    /// `const <p>_params *p, const <p>_gains *g, const T x[N], const T yd[R]`.
    common: String,
    zero: String,
}

impl<'a> Mimo<'a> {
    fn new(u: &mut Unit, m: &Model, law: &'a SmcLaw, rl: ReachingLaw) -> Mimo<'a> {
        let pre = u.p().to_string();
        let mm = law.outputs.len();
        let nyd: usize = law.yd.iter().map(Vec::len).sum();
        let integral = law.surface == Surface::Integral;
        let stateful = rl.has_state() || integral;
        u.api.reference = nyd;
        u.api.stateful = stateful;
        u.api.control_takes_state = stateful;
        u.api.control_takes_dt = stateful;
        u.rt.need(Piece::Reaching(rl));
        u.rt.need(Piece::Solve(mm));
        let mut inputs = elements("x", m.states.len());
        inputs.extend(elements("yd", nyd));
        Mimo {
            law,
            rl,
            up: pre.to_uppercase(),
            ty: u.ty(),
            mm,
            k: step_roots(law).len(),
            integral,
            stateful,
            finite: all_finite(&inputs),
            common: format!("{}, {}, {}", u.pg_decl(), u.x_decl(), u.yd_decl()),
            zero: u.t.lit(0.0),
            pre,
        }
    }

    fn about(&self, u: &mut Unit, m: &Model) {
        let names = |it: &mut dyn Iterator<Item = String>| it.collect::<Vec<_>>().join(", ");
        let rs: Vec<String> = self.law.outputs.iter().map(|o| o.r.to_string()).collect();
        u.about = format!(
            "Multi-input sliding mode for the plant `{}`: x = [{}], u = [{}];\n\
             {} outputs of relative degree {}; surface {}; reaching law {}\n\
             ({}) on every output, normalized: B(x) u = −ṡ|u=0{} + v(σ)\n\
             is solved at run time (Gaussian elimination with partial pivoting; refused where the\n\
             Hadamard ratio |det B|/Π‖B_j‖ is below min_conditioning). The reference:\n{}.",
            m.item.ident,
            names(&mut m.states.iter().map(|s| s.ident.to_string())),
            names(&mut m.inputs.iter().map(|s| s.ident.to_string())),
            self.mm,
            rs.join(", "),
            self.law.surface.name(),
            self.rl.name(),
            self.rl.rust(),
            if self.integral { " − λ s₀" } else { "" },
            layout_yd(self.law).replace("; ", ";\n"),
        );
    }

    fn gains(&self, u: &mut Unit) {
        let (ty, mm) = (self.ty, self.mm);
        let nc: usize = self.law.c.iter().map(Vec::len).sum();
        let mut fields = Vec::new();
        let mut defaults = Vec::new();
        if nc > 0 {
            fields.push((
                format!("{ty} c[{nc}]"),
                format!(
                    "surface coefficients, s_j = e_j^(r_j−1) + Σ_i c_i e_j^(i): {} (required)",
                    layout_c(self.law)
                ),
            ));
            defaults.extend((0..nc).map(|i| (format!("c[{i}]"), "NAN".to_string())));
        }
        if self.integral {
            fields.push((
                format!("{ty} lambda"),
                "λ of the nominal loop ṡ₀ = −λ s₀ (default 1, in 1/s)".to_string(),
            ));
            defaults.push(("lambda".to_string(), u.t.lit(1.0)));
        }
        // smc_runtime::__private::default_min_ratio: √ε of the float type, computed in it.
        let min_ratio = match u.t.float {
            smc_symbolic::FloatTy::F64 => f64::EPSILON.sqrt(),
            smc_symbolic::FloatTy::F32 => f64::from(f32::EPSILON.sqrt()),
        };
        fields.push((
            format!("{ty} min_conditioning"),
            "the decoupling matrix is refused (SingularGain) where its Hadamard ratio \
             |det B|/Π‖B_j‖ is below this (default √ε)"
                .to_string(),
        ));
        defaults.push(("min_conditioning".to_string(), u.t.lit(min_ratio)));
        let law_ty = reaching_type(self.rl).replace("$P", &self.pre);
        fields.push((
            format!("{law_ty} reaching[{mm}]"),
            format!(
                "the reaching laws' gains ({}), reaching[j] for output j + 1",
                self.rl.rust()
            ),
        ));
        for j in 0..mm {
            defaults.extend(law_defaults(u, self.rl, &format!("reaching[{j}]")));
        }
        u.gains(
            "Gains (runtime values, as in the Rust controller).",
            &fields,
            &defaults,
        );
    }

    fn state(&self, u: &mut Unit) {
        if !self.stateful {
            return;
        }
        let (pre, ty, mm, up) = (&self.pre, self.ty, self.mm, &self.up);
        let law_ty = reaching_type(self.rl).replace("$P", pre);
        let mut st = String::new();
        if self.rl.has_state() {
            st.push_str(&format!(
                "    {law_ty}_state reaching[{mm}]; /**< the reaching laws' states, one per output */\n"
            ));
        }
        if self.integral {
            st.push_str(&format!(
                "    {ty} integral[{mm}]; /**< ∫ s₀_j dt over the steps so far */\n    \
                 {ty} s0_start[{mm}]; /**< s₀_j at the first step */\n    int started;\n"
            ));
        }
        u.types.push_str(&format!(
            "/** The controller's state: the reaching laws', the integral surface's, the held output\n * and the last fault. */\n\
             typedef struct {pre}_state {{\n{st}    {ty} last[{mm}]; /**< the control step() holds on a fault (0 before the first) */\n    \
             int fault; /**< why the last step() held its output or advanced nothing ({up}_OK if it did not) */\n}} {pre}_state;\n\n"
        ));
    }

    fn programs(&self, u: &mut Unit, m: &Model) {
        let (law, pre, ty) = (self.law, &self.pre, self.ty);
        let g = &m.graph;
        let mut names = u.plant_names(m);
        let yd: Vec<_> = law.yd.iter().flatten().copied().collect();
        names.array("yd", &yd);
        let c: Vec<_> = law.c.iter().flatten().copied().collect();
        names.array("g->c", &c);
        if let Some(p) = law.param {
            names.expr(p, "g->lambda".to_string());
        }
        let args = [
            (format!("const {pre}_params *p"), "p"),
            (format!("const {pre}_gains *g"), "g"),
            (u.x_decl(), "x"),
            (u.yd_decl(), "yd"),
        ];
        u.api.ops = u.program(
            g,
            &names,
            "eval_step",
            if self.integral {
                "s₀_j, a_j (ṡ₀ = a + B u) and the decoupling matrix B_jk = ∂ṡ₀_j/∂u_k row by row"
            } else {
                "s_j, a_j (ṡ = a + B u) and the decoupling matrix B_jk = ∂ṡ_j/∂u_k row by row"
            },
            &args,
            &step_roots(law),
        );
        u.api.ops_function = format!("{pre}_eval_step");
        u.program(
            g,
            &names,
            "eval_surface",
            "s_j (s₀_j for the integral surface)",
            &args,
            &law.s,
        );
        let mut dot_args = args.to_vec();
        dot_args.push((format!("const {ty} u[{}]", self.mm), "u"));
        let mut dot_names = names.clone();
        let inputs: Vec<_> = m.inputs.iter().map(|i| i.sym).collect();
        dot_names.array("u", &inputs);
        let mut roots = law.s.clone();
        roots.extend(&law.s_dot);
        u.program(
            g,
            &dot_names,
            "eval_lyapunov_dot",
            "s_j, then ṡ_j along the model with input u",
            &dot_args,
            &roots,
        );
    }

    /// `for (j = 0; j < M; j++) { body }`, unindented.
    fn each(&self, body: &str) -> String {
        format!("for (j = 0; j < {}; j++) {{\n{}}}\n", self.mm, ind(1, body))
    }

    /// `const T bm[M][M] = {{out[2M], …}, …};`: B from `eval_step`'s outputs.
    fn matrix(&self) -> String {
        let mm = self.mm;
        let rows: Vec<String> = (0..mm)
            .map(|j| {
                let row: Vec<String> = (0..mm)
                    .map(|k| format!("out[{}]", 2 * mm + j * mm + k))
                    .collect();
                format!("{{{}}}", row.join(", "))
            })
            .collect();
        format!(
            "const {} bm[{mm}][{mm}] = {{{}}};\n",
            self.ty,
            rows.join(", ")
        )
    }

    /// `rhs_j = −a_j (− λ s₀_j)`.
    fn rhs(&self) -> String {
        let mm = self.mm;
        self.each(&if self.integral {
            format!("rhs[j] = -out[{mm} + j] - g->lambda * out[j];\n")
        } else {
            format!("rhs[j] = -out[{mm} + j];\n")
        })
    }

    /// `e = P_solve_M(bm, rhs, g->min_conditioning, sol);`
    fn solve(&self) -> String {
        format!(
            "e = {}_solve_{}(bm, rhs, g->min_conditioning, sol);\n",
            self.pre, self.mm
        )
    }

    /// The locals of a step (`sol` zeroed: it is read only after a solve that wrote it, which
    /// GCC's -Wmaybe-uninitialized cannot see through the weakest-row search).
    fn locals(&self) -> String {
        let (ty, mm, k) = (self.ty, self.mm, self.k);
        format!("{ty} out[{k}];\n{ty} rhs[{mm}];\n{ty} sol[{mm}] = {{0}};\nint j;\nint e;\n")
    }

    /// Without state: `control_checked` is the Rust `step` without the held output.
    fn stateless_functions(&self, u: &mut Unit) {
        let (pre, ty, up, mm) = (&self.pre, self.ty, &self.up, self.mm);
        let common = &self.common;
        let reach = reach_call(pre, self.rl, "", "g->reaching[j]", "out[j]");
        let fail = format!("if (e != {up}_OK) {{\n    return e;\n}}\n");
        let body = format!(
            "{locals}e = {pre}_invalid_gain(g);\nif (e != {up}_OK) {{\n    return e;\n}}\n\
             if (!({finite})) {{\n    return {up}_NON_FINITE_INPUT;\n}}\n\
             {pre}_eval_step(p, g, x, yd, out);\n{{\n{inner}}}\n{fail}{copy}return {up}_OK;\n",
            locals = self.locals(),
            finite = self.finite,
            inner = ind(
                1,
                &format!(
                    "{}{}/* Probe B as the Rust step does. */\n{}{fail}{}{}",
                    self.matrix(),
                    self.rhs(),
                    self.solve(),
                    self.each(&format!("rhs[j] += {reach};\n")),
                    self.solve()
                )
            ),
            copy = self.each("u[j] = sol[j];\n"),
        );
        u.public(
            "The control in u, or why it cannot be computed (u untouched): INVALID_GAIN - i for a\n\
             design parameter that is not finite and positive (see invalid_gain; tested first),\n\
             NON_FINITE_INPUT for a non-finite x or yd; i > 0 (SingularGain, i the row of B with the smallest Σ_k |B_ik|)\n\
             where the decoupling matrix B is singular or its Hadamard ratio is below\n\
             min_conditioning; NON_FINITE_OUTPUT for an overflow. B u = −a is solved first (as the\n\
             Rust step probes B), then B u = −a + v(s).",
            &format!("int {pre}_control_checked({common}, {ty} u[{mm}])"),
            &["p", "g", "x", "yd", "u"],
            &ind(1, &body),
        );
        let body = format!(
            "int j;\nif ({pre}_control_checked(p, g, x, yd, u) != {up}_OK) {{\n{}}}\n",
            ind(1, &self.each("u[j] = NAN;\n"))
        );
        u.public(
            "The control u = B⁻¹ (−a + v(s)) in u; NaN in every entry where control_checked\n\
             reports an error (the Rust equivalent_control's convention).",
            &format!("void {pre}_control({common}, {ty} u[{mm}])"),
            &["p", "g", "x", "yd", "u"],
            &ind(1, &body),
        );
    }

    /// With state: `init`, `step` (the Rust `step` statement by statement), and `control` and
    /// `control_checked` as `step` on a copy.
    fn stateful_functions(&self, u: &mut Unit) {
        let (pre, ty, up, mm, zero) = (&self.pre, self.ty, &self.up, self.mm, &self.zero);
        let common = &self.common;
        let mut init = "int j;\n".to_string();
        if self.rl.has_state() {
            init.push_str(&self.each(&format!(
                "{pre}_reaching_{}_reset(&st->reaching[j], &g->reaching[j]);\n",
                self.rl.name()
            )));
        }
        if self.integral {
            init.push_str(&self.each(&format!(
                "st->integral[j] = {zero};\nst->s0_start[j] = {zero};\n"
            )));
            init.push_str("st->started = 0;\n");
        }
        init.push_str(&self.each(&format!("st->last[j] = {zero};\n")));
        init.push_str(&format!("st->fault = {up}_OK;\n"));
        u.public(
            "Starts (or restarts) the controller: the reaching laws' initial states (read from g),\n\
             the integral surface's start, no held output (0), no fault.",
            &format!("void {pre}_init({pre}_state *st, const {pre}_gains *g)"),
            &["st", "g"],
            &ind(1, &init),
        );
        let hold = |code: &str| -> String {
            format!(
                "st->fault = {code};\n{}return;\n",
                self.each("u[j] = st->last[j];\n")
            )
        };
        let start = if self.integral {
            format!(
                "if (!st->started) {{\n{}    st->started = 1;\n}}\n",
                ind(
                    1,
                    &self.each(&format!(
                        "st->s0_start[j] = out[j];\nst->integral[j] = {zero};\n"
                    ))
                )
            )
        } else {
            String::new()
        };
        let sigma = if self.integral {
            "out[j] - st->s0_start[j] + g->lambda * st->integral[j]"
        } else {
            "out[j]"
        };
        let reach = reach_call(pre, self.rl, "st->reaching[j]", "g->reaching[j]", "sigma");
        let advance = if self.integral {
            self.each("st->integral[j] += out[j] * dt;\n")
        } else {
            String::new()
        };
        let inner = format!(
            "{}{}/* Probe B before advancing any reaching law. */\n{}if (e != {up}_OK) {{\n{}}}\n{start}{}{}",
            self.matrix(),
            self.rhs(),
            self.solve(),
            ind(1, &hold("e")),
            self.each(&format!(
                "const {ty} sigma = {sigma};\nrhs[j] += {reach};\n"
            )),
            self.solve(),
        );
        let body = format!(
            "{locals}e = {pre}_invalid_gain(g);\nif (e != {up}_OK) {{\n{invalid}}}\n\
             if (!({finite})) {{\n{nonfinite}}}\n{pre}_eval_step(p, g, x, yd, out);\n{{\n{inner}}}\n\
             if (e != {up}_OK) {{\n{failed}}}\n{keep}\
             if (!(dt > {zero} && isfinite(dt))) {{\n    st->fault = {up}_INVALID_STEP;\n    return;\n}}\n\
             {advance}st->fault = {up}_OK;\n",
            locals = self.locals(),
            finite = self.finite,
            nonfinite = ind(1, &hold(&format!("{up}_NON_FINITE_INPUT"))),
            invalid = ind(1, &hold("e")),
            inner = ind(1, &inner),
            failed = ind(1, &hold("e")),
            keep = self.each("st->last[j] = sol[j];\nu[j] = sol[j];\n"),
        );
        u.public(
            "One sample: B u = −a (− λ s₀) + v(σ), v_j from reaching law j advanced by dt, written to\n\
             u. A design parameter that is not finite and positive (INVALID_GAIN - i, see\n\
             invalid_gain) holds the last good input. B u = −a (− λ s₀) is solved first: where that fails (non-finite input, B singular\n\
             or its Hadamard ratio below min_conditioning: i > 0 the row with the smallest\n\
             Σ_k |B_ik|, an overflow) no reaching law advances; where either solve fails the last\n\
             good input is held (0 before the first) and st->fault says why. A dt that is not a\n\
             finite positive number gives this sample's control but advances nothing (INVALID_STEP:\n\
             neither the reaching laws, which check dt themselves, nor the integral). A plant\n\
             started exactly where B is singular and that does not move under u = 0 stays there:\n\
             start elsewhere, or supply an open-loop input until st->fault clears.",
            &format!("void {pre}_step({pre}_state *st, {common}, {ty} dt, {ty} u[{mm}])"),
            &["st", "p", "g", "x", "yd", "dt", "u"],
            &ind(1, &body),
        );
        let st_common = format!("const {pre}_state *st, {common}");
        let body = format!(
            "{pre}_state c = *st;\n{ty} v[{mm}];\nint j;\n{pre}_step(&c, p, g, x, yd, dt, v);\n\
             if (c.fault == {up}_OK || c.fault == {up}_INVALID_STEP) {{\n{}}}\nreturn c.fault;\n",
            ind(1, &self.each("u[j] = v[j];\n")),
        );
        u.public(
            "The control step() would give now in u (the state is not advanced), or why it would\n\
             hold its output (u untouched): INVALID_GAIN - i, NON_FINITE_INPUT, i > 0 for a singular or\n\
             ill-conditioned decoupling matrix, NON_FINITE_OUTPUT; INVALID_STEP (u set) for an\n\
             unusable dt.",
            &format!("int {pre}_control_checked({st_common}, {ty} dt, {ty} u[{mm}])"),
            &["st", "p", "g", "x", "yd", "dt", "u"],
            &ind(1, &body),
        );
        let body = format!(
            "int j;\nconst int e = {pre}_control_checked(st, p, g, x, yd, dt, u);\n\
             if (!(e == {up}_OK || e == {up}_INVALID_STEP)) {{\n{}}}\n",
            ind(1, &self.each("u[j] = NAN;\n")),
        );
        u.public(
            "The control step() would give now in u (the state is not advanced); NaN in every\n\
             entry where step() would hold its output (the Rust equivalent_control's convention).",
            &format!("void {pre}_control({st_common}, {ty} dt, {ty} u[{mm}])"),
            &["st", "p", "g", "x", "yd", "dt", "u"],
            &ind(1, &body),
        );
    }

    /// `lyapunov` and `lyapunov_dot`: V = ½ Σ σ_j², V̇ = Σ σ_j σ̇_j.
    fn certificate(&self, u: &mut Unit) {
        let (pre, ty, mm, zero) = (&self.pre, self.ty, self.mm, &self.zero);
        let common = &self.common;
        let (st_arg, mut a) = if self.stateful {
            (format!("const {pre}_state *st, "), vec!["st"])
        } else {
            (String::new(), vec![])
        };
        a.extend(["p", "g", "x", "yd"]);
        // σ_j of the Rust `surface`: s_j, or for the integral surface 0 before the first step.
        let sigma = if self.integral {
            format!("st->started ? out[j] - st->s0_start[j] + g->lambda * st->integral[j] : {zero}")
        } else {
            "out[j]".to_string()
        };
        let half = u.t.lit(0.5);
        let body = format!(
            "{ty} out[{mm}];\n{ty} acc = {zero};\nint j;\n{pre}_eval_surface(p, g, x, yd, out);\n{}return acc;\n",
            self.each(&format!(
                "const {ty} sigma = {sigma};\nacc += {half} * sigma * sigma;\n"
            )),
        );
        u.public(
            "V = ½ Σ s_j² (½ Σ σ_j² for the integral surface).",
            &format!("{ty} {pre}_lyapunov({st_arg}{common})"),
            &a,
            &ind(1, &body),
        );
        a.push("u");
        let sdot = if self.integral {
            format!("out[{mm} + j] + g->lambda * out[j]")
        } else {
            format!("out[{mm} + j]")
        };
        let body = format!(
            "{ty} out[{}];\n{ty} acc = {zero};\nint j;\n{pre}_eval_lyapunov_dot(p, g, x, yd, u, out);\n{}return acc;\n",
            2 * mm,
            self.each(&format!(
                "const {ty} sigma = {sigma};\nacc += sigma * ({sdot});\n"
            )),
        );
        u.public(
            "V̇ = Σ s_j ṡ_j along the model with input u (Σ σ_j (ṡ₀_j + λ s₀_j) for the integral\n\
             surface).",
            &format!("{ty} {pre}_lyapunov_dot({st_arg}{common}, const {ty} u[{mm}])"),
            &a,
            &ind(1, &body),
        );
    }
}

/// Every non-empty line of `text` indented by `depth` × four spaces.
fn ind(depth: usize, text: &str) -> String {
    let pad = "    ".repeat(depth);
    text.lines()
        .map(|l| {
            if l.is_empty() {
                "\n".to_string()
            } else {
                format!("{pad}{l}\n")
            }
        })
        .collect()
}
