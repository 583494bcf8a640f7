//! C export of dynamic surface control and command-filtered backstepping: the functions of the
//! filtered `PBackstepping` (see [`crate::emit::filtered`]), from the same programs, with the
//! filters of `smc_runtime::filter` ported in [`super::runtime`].

use super::runtime::Piece;
use super::{Unit, all_finite, elements};
use crate::design::filtered::{Filtered, Method};
use crate::emit::filtered::step_roots;
use crate::model::Model;

/// Writes the gains and state structs and `init`, `control`, `control_checked`, `step`,
/// `set_input_limit`, `lyapunov`, `lyapunov_dot`.
pub(crate) fn write(u: &mut Unit, m: &Model, f: &Filtered) {
    let g = &m.graph;
    let n = m.states.len();
    let nf = n - 1;
    let (pre, ty) = (u.p().to_string(), u.ty());
    let up = pre.to_uppercase();
    let cf = f.method == Method::CommandFilter;
    u.api.reference = n + 1;
    u.api.stateful = true;
    u.api.control_takes_state = true;
    let (method, cite, filter) = if cf {
        u.rt.need(Piece::CommandFilter);
        (
            "Command-filtered backstepping",
            "Farrell, Polycarpou, Sharma & Dong, IEEE TAC 54(6), 2009",
            format!("{pre}_command_filter"),
        )
    } else {
        u.rt.need(Piece::FirstOrderFilter);
        (
            "Dynamic surface control",
            "Swaroop, Hedrick, Yip & Gerdes, IEEE TAC 45(10), 2000",
            format!("{pre}_first_order_filter"),
        )
    };
    u.about = format!(
        "{method} ({cite}) for the plant `{}`: x = [{}], u = {}. Each virtual control\n\
         passes a filter whose output and rate replace it at the next level; only yd[0] and\n\
         yd[1] are read (yd keeps the analytic layout of n + 1 entries).",
        m.item.ident,
        m.states
            .iter()
            .map(|s| s.ident.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        m.inputs[0].ident
    );

    // Gains and state.
    let mut fields = vec![(
        format!("{ty} k[{n}]"),
        "gains k_1..k_n > 0 (required)".to_string(),
    )];
    let mut defaults: Vec<(String, String)> = (0..n)
        .map(|i| (format!("k[{i}]"), "NAN".to_string()))
        .collect();
    if cf {
        fields.push((
            format!("{pre}_command_filter_gains filter[{nf}]"),
            "one command filter per virtual control, x_2..x_n (ωₙ, ζ required)".to_string(),
        ));
        for i in 0..nf {
            for (fld, v) in [
                ("omega_n", "NAN"),
                ("zeta", "NAN"),
                ("lo", "(-INFINITY)"),
                ("hi", "INFINITY"),
                ("rate_limit", "INFINITY"),
            ] {
                defaults.push((format!("filter[{i}].{fld}"), v.to_string()));
            }
        }
    } else {
        fields.push((
            format!("{ty} tau[{nf}]"),
            "time constants τ_2..τ_n [s] of the first-order filters (required, finite and > 0: step() refuses others)"
                .to_string(),
        ));
        defaults.extend((0..nf).map(|i| (format!("tau[{i}]"), "NAN".to_string())));
    }
    fields.push((
        format!("{ty} min_gain"),
        "|g_i(x)| at or below this counts as vanishing (default: the float's ε)".to_string(),
    ));
    defaults.push(("min_gain".to_string(), u.t.epsilon()));
    let (limit_field, limit_defaults) = u.input_limit_gains();
    fields.push(limit_field);
    defaults.extend(limit_defaults);
    u.gains(
        "Gains and filter parameters (runtime values, as in the Rust controller).",
        &fields,
        &defaults,
    );
    let xi_field = if cf {
        format!(
            "    {ty} xi[{n}]; /**< ξ_1..ξ_n of the compensated errors (ξ_n integrates the input limit's u − u⁰) */\n"
        )
    } else {
        String::new()
    };
    u.types.push_str(&format!(
        "/** The controller's state: the filters, the input limit's last input, the held output and the last fault. */\n\
         typedef struct {pre}_state {{\n    {filter} filter[{nf}];\n{xi_field}    {pre}_input_limit limit;\n    int started;\n    \
         {ty} last; /**< the control step() holds on a fault (0 before the first) */\n    \
         int fault; /**< why the last step() held its output or advanced nothing ({up}_OK if it did not) */\n}} {pre}_state;\n\n"
    ));

    // Programs.
    let mut names = u.plant_names(m);
    names.array("yd", &f.yd);
    for (i, s) in f.k.iter().enumerate() {
        names.expr(*s, format!("g->k[{i}]"));
    }
    names.array("xc", &f.syms.xc);
    names.array("rate", &f.syms.rate);
    names.array("xi", &f.syms.xi);
    let mut args = vec![
        (format!("const {pre}_params *p"), "p"),
        (format!("const {pre}_gains *g"), "g"),
        (u.x_decl(), "x"),
        (u.yd_decl(), "yd"),
        (format!("const {ty} xc[{nf}]"), "xc"),
        (format!("const {ty} rate[{nf}]"), "rate"),
    ];
    if cf {
        args.push((format!("const {ty} xi[{n}]"), "xi"));
    }
    let run = step_roots(&f.running);
    let k = run.len();
    u.api.ops = u.program(
        g,
        &names,
        "eval_step",
        "u, the virtual controls α_1..α_{n−1} and the input gains g_1..g_n",
        &args,
        &run,
    );
    u.api.ops_function = format!("{pre}_eval_step");
    u.program(
        g,
        &names,
        "eval_start",
        "the same at the first sample (filters at rest at the virtual controls)",
        &args,
        &step_roots(&f.start),
    );
    u.program(g, &names, "eval_lyapunov", "V", &args, &[f.running.v_fn]);
    let mut dot_args = args.clone();
    dot_args.push((format!("{ty} u"), "u"));
    let mut dot_names = names.clone();
    dot_names.expr(m.inputs[0].sym, "u".to_string());
    u.program(
        g,
        &dot_names,
        "eval_lyapunov_dot",
        "V̇ along the model with input u",
        &dot_args,
        &[f.running.v_dot],
    );

    // The filters as the law sees them, and their outputs and rates.
    let zero = u.t.lit(0.0);
    let start_filter = if cf {
        format!("{pre}_command_filter_step(&f[i], &g->filter[i], out[1 + i], {zero});")
    } else {
        format!("{pre}_first_order_filter_step(&f[i], g->tau[i], out[1 + i], {zero});")
    };
    let xi_arg = if cf { ", st->xi" } else { "" };
    let start_xi = if cf {
        format!(
            "    const {ty} xi[{n}] = {{{}}};\n",
            vec![zero.clone(); n].join(", ")
        )
    } else {
        String::new()
    };
    let start_xi_arg = if cf { ", xi" } else { "" };
    let zeros = vec![zero.clone(); nf].join(", ");
    let f_now = u.function(
        &format!(
            "static inline void {pre}_filters_now(const {pre}_state *st, {}, {}, {}, {filter} f[{nf}])",
            u.pg_decl(),
            u.x_decl(),
            u.yd_decl()
        ),
        &["st", "p", "g", "x", "yd", "f"],
        &format!(
            "    const {ty} xc[{nf}] = {{{zeros}}};\n    const {ty} rate[{nf}] = {{{zeros}}};\n{start_xi}    {ty} out[{k}];\n    int i;\n    \
             for (i = 0; i < {nf}; i++) {{\n        f[i] = st->filter[i];\n    }}\n    if (st->started) {{\n        return;\n    }}\n    \
             {pre}_eval_start(p, g, x, yd, xc, rate{start_xi_arg}, out);\n    for (i = 0; i < {nf}; i++) {{\n        {start_filter}\n    }}\n"
        ),
    );
    u.body.push_str(&format!(
        "/* The filters as the law sees them now: their states, or before the first step the\n * states they will start from (at rest at the virtual controls). */\n{f_now}\n"
    ));
    let read = if cf {
        format!("        {pre}_command_filter_state(&f[i], &xc[i], &rate[i]);\n")
    } else {
        format!(
            "        const {ty} tau = g->tau[i];\n        xc[i] = {pre}_first_order_filter_output(&f[i]);\n        \
             rate[i] = tau > {zero} ? {one} / tau : {zero};\n",
            one = u.t.lit(1.0)
        )
    };
    let read_f = u.function(
        &format!(
            "static inline void {pre}_read_filters(const {filter} f[{nf}], const {pre}_gains *g, {ty} xc[{nf}], {ty} rate[{nf}])"
        ),
        &["f", "g", "xc", "rate"],
        &format!("    int i;\n    for (i = 0; i < {nf}; i++) {{\n{read}    }}\n"),
    );
    u.body.push_str(&format!(
        "/* The filters' outputs x_{{i+1,c}} and rates (DSC: 1/τ, the rate being (α − x_c)/τ). */\n{read_f}\n"
    ));

    // Public functions.
    let st_common = format!(
        "const {pre}_state *st, {}, {}, {}",
        u.pg_decl(),
        u.x_decl(),
        u.yd_decl()
    );
    let prelude = format!(
        "    {filter} f[{nf}];\n    {ty} xc[{nf}];\n    {ty} rate[{nf}];\n    {pre}_filters_now(st, p, g, x, yd, f);\n    {pre}_read_filters(f, g, xc, rate);\n"
    );
    let a = ["st", "p", "g", "x", "yd"];
    let init_body = if cf {
        format!(
            "    int i;\n    for (i = 0; i < {nf}; i++) {{\n        {pre}_command_filter_reset(&st->filter[i]);\n    }}\n    \
             for (i = 0; i < {n}; i++) {{\n        st->xi[i] = {zero};\n    }}\n"
        )
    } else {
        format!(
            "    int i;\n    for (i = 0; i < {nf}; i++) {{\n        {pre}_first_order_filter_reset(&st->filter[i]);\n    }}\n"
        )
    };
    u.public(
        "Starts (or restarts) the controller: filters at rest, to start at the virtual controls at\n\
         the first step(); ξ = 0; the input limit forgets its last input; no held output, no\n\
         fault. g is not read.",
        &format!("void {pre}_init({pre}_state *st, const {pre}_gains *g)"),
        &["st", "g"],
        &format!(
            "{init_body}    {pre}_input_limit_reset(&st->limit);\n    st->started = 0;\n    st->last = {zero};\n    st->fault = {up}_OK;\n"
        ),
    );
    u.public(
        "The control the law gives now, from the filters' current states (before the first step:\n\
         the states they will start from). Where an input gain g_i(x) vanishes it divides by\n\
         zero (±∞ or NaN).",
        &format!("{ty} {pre}_control({st_common})"),
        &a,
        &format!(
            "{prelude}    {ty} out[{k}];\n    {pre}_eval_step(p, g, x, yd, xc, rate{xi_arg}, out);\n    return out[0];\n"
        ),
    );
    let mut inputs = elements("x", n);
    inputs.extend(["yd[0]".to_string(), "yd[1]".to_string()]);
    let finite = all_finite(&inputs);
    let gain_checks = |on_fault: &dyn Fn(String) -> String| -> String {
        (0..n)
            .map(|i| {
                format!(
                    "    if (!(out[{j}] > g->min_gain || out[{j}] < -g->min_gain)) {{\n{}    }}\n",
                    on_fault((i + 1).to_string()),
                    j = n + i
                )
            })
            .collect()
    };
    let outputs_finite = all_finite(&elements("out", n));
    let mut param_checks = u.positive_checks("g->k", n, 0);
    let what = if cf {
        let wn = u.positive_check("g->filter[i].omega_n", &format!("{} + 2 * i", n + 1));
        let ze = u.positive_check("g->filter[i].zeta", &format!("{} + 2 * i", n + 2));
        let body: String = format!("{wn}{ze}")
            .lines()
            .map(|l| format!("    {l}\n"))
            .collect();
        param_checks.push_str(&format!(
            "    for (i = 0; i < {nf}; i++) {{\n{body}    }}\n"
        ));
        "the gains k_1..k_n (index i) and each command filter's ωₙ and ζ (filter j = 1..n−1:\n\
         index n + 2j − 1 and n + 2j)"
    } else {
        param_checks.push_str(&u.positive_checks("g->tau", nf, n));
        "the gains k_1..k_n (index i) and the filters' time constants τ (filter j = 1..n−1:\n\
         index n + j)"
    };
    u.invalid_gain_fn(what, &param_checks);
    u.public(
        "The control of this sample in *u (filters not advanced), or why step() would hold its\n\
         output (u untouched): INVALID_GAIN - i for a design parameter that is not finite and\n\
         positive (see invalid_gain; tested first), NON_FINITE_INPUT for a non-finite x, yd[0] or yd[1], i > 0 for an\n\
         input gain with |g_i(x)| ≤ min_gain, NON_FINITE_OUTPUT for an overflow.",
        &format!("int {pre}_control_checked({st_common}, {ty} *u)"),
        &["st", "p", "g", "x", "yd", "u"],
        &format!(
            "    {filter} f[{nf}];\n    {ty} xc[{nf}];\n    {ty} rate[{nf}];\n    {ty} out[{k}];\n    int ge;\n    \
             ge = {pre}_invalid_gain(g);\n    if (ge != {up}_OK) {{\n        return ge;\n    }}\n    \
             if (!({finite})) {{\n        return {up}_NON_FINITE_INPUT;\n    }}\n    \
             {pre}_filters_now(st, p, g, x, yd, f);\n    {pre}_read_filters(f, g, xc, rate);\n    \
             {pre}_eval_step(p, g, x, yd, xc, rate{xi_arg}, out);\n{checks}    if (!({outputs_finite})) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n    \
             *u = out[0];\n    return {up}_OK;\n",
            checks = gain_checks(&|i| format!("        return {i};\n")),
        ),
    );
    // Implicit Euler on the upper-triangular ξ system, from ξ_n (driven by the actuator's
    // deficit u − u⁰) down to ξ_1, as the Rust step.
    let one = u.t.lit(1.0);
    let xi_update: String = if cf {
        let top = format!(
            "    st->xi[{l}] = (st->xi[{l}] + dt * out[{gn}] * (applied - out[0])) / ({one} + dt * g->k[{l}]);\n",
            l = n - 1,
            gn = 2 * n - 1,
        );
        let rest: String = (0..nf)
            .rev()
            .map(|i| {
                format!(
                    "    st->xi[{i}] = (st->xi[{i}] + dt * out[{gi}] * (st->xi[{next}] + (xc[{i}] - out[{ai}]))) / ({one} + dt * g->k[{i}]);\n",
                    gi = n + i,
                    ai = 1 + i,
                    next = i + 1,
                )
            })
            .collect();
        format!("{top}{rest}")
    } else {
        String::new()
    };
    let advance = if cf {
        format!("{pre}_command_filter_step(&st->filter[i], &g->filter[i], out[1 + i], dt);")
    } else {
        format!("{pre}_first_order_filter_step(&st->filter[i], g->tau[i], out[1 + i], dt);")
    };
    let limit_doc = if cf {
        "ξ_n integrates the difference u − u⁰, so V = ½ Σ v_i² keeps V̇ = −Σ k_i v_i² whatever\n\
         the limit does."
    } else {
        "While a limit is active V̇ = −Σ k_i z_i² + z_n g_n (u − u⁰) (plus the filters' terms),\n\
         which can be positive."
    };
    u.public(
        &format!(
            "One sample: the law's u⁰ from the filters' states at this sample through the input\n\
             limit (magnitude, then rate), then the filters (and ξ) advanced by dt with the virtual\n\
             controls held. On a design parameter that is not finite and positive (INVALID_GAIN - i,\n\
             see invalid_gain), a non-finite x, yd[0] or yd[1], a vanishing input gain or an overflow,\n\
             the last good control is held, nothing advances, and st->fault says why; a dt that is\n\
             not a finite positive number gives this sample's control but advances nothing\n\
             (INVALID_STEP). {limit_doc}"
        ),
        &format!(
            "{ty} {pre}_step({pre}_state *st, {}, {}, {}, {ty} dt)",
            u.pg_decl(),
            u.x_decl(),
            u.yd_decl()
        ),
        &["st", "p", "g", "x", "yd", "dt"],
        &format!(
            "    {filter} f[{nf}];\n    {ty} xc[{nf}];\n    {ty} rate[{nf}];\n    {ty} out[{k}];\n    {ty} applied;\n    int i;\n    int ge;\n    \
             ge = {pre}_invalid_gain(g);\n    if (ge != {up}_OK) {{\n        st->fault = ge;\n        return st->last;\n    }}\n    \
             if (!({finite})) {{\n        st->fault = {up}_NON_FINITE_INPUT;\n        return st->last;\n    }}\n    \
             {pre}_filters_now(st, p, g, x, yd, f);\n    {pre}_read_filters(f, g, xc, rate);\n    \
             {pre}_eval_step(p, g, x, yd, xc, rate{xi_arg}, out);\n{checks}    \
             if (!({outputs_finite})) {{\n        st->fault = {up}_NON_FINITE_OUTPUT;\n        return st->last;\n    }}\n    \
             applied = {pre}_input_limit_apply(&st->limit, &g->input_limit, out[0], dt);\n    \
             for (i = 0; i < {nf}; i++) {{\n        st->filter[i] = f[i];\n    }}\n    st->started = 1;\n    st->last = applied;\n    \
             if (!(dt > {zero} && isfinite(dt))) {{\n        st->fault = {up}_INVALID_STEP;\n        return applied;\n    }}\n\
             {xi_update}    for (i = 0; i < {nf}; i++) {{\n        {advance}\n    }}\n    st->fault = {up}_OK;\n    return applied;\n",
            checks = gain_checks(&|i| format!(
                "        st->fault = {i};\n        return st->last;\n"
            )),
        ),
    );
    u.input_limit_setter(limit_doc);
    u.public(
        "V = ½ Σ v_i² (v_i = z_i for dynamic surface control), with the filters as control() sees them.",
        &format!("{ty} {pre}_lyapunov({st_common})"),
        &a,
        &format!(
            "{prelude}    {ty} out[1];\n    {pre}_eval_lyapunov(p, g, x, yd, xc, rate{xi_arg}, out);\n    return out[0];\n"
        ),
    );
    u.public(
        "V̇ along the model with input u, the filter states moving as the design says.",
        &format!("{ty} {pre}_lyapunov_dot({st_common}, {ty} u)"),
        &["st", "p", "g", "x", "yd", "u"],
        &format!(
            "{prelude}    {ty} out[1];\n    {pre}_eval_lyapunov_dot(p, g, x, yd, xc, rate{xi_arg}, u, out);\n    return out[0];\n"
        ),
    );
}
