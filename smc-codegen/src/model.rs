//! The plant model: the user's struct and `state/input/let/der/output` items, with every
//! expression lowered to the symbolic DAG and a span table back to the user's tokens.
//!
//! [`build`] runs a [`Builder`]: sort the items (`Builder::collect`), read the struct's
//! fields, declare the names, lower the `let`s, the derivatives and the outputs
//! (`lower`), and check that every state has its derivative.
//!
//! Spans are kept as [`SpanRange`]s (the first and the last token of a subexpression), never
//! as copies of the tokens, so building a model costs time and memory linear in the input.

mod lower;

use proc_macro2::{Span, TokenStream};
use smc_symbolic::{FxHashMap, Graph, Id, Sym};
use syn::{Expr, Ident, ItemStruct};

use crate::ctxt::{Ctxt, did_you_mean};
use crate::parse::tree::range;
use crate::parse::{self, FloatChoice, Item, SpanRange};
pub use lower::SUPPORTED_FUNCTIONS;
use lower::{CONSTS, LetDef, Lowerer};

/// A named symbol of the model.
#[derive(Clone)]
pub struct Named {
    /// The user's identifier.
    pub ident: Ident,
    /// Its symbol.
    pub sym: Sym,
}

/// The plant as the macro understood it.
pub struct Model {
    /// The user's struct, emitted unchanged.
    pub item: ItemStruct,
    /// `float = ..`
    pub float: FloatChoice,
    /// The expression DAG.
    pub graph: Graph,
    /// States in the order of `state(..)`.
    pub states: Vec<Named>,
    /// Inputs in the order of `input(..)`.
    pub inputs: Vec<Named>,
    /// The struct's fields (the parameters).
    pub params: Vec<Named>,
    /// `der(x_i)` per state.
    pub der: Vec<Id>,
    /// The span of each `der(..) = …` right-hand side (its first and last token, see
    /// [`SpanRange`]), for errors about it.
    pub der_src: Vec<TokenStream>,
    /// First occurrence of each symbol in each `der` right-hand side.
    pub occurrences: Vec<FxHashMap<Sym, Span>>,
    /// `output = …` expressions (sliding mode), with their spans.
    pub outputs: Vec<(Id, TokenStream)>,
    /// First occurrences of symbols in each output.
    pub output_occurrences: Vec<FxHashMap<Sym, Span>>,
    /// Spans of DAG nodes built from the user's expressions (first occurrence), so an error
    /// underlines the whole subexpression (kept as a range; tokens only for a message).
    pub src: FxHashMap<Id, SpanRange>,
    /// Options not consumed by the model (`method`, `surface`, …), for the macro.
    pub options: Vec<(Ident, Expr)>,
    /// Block sizes of `state([..], [..])`, in state order; `None` when the states were
    /// listed without brackets (each its own block).
    pub blocks: Option<Vec<usize>>,
    /// The fields named in `unknown(..)`, in that order: parameters estimated online (each
    /// ident spans its name in the list).
    pub unknowns: Vec<Named>,
    /// The span of `unknown(..)`, for errors about the list as a whole.
    pub unknown_src: Option<TokenStream>,
}

impl Model {
    /// The symbol of the state named `name`.
    pub fn state_index(&self, s: Sym) -> Option<usize> {
        self.states.iter().position(|n| n.sym == s)
    }
}

/// `a, b and c`
pub fn list(items: impl IntoIterator<Item = String>) -> String {
    let v: Vec<String> = items.into_iter().map(|s| format!("`{s}`")).collect();
    match v.len() {
        0 => String::new(),
        1 => v[0].clone(),
        _ => format!("{} and {}", v[..v.len() - 1].join(", "), v[v.len() - 1]),
    }
}

/// The keys a macro accepts, for messages.
pub struct Keys<'a> {
    /// The macro's name, e.g. `backstepping`.
    pub macro_name: &'a str,
    /// Option keys beyond `state`, `input`, `der` and `float`.
    pub options: &'a [&'a str],
    /// Whether `output` is accepted.
    pub output: bool,
    /// Whether `state(..)` may group states in blocks and `unknown(..)` is accepted
    /// (backstepping).
    pub backstepping: bool,
    /// Reports option values that are not words of the option (`method = dcs`), what the
    /// design checks, for a model that stops before its design: so a bad option is reported
    /// together with the names that stopped it.
    pub option_words: fn(&[(Ident, Expr)], &mut Ctxt),
}

/// Builds the model; reports every problem it finds in `cx` and returns `None` if the
/// model is unusable.
pub fn build(
    attr: TokenStream,
    item: &ItemStruct,
    keys: &Keys<'_>,
    cx: &mut Ctxt,
) -> Option<Model> {
    let parsed = parse::parse_items(attr, cx)?;
    Builder { item, keys, cx }.build(&parsed)
}

/// The items of an attribute sorted by kind, before any name is resolved.
#[derive(Default)]
struct Collected<'p> {
    float: Option<FloatChoice>,
    states: Option<Vec<Ident>>,
    blocks: Option<Vec<usize>>,
    /// `false` when `state(..)` mixed blocks and plain names (reported).
    blocks_broken: bool,
    unknowns: Option<(Vec<Ident>, TokenStream)>,
    inputs: Option<Vec<Ident>>,
    lets: Vec<(&'p Ident, &'p Expr)>,
    ders: Vec<Der<'p>>,
    outputs: Vec<&'p Expr>,
    options: Vec<(Ident, Expr)>,
    /// Keys that are not items of this macro (for "did you mean" on missing items).
    unknown_keys: Vec<String>,
}

/// A `der(..)` item: one state, or several at once.
enum Der<'p> {
    One(&'p Ident, &'p Expr),
    Vector(&'p [Ident], SpanRange, &'p Expr),
}

/// The model-building stage: the struct, the macro's keys and the error context.
pub struct Builder<'a> {
    item: &'a ItemStruct,
    keys: &'a Keys<'a>,
    cx: &'a mut Ctxt,
}

/// Largest mass matrix `solve(..)` inverts in closed form.
pub const MAX_SOLVE: usize = 4;

impl Builder<'_> {
    /// `None`, after reporting the option values the design would refuse (it does not run).
    fn fail(&mut self, col: &Collected<'_>) -> Option<Model> {
        (self.keys.option_words)(&col.options, self.cx);
        None
    }

    /// The model of `parsed`, or `None` (with every problem in `cx`).
    fn build(&mut self, parsed: &parse::Parsed) -> Option<Model> {
        let col = self.collect(&parsed.items);
        let float = col.float.unwrap_or(FloatChoice::F64);
        let mut g = Graph::new();
        let (params, struct_ok) = self.parameters(float, &mut g);
        let meant = |k: &str| {
            col.unknown_keys
                .iter()
                .any(|u| did_you_mean(u, [k]).is_some())
        };
        let Some(state_names) = col.states.clone() else {
            if !meant(parse::STATE) {
                self.cx.error_at(
                    Span::call_site(),
                    format!(
                        "`#[{}]` needs `state(x1, x2, ..)` listing the states in chain order",
                        self.keys.macro_name
                    ),
                );
            }
            return self.fail(&col);
        };
        let Some(input_names) = col.inputs.clone() else {
            if !meant(parse::INPUT) {
                self.cx.error_at(
                    Span::call_site(),
                    format!(
                        "`#[{}]` needs `input(u)` naming the input",
                        self.keys.macro_name
                    ),
                );
            }
            return self.fail(&col);
        };
        if state_names.is_empty() || input_names.is_empty() || !struct_ok {
            return self.fail(&col);
        }
        let (states, inputs, lets, names_ok) =
            self.declare(&params, &state_names, &input_names, &col.lets, &mut g);
        let (unknowns, unknown_src) = match &col.unknowns {
            Some((names, src)) => (
                resolve_unknowns(names, &params, &self.item.ident, self.cx),
                Some(src.clone()),
            ),
            None => (Vec::new(), None),
        };
        let mut lw = Lowerer::new(
            &mut g,
            &states,
            &inputs,
            &params,
            self.item.ident.to_string(),
            lets,
            self.cx,
        );
        let mut fatal = lower_lets(&mut lw, &col.lets);
        let (der, given, bad) = lower_ders(&mut lw, &col.ders);
        fatal |= bad;
        let mut outputs = Vec::new();
        let mut output_occurrences = Vec::new();
        for o in &col.outputs {
            lw.context = "output".to_string();
            lw.occ = FxHashMap::default();
            let r = range(o);
            match lw.lower(o) {
                Some(e) if lw.divides_by_zero(e, r) => fatal = true,
                Some(e) => {
                    outputs.push((e, r.tokens()));
                    output_occurrences.push(std::mem::take(&mut lw.occ));
                }
                None => fatal = true,
            }
        }
        let src = std::mem::take(&mut lw.src);
        let unused: Vec<Ident> = lw
            .lets
            .iter()
            .filter(|l| l.defined && !l.used && !l.name.to_string().starts_with('_'))
            .map(|l| l.name.clone())
            .collect();
        drop(lw);
        // Only for a model that is otherwise fine: after an error, a name may be unused
        // only because the item that used it failed.
        if self.cx.ok() {
            for name in &unused {
                self.cx.warn_unused(name);
            }
        }
        let mut missing = false;
        for (i, d) in der.iter().enumerate() {
            let broken = parsed.broken_ders.contains(&states[i].ident);
            if d.is_none() && !given[i] && !broken {
                self.cx.error_spanned(
                    &states[i].ident,
                    format!(
                        "state `{}` has no `der({}) = ..`; every state needs its derivative",
                        states[i].ident, states[i].ident
                    ),
                );
            }
            missing |= d.is_none();
        }
        // Errors that leave the model whole (a bad option, say) do not stop the structure
        // checks, so they are reported together with structural mistakes.
        if missing || fatal || !names_ok || col.blocks_broken {
            return self.fail(&col);
        }
        let der: Vec<LoweredDer> = der.into_iter().map(|d| d.expect("checked")).collect();
        Some(Model {
            item: self.item.clone(),
            float,
            graph: g,
            states,
            inputs,
            params,
            der: der.iter().map(|d| d.0).collect(),
            der_src: der.iter().map(|d| d.1.clone()).collect(),
            occurrences: der.into_iter().map(|d| d.2).collect(),
            outputs,
            output_occurrences,
            src,
            options: col.options,
            blocks: col.blocks,
            unknowns,
            unknown_src,
        })
    }

    /// Sorts the items by kind; reports items given twice and keys the macro does not have.
    fn collect<'p>(&mut self, items: &'p [Item]) -> Collected<'p> {
        let keys = self.keys;
        let cx = &mut *self.cx;
        let mut col = Collected::default();
        for it in items {
            match it {
                // state(x1, x2) | state([q1, q2], [w1, w2])
                Item::List { key, args, .. } if key == parse::STATE => {
                    let list = parse::state_list(key, args, keys.backstepping, cx);
                    col.blocks_broken |= !list.ok;
                    if col.blocks.is_none() {
                        col.blocks = list.blocks;
                    }
                    twice(&mut col.states, list.names, key, "state", "states", cx);
                }
                // input(u)
                Item::List { key, args, .. } if key == parse::INPUT => {
                    let names = parse::name_list(key, args, cx);
                    twice(&mut col.inputs, names, key, "input", "inputs", cx);
                }
                // unknown(b, mgl)
                Item::List { key, args, .. } if key == parse::UNKNOWN && keys.backstepping => {
                    let names = parse::name_list(key, args, cx);
                    if col.unknowns.is_some() {
                        cx.error_spanned(
                            key,
                            "`unknown(..)` is given twice; list all unknown parameters in one item",
                        );
                    } else {
                        let last = args.last().map_or(key.span(), |a| range(a).last);
                        let src = SpanRange {
                            first: key.span(),
                            last,
                        }
                        .tokens();
                        col.unknowns = Some((names, src));
                    }
                }
                // output(y1, y2)
                Item::List { key, args, .. } if key == parse::OUTPUT && keys.output => {
                    col.outputs.extend(args.iter());
                }
                // output = y
                Item::Assign { key, value, .. } if key == parse::OUTPUT && keys.output => {
                    col.outputs.push(value);
                }
                // let h = expr
                Item::Let { name, value, .. } => col.lets.push((name, value)),
                // der(x) = expr
                Item::Der { target, value, .. } => col.ders.push(Der::One(target, value)),
                // der([w1, w2]) = solve(M, rhs)
                Item::DerVector {
                    targets,
                    target_span,
                    value,
                    ..
                } => col.ders.push(Der::Vector(targets, *target_span, value)),
                // float = f32
                Item::Assign { key, value, .. } if key == parse::FLOAT => {
                    if col.float.is_some() {
                        cx.error_spanned(key, "`float` is given twice");
                    }
                    let f = parse::float_option(value, cx);
                    col.float = Some(f.or(col.float).unwrap_or(FloatChoice::F64));
                }
                // method = dsc, surface = integral, …
                Item::Assign { key, value, .. } if keys.options.iter().any(|o| key == o) => {
                    if col.options.iter().any(|(k, _)| k == key) {
                        cx.error_spanned(key, format!("`{key}` is given twice"));
                    } else if let Some(v) = small_option(value) {
                        col.options.push((key.clone(), v));
                    } else {
                        cx.error_spanned(
                            range(value),
                            format!("`{key}` takes a name, as in `{key} = …` with one word"),
                        );
                    }
                }
                Item::List { key, .. } | Item::Assign { key, .. } => {
                    col.unknown_keys.push(key.to_string());
                    unknown_item(key, keys, cx);
                }
            }
        }
        col
    }

    /// The struct's named fields of the float type: the parameters. `false` when the struct
    /// cannot be a plant at all.
    fn parameters(&mut self, float: FloatChoice, g: &mut Graph) -> (Vec<Named>, bool) {
        let item = self.item;
        let mut params = Vec::new();
        let mut ok = true;
        if !item.generics.params.is_empty() {
            self.cx.error_spanned(
                &item.generics,
                "a plant struct cannot be generic; its fields are its float parameters",
            );
            ok = false;
        }
        match &item.fields {
            syn::Fields::Named(fields) => {
                for f in &fields.named {
                    let name = f.ident.clone().expect("named field");
                    let ty_ok = matches!(&f.ty, syn::Type::Path(p) if p.qself.is_none() && p.path.is_ident(float.name()));
                    if !ty_ok {
                        self.cx.error_spanned(
                            &f.ty,
                            format!(
                                "field `{name}` of a plant must be `{}`: the fields are the model's parameters{}",
                                float.name(),
                                if float == FloatChoice::F64 { " (use `float = f32` for an f32 plant)" } else { "" }
                            ),
                        );
                    }
                    let sym = g.sym(&name.to_string());
                    params.push(Named { ident: name, sym });
                }
            }
            syn::Fields::Unit => {}
            syn::Fields::Unnamed(u) => {
                self.cx.error_spanned(
                    u,
                    "a plant struct needs named fields (its parameters), as in `struct P { m: f64 }`",
                );
                ok = false;
            }
        }
        (params, ok)
    }

    /// Symbols for the states and inputs, and the `let` names; every name must be distinct
    /// from the fields, the others and the constants. The flag is `false` on a clash.
    fn declare(
        &mut self,
        params: &[Named],
        states: &[Ident],
        inputs: &[Ident],
        lets: &[(&Ident, &Expr)],
        g: &mut Graph,
    ) -> (Vec<Named>, Vec<Named>, Vec<LetDef>, bool) {
        let mut names: FxHashMap<String, &'static str> = FxHashMap::default();
        for p in params {
            names.insert(p.ident.to_string(), "a field");
        }
        let mut ok = true;
        let mut declare = |i: &Ident, what: &'static str, cx: &mut Ctxt, ok: &mut bool| {
            if let Some(prev) = names.get(&i.to_string()) {
                *ok = false;
                cx.error_spanned(
                    i,
                    format!("`{i}` is already {prev} of the plant; every name must be distinct"),
                );
            }
            names.insert(i.to_string(), what);
        };
        let mut named =
            |ids: &[Ident], what: &'static str, cx: &mut Ctxt, g: &mut Graph, ok: &mut bool| {
                ids.iter()
                    .map(|i| {
                        declare(i, what, cx, ok);
                        Named {
                            ident: i.clone(),
                            sym: g.sym(&i.to_string()),
                        }
                    })
                    .collect::<Vec<_>>()
            };
        let states = named(states, "a state", self.cx, g, &mut ok);
        let inputs = named(inputs, "an input", self.cx, g, &mut ok);
        let mut defs: Vec<LetDef> = Vec::new();
        for (name, _) in lets {
            if defs.iter().any(|d| d.name == **name) {
                self.cx.error_spanned(
                    name,
                    format!("`{name}` is defined by two `let` items; give each its own name"),
                );
                ok = false;
                continue;
            }
            let mut mine = true;
            if CONSTS.iter().any(|(c, _)| *name == c) {
                self.cx.error_spanned(
                    name,
                    format!(
                        "`{name}` is a constant of `core::f64::consts`; a `let` needs a new name"
                    ),
                );
                mine = false;
            } else {
                declare(name, "a `let` name", self.cx, &mut mine);
            }
            ok &= mine;
            defs.push(LetDef {
                name: (*name).clone(),
                id: None,
                syms: Vec::new(),
                defined: false,
                used: false,
                ok: mine,
            });
        }
        (states, inputs, defs, ok)
    }
}

/// `first` is the list given before; a second `state(..)`/`input(..)` is an error, and its
/// names are kept so they are not reported again as unknown.
fn twice(
    first: &mut Option<Vec<Ident>>,
    names: Vec<Ident>,
    key: &Ident,
    item: &str,
    what: &str,
    cx: &mut Ctxt,
) {
    match first {
        Some(prev) => {
            cx.error_spanned(
                key,
                format!("`{item}(..)` is given twice; list all {what} in one item"),
            );
            let new: Vec<Ident> = names.into_iter().filter(|n| !prev.contains(n)).collect();
            prev.extend(new);
        }
        None => *first = Some(names),
    }
}

/// An option's value when it is small enough to keep (a name or a short path): the designs
/// read, clone and print option values, which syn does recursively.
fn small_option(value: &Expr) -> Option<Expr> {
    match value {
        Expr::Path(_) | Expr::Lit(_) => Some(value.clone()),
        _ => None,
    }
}

fn unknown_item(key: &Ident, keys: &Keys<'_>, cx: &mut Ctxt) {
    let known: Vec<&str> = [parse::STATE, parse::INPUT, parse::DER, parse::FLOAT]
        .into_iter()
        .chain(keys.output.then_some(parse::OUTPUT))
        .chain(keys.backstepping.then_some(parse::UNKNOWN))
        .chain(keys.options.iter().copied())
        .collect();
    let hint = did_you_mean(&key.to_string(), known)
        .map(|s| format!(" (did you mean `{s}`?)"))
        .unwrap_or_default();
    let mut accepted: Vec<String> = [
        "state(..)",
        "input(..)",
        "der(..) = ..",
        "let name = ..",
        "float = f32 | f64",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    if keys.output {
        accepted.push("output = ..".to_string());
    }
    if keys.backstepping {
        accepted.push("unknown(..)".to_string());
    }
    accepted.extend(keys.options.iter().map(|o| format!("{o} = ..")));
    cx.error_spanned(
        key,
        format!(
            "`#[{}]` has no item `{key}`{hint}; it accepts {}",
            keys.macro_name,
            list(accepted)
        ),
    );
}

/// Lowers the `let` items in order; each can use the ones before it. `true` on an error.
fn lower_lets(lw: &mut Lowerer<'_>, lets: &[(&Ident, &Expr)]) -> bool {
    let mut fatal = false;
    for (name, value) in lets {
        let Some(k) = lw.lets.iter().position(|d| d.name == **name && !d.defined) else {
            // A duplicate name, already reported.
            continue;
        };
        lw.context = format!("let {name}");
        lw.occ = FxHashMap::default();
        lw.current_let = Some(k);
        let id = lw.lower(value);
        lw.current_let = None;
        let r = range(value);
        let id = match id {
            Some(e) if lw.divides_by_zero(e, r) => None,
            other => other,
        };
        fatal |= id.is_none();
        let mut syms: Vec<Sym> = lw.occ.keys().copied().collect();
        syms.sort_unstable();
        let d = &mut lw.lets[k];
        d.id = id;
        d.syms = syms;
        d.defined = true;
    }
    fatal
}

/// Lowers every `der(..)` item: per state its node, span and occurrences, whether it was
/// given, and whether any had an error.
fn lower_ders(
    lw: &mut Lowerer<'_>,
    ders: &[Der<'_>],
) -> (Vec<Option<LoweredDer>>, Vec<bool>, bool) {
    let n = lw.states.len();
    let mut der: Vec<Option<LoweredDer>> = vec![None; n];
    let mut given = vec![false; n];
    let mut fatal = false;
    for d in ders {
        let (targets, value, whole): (Vec<&Ident>, &Expr, SpanRange) = match d {
            Der::One(t, v) => (vec![*t], *v, SpanRange::at(t.span()).to(range(v))),
            Der::Vector(ts, at, v) => (ts.iter().collect(), *v, at.to(range(v))),
        };
        let mut slots = Vec::with_capacity(targets.len());
        for target in &targets {
            match der_slot(lw, target, &mut given, whole) {
                Some(i) => slots.push(i),
                None => fatal |= lw.states.iter().any(|s| s.ident == **target),
            }
        }
        if slots.len() != targets.len() {
            continue;
        }
        lw.context = match d {
            Der::One(t, _) => format!("der({t})"),
            Der::Vector(ts, ..) => format!("der([{}])", join_names(ts)),
        };
        lw.occ = FxHashMap::default();
        let lowered = match d {
            Der::One(_, v) => lw.lower(v).map(|e| vec![e]),
            Der::Vector(ts, _, v) => lower_vector(lw, ts.len(), v),
        };
        let r = range(value);
        match lowered {
            Some(es) if es.iter().any(|&e| lw.divides_by_zero(e, r)) => fatal = true,
            Some(es) => {
                let occ = std::mem::take(&mut lw.occ);
                for (i, e) in slots.into_iter().zip(es) {
                    der[i] = Some((e, r.tokens(), occ.clone()));
                }
            }
            None => fatal = true,
        }
    }
    (der, given, fatal)
}

fn join_names(ts: &[Ident]) -> String {
    ts.iter()
        .map(|t| t.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The index of state `target` for a `der(..)` item, or `None` (reported) when it is not a
/// state or was given before.
fn der_slot(
    lw: &mut Lowerer<'_>,
    target: &Ident,
    given: &mut [bool],
    whole: SpanRange,
) -> Option<usize> {
    let state_names = || list(lw.states.iter().map(|s| s.ident.to_string()));
    let Some(i) = lw.states.iter().position(|s| s.ident == *target) else {
        let names: Vec<String> = lw.states.iter().map(|s| s.ident.to_string()).collect();
        let hint = did_you_mean(&target.to_string(), names.iter().map(String::as_str))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        let msg = if lw.inputs.iter().any(|n| n.ident == *target) {
            format!(
                "`{target}` is the input; `der(..)` is for states ({})",
                state_names()
            )
        } else {
            format!(
                "`{target}` is not a state{hint}; `der(..)` takes one of {}",
                state_names()
            )
        };
        lw.cx.error_spanned(target, msg);
        return None;
    };
    if std::mem::replace(&mut given[i], true) {
        lw.cx.error_spanned(
            whole,
            format!("`der({target})` is given twice; give each state's derivative once"),
        );
        return None;
    }
    Some(i)
}

/// `[e1, e2]` or `solve(M, rhs)` for `n` states.
fn lower_vector(lw: &mut Lowerer<'_>, n: usize, v: &Expr) -> Option<Vec<Id>> {
    fn elems(e: &Expr) -> Option<Vec<&Expr>> {
        match e {
            Expr::Array(a) => Some(a.elems.iter().collect()),
            _ => None,
        }
    }
    if let Some(es) = elems(v) {
        if es.len() != n {
            lw.cx.error_spanned(
                range(v),
                format!(
                    "{n} states in `{}` but {} expressions here",
                    lw.context,
                    es.len()
                ),
            );
            return None;
        }
        let out: Vec<Option<Id>> = es.iter().map(|e| lw.lower(e)).collect();
        return out.into_iter().collect();
    }
    let solve = match v {
        Expr::Call(c) if parse::as_ident(&c.func).is_some_and(|f| f == parse::SOLVE) => Some(c),
        _ => None,
    };
    let usage = "write `[e1, e2]` (one expression per state) or `solve([[m11, m12], [m21, m22]], \
                 [r1, r2])` for M·ẇ = rhs";
    let Some(call) = solve else {
        lw.cx.error_spanned(
            range(v),
            format!(
                "the right-hand side of `{}` is a vector: {usage}",
                lw.context
            ),
        );
        return None;
    };
    let args: Vec<&Expr> = call.args.iter().collect();
    let matrix: Option<Vec<Vec<&Expr>>> = match args.as_slice() {
        [m, _] => elems(m).and_then(|rows| rows.into_iter().map(elems).collect()),
        _ => None,
    };
    let rhs = args.get(1).and_then(|r| elems(r));
    let (Some(matrix), Some(rhs)) = (matrix, rhs) else {
        lw.cx.error_spanned(
            range(v),
            format!("`solve` takes a matrix (rows in brackets) and a vector: {usage}"),
        );
        return None;
    };
    let square = matrix.len() == n && matrix.iter().all(|r| r.len() == n) && rhs.len() == n;
    if !square {
        lw.cx.error_spanned(
            range(v),
            format!(
                "`{}` names {n} states, so `solve` needs a {n}×{n} matrix and {n} right-hand sides \
                 (here {} row(s) of lengths {} and {} right-hand side(s))",
                lw.context,
                matrix.len(),
                matrix
                    .iter()
                    .map(|r| r.len().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                rhs.len()
            ),
        );
        return None;
    }
    if n > MAX_SOLVE {
        lw.cx.error_spanned(
            range(v),
            format!(
                "`solve` inverts mass matrices up to {MAX_SOLVE}×{MAX_SOLVE} in closed form (here \
                 {n}×{n}); write M⁻¹·rhs with `let` items, or split the model into blocks"
            ),
        );
        return None;
    }
    let m: Vec<Option<Id>> = matrix.iter().flatten().map(|e| lw.lower(e)).collect();
    let r: Vec<Option<Id>> = rhs.iter().map(|e| lw.lower(e)).collect();
    let m: Vec<Id> = m.into_iter().collect::<Option<_>>()?;
    let r: Vec<Id> = r.into_iter().collect::<Option<_>>()?;
    let rows: Vec<Vec<Id>> = m.chunks(n).map(<[Id]>::to_vec).collect();
    let det = determinant(lw.g, &rows);
    if lw.g.is_zero(det) {
        lw.cx.error_spanned(
            range(v),
            format!(
                "the matrix of `solve` in `{}` is singular: its determinant simplifies to 0",
                lw.context
            ),
        );
        return None;
    }
    Some(solve_exact(lw.g, &rows, &r))
}

/// `det M` by Laplace expansion along the first row, sharing minors (as DAG nodes).
fn determinant(g: &mut Graph, m: &[Vec<Id>]) -> Id {
    let n = m.len();
    // minor[(row, columns)] = det of rows row..n over the columns in the bit set.
    let mut memo: FxHashMap<(usize, u32), Id> = FxHashMap::default();
    fn det(
        g: &mut Graph,
        m: &[Vec<Id>],
        row: usize,
        cols: u32,
        memo: &mut FxHashMap<(usize, u32), Id>,
    ) -> Id {
        if cols == 0 {
            return g.one();
        }
        if let Some(&d) = memo.get(&(row, cols)) {
            return d;
        }
        let mut terms = Vec::new();
        let mut sign = smc_symbolic::Num::ONE;
        for c in 0..m.len() {
            if cols & (1 << c) == 0 {
                continue;
            }
            let minor = det(g, m, row + 1, cols & !(1 << c), memo);
            terms.push((g.mul(m[row][c], minor), sign));
            sign = -sign;
        }
        let d = g.add_terms(smc_symbolic::Num::ZERO, &terms);
        memo.insert((row, cols), d);
        d
    }
    det(g, m, 0, (1u32 << n) - 1, &mut memo)
}

/// `M⁻¹ r` by Cramer's rule, `x_i = det M_i / det M` with `M_i` the matrix whose column `i`
/// is `r`: the adjugate applied to `r`, over the shared determinant. Exact; where
/// `det M = 0` the quotient is not finite (the plant's `dynamics` is singular there).
fn solve_exact(g: &mut Graph, m: &[Vec<Id>], r: &[Id]) -> Vec<Id> {
    let n = m.len();
    let d = determinant(g, m);
    (0..n)
        .map(|i| {
            let mi: Vec<Vec<Id>> = (0..n)
                .map(|row| {
                    let mut v = m[row].clone();
                    v[i] = r[row];
                    v
                })
                .collect();
            let di = determinant(g, &mi);
            g.div(di, d)
        })
        .collect()
}

/// The fields named in `unknown(..)`: each must be a field of the struct.
fn resolve_unknowns(names: &[Ident], params: &[Named], plant: &Ident, cx: &mut Ctxt) -> Vec<Named> {
    let mut out = Vec::new();
    for n in names {
        match params.iter().find(|p| p.ident == *n) {
            // The name as written in `unknown(..)` (its span), the field's symbol.
            Some(p) => out.push(Named {
                ident: n.clone(),
                sym: p.sym,
            }),
            None => {
                let hint = did_you_mean(
                    &n.to_string(),
                    params
                        .iter()
                        .map(|p| p.ident.to_string())
                        .collect::<Vec<_>>()
                        .iter()
                        .map(String::as_str),
                )
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
                cx.error_spanned(
                    n,
                    format!(
                        "`{n}` is not a field of `{plant}`{hint}: `unknown(..)` names the fields whose true \
                         values are unknown ({})",
                        if params.is_empty() {
                            "this struct has none".to_string()
                        } else {
                            list(params.iter().map(|p| p.ident.to_string()))
                        }
                    ),
                );
            }
        }
    }
    out
}

/// A lowered `der(..)` right-hand side: its node, its span, and where each symbol first
/// occurs in it.
type LoweredDer = (Id, TokenStream, FxHashMap<Sym, Span>);
