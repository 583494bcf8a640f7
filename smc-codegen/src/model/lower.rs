//! Lowering the user's expressions to the DAG: names, numbers, operators and functions,
//! with the span of every subexpression, iteratively (an expression may be a chain as long
//! as the input). Indeterminate forms are refused here, on the term the user wrote, because
//! the DAG's constructors fold `0·x → 0` and `0/x → 0` (right inside the designs, where `x` is
//! finite, but not for a user's `0.0 * (1.0 / 0.0)`, which Rust evaluates to NaN).

use proc_macro2::Span;
use smc_symbolic::{Domain, Func, FxHashMap, Graph, Id, Node, Num, Sym};
use syn::{Expr, Ident};

use super::{Named, list};
use crate::ctxt::{Ctxt, did_you_mean};
use crate::parse::SpanRange;
use crate::parse::tree::range;

/// The functions accepted in expressions, for messages.
pub const SUPPORTED_FUNCTIONS: &str = "sin, cos, tan, exp, ln, sqrt, abs, signum, tanh, atan, \
     atan2, powi, powf, recip, min, max, clamp, mul_add, hypot (as methods `x.sin()`, calls \
     `sin(x)` or `f64::sin(x)`), and `sat(x)` (clamp to [−1, 1])";

/// One-argument functions and their DAG function.
const UNARY: [(&str, Func); 9] = [
    ("sin", Func::Sin),
    ("cos", Func::Cos),
    ("tan", Func::Tan),
    ("exp", Func::Exp),
    ("ln", Func::Ln),
    ("abs", Func::Abs),
    ("signum", Func::Signum),
    ("tanh", Func::Tanh),
    ("atan", Func::Atan),
];

/// The other functions, with how many arguments they take besides the first.
const OTHER: [(&str, usize); 10] = [
    ("sqrt", 0),
    ("recip", 0),
    ("powi", 1),
    ("powf", 1),
    ("atan2", 1),
    ("min", 1),
    ("max", 1),
    ("hypot", 1),
    ("clamp", 2),
    ("mul_add", 2),
];

/// Arguments besides the receiver, or `None` for an unknown function.
fn arity(name: &str) -> Option<usize> {
    if UNARY.iter().any(|u| u.0 == name) {
        return Some(0);
    }
    OTHER.iter().find(|o| o.0 == name).map(|o| o.1)
}

fn function_names() -> Vec<&'static str> {
    UNARY
        .iter()
        .map(|u| u.0)
        .chain(OTHER.iter().map(|o| o.0))
        .collect()
}

pub(super) const CONSTS: [(&str, f64); 18] = [
    ("PI", core::f64::consts::PI),
    ("TAU", core::f64::consts::TAU),
    ("E", core::f64::consts::E),
    ("FRAC_PI_2", core::f64::consts::FRAC_PI_2),
    ("FRAC_PI_3", core::f64::consts::FRAC_PI_3),
    ("FRAC_PI_4", core::f64::consts::FRAC_PI_4),
    ("FRAC_PI_6", core::f64::consts::FRAC_PI_6),
    ("FRAC_PI_8", core::f64::consts::FRAC_PI_8),
    ("FRAC_1_PI", core::f64::consts::FRAC_1_PI),
    ("FRAC_2_PI", core::f64::consts::FRAC_2_PI),
    ("FRAC_2_SQRT_PI", core::f64::consts::FRAC_2_SQRT_PI),
    ("SQRT_2", core::f64::consts::SQRT_2),
    ("FRAC_1_SQRT_2", core::f64::consts::FRAC_1_SQRT_2),
    ("LN_2", core::f64::consts::LN_2),
    ("LN_10", core::f64::consts::LN_10),
    ("LOG2_E", core::f64::consts::LOG2_E),
    ("LOG10_E", core::f64::consts::LOG10_E),
    ("LOG10_2", core::f64::consts::LOG10_2),
];

/// A `let` item: its name, its node once lowered, and the symbols it brings into an
/// expression that uses it.
pub(super) struct LetDef {
    pub name: Ident,
    pub id: Option<Id>,
    pub syms: Vec<Sym>,
    pub defined: bool,
    pub used: bool,
    /// `false` when the name clashes with another (reported): not offered in messages.
    pub ok: bool,
}

/// A lowered subexpression (`None` when it had an error, already reported) and its tokens.
#[derive(Clone, Copy)]
struct Val {
    id: Option<Id>,
    range: SpanRange,
}

/// How a function was called.
#[derive(Clone, Copy)]
enum Form {
    /// `x.f(a)`
    Method,
    /// `f64::f(x, a)`
    Path,
    /// `f(x, a)`
    Free,
}

/// A function application whose first argument (the receiver) is lowered first.
#[derive(Clone)]
struct CallSite<'e> {
    name: &'e Ident,
    rest: Vec<&'e Expr>,
    whole: &'e Expr,
    form: Form,
}

enum Task<'e> {
    Visit(&'e Expr),
    /// Parentheses: the inner value with the outer tokens.
    Wrap(&'e Expr),
    Neg(&'e Expr),
    Binary(&'e syn::ExprBinary),
    /// The receiver is lowered: check the name and arity, then lower the arguments.
    CallCheck(CallSite<'e>),
    CallFinish(CallSite<'e>),
    Sat(&'e Expr),
}

pub(super) struct Lowerer<'a> {
    pub g: &'a mut Graph,
    pub states: &'a [Named],
    pub inputs: &'a [Named],
    pub params: &'a [Named],
    pub plant: String,
    pub src: FxHashMap<Id, SpanRange>,
    pub occ: FxHashMap<Sym, Span>,
    pub cx: &'a mut Ctxt,
    pub context: String,
    pub lets: Vec<LetDef>,
    /// The `let` being lowered, so it cannot use itself.
    pub current_let: Option<usize>,
    domain: Domain,
}

impl<'a> Lowerer<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        g: &'a mut Graph,
        states: &'a [Named],
        inputs: &'a [Named],
        params: &'a [Named],
        plant: String,
        lets: Vec<LetDef>,
        cx: &'a mut Ctxt,
    ) -> Lowerer<'a> {
        Lowerer {
            g,
            states,
            inputs,
            params,
            plant,
            src: FxHashMap::default(),
            occ: FxHashMap::default(),
            cx,
            context: String::new(),
            lets,
            current_let: None,
            domain: Domain::new(),
        }
    }

    fn record(&mut self, id: Id, r: SpanRange) {
        self.src.entry(id).or_insert(r);
    }

    /// Lowers `e`; every problem is reported in `cx`. `None` when `e` has an error.
    pub fn lower(&mut self, e: &Expr) -> Option<Id> {
        let mut tasks: Vec<Task<'_>> = vec![Task::Visit(e)];
        let mut vals: Vec<Val> = Vec::new();
        while let Some(t) = tasks.pop() {
            match t {
                Task::Visit(e) => self.visit(e, &mut tasks, &mut vals),
                Task::Wrap(e) => {
                    let v = vals.pop().expect("inner value");
                    vals.push(Val {
                        id: v.id,
                        range: range_of(e, &[v]),
                    });
                }
                Task::Neg(e) => {
                    let v = vals.pop().expect("operand");
                    let id = v.id.map(|a| self.g.neg(a));
                    let r = range_of(e, &[v]);
                    vals.push(self.checked(id, r));
                }
                Task::Binary(b) => {
                    let r = vals.pop().expect("right operand");
                    let l = vals.pop().expect("left operand");
                    let whole = l.range.to(r.range);
                    let id = match (l.id, r.id) {
                        (Some(l), Some(r)) => self.binary(b, l, r, whole),
                        _ => None,
                    };
                    vals.push(self.checked(id, whole));
                }
                Task::CallCheck(site) => {
                    let recv = vals.pop().expect("receiver");
                    let whole = call_range(site.whole, recv.range);
                    match self.check_call(&site, recv, whole) {
                        None => vals.push(Val {
                            id: None,
                            range: whole,
                        }),
                        Some(Some(done)) => {
                            let v = self.checked(Some(done), whole);
                            vals.push(v);
                        }
                        Some(None) => {
                            vals.push(recv);
                            let rest = site.rest.clone();
                            tasks.push(Task::CallFinish(site));
                            for a in rest.into_iter().rev() {
                                tasks.push(Task::Visit(a));
                            }
                        }
                    }
                }
                Task::CallFinish(site) => {
                    let args = vals.split_off(vals.len() - site.rest.len());
                    let recv = vals.pop().expect("receiver");
                    let ids: Option<Vec<Id>> = args.iter().map(|v| v.id).collect();
                    let whole = call_range(site.whole, recv.range);
                    let id = match (recv.id, ids) {
                        (Some(r), Some(a)) => self.apply(site.name, r, &a, whole),
                        _ => None,
                    };
                    vals.push(self.checked(id, whole));
                }
                Task::Sat(e) => {
                    let v = vals.pop().expect("argument");
                    let id = v.id.map(|a| {
                        let lo = self.g.int(-1);
                        let hi = self.g.one();
                        self.g.func(Func::Clamp, &[a, lo, hi])
                    });
                    vals.push(self.checked(id, range(e)));
                }
            }
        }
        debug_assert_eq!(vals.len(), 1);
        vals.pop().and_then(|v| v.id)
    }

    /// A built node, recorded with its tokens; a constant that is not finite (`ln 0`,
    /// `1e308 * 10.0`) or a coefficient that overflowed is reported on this term and stops
    /// there, so the terms above it are not reported again.
    fn checked(&mut self, id: Option<Id>, r: SpanRange) -> Val {
        let Some(id) = id else {
            return Val { id: None, range: r };
        };
        if let Some(v) = self.domain.constant(self.g, id)
            && !v.is_finite()
        {
            self.cx.error_spanned(
                r,
                format!(
                    "this constant is not finite in f64 (it evaluates to {v}) in `{}`: \
                     a division by zero, the logarithm of 0, or an overflow; the macro \
                     does not fold it away",
                    self.context
                ),
            );
            return Val { id: None, range: r };
        }
        let own_finite = match self.g.node(id) {
            Node::Add(c, ts) => c.is_finite() && ts.iter().all(|t| t.1.is_finite()),
            _ => true,
        };
        if !own_finite {
            self.cx.error_spanned(
                r,
                format!(
                    "a coefficient of this term is not finite in f64 in `{}` (a constant factor \
                     overflows or divides by zero)",
                    self.context
                ),
            );
            return Val { id: None, range: r };
        }
        self.record(id, r);
        Val {
            id: Some(id),
            range: r,
        }
    }

    fn visit<'e>(&mut self, e: &'e Expr, tasks: &mut Vec<Task<'e>>, vals: &mut Vec<Val>) {
        let leaf = |id: Option<Id>, this: &mut Self| this.checked(id, range(e));
        match e {
            Expr::Paren(p) => {
                tasks.push(Task::Wrap(e));
                tasks.push(Task::Visit(&p.expr));
            }
            Expr::Group(g) => {
                tasks.push(Task::Wrap(e));
                tasks.push(Task::Visit(&g.expr));
            }
            Expr::Lit(l) => {
                let id = self.literal(&l.lit);
                vals.push(leaf(id, self));
            }
            Expr::Path(p) => {
                let id = self.path(e, p);
                vals.push(leaf(id, self));
            }
            Expr::Field(f) => {
                // self.m
                let is_self = matches!(&*f.base, Expr::Path(p) if p.path.is_ident("self"));
                let id = match (&f.member, is_self) {
                    (syn::Member::Named(m), true) if self.params.iter().any(|p| p.ident == *m) => {
                        self.name(m)
                    }
                    _ => {
                        self.cx.error_spanned(
                            range(e),
                            format!(
                                "only `self.field` field accesses are allowed, naming a field of `{}` ({})",
                                self.plant,
                                list(self.params.iter().map(|n| n.ident.to_string()))
                            ),
                        );
                        None
                    }
                };
                vals.push(leaf(id, self));
            }
            Expr::Unary(u) => match u.op {
                syn::UnOp::Neg(_) => {
                    tasks.push(Task::Neg(e));
                    tasks.push(Task::Visit(&u.expr));
                }
                _ => {
                    self.unsupported(e, "this unary operator");
                    vals.push(Val {
                        id: None,
                        range: range(e),
                    });
                }
            },
            Expr::Binary(b) => {
                tasks.push(Task::Binary(b));
                tasks.push(Task::Visit(&b.right));
                tasks.push(Task::Visit(&b.left));
            }
            Expr::MethodCall(m) => {
                tasks.push(Task::CallCheck(CallSite {
                    name: &m.method,
                    rest: m.args.iter().collect(),
                    whole: e,
                    form: Form::Method,
                }));
                tasks.push(Task::Visit(&m.receiver));
            }
            Expr::Call(c) => self.visit_call(e, c, tasks, vals),
            _ => {
                self.unsupported(e, "this syntax");
                vals.push(Val {
                    id: None,
                    range: range(e),
                });
            }
        }
    }

    /// `sat(x)`, `f64::sin(x)`, `sin(x)`.
    fn visit_call<'e>(
        &mut self,
        e: &'e Expr,
        c: &'e syn::ExprCall,
        tasks: &mut Vec<Task<'e>>,
        vals: &mut Vec<Val>,
    ) {
        let fail = |vals: &mut Vec<Val>| {
            vals.push(Val {
                id: None,
                range: range(e),
            })
        };
        let Expr::Path(p) = &*c.func else {
            self.unsupported(e, "this call");
            return fail(vals);
        };
        let segs: Vec<&Ident> = p.path.segments.iter().map(|s| &s.ident).collect();
        let args: Vec<&Expr> = c.args.iter().collect();
        let (name, form) = match segs.as_slice() {
            [f] if *f == "sat" => {
                if args.len() != 1 {
                    self.cx
                        .error_spanned(range(e), "`sat(x)` takes one argument");
                    return fail(vals);
                }
                tasks.push(Task::Sat(e));
                tasks.push(Task::Visit(args[0]));
                return;
            }
            [ty, f] if *ty == "f64" || *ty == "f32" => {
                if args.is_empty() {
                    self.cx
                        .error_spanned(range(e), format!("`{ty}::{f}` needs its argument"));
                    return fail(vals);
                }
                (*f, Form::Path)
            }
            [f] if arity(&f.to_string()).is_some() => {
                if args.is_empty() {
                    self.cx
                        .error_spanned(range(e), format!("`{f}(..)` needs its argument"));
                    return fail(vals);
                }
                (*f, Form::Free)
            }
            _ => {
                let shown: String = segs
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join("::");
                let hint = match segs.as_slice() {
                    [f] => did_you_mean(&f.to_string(), function_names())
                        .map(|s| format!(" (did you mean `{s}`?)"))
                        .unwrap_or_default(),
                    _ => String::new(),
                };
                self.cx.error_spanned(
                    range(&c.func),
                    format!(
                        "unsupported function `{shown}` in `{}`{hint}; supported: {SUPPORTED_FUNCTIONS}",
                        self.context
                    ),
                );
                return fail(vals);
            }
        };
        tasks.push(Task::CallCheck(CallSite {
            name,
            rest: args[1..].to_vec(),
            whole: e,
            form,
        }));
        tasks.push(Task::Visit(args[0]));
    }

    /// After the receiver: `None` on an error (reported); `Some(Some(id))` when the call is
    /// complete already (`powi`, whose exponent is a literal); `Some(None)` to go on with the
    /// arguments.
    fn check_call(
        &mut self,
        site: &CallSite<'_>,
        recv: Val,
        whole: SpanRange,
    ) -> Option<Option<Id>> {
        let name = site.name.to_string();
        let Some(n) = arity(&name) else {
            let hint = did_you_mean(&name, function_names())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            self.cx.error_spanned(
                site.name,
                format!(
                    "unsupported function `{name}` in `{}`{hint}; supported: {SUPPORTED_FUNCTIONS}",
                    self.context
                ),
            );
            return None;
        };
        if site.rest.len() != n {
            let msg = match site.form {
                Form::Free => format!("`{name}(..)` takes {} argument(s)", n + 1),
                Form::Method | Form::Path => {
                    format!("`{name}` takes {n} argument(s) besides its receiver")
                }
            };
            self.cx.error_spanned(whole, msg);
            return None;
        }
        if name == "powi" {
            let arg = site.rest[0];
            let Some(k) = int_literal(arg) else {
                self.cx.error_spanned(
                    range(arg),
                    "`powi` needs an integer literal exponent, as in `x.powi(3)`; use `powf` for a real exponent",
                );
                return None;
            };
            let Ok(k) = i32::try_from(k) else {
                self.cx.error_spanned(
                    range(arg),
                    format!(
                        "the exponent of `powi` is an `i32`: {k} is out of its range ({} ..= {})",
                        i32::MIN,
                        i32::MAX
                    ),
                );
                return None;
            };
            let r = recv.id?;
            return Some(Some(self.g.powi(r, i64::from(k))));
        }
        Some(None)
    }

    fn apply(&mut self, method: &Ident, r: Id, a: &[Id], whole: SpanRange) -> Option<Id> {
        let name = method.to_string();
        let g = &mut *self.g;
        Some(match name.as_str() {
            "sqrt" => g.sqrt(r),
            "recip" => g.recip(r),
            "powf" => g.func(Func::Powf, &[r, a[0]]),
            "atan2" => g.func(Func::Atan2, &[r, a[0]]),
            "min" => g.func(Func::Min, &[r, a[0]]),
            "max" => g.func(Func::Max, &[r, a[0]]),
            "clamp" => g.func(Func::Clamp, &[r, a[0], a[1]]),
            "mul_add" => {
                let p = self.product(r, a[0], whole)?;
                self.g.add(p, a[1])
            }
            "hypot" => {
                let x2 = g.powi(r, 2);
                let y2 = g.powi(a[0], 2);
                let s = g.add(x2, y2);
                g.sqrt(s)
            }
            _ => {
                let f = UNARY
                    .iter()
                    .find(|u| u.0 == name)
                    .map(|u| u.1)
                    .expect("known");
                g.func(f, &[r])
            }
        })
    }

    /// `l · r`, refused when one side is zero and the other is not finite everywhere (Rust
    /// gives NaN there, the DAG would give 0).
    fn product(&mut self, l: Id, r: Id, whole: SpanRange) -> Option<Id> {
        for (zero, other) in [(l, r), (r, l)] {
            if self.g.is_zero(zero) && !self.domain.is_total(self.g, other) {
                self.cx.error_spanned(
                    whole,
                    format!(
                        "this product is zero times a factor that is not finite everywhere (it \
                         divides, or takes `ln`, `sqrt`, `tan` or `powf`) in `{}`: Rust evaluates \
                         it to NaN where that factor is not finite, and the macro will not \
                         simplify it to 0; remove the term, or write the factor without the zero",
                        self.context
                    ),
                );
                return None;
            }
        }
        Some(self.g.mul(l, r))
    }

    fn binary(&mut self, b: &syn::ExprBinary, l: Id, r: Id, whole: SpanRange) -> Option<Id> {
        match b.op {
            syn::BinOp::Add(_) => Some(self.g.add(l, r)),
            syn::BinOp::Sub(_) => Some(self.g.sub(l, r)),
            syn::BinOp::Mul(_) => self.product(l, r, whole),
            syn::BinOp::Div(_) => {
                let (lz, rz) = (self.g.is_zero(l), self.g.is_zero(r));
                let nonzero_constant = self.g.as_num(r).is_some_and(|n| !n.is_zero());
                let msg = if lz && rz {
                    Some(
                        "this quotient is 0/0 (both sides are identically zero), which is \
                         indeterminate: Rust evaluates it to NaN and the macro will not simplify it; \
                         remove the term"
                            .to_string(),
                    )
                } else if rz {
                    Some(
                        "this divides by an expression that is identically zero: the term is not \
                         finite anywhere"
                            .to_string(),
                    )
                } else if lz && !nonzero_constant {
                    // A numerator written as an expression cancelled: say so, since the usual
                    // cause is a sign or a factor that removed a term the user meant to keep
                    // (an input, say), not a zero they meant to write.
                    let cancelled = !matches!(strip_parens(&b.left), Expr::Lit(_));
                    Some(if cancelled {
                        "this quotient is 0 divided by an expression that can vanish: its numerator \
                         cancels to 0 identically, and Rust evaluates 0/0 to NaN where the \
                         denominator is 0 (the macro does not assume a field or a state is \
                         nonzero), so it will not simplify the quotient to 0; if a term of the \
                         numerator was meant to remain, check its signs and factors, otherwise \
                         remove the quotient"
                            .to_string()
                    } else {
                        "this quotient is 0 divided by an expression that can vanish: Rust \
                         evaluates it to NaN where the denominator is 0, and the macro will not \
                         simplify it to 0; remove the term"
                            .to_string()
                    })
                } else {
                    None
                };
                if let Some(m) = msg {
                    self.cx
                        .error_spanned(whole, format!("{m} (in `{}`)", self.context));
                    return None;
                }
                Some(self.g.div(l, r))
            }
            _ => {
                self.cx.error_spanned(
                    b.op,
                    format!(
                        "operator `{}` is not supported in `{}`: use + − * / and functions",
                        quote::ToTokens::to_token_stream(&b.op).to_string().trim(),
                        self.context
                    ),
                );
                None
            }
        }
    }

    fn path(&mut self, e: &Expr, p: &syn::ExprPath) -> Option<Id> {
        if p.qself.is_some() {
            self.unsupported(e, "a qualified path");
            return None;
        }
        if let Some(i) = p.path.get_ident() {
            return self.name(i);
        }
        // core::f64::consts::PI and friends
        let segs: Vec<String> = p
            .path
            .segments
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        let last = segs.last().cloned().unwrap_or_default();
        let konst = CONSTS.iter().find(|(c, _)| *c == last);
        match konst {
            Some((_, v)) if segs.len() >= 2 && segs[segs.len() - 2] == "consts" => {
                Some(self.g.float(*v))
            }
            _ => {
                self.cx.error_spanned(
                    range(e),
                    format!(
                        "unknown path `{}` in `{}`: paths may name constants of `core::f64::consts`, such as `core::f64::consts::PI`",
                        segs.join("::"),
                        self.context
                    ),
                );
                None
            }
        }
    }

    fn name(&mut self, ident: &Ident) -> Option<Id> {
        let s = ident.to_string();
        for n in self.states.iter().chain(self.inputs).chain(self.params) {
            if n.ident == s {
                self.occ.entry(n.sym).or_insert(ident.span());
                return Some(self.g.sym_node(n.sym));
            }
        }
        if let Some(k) = self.lets.iter().position(|l| l.name == s) {
            return self.let_value(k, ident);
        }
        if let Some((_, v)) = CONSTS.iter().find(|(c, _)| *c == s) {
            return Some(self.g.float(*v));
        }
        let all: Vec<String> = self
            .states
            .iter()
            .chain(self.inputs)
            .chain(self.params)
            .map(|n| n.ident.to_string())
            .chain(self.lets.iter().map(|l| l.name.to_string()))
            .collect();
        let hint = did_you_mean(&s, all.iter().map(String::as_str))
            .map(|c| format!(" (did you mean `{c}`?)"))
            .unwrap_or_default();
        let fields = if self.params.is_empty() {
            String::new()
        } else {
            format!(
                ", a field of `{}` ({})",
                self.plant,
                list(self.params.iter().map(|n| n.ident.to_string()))
            )
        };
        let lets = if self.lets.iter().any(|l| l.defined && l.ok) {
            format!(
                ", a `let` name ({})",
                list(
                    self.lets
                        .iter()
                        .filter(|l| l.defined && l.ok)
                        .map(|l| l.name.to_string())
                )
            )
        } else {
            String::new()
        };
        self.cx.error_spanned(
            ident,
            format!(
                "unknown name `{s}` in `{}`{hint}: expected a state ({}), the input ({}){fields}{lets}, \
                 a number or a constant such as `PI`",
                self.context,
                list(self.states.iter().map(|n| n.ident.to_string())),
                list(self.inputs.iter().map(|n| n.ident.to_string())),
            ),
        );
        None
    }

    /// The node of `let` number `k` used at `ident`: its symbols count as occurring here.
    fn let_value(&mut self, k: usize, ident: &Ident) -> Option<Id> {
        if self.current_let == Some(k) {
            self.cx.error_spanned(
                ident,
                format!("`let {ident} = …` uses its own name; a `let` can use only earlier items"),
            );
            return None;
        }
        let l = &mut self.lets[k];
        if !l.defined {
            self.cx.error_spanned(
                ident,
                format!(
                    "`{ident}` is used before its `let`: a name can be used only in the items after \
                     `let {ident} = …`; move that item up"
                ),
            );
            return None;
        }
        l.used = true;
        let id = l.id?;
        for &s in &l.syms {
            self.occ.entry(s).or_insert(ident.span());
        }
        Some(id)
    }

    /// Reports a constant that folded to a non-finite value (a last net behind the checks on
    /// every term).
    pub fn divides_by_zero(&mut self, e: Id, src: SpanRange) -> bool {
        let bad = self.g.has_nonfinite_constant(e);
        if bad {
            self.cx.error_spanned(
                src,
                format!(
                    "`{}` contains a constant that is not finite (a division by zero?)",
                    self.context
                ),
            );
        }
        bad
    }

    fn unsupported(&mut self, e: &Expr, what: &str) {
        self.cx.error_spanned(
            range(e),
            format!(
                "{what} is not supported in `{}`: expressions may use + − * /, parentheses, numbers, \
                 states, the input, fields, `let` names, and {SUPPORTED_FUNCTIONS}",
                self.context
            ),
        );
    }

    fn literal(&mut self, l: &syn::Lit) -> Option<Id> {
        let text = match l {
            syn::Lit::Float(f) => f.base10_digits().to_string(),
            syn::Lit::Int(i) => i.base10_digits().to_string(),
            _ => {
                self.cx
                    .error_spanned(l, "only numeric literals are allowed");
                return None;
            }
        };
        match Num::parse_decimal(&text) {
            Some(n) if n.is_finite() => Some(self.g.num(n)),
            _ => {
                self.cx.error_spanned(l, "this number is not finite in f64");
                None
            }
        }
    }
}

/// The tokens of a call whose receiver (first argument) spans `recv`, without walking the
/// receiver again (a chain of calls is as deep as it is long).
fn call_range(whole: &Expr, recv: SpanRange) -> SpanRange {
    match whole {
        Expr::MethodCall(m) => SpanRange {
            first: recv.first,
            last: m.paren_token.span.close(),
        },
        Expr::Call(c) => SpanRange {
            first: range(&c.func).first,
            last: c.paren_token.span.close(),
        },
        _ => range(whole),
    }
}

/// The tokens of `e`, from its lowered children's ranges when it is a chain (no walk).
fn range_of(e: &Expr, children: &[Val]) -> SpanRange {
    match (e, children) {
        (Expr::Unary(u), [v]) => SpanRange::at(range_first_token(&u.op)).to(v.range),
        _ => range(e),
    }
}

fn range_first_token(op: &syn::UnOp) -> Span {
    quote::ToTokens::to_token_stream(op)
        .into_iter()
        .next()
        .map_or_else(Span::call_site, |t| t.span())
}

fn int_literal(e: &Expr) -> Option<i64> {
    let mut e = e;
    let mut negate = false;
    loop {
        match e {
            Expr::Lit(syn::ExprLit {
                lit: syn::Lit::Int(i),
                ..
            }) => {
                let v = i.base10_parse::<i64>().ok()?;
                return if negate { v.checked_neg() } else { Some(v) };
            }
            Expr::Unary(u) if matches!(u.op, syn::UnOp::Neg(_)) => {
                negate = !negate;
                e = &u.expr;
            }
            Expr::Paren(p) => e = &p.expr,
            _ => return None,
        }
    }
}

/// `e` without the parentheses around it.
fn strip_parens(mut e: &Expr) -> &Expr {
    while let Expr::Paren(p) = e {
        e = &p.expr;
    }
    e
}
