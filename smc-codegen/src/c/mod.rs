//! C export of a derived design: a header and a source file in C99 that compute what the
//! Rust controller computes, for firmware written in C (the `smc` command's `export --lang c`).
//!
//! One derivation, two printers: every function evaluates the same straight-line
//! [`Program`]s, with the same roots, that the Rust emission in [`crate::emit`] evaluates, printed
//! by [`smc_symbolic::emit_c`] in the layout of the Rust printer, so the C does the same
//! operations in the same order and its op count is the Rust `OPS`. The runtime pieces a plant
//! uses (reaching laws, filters, the decoupling solve of multi-input sliding mode) are ported in
//! [`runtime`].
//!
//! The generated code is C99: no allocation, no recursion, no global state, no header but
//! `<math.h>` (and its own); every helper is `static inline`. One module per design writes its
//! types and functions ([`adaptive`], [`backstepping`], [`block`], [`filtered`],
//! [`sliding_mode`]); adding a design is one module and one arm in [`export`].

pub mod adaptive;
pub mod backstepping;
pub mod block;
pub mod filtered;
pub mod runtime;
pub mod sliding_mode;

use proc_macro2::Span;
use smc_symbolic::{
    CConfig, Call, FloatTy, FxHashMap, Graph, Id, Instr, Program, Sym, c_type, emit_c,
};

use crate::design::Design;
use crate::emit::float_ty;
use crate::model::Model;
pub use runtime::ReachingLaw;
use runtime::{Piece, Runtime, Target};

/// What the export needs besides the model and the design.
pub struct Options<'a> {
    /// The derivation text (the Rust controller's `DERIVATION`), for the header's comment.
    pub derivation: &'a str,
    /// Where the plant came from, for the header's first line.
    pub source: &'a str,
    /// Sliding mode: the reaching law the C controller uses, and the tokens that chose it.
    pub reaching_law: Option<(ReachingLaw, Span)>,
}

/// The two files.
pub struct Export {
    /// `<prefix>.h`
    pub header: String,
    /// `<prefix>.c`
    pub source: String,
    /// How to call it.
    pub api: Api,
}

/// The shape of the exported API, for tools that drive it (a test harness, bindings).
#[derive(Clone, Debug)]
pub struct Api {
    /// Prefix of every name (`<prefix>_control`, `<prefix>_params`, …).
    pub prefix: String,
    /// Scalar type.
    pub float: FloatTy,
    /// Number of states (length of `x`).
    pub states: usize,
    /// Length of `yd`.
    pub reference: usize,
    /// Number of inputs.
    pub inputs: usize,
    /// Fields of `<prefix>_params`, in order.
    pub params: Vec<String>,
    /// Every scalar of `<prefix>_gains` as a C member path (`k[0]`, `reaching.eps`, …).
    pub gains: Vec<String>,
    /// `true` when the design has a `<prefix>_state` (with `_init` and `_step`).
    pub stateful: bool,
    /// `true` when `control`, `control_checked`, `lyapunov` and `lyapunov_dot` take the state
    /// first (the law reads it); `false` when only `step` keeps one (an input limit's memory).
    pub control_takes_state: bool,
    /// `true` when `control` and `control_checked` take the sample time `dt` last.
    pub control_takes_dt: bool,
    /// Adaptive backstepping: the unknown fields `theta_hat` estimates, in the order of
    /// `unknown(..)` (empty for the other designs).
    pub unknowns: Vec<String>,
    /// The `static inline` function whose operations are the Rust `OPS`.
    pub ops_function: String,
    /// Its operation count.
    pub ops: usize,
}

/// The C export of design `d` of model `m`; an error on the tokens that cannot be exported.
pub fn export(m: &Model, d: &Design, opts: &Options<'_>) -> Result<Export, syn::Error> {
    check_names(m)?;
    let mut u = Unit::new(m, opts);
    match d {
        Design::Backstepping { plant, law } => backstepping::write(&mut u, m, plant, law),
        Design::Filtered { law, .. } => filtered::write(&mut u, m, law),
        Design::Block { plant, law } => block::write(&mut u, m, plant, law),
        Design::Adaptive { plant, law } => adaptive::write(&mut u, m, plant, law),
        Design::SlidingMode { law, reaching } => sliding_mode::write(&mut u, m, law, *reaching)?,
    }
    Ok(u.finish())
}

/// C99 keywords and the object-like macros of `<math.h>`: a parameter named so would not
/// compile as a struct member.
const RESERVED: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    "NAN",
    "INFINITY",
    "HUGE_VAL",
    "HUGE_VALF",
    "HUGE_VALL",
    "FP_NAN",
    "FP_INFINITE",
    "FP_ZERO",
    "FP_SUBNORMAL",
    "FP_NORMAL",
    "FP_FAST_FMA",
    "FP_FAST_FMAF",
    "FP_FAST_FMAL",
    "FP_ILOGB0",
    "FP_ILOGBNAN",
    "MATH_ERRNO",
    "MATH_ERREXCEPT",
    "math_errhandling",
];

fn check_names(m: &Model) -> Result<(), syn::Error> {
    let mut err: Option<syn::Error> = None;
    for prm in &m.params {
        let name = prm.ident.to_string();
        if RESERVED.contains(&name.as_str()) || name.starts_with("r#") {
            let e = syn::Error::new(
                prm.ident.span(),
                format!(
                    "`{name}` cannot name a parameter of the C export: it is a C keyword or a \
                     `<math.h>` macro; rename it (the Rust controller does not mind)"
                ),
            );
            match &mut err {
                Some(all) => all.combine(e),
                None => err = Some(e),
            }
        }
    }
    err.map_or(Ok(()), Err)
}

/// `QuadAltitude` → `quad_altitude`.
pub fn snake_case(name: &str) -> String {
    let chars: Vec<char> = name.chars().collect();
    let mut out = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if c.is_uppercase() {
            let prev = i.checked_sub(1).map(|j| chars[j]);
            let next = chars.get(i + 1);
            let boundary = match prev {
                Some(p) if p.is_lowercase() || p.is_ascii_digit() => true,
                Some(p) if p.is_uppercase() => next.is_some_and(|n| n.is_lowercase()),
                _ => false,
            };
            if boundary && !out.ends_with('_') {
                out.push('_');
            }
            out.extend(c.to_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

/// `true` when `text` contains `name` as a whole identifier (not as a member, `s->name` or
/// `s.name`).
fn mentions(text: &str, name: &str) -> bool {
    let is_ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(at) = text[from..].find(name) {
        let start = from + at;
        let end = start + name.len();
        let before = text[..start].chars().next_back();
        let after = text[end..].chars().next();
        let member = text[..start].ends_with("->") || text[..start].ends_with('.');
        if !member && !before.is_some_and(is_ident) && !after.is_some_and(is_ident) {
            return true;
        }
        from = end;
    }
    false
}

/// A comment block, each line prefixed with ` * ` (and no `*/` inside).
pub(crate) fn comment_lines(text: &str) -> String {
    text.lines()
        .map(|l| {
            let l = l.replace("*/", "* /");
            if l.is_empty() {
                " *\n".to_string()
            } else {
                format!(" * {l}\n")
            }
        })
        .collect()
}

/// How the symbols of one function read in C.
#[derive(Default, Clone)]
pub(crate) struct Names {
    map: FxHashMap<Sym, String>,
}

impl Names {
    /// `syms[i]` reads `array[i]`.
    pub fn array(&mut self, array: &str, syms: &[Sym]) {
        for (i, &s) in syms.iter().enumerate() {
            self.map.insert(s, format!("{array}[{i}]"));
        }
    }
    /// `s` reads `expr`.
    pub fn expr(&mut self, s: Sym, expr: String) {
        self.map.insert(s, expr);
    }
}

/// An export under construction.
pub(crate) struct Unit {
    /// Scalar type and prefix.
    pub t: Target,
    /// Runtime pieces used.
    pub rt: Runtime,
    /// Header: the design's types.
    pub types: String,
    /// Header: prototypes of the public functions.
    pub decls: String,
    /// Source: programs and public functions.
    pub body: String,
    /// The API description.
    pub api: Api,
    /// Header comment: what the design is.
    pub about: String,
    /// Sliding mode: the reaching law the plant file names.
    pub reaching_law: Option<(ReachingLaw, Span)>,
    derivation: String,
    source: String,
}

impl Unit {
    fn new(m: &Model, opts: &Options<'_>) -> Unit {
        let prefix = snake_case(&m.item.ident.to_string());
        let float = float_ty(m.float);
        Unit {
            t: Target {
                float,
                prefix: prefix.clone(),
            },
            rt: Runtime::default(),
            types: String::new(),
            decls: String::new(),
            body: String::new(),
            api: Api {
                prefix,
                float,
                states: m.states.len(),
                reference: 0,
                inputs: m.inputs.len(),
                params: m.params.iter().map(|p| p.ident.to_string()).collect(),
                gains: Vec::new(),
                stateful: false,
                control_takes_state: false,
                control_takes_dt: false,
                unknowns: Vec::new(),
                ops_function: String::new(),
                ops: 0,
            },
            about: String::new(),
            reaching_law: opts.reaching_law,
            derivation: opts.derivation.to_string(),
            source: opts.source.to_string(),
        }
    }

    /// The prefix.
    pub fn p(&self) -> &str {
        &self.t.prefix
    }

    /// The scalar type.
    pub fn ty(&self) -> &'static str {
        c_type(self.t.float)
    }

    /// `const T x[N]`-style declarations of the common arguments.
    pub fn x_decl(&self) -> String {
        format!("const {} x[{}]", self.ty(), self.api.states)
    }

    /// `const T yd[R]`.
    pub fn yd_decl(&self) -> String {
        format!("const {} yd[{}]", self.ty(), self.api.reference)
    }

    /// `const <p>_params *p, const <p>_gains *g`.
    pub fn pg_decl(&self) -> String {
        format!("const {0}_params *p, const {0}_gains *g", self.p())
    }

    /// Binds the states to `x[i]` and the parameters to `p->name`.
    pub fn plant_names(&self, m: &Model) -> Names {
        let mut n = Names::default();
        let xs: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
        n.array("x", &xs);
        for prm in &m.params {
            n.expr(prm.sym, format!("p->{}", prm.ident));
        }
        n
    }

    /// Writes `static inline void <p>_<name>(args, T out[K])` evaluating `roots`; returns its
    /// operation count. `args` are `(declaration, name)` pairs.
    pub fn program(
        &mut self,
        g: &Graph,
        names: &Names,
        name: &str,
        doc: &str,
        args: &[(String, &str)],
        roots: &[Id],
    ) -> usize {
        let prog = Program::build(g, roots);
        let uses_signum = prog
            .instrs
            .iter()
            .any(|i| matches!(i, Instr::Call(Call::Signum, _)));
        if uses_signum {
            self.rt.need(Piece::Signum);
        }
        let signum = format!("{}_signum", self.p());
        let symbol = |s: Sym| -> String {
            names
                .map
                .get(&s)
                .cloned()
                .unwrap_or_else(|| format!("SMC_INTERNAL_ERROR_UNBOUND_{}", s.index()))
        };
        let cfg = CConfig {
            float: self.t.float,
            symbol: &symbol,
            signum: &signum,
            prefix: "t",
            indent: "    ",
        };
        let e = emit_c(&prog, &cfg);
        let mut body = e.stmts;
        for (i, o) in e.outputs.iter().enumerate() {
            body.push_str(&format!("    out[{i}] = {o};\n"));
        }
        let mut decls: Vec<String> = args.iter().map(|(d, _)| d.clone()).collect();
        decls.push(format!("{} out[{}]", self.ty(), roots.len()));
        let names: Vec<&str> = args.iter().map(|(_, n)| *n).collect();
        let f = self.function(
            &format!(
                "static inline void {}_{name}({})",
                self.p(),
                decls.join(", ")
            ),
            &names,
            &body,
        );
        self.body.push_str(&format!("/* {doc} */\n{f}\n"));
        prog.ops()
    }

    /// A function `signature { body }`, with `(void)a;` for each argument the body never reads.
    pub fn function(&self, signature: &str, args: &[&str], body: &str) -> String {
        let mut unused = String::new();
        for a in args {
            if !mentions(body, a) {
                unused.push_str(&format!("    (void){a};\n"));
            }
        }
        format!("{signature}\n{{\n{unused}{body}}}\n")
    }

    /// A public function: its prototype (with `doc`) in the header, its definition in the
    /// source.
    pub fn public(&mut self, doc: &str, signature: &str, args: &[&str], body: &str) {
        self.decls
            .push_str(&format!("/**\n{} */\n{signature};\n\n", comment_lines(doc)));
        let f = self.function(signature, args, body);
        self.body.push_str(&f);
        self.body.push('\n');
    }

    /// Declares `<p>_gains` with `fields` (`(declaration, doc)`) and `<p>_default_gains`
    /// setting each scalar in `defaults` (`(member path, C value)`); records the member paths.
    pub fn gains(&mut self, doc: &str, fields: &[(String, String)], defaults: &[(String, String)]) {
        let p = self.p().to_string();
        let body: String = fields
            .iter()
            .map(|(d, doc)| format!("    {d}; /**< {doc} */\n"))
            .collect();
        self.types.push_str(&format!(
            "/**\n{} */\ntypedef struct {p}_gains {{\n{body}}} {p}_gains;\n\n",
            comment_lines(doc)
        ));
        let set: String = defaults
            .iter()
            .map(|(path, v)| format!("    g->{path} = {v};\n"))
            .collect();
        self.public(
            "Sets every gain: the optional ones to the Rust controller's defaults, the required \
             ones (those without a default) to NaN, so a gain left unset shows as a NaN control \
             (and INVALID_GAIN - i, or NON_FINITE_OUTPUT, from the checked calls) instead of a \
             silently wrong one.",
            &format!("void {p}_default_gains({p}_gains *g)"),
            &["g"],
            &set,
        );
        self.api.gains = defaults.iter().map(|(path, _)| path.clone()).collect();
    }

    /// `    if (!(isfinite(e) && e > 0)) { return <P>_INVALID_GAIN - (index); }`: the test of one
    /// design parameter the certificate needs finite and positive (`index` a C expression,
    /// 1-based as `ControlError::InvalidGain` numbers it).
    pub fn positive_check(&self, e: &str, index: &str) -> String {
        let (up, zero) = (self.p().to_uppercase(), self.t.lit(0.0));
        format!(
            "    if (!(isfinite({e}) && {e} > {zero})) {{\n        return {up}_INVALID_GAIN - ({index});\n    }}\n"
        )
    }

    /// [`Unit::positive_check`] of `len` array entries `{array}[i]`, numbered from
    /// `offset + 1`.
    pub fn positive_checks(&self, array: &str, len: usize, offset: usize) -> String {
        if len == 0 {
            return String::new();
        }
        let check = self.positive_check(&format!("{array}[i]"), &format!("{} + i", offset + 1));
        let check: String = check.lines().map(|l| format!("    {l}\n")).collect();
        format!("    for (i = 0; i < {len}; i++) {{\n{check}    }}\n")
    }

    /// The public `int <p>_invalid_gain(const <p>_gains *g)`: `<P>_OK`, or the code of the
    /// first design parameter the certificate cannot use. `what` says what it tests (after
    /// "Tests "), `checks` is its body (it may use `int i`). The checked calls and `step` call
    /// it first.
    pub fn invalid_gain_fn(&mut self, what: &str, checks: &str) {
        let (p, up) = (self.p().to_string(), self.p().to_uppercase());
        let decl = if checks.contains("[i]") {
            "    int i;\n"
        } else {
            ""
        };
        self.public(
            &format!(
                "Tests {what}: the design parameters the certificate needs finite and positive.\n\
                 {up}_OK, or {up}_INVALID_GAIN - i for the first that is not (zero, negative, NaN\n\
                 or infinite), i numbered as smc_runtime::ControlError::InvalidGain {{ index: i }}.\n\
                 The checked calls and step() call it first (step() then holds its output)."
            ),
            &format!("int {p}_invalid_gain(const {p}_gains *g)"),
            &["g"],
            &format!("{decl}{checks}    return {up}_OK;\n"),
        );
    }

    /// Backstepping's input limit (`smc_runtime::InputLimit`, applied by `step`): the gains
    /// member `input_limit` with its doc, and the defaults of its scalars (no limit).
    pub fn input_limit_gains(&mut self) -> ((String, String), Vec<(String, String)>) {
        self.rt.need(Piece::InputLimit);
        let field = (
            format!("{}_input_limit_gains input_limit", self.p()),
            format!(
                "magnitude and rate limits on the input step() returns (default: none; see {}_set_input_limit)",
                self.p()
            ),
        );
        let defaults = [
            ("lo", f64::NEG_INFINITY),
            ("hi", f64::INFINITY),
            ("rate", f64::INFINITY),
        ]
        .iter()
        .map(|(f, v)| (format!("input_limit.{f}"), self.t.lit(*v)))
        .collect();
        (field, defaults)
    }

    /// `<p>_set_input_limit`, the C of `input_limit = InputLimit::none().with_magnitude(lo,
    /// hi).with_rate(rate)`; `certificate` says what the limit does to V̇.
    pub fn input_limit_setter(&mut self, certificate: &str) {
        let (p, ty) = (self.p().to_string(), self.ty());
        self.public(
            &format!(
                "Limits the input step() returns to lo ≤ u ≤ hi and |u_k − u_(k−1)| ≤ rate·dt, as the Rust\n\
                 controller's input_limit = InputLimit::none().with_magnitude(lo, hi).with_rate(rate):\n\
                 ±INFINITY (or NaN) for no magnitude limit, INFINITY (or anything not positive) for no\n\
                 rate limit. control() and control_checked() stay the law's u⁰. The last input the\n\
                 rate limit starts from is in the state ({p}_init forgets it). {certificate}"
            ),
            &format!("void {p}_set_input_limit({p}_gains *g, {ty} lo, {ty} hi, {ty} rate)"),
            &["g", "lo", "hi", "rate"],
            "    g->input_limit.lo = lo;\n    g->input_limit.hi = hi;\n    g->input_limit.rate = rate;\n",
        );
    }

    fn finish(self) -> Export {
        let p = &self.t.prefix;
        let up = p.to_uppercase();
        let ty = self.ty();
        let params_body: String = if self.api.params.is_empty() {
            "    int none; /**< the plant has no parameters */\n".to_string()
        } else {
            self.api
                .params
                .iter()
                .map(|n| format!("    {ty} {n};\n"))
                .collect()
        };
        let derivation = comment_lines(&self.derivation);
        let about = comment_lines(&self.about);
        let mut header = format!(
            "/* {p}.h: generated by `smc export --lang c` from {}; do not edit.\n *\n{about} *\n",
            self.source
        );
        header.push_str(&format!(
            " * Error codes mirror smc_runtime::ControlError: {up}_OK (0), {up}_NON_FINITE_INPUT,\n * {up}_NON_FINITE_OUTPUT, {up}_INVALID_STEP (negative), i > 0 for\n * SingularGain {{ index: i }} (input gain g_i, or row i of a decoupling matrix), and\n * {up}_INVALID_GAIN - i (≤ -101) for InvalidGain {{ index: i }}: design parameter i (1-based:\n * the gains k_i, then the further parameters as {p}_invalid_gain documents) is not finite\n * and positive, so the certificate does not hold; the checked calls and step() refuse it.\n *\n * The derivation (the Rust controller's DERIVATION):\n *\n{derivation} */\n"
        ));
        header.push_str(&format!(
            "#ifndef {up}_H\n#define {up}_H\n\n#ifdef __cplusplus\nextern \"C\" {{\n#endif\n\n\
             #define {up}_STATES {n}\n#define {up}_REFERENCE {r}\n#define {up}_INPUTS {mi}\n\
             /** Operations (+ - * /, negations, calls) of the law's straight-line program after\n \
             * common-subexpression elimination: the Rust controller's OPS. */\n\
             #define {up}_OPS {ops}\n\n\
             enum {{\n    {up}_OK = 0,\n    {up}_NON_FINITE_INPUT = -1,\n    {up}_NON_FINITE_OUTPUT = -2,\n    {up}_INVALID_STEP = -3,\n    {up}_INVALID_GAIN = -100\n}};\n\n\
             /** The plant's parameters (the fields of the Rust struct). */\n\
             typedef struct {p}_params {{\n{params_body}}} {p}_params;\n\n",
            n = self.api.states,
            r = self.api.reference,
            mi = self.api.inputs,
            ops = self.api.ops,
        ));
        header.push_str(&self.rt.header_types(&self.t));
        header.push_str(&self.types);
        header.push_str(&self.decls);
        header.push_str(&format!(
            "#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {up}_H */\n"
        ));
        let source = format!(
            "/* {p}.c: generated by `smc export --lang c` from {src}; do not edit. */\n\
             #include \"{p}.h\"\n\n#include <math.h>\n\n{rt}{body}",
            src = self.source,
            rt = self.rt.functions(&self.t),
            body = self.body,
        );
        Export {
            header,
            source,
            api: self.api,
        }
    }
}

/// `isfinite(a) && isfinite(b) && …`: every item finite (`1` for none).
pub(crate) fn all_finite(items: &[String]) -> String {
    if items.is_empty() {
        return "1".to_string();
    }
    items
        .iter()
        .map(|i| format!("isfinite({i})"))
        .collect::<Vec<_>>()
        .join(" && ")
}

/// `a[0]`, …, `a[n − 1]`.
pub(crate) fn elements(a: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{a}[{i}]")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snake_case_splits_words_and_acronyms() {
        assert_eq!(snake_case("QuadAltitude"), "quad_altitude");
        assert_eq!(snake_case("Servo32"), "servo32");
        assert_eq!(snake_case("DCServo"), "dc_servo");
        assert_eq!(snake_case("link"), "link");
    }

    #[test]
    fn mentions_finds_whole_identifiers_only() {
        assert!(mentions("p->m + x[0]", "p"));
        assert!(!mentions("yd[0] + gp", "g"));
        assert!(mentions("g->k[0]", "g"));
        assert!(!mentions("g->gamma[0]", "gamma"));
        assert!(!mentions("st.last", "last"));
    }
}
