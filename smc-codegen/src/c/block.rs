//! C export of multi-input (block) backstepping: the functions of `PBackstepping` for a block
//! strict-feedback plant that compute (see [`crate::emit::block`]), from the same programs.

use super::runtime::Piece;
use super::{Unit, all_finite, elements};
use crate::design::block::{BlockLaw, BlockStrictFeedback};
use crate::emit::block::checked_blocks;
use crate::model::Model;

/// Writes the gains struct and `control`, `control_checked`, `lyapunov`, `lyapunov_dot`.
pub(crate) fn write(u: &mut Unit, m: &Model, p: &BlockStrictFeedback, law: &BlockLaw) {
    let g = &m.graph;
    let n = m.states.len();
    let (mm, nb) = (p.m, p.x.len());
    let nyd = mm * (nb + 1);
    let (pre, ty) = (u.p().to_string(), u.ty());
    u.api.reference = nyd;
    let names_of = |syms: &[smc_symbolic::Sym]| -> String {
        syms.iter()
            .map(|&s| g.sym_name(s))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let blocks: Vec<String> = p.x.iter().map(|b| format!("[{}]", names_of(b))).collect();
    u.about = format!(
        "Multi-input backstepping (block strict-feedback form, Krstić, Kanellakopoulos & Kokotović\n\
         1995 §6.1 in vector form) for the plant `{}`: x = [{}] in blocks {}, u = [{}];\n\
         yd = [y1, y1', …, y1^({nb}), y2, …] output by output (the outputs are the first block's\n\
         states). The certificate V̇ = −Σ z_iᵀ K_i z_i under u was checked when the law was derived.",
        m.item.ident,
        m.states
            .iter()
            .map(|s| s.ident.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        blocks.join(" "),
        m.inputs
            .iter()
            .map(|s| s.ident.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let min_ratio = match u.t.float {
        smc_symbolic::FloatTy::F64 => f64::EPSILON.sqrt(),
        smc_symbolic::FloatTy::F32 => f64::from(f32::EPSILON.sqrt()),
    };
    let gains_fields = [
        (
            format!("{ty} k[{n}]"),
            "gains k_1..k_N > 0 in state order (required)".to_string(),
        ),
        (
            format!("{ty} min_conditioning"),
            "an input matrix G_i whose Hadamard ratio |det G_i|/Π‖rows‖ is below this counts as \
             singular in control_checked (default √ε)"
                .to_string(),
        ),
    ];
    let mut defaults: Vec<(String, String)> = (0..n)
        .map(|i| (format!("k[{i}]"), "NAN".to_string()))
        .collect();
    defaults.push((
        "min_conditioning".to_string(),
        smc_symbolic::c_literal(u.t.float, min_ratio),
    ));
    u.gains(
        "Gains of the law (runtime values, as in the Rust controller).",
        &gains_fields,
        &defaults,
    );

    let mut names = u.plant_names(m);
    let yd_flat: Vec<_> = law.yd.iter().flatten().copied().collect();
    names.array("yd", &yd_flat);
    for (i, s) in law.k.iter().enumerate() {
        names.expr(*s, format!("g->k[{i}]"));
    }
    let args = [
        (format!("const {pre}_params *p"), "p"),
        (format!("const {pre}_gains *g"), "g"),
        (u.x_decl(), "x"),
        (u.yd_decl(), "yd"),
    ];
    let ops = u.program(g, &names, "eval_control", "u = α_B(x, yd)", &args, &law.u);
    u.api.ops = ops;
    u.api.ops_function = format!("{pre}_eval_control");
    let (varying, checked_roots) = checked_blocks(g, p, law);
    u.program(
        g,
        &names,
        "eval_checked",
        "the entries of the input matrices that vary, then u",
        &args,
        &checked_roots,
    );
    u.program(
        g,
        &names,
        "eval_lyapunov",
        "V = ½ Σ |z_i|²",
        &args,
        &[law.v],
    );
    let mut dot_args = args.to_vec();
    dot_args.push((format!("const {ty} u[{mm}]"), "u"));
    let mut dot_names = names.clone();
    let inputs: Vec<_> = m.inputs.iter().map(|i| i.sym).collect();
    dot_names.array("u", &inputs);
    u.program(
        g,
        &dot_names,
        "eval_lyapunov_dot",
        "V̇ = Σ z_iᵀ ż_i along the model with input u",
        &dot_args,
        &[law.v_dot],
    );

    let common = format!("{}, {}, {}", u.pg_decl(), u.x_decl(), u.yd_decl());
    let call = "p, g, x, yd";
    let copy_out: String = (0..mm)
        .map(|j| format!("    u[{j}] = out[{j}];\n"))
        .collect();
    u.public(
        "The control u = α_B(x, yd), written to u. Where an input matrix G_i is singular the law\n\
         divides by det G_i = 0 and returns ±∞ or NaN, as IEEE 754 division does; use the checked\n\
         variant to be told instead.",
        &format!("void {pre}_control({common}, {ty} u[{mm}])"),
        &["p", "g", "x", "yd", "u"],
        &format!("    {ty} out[{mm}];\n    {pre}_eval_control({call}, out);\n{copy_out}"),
    );
    let mut inputs_all = elements("x", n);
    inputs_all.extend(elements("yd", nyd));
    let per = mm * mm;
    let mut checks = String::new();
    for (slot, &i) in varying.iter().enumerate() {
        u.rt.need(Piece::HadamardRatio(mm));
        let rows: Vec<String> = (0..mm)
            .map(|r| {
                let row: Vec<String> = (0..mm)
                    .map(|c| format!("out[{}]", slot * per + r * mm + c))
                    .collect();
                format!("{{{}}}", row.join(", "))
            })
            .collect();
        checks.push_str(&format!(
            "    {{\n        const {ty} gm[{mm}][{mm}] = {{{}}};\n        if (!({pre}_hadamard_ratio_{mm}(gm) >= g->min_conditioning)) {{\n            return {};\n        }}\n    }}\n",
            rows.join(", "),
            i + 1
        ));
    }
    let up = pre.to_uppercase();
    let first_u = varying.len() * per;
    let finite_u: Vec<String> = (0..mm).map(|j| format!("out[{}]", first_u + j)).collect();
    let write_u: String = (0..mm)
        .map(|j| format!("    u[{j}] = out[{}];\n", first_u + j))
        .collect();
    let gain_checks = u.positive_checks("g->k", n, 0);
    u.invalid_gain_fn("the gains k_1..k_N (index i, state order)", &gain_checks);
    u.public(
        "The control in u, or why it cannot be computed (u untouched): INVALID_GAIN - i for a\n\
         gain k_i that is not finite and positive (tested first), NON_FINITE_INPUT for a\n\
         non-finite x or yd, i > 0 for an input matrix G_i singular or ill-conditioned at this\n\
         state (i the block), NON_FINITE_OUTPUT for a result that overflowed.",
        &format!("int {pre}_control_checked({common}, {ty} u[{mm}])"),
        &["p", "g", "x", "yd", "u"],
        &format!(
            "    {ty} out[{len}];\n    const int ge = {pre}_invalid_gain(g);\n    if (ge != {up}_OK) {{\n        return ge;\n    }}\n    \
             if (!({finite})) {{\n        return {up}_NON_FINITE_INPUT;\n    }}\n    \
             {pre}_eval_checked({call}, out);\n{checks}    if (!({finite_out})) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n\
             {write_u}    return {up}_OK;\n",
            len = checked_roots.len(),
            finite = all_finite(&inputs_all),
            finite_out = all_finite(&finite_u),
        ),
    );
    let a = ["p", "g", "x", "yd"];
    u.public(
        "V = ½ Σ |z_i|².",
        &format!("{ty} {pre}_lyapunov({common})"),
        &a,
        &format!("    {ty} out[1];\n    {pre}_eval_lyapunov({call}, out);\n    return out[0];\n"),
    );
    u.public(
        "V̇ = Σ z_iᵀ ż_i along the model with input u (equal to −Σ z_iᵀ K_i z_i when u is the\n\
         control).",
        &format!("{ty} {pre}_lyapunov_dot({common}, const {ty} u[{mm}])"),
        &["p", "g", "x", "yd", "u"],
        &format!(
            "    {ty} out[1];\n    {pre}_eval_lyapunov_dot({call}, u, out);\n    return out[0];\n"
        ),
    );
}
