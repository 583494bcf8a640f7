//! C export of sliding mode: the functions of `PSlidingMode<R>` that compute (see
//! [`crate::emit::sliding_mode`]), from the same programs, for one reaching law of
//! `smc_runtime::reaching` ported in [`super::runtime`] (the Rust controller takes the law as a
//! type parameter; the C one is written for the law the plant file names). One input here;
//! several (the run-time decoupling solve) in the submodule `mimo`.

mod mimo;

use super::runtime::{Piece, ReachingLaw, reaching_type};
use super::{Unit, all_finite, elements};
use crate::design::sliding_mode::{Reaching, SmcLaw, Surface};
use crate::emit::sliding_mode::step_roots;
use crate::model::Model;

/// The reaching law the plant file names; an error on the plant's name without one.
fn required_law(u: &Unit, m: &Model) -> Result<ReachingLaw, syn::Error> {
    match u.reaching_law {
        Some((rl, _)) => Ok(rl),
        None => {
            let names: Vec<&str> = ReachingLaw::ALL.iter().map(|(n, _)| *n).collect();
            Err(syn::Error::new(
                m.item.ident.span(),
                format!(
                    "the C export of a sliding-mode plant needs `reaching_law = ..` in the plant \
                     file, one of {}: the Rust controller takes its reaching law as a type, the C \
                     one is written for one law",
                    crate::model::list(names.iter().map(|s| s.to_string()))
                ),
            ))
        }
    }
}

/// The call of the reaching law's step on `sigma`: `state` and `gains` are C expressions of
/// the law's state (stateful laws only) and gains structs.
fn reach_call(pre: &str, rl: ReachingLaw, state: &str, gains: &str, sigma: &str) -> String {
    if rl.has_state() {
        format!(
            "{pre}_reaching_{}_step(&{state}, &{gains}, {sigma}, dt)",
            rl.name()
        )
    } else {
        format!("{pre}_reaching_{}_step(&{gains}, {sigma})", rl.name())
    }
}

/// Writes `<p>_invalid_gain` for the sliding-mode export: every entry of `c` finite and
/// positive, each output's polynomial Hurwitz from order 3 (a port of
/// `smc_runtime::surface::is_hurwitz`; the index of that output's c_0 if not), the terminal
/// exponent in its range or λ finite and positive, then one index per reaching law at `laws`
/// (C paths such as `g->reaching`), as `ReachingLaw::invalid_gain` of the Rust law tests it.
/// The numbering is the Rust controller's (see its `new`).
pub(super) fn write_invalid_gain(u: &mut Unit, law: &SmcLaw, rl: ReachingLaw, laws: &[String]) {
    let (pre, ty, up) = (u.p().to_string(), u.ty(), u.p().to_uppercase());
    let nc: usize = law.c.iter().map(Vec::len).sum();
    let mut body = u.positive_checks("g->c", nc, 0);
    let mut off = 0;
    let mut orders: Vec<usize> = Vec::new();
    for cs in &law.c {
        let k = cs.len();
        if k >= 3 && matches!(law.surface, Surface::Linear | Surface::Integral) {
            body.push_str(&format!(
                "    if (!{pre}_is_hurwitz_{k}(&g->c[{off}])) {{\n        return {up}_INVALID_GAIN - {};\n    }}\n",
                off + 1
            ));
            if !orders.contains(&k) {
                orders.push(k);
            }
        }
        off += k;
    }
    let hurwitz = !orders.is_empty();
    for k in orders {
        let (zero, one) = (u.t.lit(0.0), u.t.lit(1.0));
        let w = k + 2;
        let f = u.function(
            &format!("static int {pre}_is_hurwitz_{k}(const {ty} c[{k}])"),
            &["c"],
            &format!(
                "    {ty} a[{a}];\n    {ty} r0[{w}];\n    {ty} r1[{w}];\n    {ty} next[{w}];\n    int i;\n    int j;\n    \
                 a[0] = {one};\n    for (i = 1; i <= {k}; i++) {{\n        a[i] = c[{k} - i];\n        if (!isfinite(a[i])) {{\n            return 0;\n        }}\n    }}\n    \
                 for (j = 0; j < {w}; j++) {{\n        r0[j] = {zero};\n        r1[j] = {zero};\n    }}\n    \
                 for (j = 0; j <= {k} / 2; j++) {{\n        r0[j] = a[2 * j];\n        if (2 * j < {k}) {{\n            r1[j] = a[2 * j + 1];\n        }}\n    }}\n    \
                 for (i = 0; i < {k}; i++) {{\n        if (!(r1[0] > {zero})) {{\n            return 0;\n        }}\n        \
                 for (j = 0; j + 1 < {w}; j++) {{\n            next[j] = (r1[0] * r0[j + 1] - r0[0] * r1[j + 1]) / r1[0];\n        }}\n        next[{w} - 1] = {zero};\n        \
                 for (j = 0; j < {w}; j++) {{\n            r0[j] = r1[j];\n            r1[j] = next[j];\n        }}\n    }}\n    return 1;\n",
                a = k + 1,
            ),
        );
        u.body.push_str(&format!(
            "/* smc_runtime::surface::is_hurwitz: λ^{k} + c[{}] λ^{} + … + c[0] by Routh–Hurwitz. */\n{f}\n",
            k - 1,
            k - 1
        ));
    }
    let (zero, one, two) = (u.t.lit(0.0), u.t.lit(1.0), u.t.lit(2.0));
    let mut what = format!("the surface coefficients c[0..{nc}] (index i + 1)");
    if hurwitz {
        what.push_str(
            " (from order 3 they must also make the surface polynomial Hurwitz, by Routh–Hurwitz; \
             if not, the index is that of the output's c[0])",
        );
    }
    match law.surface {
        Surface::Terminal | Surface::NonsingularTerminal => {
            let (lo, hi, range) = if law.surface == Surface::Terminal {
                (&zero, &one, "0 < γ < 1")
            } else {
                (&one, &two, "1 < γ < 2")
            };
            body.push_str(&format!(
                "    if (!(g->exponent > {lo} && g->exponent < {hi})) {{\n        return {up}_INVALID_GAIN - {};\n    }}\n",
                nc + 1
            ));
            what.push_str(&format!(", the exponent ({range}, index {})", nc + 1));
        }
        Surface::Integral => {
            body.push_str(&u.positive_check("g->lambda", &(nc + 1).to_string()));
            what.push_str(&format!(", λ (index {})", nc + 1));
        }
        Surface::Linear => {}
    }
    let base = nc + usize::from(law.surface != Surface::Linear);
    let finite_nonneg = |e: &str| format!("(isfinite({e}) && {e} >= {zero})");
    let pos = |e: &str| format!("(isfinite({e}) && {e} > {zero})");
    for (j, path) in laws.iter().enumerate() {
        let ok = match rl {
            ReachingLaw::Sign | ReachingLaw::Saturation | ReachingLaw::Tanh => {
                pos(&format!("{path}.k"))
            }
            ReachingLaw::ConstantProportional => format!(
                "{} && {}",
                pos(&format!("{path}.k")),
                finite_nonneg(&format!("{path}.q"))
            ),
            ReachingLaw::PowerRate => format!(
                "{} && {}",
                pos(&format!("{path}.k")),
                pos(&format!("{path}.a"))
            ),
            ReachingLaw::SuperTwisting | ReachingLaw::SuperTwistingImplicit => format!(
                "{} && {}",
                pos(&format!("{path}.alpha")),
                pos(&format!("{path}.beta"))
            ),
            ReachingLaw::Twisting => format!(
                "{} && {} && {path}.r1 > {path}.r2",
                pos(&format!("{path}.r1")),
                pos(&format!("{path}.r2"))
            ),
            ReachingLaw::AdaptivePlestan
            | ReachingLaw::AdaptiveSigmaModification
            | ReachingLaw::AdaptiveDeadZone => continue,
        };
        body.push_str(&format!(
            "    if (!({ok})) {{\n        return {up}_INVALID_GAIN - {};\n    }}\n",
            base + j + 1
        ));
    }
    if !matches!(
        rl,
        ReachingLaw::AdaptivePlestan
            | ReachingLaw::AdaptiveSigmaModification
            | ReachingLaw::AdaptiveDeadZone
    ) {
        what.push_str(&format!(
            " and the reaching law{} (index {}{}: the gains its reaching condition needs)",
            if laws.len() > 1 { "s" } else { "" },
            base + 1,
            if laws.len() > 1 {
                format!("..{}", base + laws.len())
            } else {
                String::new()
            }
        ));
    }
    u.invalid_gain_fn(&what, &body);
}

/// `(member path, default)` of every gain of the law at `path` (`reaching`, `reaching[1]`).
fn law_defaults(u: &Unit, rl: ReachingLaw, path: &str) -> Vec<(String, String)> {
    rl.gains()
        .iter()
        .map(|(f, _, d)| {
            (
                format!("{path}.{f}"),
                d.map_or("NAN".to_string(), |d| u.t.lit(d)),
            )
        })
        .collect()
}

/// Writes the gains (and, for a stateful law or the integral surface, state) structs and
/// `control`, `control_checked`, `lyapunov`, `lyapunov_dot` (and `init`, `step`).
pub(crate) fn write(
    u: &mut Unit,
    m: &Model,
    law: &SmcLaw,
    reaching: Reaching,
) -> Result<(), syn::Error> {
    let rl = required_law(u, m)?;
    if law.outputs.len() > 1 {
        mimo::write(u, m, law, rl);
        return Ok(());
    }
    let g = &m.graph;
    let (pre, ty) = (u.p().to_string(), u.ty());
    let up = pre.to_uppercase();
    let integral = law.surface == Surface::Integral;
    let stateful = rl.has_state() || integral;
    let nyd = law.yd[0].len();
    let nc = law.c[0].len();
    u.api.reference = nyd;
    u.api.stateful = stateful;
    u.api.control_takes_state = stateful;
    u.api.control_takes_dt = stateful;
    u.rt.need(Piece::Reaching(rl));
    u.rt.need(Piece::Sign);
    u.about = format!(
        "Sliding mode for the plant `{}`: x = [{}], u = {}; surface {}, reaching law {} ({}),\n\
         reaching term {}. yd[k] = the k-th derivative of the reference (k = 0..{}).",
        m.item.ident,
        m.states
            .iter()
            .map(|s| s.ident.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        m.inputs[0].ident,
        law.surface.name(),
        rl.name(),
        rl.rust(),
        match reaching {
            Reaching::InputUnits => "in input units, u = u_eq + sign(b)·v(s)",
            Reaching::Normalized => "normalized, u = u_eq + v(s)/b",
        },
        nyd - 1
    );

    // Gains.
    let mut fields = Vec::new();
    let mut defaults = Vec::new();
    if nc > 0 {
        let what = match law.surface {
            Surface::Terminal | Surface::NonsingularTerminal => "β of the terminal surface",
            _ => "surface coefficients c_0..c_{r−2} (s = e^(r−1) + Σ c_i e^(i))",
        };
        fields.push((format!("{ty} c[{nc}]"), format!("{what} (required)")));
        defaults.extend((0..nc).map(|i| (format!("c[{i}]"), "NAN".to_string())));
    }
    match law.surface {
        Surface::Terminal | Surface::NonsingularTerminal => {
            let (d, range) = if law.surface == Surface::Terminal {
                (0.6, "0 < γ < 1")
            } else {
                (5.0 / 3.0, "1 < γ < 2")
            };
            fields.push((
                format!("{ty} exponent"),
                format!("exponent γ of the surface ({range}; default {d:.4})"),
            ));
            defaults.push(("exponent".to_string(), u.t.lit(d)));
        }
        Surface::Integral => {
            fields.push((
                format!("{ty} lambda"),
                "λ of the nominal loop ṡ₀ = −λ s₀ (default 1, in 1/s)".to_string(),
            ));
            defaults.push(("lambda".to_string(), u.t.lit(1.0)));
        }
        Surface::Linear => {}
    }
    fields.push((
        format!("{ty} min_gain"),
        "|∂ṡ/∂u| at or below this counts as vanishing (default: the float's ε)".to_string(),
    ));
    defaults.push(("min_gain".to_string(), u.t.epsilon()));
    let law_ty = reaching_type(rl).replace("$P", &pre);
    fields.push((
        format!("{law_ty} reaching"),
        format!("the reaching law's gains ({})", rl.rust()),
    ));
    defaults.extend(law_defaults(u, rl, "reaching"));
    u.gains(
        "Gains (runtime values, as in the Rust controller).",
        &fields,
        &defaults,
    );
    if stateful {
        let mut st = String::new();
        if rl.has_state() {
            st.push_str(&format!(
                "    {law_ty}_state reaching; /**< the reaching law's state */\n"
            ));
        }
        if integral {
            st.push_str(&format!(
                "    {ty} integral; /**< ∫ s₀ dt over the steps so far */\n    {ty} s0_start; /**< s₀ at the first step */\n    int started;\n"
            ));
        }
        u.types.push_str(&format!(
            "/** The controller's state: the reaching law's, the integral surface's, the held output\n * and the last fault. */\n\
             typedef struct {pre}_state {{\n{st}    {ty} last; /**< the control step() holds on a fault (0 before the first) */\n    \
             int fault; /**< why the last step() held its output or advanced nothing ({up}_OK if it did not) */\n}} {pre}_state;\n\n"
        ));
    }

    // Programs.
    let mut names = u.plant_names(m);
    names.array("yd", &law.yd[0]);
    for (i, s) in law.c[0].iter().enumerate() {
        names.expr(*s, format!("g->c[{i}]"));
    }
    if let Some(p) = law.param {
        let f = if integral { "lambda" } else { "exponent" };
        names.expr(p, format!("g->{f}"));
    }
    let args = [
        (format!("const {pre}_params *p"), "p"),
        (format!("const {pre}_gains *g"), "g"),
        (u.x_decl(), "x"),
        (u.yd_decl(), "yd"),
    ];
    let roots = step_roots(law);
    let k = roots.len();
    u.api.ops = u.program(
        g,
        &names,
        "eval_step",
        if law.terminal_origin.is_some() {
            "s, u_eq, the input gain b, and e, ė, u_eq at e = ė = 0"
        } else {
            "s, u_eq and the input gain b = ∂ṡ/∂u"
        },
        &args,
        &roots,
    );
    u.api.ops_function = format!("{pre}_eval_step");
    u.program(
        g,
        &names,
        "eval_surface",
        "s (s₀ for the integral surface)",
        &args,
        &[law.s[0]],
    );
    let mut dot_args = args.to_vec();
    dot_args.push((format!("{ty} u"), "u"));
    let mut dot_names = names.clone();
    dot_names.expr(m.inputs[0].sym, "u".to_string());
    u.program(
        g,
        &dot_names,
        "eval_lyapunov_dot",
        "s and ṡ along the model with input u",
        &dot_args,
        &[law.s[0], law.s_dot[0]],
    );

    // Pieces of the step.
    let zero = u.t.lit(0.0);
    let ueq = if law.terminal_origin.is_some() {
        // e = ė = 0 (the terminal surface's origin), written `v >= 0 && v <= 0` for `v == 0`:
        // the same for every value and NaN, and clean under `-Wfloat-equal`.
        let is_zero = |v: &str| format!("{v} >= {zero} && {v} <= {zero}");
        format!(
            "({} && {}) ? out[5] : out[1]",
            is_zero("out[3]"),
            is_zero("out[4]")
        )
    } else {
        "out[1]".to_string()
    };
    let combine = match reaching {
        Reaching::InputUnits => format!("ueq + {pre}_sign(b) * v"),
        Reaching::Normalized => "ueq + v / b".to_string(),
    };
    let reach = |state: &str| -> String {
        reach_call(
            &pre,
            rl,
            &format!("{state}reaching"),
            "g->reaching",
            "sigma",
        )
    };
    let sigma = |state: &str| -> String {
        if integral {
            format!(
                "    if (!{state}started) {{\n        {state}s0_start = s;\n        {state}integral = {zero};\n        {state}started = 1;\n    }}\n    \
                 sigma = s - {state}s0_start + g->lambda * {state}integral;\n"
            )
        } else {
            "    sigma = s;\n".to_string()
        }
    };
    let mut inputs = elements("x", m.states.len());
    inputs.extend(elements("yd", nyd));
    let finite = all_finite(&inputs);
    let locals = format!(
        "    {ty} out[{k}];\n    {ty} s;\n    {ty} ueq;\n    {ty} b;\n    {ty} sigma;\n    {ty} v;\n    {ty} uu;\n"
    );
    let eval = format!(
        "    {pre}_eval_step(p, g, x, yd, out);\n    s = out[0];\n    ueq = {ueq};\n    b = out[2];\n"
    );
    let common = format!("{}, {}, {}", u.pg_decl(), u.x_decl(), u.yd_decl());
    let gain_doc = "Where the input gain b(x) vanishes it divides by zero (±∞ or NaN, as IEEE 754 does); \
         design parameters that are not finite and positive are used as given (no certificate).";
    write_invalid_gain(u, law, rl, &["g->reaching".to_string()]);
    let ge = format!("    const int ge = {pre}_invalid_gain(g);\n");

    if stateful {
        let init_reach = if rl.has_state() {
            format!(
                "    {pre}_reaching_{}_reset(&st->reaching, &g->reaching);\n",
                rl.name()
            )
        } else {
            String::new()
        };
        let init_int = if integral {
            format!(
                "    st->integral = {zero};\n    st->s0_start = {zero};\n    st->started = 0;\n"
            )
        } else {
            String::new()
        };
        u.public(
            "Starts (or restarts) the controller: the reaching law's initial state (read from g),\n\
             the integral surface's start, no held output, no fault.",
            &format!("void {pre}_init({pre}_state *st, const {pre}_gains *g)"),
            &["st", "g"],
            &format!("{init_reach}{init_int}    st->last = {zero};\n    st->fault = {up}_OK;\n"),
        );
        let advance = if integral {
            "    st->integral += s * dt;\n".to_string()
        } else {
            String::new()
        };
        u.public(
            "One sample: u = u_eq + (reaching term), the reaching law advanced by dt. On a design\n\
             parameter that is not finite and positive (INVALID_GAIN - i, see invalid_gain), a\n\
             non-finite input, a vanishing input gain or an overflow, the last good input is held\n\
             (0 before the first), the reaching law is not advanced, and st->fault says why; a dt\n\
             that is not a finite positive number gives this sample's control but advances\n\
             nothing (INVALID_STEP).",
            &format!("{ty} {pre}_step({pre}_state *st, {common}, {ty} dt)"),
            &["st", "p", "g", "x", "yd", "dt"],
            &format!(
                "{locals}{ge}    if (ge != {up}_OK) {{\n        st->fault = ge;\n        return st->last;\n    }}\n    \
                 if (!({finite})) {{\n        st->fault = {up}_NON_FINITE_INPUT;\n        return st->last;\n    }}\n{eval}    \
                 if (!(b > g->min_gain || b < -g->min_gain)) {{\n        st->fault = 1;\n        return st->last;\n    }}\n{sig}    \
                 if (!(isfinite(sigma) && isfinite(ueq))) {{\n        st->fault = {up}_NON_FINITE_OUTPUT;\n        return st->last;\n    }}\n    \
                 v = {r};\n    uu = {combine};\n    if (!isfinite(uu)) {{\n        st->fault = {up}_NON_FINITE_OUTPUT;\n        return st->last;\n    }}\n    \
                 st->last = uu;\n    if (!(dt > {zero} && isfinite(dt))) {{\n        st->fault = {up}_INVALID_STEP;\n        return uu;\n    }}\n{advance}    \
                 st->fault = {up}_OK;\n    return uu;\n",
                sig = sigma("st->"),
                r = reach("st->"),
            ),
        );
        let st_common = format!("const {pre}_state *st, {common}");
        u.public(
            &format!(
                "The control step() would give now (the state is not advanced): u_eq + the reaching\n\
                 law's output at this sample (dt is read by the laws that need it). {gain_doc}"
            ),
            &format!("{ty} {pre}_control({st_common}, {ty} dt)"),
            &["st", "p", "g", "x", "yd", "dt"],
            &format!(
                "    {pre}_state c = *st;\n{locals}{eval}{sig}    v = {r};\n    uu = {combine};\n    return uu;\n",
                sig = sigma("c."),
                r = reach("c."),
            ),
        );
        u.public(
            "The control step() would give now in *u (the state is not advanced), or why it would\n\
             hold its output (u untouched): INVALID_GAIN - i, NON_FINITE_INPUT, 1 for a vanishing input gain,\n\
             NON_FINITE_OUTPUT; INVALID_STEP (u set) for an unusable dt.",
            &format!("int {pre}_control_checked({st_common}, {ty} dt, {ty} *u)"),
            &["st", "p", "g", "x", "yd", "dt", "u"],
            &format!(
                "    {pre}_state c = *st;\n    const {ty} v = {pre}_step(&c, p, g, x, yd, dt);\n    \
                 if (c.fault == {up}_OK || c.fault == {up}_INVALID_STEP) {{\n        *u = v;\n    }}\n    return c.fault;\n"
            ),
        );
    } else {
        u.public(
            &format!("The control u = u_eq + (reaching term). {gain_doc} Use the checked variant to be told."),
            &format!("{ty} {pre}_control({common})"),
            &["p", "g", "x", "yd"],
            &format!(
                "{locals}{eval}{sig}    v = {r};\n    uu = {combine};\n    return uu;\n",
                sig = sigma(""),
                r = reach(""),
            ),
        );
        u.public(
            "The control in *u, or why it cannot be computed (u untouched): INVALID_GAIN - i for a\n\
             design parameter that is not finite and positive (see invalid_gain; tested first),\n\
             NON_FINITE_INPUT for a non-finite x or yd, 1 for an input gain with |b| ≤ min_gain, NON_FINITE_OUTPUT for an\n\
             overflow.",
            &format!("int {pre}_control_checked({common}, {ty} *u)"),
            &["p", "g", "x", "yd", "u"],
            &format!(
                "{locals}{ge}    if (ge != {up}_OK) {{\n        return ge;\n    }}\n    \
                 if (!({finite})) {{\n        return {up}_NON_FINITE_INPUT;\n    }}\n{eval}    \
                 if (!(b > g->min_gain || b < -g->min_gain)) {{\n        return 1;\n    }}\n{sig}    \
                 if (!(isfinite(sigma) && isfinite(ueq))) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n    \
                 v = {r};\n    uu = {combine};\n    if (!isfinite(uu)) {{\n        return {up}_NON_FINITE_OUTPUT;\n    }}\n    \
                 *u = uu;\n    return {up}_OK;\n",
                sig = sigma(""),
                r = reach(""),
            ),
        );
    }

    // V and V̇.
    let (st_arg, st_name) = if stateful {
        (format!("const {pre}_state *st, "), vec!["st"])
    } else {
        (String::new(), vec![])
    };
    let surface_value = |s: &str| -> String {
        if integral {
            format!("(st->started ? {s} - st->s0_start + g->lambda * st->integral : {zero})")
        } else {
            s.to_string()
        }
    };
    let mut a: Vec<&str> = st_name.clone();
    a.extend(["p", "g", "x", "yd"]);
    u.public(
        "V = ½ s² (½ σ² for the integral surface).",
        &format!("{ty} {pre}_lyapunov({st_arg}{common})"),
        &a,
        &format!(
            "    {ty} out[1];\n    {ty} s;\n    {pre}_eval_surface(p, g, x, yd, out);\n    s = {sv};\n    return {half} * s * s;\n",
            sv = surface_value("out[0]"),
            half = u.t.lit(0.5)
        ),
    );
    let mut a = a.clone();
    a.push("u");
    let sdot = if integral {
        "out[1] + g->lambda * out[0]".to_string()
    } else {
        "out[1]".to_string()
    };
    u.public(
        "V̇ = s·ṡ along the model with input u (σ·(ṡ₀ + λ s₀) for the integral surface).",
        &format!("{ty} {pre}_lyapunov_dot({st_arg}{common}, {ty} u)"),
        &a,
        &format!(
            "    {ty} out[2];\n    {pre}_eval_lyapunov_dot(p, g, x, yd, u, out);\n    return {sv} * ({sdot});\n",
            sv = surface_value("out[0]"),
        ),
    );
    Ok(())
}
