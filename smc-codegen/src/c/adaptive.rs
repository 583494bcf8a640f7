//! C export of adaptive backstepping with tuning functions (`unknown(..)`): the functions of
//! the adaptive `PBackstepping` (see [`crate::emit::adaptive`]), from the same programs, with
//! the projection's choice of frozen components (`__smc_gamma`) and the estimate's update
//! (`step`) ported statement by statement.
//!
//! The Rust controller owns the plant, the gains, Γ and θ̂; here, as for the other exports, the
//! plant is `<p>_params`, the gains and Γ are `<p>_gains`, and what the controller changes —
//! θ̂, the projection's box, the held output and the fault — is `<p>_state`.

use super::{Unit, all_finite, elements};
use crate::design::adaptive::{AdaptiveLaw, LinearlyParametrized};
use crate::emit::backstepping::varying_gains;
use crate::model::Model;

/// Writes the gains and state structs and `init`, `reset`, `set_bounds`, `clear_bounds`,
/// `control`, `adaptation`, `law_checked`, `control_checked`, `adaptation_checked`, `step`,
/// `lyapunov`, `lyapunov_dot`.
pub(crate) fn write(u: &mut Unit, m: &Model, lp: &LinearlyParametrized, law: &AdaptiveLaw) {
    let g = &m.graph;
    let n = m.states.len();
    let np = m.unknowns.len();
    let s = &law.syms;
    let (pre, ty) = (u.p().to_string(), u.ty());
    let up = pre.to_uppercase();
    let unknowns: Vec<String> = m.unknowns.iter().map(|v| v.ident.to_string()).collect();
    u.api.reference = n + 1;
    u.api.stateful = true;
    u.api.control_takes_state = true;
    u.api.unknowns = unknowns.clone();
    u.about = format!(
        "Adaptive backstepping with tuning functions (Krstić, Kanellakopoulos & Kokotović 1995,\n\
         §4.2, Table 4.1) for the plant `{}`: x = [{}], u = {}, yd[k] = the k-th derivative of\n\
         the reference. The unknown fields θ = [{}] are estimated online: st->theta_hat starts at\n\
         their values in the params (<p>_init) and moves at θ̂̇ = Γτ_n (<p>_adaptation) on every\n\
         <p>_step. The certificate V̇ = −Σ k_i z_i² (V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j, for\n\
         every θ and θ̂) was checked when the law was derived.",
        m.item.ident,
        m.states
            .iter()
            .map(|v| v.ident.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        m.inputs[0].ident,
        unknowns.join(", "),
    )
    .replace("<p>", &pre);

    // Gains and state.
    let fields = [
        (
            format!("{ty} k[{n}]"),
            "gains k_1..k_n > 0 (required)".to_string(),
        ),
        (
            format!("{ty} gamma[{np}]"),
            format!(
                "adaptation gains γ_1..γ_P > 0, Γ = diag γ, in the order [{}] (required)",
                unknowns.join(", ")
            ),
        ),
        (
            format!("{ty} min_gain"),
            "|g_i(x)| at or below this counts as vanishing in the checked calls and step (default: the float's ε)"
                .to_string(),
        ),
    ];
    let mut defaults: Vec<(String, String)> = (0..n)
        .map(|i| (format!("k[{i}]"), "NAN".to_string()))
        .collect();
    defaults.extend((0..np).map(|j| (format!("gamma[{j}]"), "NAN".to_string())));
    defaults.push(("min_gain".to_string(), u.t.epsilon()));
    u.gains(
        "Gains of the law and of the update law (runtime values, as in the Rust controller).",
        &fields,
        &defaults,
    );
    u.types.push_str(&format!(
        "/** Number of unknown parameters (the length of theta_hat, gamma and the adaptation). */\n\
         #define {up}_UNKNOWNS {np}\n\n\
         /** The controller's state: the estimate, the projection's box, the held output and the last fault. */\n\
         typedef struct {pre}_state {{\n    \
         {ty} theta_hat[{np}]; /**< the estimate θ̂ of [{list}] (the Rust theta_hat; may be set directly) */\n    \
         {ty} lower[{np}]; /**< the box of <p>_set_bounds (−∞ when none) */\n    \
         {ty} upper[{np}]; /**< (+∞ when none) */\n    \
         {ty} last; /**< the control step() holds on a fault (0 before the first) */\n    \
         int fault; /**< why the last step() held its output or did not adapt ({up}_OK if it did not) */\n}} {pre}_state;\n\n",
        list = unknowns.join(", "),
    ).replace("<p>", &pre));

    // Programs: the law (u, θ̂̇ = Γτ_n and τ_n, whose signs the projection reads) at the
    // effective gains `gamma`, the input gains, V and V̇.
    let mut names = u.plant_names(m);
    names.array("yd", &s.yd);
    for (i, &k) in s.k.iter().enumerate() {
        names.expr(k, format!("g->k[{i}]"));
    }
    names.array("theta_hat", &s.theta_hat);
    names.array("gamma", &s.gamma);
    for (j, &w) in s.weight.iter().enumerate() {
        names.expr(w, format!("g->gamma[{j}]"));
    }
    let args = vec![
        (format!("const {pre}_params *p"), "p"),
        (format!("const {pre}_gains *g"), "g"),
        (format!("const {ty} theta_hat[{np}]"), "theta_hat"),
        (format!("const {ty} gamma[{np}]"), "gamma"),
        (u.x_decl(), "x"),
        (u.yd_decl(), "yd"),
    ];
    let mut law_roots = vec![law.u];
    law_roots.extend(&law.theta_hat_dot);
    law_roots.extend(law.tau[n - 1].iter());
    let k = law_roots.len();
    u.api.ops = u.program(
        g,
        &names,
        "eval_law",
        "u, θ̂̇ = Γτ_n and τ_n at the estimate theta_hat and the adaptation gains gamma",
        &args,
        &law_roots,
    );
    u.api.ops_function = format!("{pre}_eval_law");
    let varying = varying_gains(g, &lp.plant);
    if !varying.is_empty() {
        u.program(
            g,
            &names,
            "eval_input_gains",
            "the input gains g_1(x)..g_n(x)",
            &[(format!("const {pre}_params *p"), "p"), (u.x_decl(), "x")],
            &lp.plant.g,
        );
    }
    let mut v_names = names.clone();
    v_names.array("theta", &lp.theta);
    let mut v_args = args.clone();
    v_args.push((format!("const {ty} theta[{np}]"), "theta"));
    u.program(
        g,
        &v_names,
        "eval_lyapunov",
        "V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j for the true θ",
        &v_args,
        &[law.v],
    );
    let mut dot_names = v_names.clone();
    dot_names.expr(m.inputs[0].sym, "u".to_string());
    dot_names.array("rate", &s.theta_hat_dot);
    let mut dot_args = args.clone();
    dot_args.push((format!("{ty} u"), "u"));
    dot_args.push((format!("const {ty} theta[{np}]"), "theta"));
    dot_args.push((format!("const {ty} rate[{np}]"), "rate"));
    u.program(
        g,
        &dot_names,
        "eval_lyapunov_dot",
        "V̇ along the plant with the true θ, input u and θ̂ moving at rate",
        &dot_args,
        &[law.v_dot],
    );

    // The projection: which components are frozen (γ_j taken as 0), as __smc_gamma decides.
    let zero = u.t.lit(0.0);
    let tau0 = 1 + np;
    let points_out = u.function(
        &format!(
            "static inline int {pre}_points_out(const {pre}_state *st, const {pre}_gains *g, int j, {ty} tau)"
        ),
        &["st", "g", "j", "tau"],
        &format!(
            "    const {ty} v = g->gamma[j] * tau;\n    \
             return (st->theta_hat[j] >= st->upper[j] && v > {zero}) || (st->theta_hat[j] <= st->lower[j] && v < {zero});\n"
        ),
    );
    u.body.push_str(&format!(
        "/* Component j's update points out of the box: on the upper bound moving up, or on the\n * lower moving down (τ_{{n,j}} weighted by the user's γ_j). */\n{points_out}\n"
    ));
    let frozen_gamma = u.function(
        &format!(
            "static inline void {pre}_frozen_gamma(const {pre}_gains *g, const int frozen[{np}], {ty} gamma[{np}])"
        ),
        &["g", "frozen", "gamma"],
        &format!(
            "    int j;\n    for (j = 0; j < {np}; j++) {{\n        gamma[j] = frozen[j] ? {zero} : g->gamma[j];\n    }}\n"
        ),
    );
    u.body.push_str(&format!(
        "/* The effective gains: γ with the frozen components at 0. */\n{frozen_gamma}\n"
    ));
    let xyd = format!("{}, {}", u.x_decl(), u.yd_decl());
    let projected = u.function(
        &format!(
            "static inline void {pre}_projected_law(const {pre}_state *st, {}, {xyd}, {ty} gamma[{np}], {ty} out[{k}])",
            u.pg_decl()
        ),
        &["st", "p", "g", "x", "yd", "gamma", "out"],
        &format!(
            "    int on[{np}];\n    int frozen[{np}];\n    int next[{np}];\n    int evaluated[{np}];\n    \
             int any = 0;\n    int settled = 0;\n    int same;\n    int changed;\n    int it;\n    int j;\n    \
             for (j = 0; j < {np}; j++) {{\n        gamma[j] = g->gamma[j];\n        \
             on[j] = st->theta_hat[j] >= st->upper[j] || st->theta_hat[j] <= st->lower[j];\n        any |= on[j];\n    }}\n    \
             {pre}_eval_law(p, g, st->theta_hat, g->gamma, x, yd, out);\n    \
             if (!any) {{\n        return;\n    }}\n    any = 0;\n    \
             for (j = 0; j < {np}; j++) {{\n        frozen[j] = on[j] && {pre}_points_out(st, g, j, out[{tau0} + j]);\n        any |= frozen[j];\n        evaluated[j] = 0;\n    }}\n    \
             if (!any) {{\n        return;\n    }}\n    \
             /* 1. The frozen set is the set of components on a face whose update, with the law\n     *    evaluated for that set, points out: iterate to that fixed point. */\n    \
             for (it = 0; it < {np}; it++) {{\n        {pre}_frozen_gamma(g, frozen, gamma);\n        \
             {pre}_eval_law(p, g, st->theta_hat, gamma, x, yd, out);\n        same = 1;\n        \
             for (j = 0; j < {np}; j++) {{\n            evaluated[j] = frozen[j];\n            next[j] = on[j] && {pre}_points_out(st, g, j, out[{tau0} + j]);\n            same &= next[j] == frozen[j];\n        }}\n        \
             if (same) {{\n            settled = 1;\n            break;\n        }}\n        \
             for (j = 0; j < {np}; j++) {{\n            frozen[j] = next[j];\n        }}\n    }}\n    \
             /* 2. Without a fixed point, keep only frozen components that still point out; each\n     *    pass unfreezes at least one or ends the search. */\n    \
             if (!settled) {{\n        for (it = 0; it < {np}; it++) {{\n            {pre}_frozen_gamma(g, frozen, gamma);\n            \
             {pre}_eval_law(p, g, st->theta_hat, gamma, x, yd, out);\n            changed = 0;\n            \
             for (j = 0; j < {np}; j++) {{\n                evaluated[j] = frozen[j];\n                if (frozen[j] && !{pre}_points_out(st, g, j, out[{tau0} + j])) {{\n                    frozen[j] = 0;\n                    changed = 1;\n                }}\n            }}\n            \
             if (!changed) {{\n                break;\n            }}\n        }}\n    }}\n    \
             {pre}_frozen_gamma(g, frozen, gamma);\n    same = 1;\n    \
             for (j = 0; j < {np}; j++) {{\n        same &= evaluated[j] == frozen[j];\n    }}\n    \
             /* out holds the law of the last set evaluated: once more only if that is not the final one. */\n    \
             if (!same) {{\n        {pre}_eval_law(p, g, st->theta_hat, gamma, x, yd, out);\n    }}\n"
        ),
    );
    u.body.push_str(&format!(
        "/* The projection (the Rust __smc_freeze): the effective adaptation gains, γ with the\n * components the projection freezes at 0 (γ itself inside the box or without one), and in\n * out the law evaluated at them. */\n{projected}\n"
    ));
    let effective = u.function(
        &format!(
            "static inline void {pre}_effective_gamma(const {pre}_state *st, {}, {xyd}, {ty} gamma[{np}])",
            u.pg_decl()
        ),
        &["st", "p", "g", "x", "yd", "gamma"],
        &format!(
            "    {ty} out[{k}];\n    int any = 0;\n    int j;\n    \
             for (j = 0; j < {np}; j++) {{\n        gamma[j] = g->gamma[j];\n        \
             any |= st->theta_hat[j] >= st->upper[j] || st->theta_hat[j] <= st->lower[j];\n    }}\n    \
             if (any) {{\n        {pre}_projected_law(st, p, g, x, yd, gamma, out);\n    }}\n"
        ),
    );
    u.body.push_str(&format!(
        "/* The effective adaptation gains alone (the Rust __smc_gamma): the law is evaluated only\n * when a component is on a face. */\n{effective}\n"
    ));
    let clamp = u.function(
        &format!("static inline {ty} {pre}_clamp_estimate({ty} th, {ty} lo, {ty} hi)"),
        &["th", "lo", "hi"],
        "    if (th < lo) {\n        th = lo;\n    }\n    if (th > hi) {\n        return hi;\n    }\n    return th;\n",
    );
    u.body.push_str(&format!(
        "/* θ̂_j clamped to its box (lo first, then hi: with lo > hi it is held at hi, as the Rust\n * controller does). */\n{clamp}\n"
    ));

    // Public functions.
    let clamp_all = format!(
        "    for (j = 0; j < {np}; j++) {{\n        st->theta_hat[j] = {pre}_clamp_estimate(st->theta_hat[j], st->lower[j], st->upper[j]);\n    }}\n"
    );
    let from_plant: String = unknowns
        .iter()
        .enumerate()
        .map(|(j, name)| format!("    st->theta_hat[{j}] = p->{name};\n"))
        .collect();
    let (inf, ninf) = (u.t.lit(f64::INFINITY), u.t.lit(f64::NEG_INFINITY));
    u.public(
        "Starts the controller as the Rust new() does: θ̂ at the params' values of the unknown\n\
         fields, no bounds, no held output, no fault.",
        &format!("void {pre}_init({pre}_state *st, const {pre}_params *p)"),
        &["st", "p"],
        &format!(
            "    int j;\n{from_plant}    for (j = 0; j < {np}; j++) {{\n        st->lower[j] = {ninf};\n        st->upper[j] = {inf};\n    }}\n    \
             st->last = {zero};\n    st->fault = {up}_OK;\n"
        ),
    );
    u.public(
        "θ̂ back to the params' values of the unknown fields (inside the bounds, if any); forgets\n\
         the held output and the fault. The bounds are kept (the Rust reset()).",
        &format!("void {pre}_reset({pre}_state *st, const {pre}_params *p)"),
        &["st", "p"],
        &format!(
            "    int j;\n{from_plant}{clamp_all}    st->last = {zero};\n    st->fault = {up}_OK;\n"
        ),
    );
    u.public(
        "Keeps θ̂ in the box lo ≤ θ̂ ≤ hi (parameter projection, the Rust set_bounds): θ̂ is moved\n\
         into the box now and clamped to it on each step. A component on a face whose update\n\
         points out of the box is frozen (its γ_j taken as 0 in the law itself), so that\n\
         V̇ ≤ −Σ k_i z_i² whenever the true θ is in the box. A component with lo_j > hi_j is\n\
         held at hi_j, as the Rust controller holds it.",
        &format!(
            "void {pre}_set_bounds({pre}_state *st, const {ty} lo[{np}], const {ty} hi[{np}])"
        ),
        &["st", "lo", "hi"],
        &format!(
            "    int j;\n    for (j = 0; j < {np}; j++) {{\n        st->lower[j] = lo[j];\n        st->upper[j] = hi[j];\n    }}\n{clamp_all}"
        ),
    );
    u.public(
        "Removes the bounds of set_bounds.",
        &format!("void {pre}_clear_bounds({pre}_state *st)"),
        &["st"],
        &format!(
            "    int j;\n    for (j = 0; j < {np}; j++) {{\n        st->lower[j] = {ninf};\n        st->upper[j] = {inf};\n    }}\n"
        ),
    );
    let st_common = format!("const {pre}_state *st, {}, {xyd}", u.pg_decl());
    let a = ["st", "p", "g", "x", "yd"];
    let law_now = format!(
        "    {ty} gamma[{np}];\n    {ty} out[{k}];\n    {pre}_projected_law(st, p, g, x, yd, gamma, out);\n"
    );
    u.public(
        "The control u = α_n(x, yd, θ̂) at the current estimate. Where an input gain g_i(x)\n\
         vanishes the law divides by zero and returns ±∞ or NaN, as IEEE 754 division does;\n\
         non-finite input propagates. Use the checked variant to be told instead.",
        &format!("{ty} {pre}_control({st_common})"),
        &a,
        &format!("{law_now}    return out[0];\n"),
    );
    let copy_rate =
        format!("    for (j = 0; j < {np}; j++) {{\n        rate[j] = out[1 + j];\n    }}\n");
    u.public(
        "The update law θ̂̇ = Γτ_n(x, yd, θ̂) at the current estimate, written to rate (with the\n\
         projection's frozen components at 0 when bounds are set).",
        &format!("void {pre}_adaptation({st_common}, {ty} rate[{np}])"),
        &["st", "p", "g", "x", "yd", "rate"],
        &format!("    int j;\n{law_now}{copy_rate}"),
    );
    let mut inputs = elements("x", n);
    inputs.extend(elements("yd", n + 1));
    let gain_checks = if varying.is_empty() {
        String::new()
    } else {
        let checks: String = varying
            .iter()
            .map(|&i| {
                format!(
                    "        if (!(gk[{i}] > g->min_gain || gk[{i}] < -g->min_gain)) {{\n            return {};\n        }}\n",
                    i + 1
                )
            })
            .collect();
        format!(
            "    {{\n        {ty} gk[{n}];\n        {pre}_eval_input_gains(p, x, gk);\n{checks}    }}\n"
        )
    };
    let mut outputs = vec!["out[0]".to_string()];
    outputs.extend((0..np).map(|j| format!("out[{}]", 1 + j)));
    let mut param_checks = u.positive_checks("g->k", n, 0);
    param_checks.push_str(&u.positive_checks("g->gamma", np, n));
    u.invalid_gain_fn(
        "the gains k_1..k_n (index i) and the adaptation gains γ_1..γ_P (index n + j)",
        &param_checks,
    );
    u.public(
        "The control in *u and the update law in rate together, or why they cannot be computed\n\
         (u and rate untouched): INVALID_GAIN - i for a gain k_i or γ_j that is not finite and\n\
         positive (see invalid_gain; tested first), NON_FINITE_INPUT for a non-finite x or yd,\n\
         i > 0 for an input\n\
         gain with |g_i(x)| ≤ min_gain, NON_FINITE_OUTPUT for a result that overflowed.",
        &format!("int {pre}_law_checked({st_common}, {ty} *u, {ty} rate[{np}])"),
        &["st", "p", "g", "x", "yd", "u", "rate"],
        &format!(
            "    {ty} gamma[{np}];\n    {ty} out[{k}];\n    int j;\n    \
             const int ge = {pre}_invalid_gain(g);\n    if (ge != {up}_OK) {{\n        return ge;\n    }}\n    \
             if (!({finite})) {{\n        return {up}_NON_FINITE_INPUT;\n    }}\n{gain_checks}    \
             {pre}_projected_law(st, p, g, x, yd, gamma, out);\n    \
             if (!({finite_out})) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n    \
             *u = out[0];\n{copy_rate}    return {up}_OK;\n",
            finite = all_finite(&inputs),
            finite_out = all_finite(&outputs),
        ),
    );
    u.public(
        "The control in *u, or why it cannot be computed (u untouched; the codes of law_checked).",
        &format!("int {pre}_control_checked({st_common}, {ty} *u)"),
        &["st", "p", "g", "x", "yd", "u"],
        &format!(
            "    {ty} v;\n    {ty} rate[{np}];\n    const int e = {pre}_law_checked(st, p, g, x, yd, &v, rate);\n    \
             if (e == {up}_OK) {{\n        *u = v;\n    }}\n    return e;\n"
        ),
    );
    u.public(
        "The update law in rate, or why it cannot be computed (rate untouched; the codes of\n\
         law_checked).",
        &format!("int {pre}_adaptation_checked({st_common}, {ty} rate[{np}])"),
        &["st", "p", "g", "x", "yd", "rate"],
        &format!(
            "    {ty} v;\n    {ty} r[{np}];\n    int j;\n    const int e = {pre}_law_checked(st, p, g, x, yd, &v, r);\n    \
             if (e == {up}_OK) {{\n        for (j = 0; j < {np}; j++) {{\n            rate[j] = r[j];\n        }}\n    }}\n    return e;\n"
        ),
    );
    u.public(
        "One sample: the control of the sample (law_checked), then θ̂ advanced over dt by forward\n\
         Euler, θ̂ ← θ̂ + dt·θ̂̇, and clamped to the bounds of set_bounds. On an error the last\n\
         good control is held (0 before the first), θ̂ is not advanced and st->fault says why;\n\
         a dt that is not finite and positive gives this sample's control and advances nothing\n\
         (INVALID_STEP).",
        &format!(
            "{ty} {pre}_step({pre}_state *st, {}, {xyd}, {ty} dt)",
            u.pg_decl()
        ),
        &["st", "p", "g", "x", "yd", "dt"],
        &format!(
            "    {ty} u;\n    {ty} rate[{np}];\n    int j;\n    const int e = {pre}_law_checked(st, p, g, x, yd, &u, rate);\n    \
             if (e != {up}_OK) {{\n        st->fault = e;\n        return st->last;\n    }}\n    st->last = u;\n    \
             if (isfinite(dt) && dt > {zero}) {{\n        for (j = 0; j < {np}; j++) {{\n            st->theta_hat[j] += dt * rate[j];\n            \
             st->theta_hat[j] = {pre}_clamp_estimate(st->theta_hat[j], st->lower[j], st->upper[j]);\n        }}\n        \
             st->fault = {up}_OK;\n    }} else {{\n        st->fault = {up}_INVALID_STEP;\n    }}\n    return u;\n"
        ),
    );
    let theta_decl = format!("const {ty} theta[{np}]");
    u.public(
        "V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j for the true parameters theta (in the order of\n\
         st->theta_hat), at the current estimate.",
        &format!("{ty} {pre}_lyapunov({st_common}, {theta_decl})"),
        &["st", "p", "g", "x", "yd", "theta"],
        &format!(
            "    {ty} gamma[{np}];\n    {ty} out[1];\n    {pre}_effective_gamma(st, p, g, x, yd, gamma);\n    \
             {pre}_eval_lyapunov(p, g, st->theta_hat, gamma, x, yd, theta, out);\n    return out[0];\n"
        ),
    );
    u.public(
        "V̇ along the plant with the true parameters theta, input u and θ̂ moving at the update\n\
         law: equal to −Σ k_i z_i² when u is the control, for any θ and θ̂ (at most that when the\n\
         projection has frozen a component and θ is inside the bounds).",
        &format!("{ty} {pre}_lyapunov_dot({st_common}, {ty} u, {theta_decl})"),
        &["st", "p", "g", "x", "yd", "u", "theta"],
        &format!(
            "    {ty} gamma[{np}];\n    {ty} law[{k}];\n    {ty} rate[{np}];\n    {ty} out[1];\n    int j;\n    \
             {pre}_projected_law(st, p, g, x, yd, gamma, law);\n    \
             for (j = 0; j < {np}; j++) {{\n        rate[j] = law[1 + j];\n    }}\n    \
             {pre}_eval_lyapunov_dot(p, g, st->theta_hat, gamma, x, yd, u, theta, rate, out);\n    return out[0];\n"
        ),
    );
}
