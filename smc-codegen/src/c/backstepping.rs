//! C export of analytic backstepping: the functions of `PBackstepping` that compute (see
//! [`crate::emit::backstepping`]), from the same programs, and its `step` with the input limit
//! (the law is stateless; the state is the limit's memory, the held output and the fault).

use super::{Unit, all_finite, elements};
use crate::design::backstepping::{Law, StrictFeedback};
use crate::emit::backstepping::varying_gains;
use crate::model::Model;

/// Writes the gains and state structs and `control`, `control_checked`, `init`, `step`,
/// `set_input_limit`, `lyapunov`, `lyapunov_dot`.
pub(crate) fn write(u: &mut Unit, m: &Model, p: &StrictFeedback, law: &Law) {
    let g = &m.graph;
    let n = m.states.len();
    let (pre, ty) = (u.p().to_string(), u.ty());
    u.api.reference = n + 1;
    u.api.stateful = true;
    u.about = format!(
        "Analytic backstepping (Krstić, Kanellakopoulos & Kokotović 1995, with the cross term)\n\
         for the plant `{}`: x = [{}], u = {}, yd[k] = the k-th derivative of the reference.\n\
         The certificate V̇ = −Σ k_i z_i² under u was checked when the law was derived.",
        m.item.ident,
        m.states
            .iter()
            .map(|s| s.ident.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        m.inputs[0].ident
    );
    let gains_fields = [
        (
            format!("{ty} k[{n}]"),
            "gains k_1..k_n, finite and > 0 (required; otherwise the checked calls and step() refuse them: INVALID_GAIN - i)".to_string(),
        ),
        (
            format!("{ty} min_gain"),
            "|g_i(x)| at or below this counts as vanishing in control_checked (default: the float's ε)"
                .to_string(),
        ),
    ];
    let mut defaults: Vec<(String, String)> = (0..n)
        .map(|i| (format!("k[{i}]"), "NAN".to_string()))
        .collect();
    defaults.push(("min_gain".to_string(), u.t.epsilon()));
    let mut gains_fields = gains_fields.to_vec();
    if law.weights.is_some() {
        gains_fields.push((
            format!("{ty} weights[{n}]"),
            "weights c_1..c_n > 0 of V = ½ Σ c_i z_i² (default 1; set with _set_weights)"
                .to_string(),
        ));
        gains_fields.push((
            format!("{ty} ratios[{}]", n - 1),
            "w_i = c_(i−1)/c_i, i = 2..n, which the law reads (kept by _set_weights)".to_string(),
        ));
        let one = smc_symbolic::c_literal(u.t.float, 1.0);
        defaults.extend((0..n).map(|i| (format!("weights[{i}]"), one.clone())));
        defaults.extend((0..n - 1).map(|i| (format!("ratios[{i}]"), one.clone())));
    }
    let (limit_field, limit_defaults) = u.input_limit_gains();
    gains_fields.push(limit_field);
    defaults.extend(limit_defaults);
    u.gains(
        "Gains of the law (runtime values, as in the Rust controller).",
        &gains_fields,
        &defaults,
    );
    let up = pre.to_uppercase();
    u.types.push_str(&format!(
        "/** What step() keeps (the law itself is stateless): the input limit's last input, the held\n * output and the last fault. control() and the other calls do not read it. */\n\
         typedef struct {pre}_state {{\n    {pre}_input_limit limit;\n    \
         {ty} last; /**< the control step() holds on a fault (0 before the first) */\n    \
         int fault; /**< why the last step() held its output ({up}_OK if it did not) */\n}} {pre}_state;\n\n"
    ));

    let mut names = u.plant_names(m);
    names.array("yd", &law.yd);
    let ks: Vec<String> = (0..n).map(|i| format!("g->k[{i}]")).collect();
    for (s, k) in law.k.iter().zip(ks) {
        names.expr(*s, k);
    }
    if let Some(wt) = &law.weights {
        for (i, &c) in wt.c.iter().enumerate() {
            names.expr(c, format!("g->weights[{i}]"));
        }
        for (i, &w) in wt.w.iter().enumerate() {
            names.expr(w, format!("g->ratios[{i}]"));
        }
    }
    let args = [
        (format!("const {pre}_params *p"), "p"),
        (format!("const {pre}_gains *g"), "g"),
        (u.x_decl(), "x"),
        (u.yd_decl(), "yd"),
    ];
    let varying = varying_gains(g, p);
    let ops = u.program(g, &names, "eval_control", "u = α_n(x, yd)", &args, &[law.u]);
    u.api.ops = ops;
    u.api.ops_function = format!("{pre}_eval_control");
    let mut checked_roots: Vec<_> = varying.iter().map(|&i| p.g[i]).collect();
    checked_roots.push(law.u);
    u.program(
        g,
        &names,
        "eval_checked",
        "the input gains that vary with x, then u",
        &args,
        &checked_roots,
    );
    u.program(g, &names, "eval_lyapunov", "V = ½ Σ z_i²", &args, &[law.v]);
    let mut dot_args = args.to_vec();
    dot_args.push((format!("{ty} u"), "u"));
    let mut dot_names = names.clone();
    dot_names.expr(m.inputs[0].sym, "u".to_string());
    u.program(
        g,
        &dot_names,
        "eval_lyapunov_dot",
        "V̇ = Σ z_i ż_i along the model with input u",
        &dot_args,
        &[law.v_dot],
    );

    let common = format!("{}, {}, {}", u.pg_decl(), u.x_decl(), u.yd_decl());
    let call = "p, g, x, yd";
    let a = ["p", "g", "x", "yd"];
    u.public(
        "The control u = α_n(x, yd). Where an input gain g_i(x) vanishes the law divides by\n\
         zero and returns ±∞ or NaN, as IEEE 754 division does; non-finite input propagates.\n\
         Gains that are not finite and positive are used as given (no certificate when a gain\n\
         is not positive). Use the checked variant to be told instead.",
        &format!("{ty} {pre}_control({common})"),
        &a,
        &format!("    {ty} out[1];\n    {pre}_eval_control({call}, out);\n    return out[0];\n"),
    );
    let mut inputs = elements("x", n);
    inputs.extend(elements("yd", n + 1));
    let checks: String = varying
        .iter()
        .enumerate()
        .map(|(j, &i)| {
            format!(
                "    if (!(out[{j}] > g->min_gain || out[{j}] < -g->min_gain)) {{\n        return {};\n    }}\n",
                i + 1
            )
        })
        .collect();
    let k = varying.len();
    let mut gain_checks = u.positive_checks("g->k", n, 0);
    let mut what = "the gains k_1..k_n (index i)".to_string();
    if law.weights.is_some() {
        gain_checks.push_str(&u.positive_checks("g->weights", n, n));
        what.push_str(" and the weights c_1..c_n (index n + i)");
    }
    u.invalid_gain_fn(&what, &gain_checks);
    u.public(
        "The control in *u, or why it cannot be computed (u untouched): INVALID_GAIN - i for a\n\
         design parameter that is not finite and positive (see invalid_gain; tested first),\n\
         NON_FINITE_INPUT for a non-finite x or yd, i > 0 for an input gain with |g_i(x)| ≤ min_gain, NON_FINITE_OUTPUT\n\
         for a result that overflowed.",
        &format!("int {pre}_control_checked({common}, {ty} *u)"),
        &["p", "g", "x", "yd", "u"],
        &format!(
            "    {ty} out[{len}];\n    const int ge = {pre}_invalid_gain(g);\n    if (ge != {up}_OK) {{\n        return ge;\n    }}\n    \
             if (!({finite})) {{\n        return {up}_NON_FINITE_INPUT;\n    }}\n    \
             {pre}_eval_checked({call}, out);\n{checks}    if (!isfinite(out[{k}])) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n    \
             *u = out[{k}];\n    return {up}_OK;\n",
            len = k + 1,
            finite = all_finite(&inputs),
        ),
    );
    let zero = u.t.lit(0.0);
    u.public(
        "Starts (or restarts) step(): the input limit forgets its last input; no held output, no\n\
         fault. g is not read.",
        &format!("void {pre}_init({pre}_state *st, const {pre}_gains *g)"),
        &["st", "g"],
        &format!(
            "    {pre}_input_limit_reset(&st->limit);\n    st->last = {zero};\n    st->fault = {up}_OK;\n"
        ),
    );
    u.public(
        "One sample: control_checked through the input limit (magnitude, then rate over dt); on\n\
         an error the last good control is held (0 before the first) and st->fault says why.",
        &format!("{ty} {pre}_step({pre}_state *st, {common}, {ty} dt)"),
        &["st", "p", "g", "x", "yd", "dt"],
        &format!(
            "    {ty} u;\n    const int e = {pre}_control_checked({call}, &u);\n    \
             if (e != {up}_OK) {{\n        st->fault = e;\n        return st->last;\n    }}\n    \
             u = {pre}_input_limit_apply(&st->limit, &g->input_limit, u, dt);\n    \
             st->last = u;\n    st->fault = {up}_OK;\n    return u;\n"
        ),
    );
    u.input_limit_setter(
        "While a limit is active V̇ = −Σ c_i k_i z_i² + c_n z_n g_n (u − u⁰), which can be positive.",
    );
    if law.weights.is_some() {
        u.public(
            "Sets the weights c_1..c_n of V = ½ Σ c_i z_i² and their ratios w_i = c_(i−1)/c_i\n\
             (as the Rust controller's with_weights): the cross terms become w_i·g_(i−1)·z_(i−1)\n\
             and V̇ = −Σ c_i k_i z_i². The weights are kept as given (as with_weights does): 1 when\n\
             every one is finite and positive, 0 otherwise, and then the checked calls and step\n\
             refuse them (INVALID_GAIN − (n + i) for c_i).",
            &format!("int {pre}_set_weights({pre}_gains *g, const {ty} c[{n}])"),
            &["g", "c"],
            &format!(
                "    int i;\n    int ok = 1;\n    for (i = 0; i < {n}; i++) {{\n        ok &= isfinite(c[i]) && c[i] > 0;\n        g->weights[i] = c[i];\n    }}\n    \
                 for (i = 0; i + 1 < {n}; i++) {{\n        g->ratios[i] = c[i] / c[i + 1];\n    }}\n    return ok;\n"
            ),
        );
    }
    u.public(
        "V = ½ Σ c_i z_i² (c_i = 1 unless set).",
        &format!("{ty} {pre}_lyapunov({common})"),
        &a,
        &format!("    {ty} out[1];\n    {pre}_eval_lyapunov({call}, out);\n    return out[0];\n"),
    );
    u.public(
        "V̇ = Σ c_i z_i ż_i along the model with input u (equal to −Σ c_i k_i z_i² when u is the\n\
         control).",
        &format!("{ty} {pre}_lyapunov_dot({common}, {ty} u)"),
        &["p", "g", "x", "yd", "u"],
        &format!(
            "    {ty} out[1];\n    {pre}_eval_lyapunov_dot({call}, u, out);\n    return out[0];\n"
        ),
    );
}
