//! The `smc` command: a plant file in the attribute grammar of the macros, derived and
//! checked by the same pipeline (`smc_codegen::derive`), printed as its derivation, or exported
//! as C (`smc_codegen::c`) or as the Rust the macro expands to.
//!
//! # The plant file
//!
//! ```text
//! // A DC servo (tour, example A).
//! sliding_mode Servo(
//!     params(j, b, kt),                  // the plant struct's fields
//!     state(theta, omega),
//!     input(i),
//!     der(theta) = omega,
//!     der(omega) = (kt * i - b * omega) / j,
//!     reaching_law = saturation,         // C export of sliding mode: the reaching law
//! )
//! ```
//!
//! `backstepping` or `sliding_mode`, the plant's name, and in parentheses exactly what the
//! attribute takes (`state`, `input`, `der`, `output`, `float`, `method`, `surface`,
//! `reaching`, `unknown`, …) plus two items of the file: `params(..)`, the struct's fields
//! (all of the `float` type, the unknowns among them; omit it for a plant without
//! parameters), and `reaching_law = ..`, which the C
//! export of a sliding-mode plant needs (`sign`, `saturation`, `tanh`,
//! `constant_proportional`, `power_rate`, `super_twisting`, `super_twisting_implicit`,
//! `twisting`, `adaptive_plestan`, `adaptive_sigma_modification`, `adaptive_dead_zone`). With
//! several outputs (multi-input sliding mode) the one `reaching_law` is the law of every output,
//! as the Rust controller's `reaching: [R; M]` holds one law type; the exported gains struct has
//! one set of the law's gains per output, `reaching[j]` for output `j + 1`:
//!
//! ```text
//! sliding_mode Coupled(
//!     state(x1, x2),
//!     input(u1, u2),
//!     output(x1, x2),
//!     der(x1) = u1 + x1 * u2,
//!     der(x2) = x1 * u1 + u2,
//!     reaching_law = saturation,         // g.reaching[0].k, g.reaching[1].k, …
//! )
//! ```
//!
//! Rust comments are comments. Errors are the macro's, at the file's line and column.

use std::fmt::Write as _;
use std::str::FromStr;

use proc_macro2::{Delimiter, Ident, Span, TokenStream, TokenTree};
use quote::quote;
use smc_codegen::c::{self, ReachingLaw};
use smc_codegen::ctxt::{Ctxt, did_you_mean};
use smc_codegen::{Design, Macro, model::Model};

/// `params`
pub const PARAMS: &str = "params";
/// `reaching_law`
pub const REACHING_LAW: &str = "reaching_law";

/// A parsed plant file.
pub struct PlantFile {
    /// Which macro.
    pub mac: Macro,
    /// The plant's name.
    pub name: Ident,
    /// The attribute's items (without `params` and `reaching_law`).
    pub attr: TokenStream,
    /// The struct the macro would see.
    pub item: syn::ItemStruct,
    /// `reaching_law = ..`
    pub reaching_law: Option<(ReachingLaw, Span)>,
}

/// Splits `tokens` at top-level commas.
fn split_items(tokens: TokenStream) -> Vec<Vec<TokenTree>> {
    let mut items = vec![Vec::new()];
    for t in tokens {
        match &t {
            TokenTree::Punct(p) if p.as_char() == ',' => items.push(Vec::new()),
            _ => items.last_mut().expect("one item").push(t),
        }
    }
    items.retain(|i| !i.is_empty());
    items
}

fn ident_is(t: Option<&TokenTree>, word: &str) -> bool {
    matches!(t, Some(TokenTree::Ident(i)) if i == word)
}

/// Reads a plant file; every problem with its own tokens is in the error.
pub fn parse_plant(text: &str) -> Result<PlantFile, syn::Error> {
    let tokens = TokenStream::from_str(text).map_err(|e| {
        syn::Error::new(
            e.span(),
            format!("the plant file does not split into Rust tokens ({e}): a delimiter is not closed or closed twice, or a character is not Rust"),
        )
    })?;
    let mut it = tokens.into_iter();
    let usage = "a plant file reads `backstepping Name( .. )` or `sliding_mode Name( .. )`, with \
                 the attribute's items and `params(..)` inside the parentheses";
    let mac_tok = it.next();
    let (mac, mac_span) = match &mac_tok {
        Some(TokenTree::Ident(i)) if i == "backstepping" => (Macro::Backstepping, i.span()),
        Some(TokenTree::Ident(i)) if i == "sliding_mode" => (Macro::SlidingMode, i.span()),
        Some(t) => {
            let hint = match t {
                TokenTree::Ident(i) => {
                    did_you_mean(&i.to_string(), ["backstepping", "sliding_mode"])
                        .map(|s| format!(" (did you mean `{s}`?)"))
                        .unwrap_or_default()
                }
                _ => String::new(),
            };
            return Err(syn::Error::new(
                t.span(),
                format!("expected `backstepping` or `sliding_mode`{hint}: {usage}"),
            ));
        }
        None => {
            return Err(syn::Error::new(
                Span::call_site(),
                format!("the plant file is empty: {usage}"),
            ));
        }
    };
    let name = match it.next() {
        Some(TokenTree::Ident(i)) => i,
        Some(t) => {
            return Err(syn::Error::new(
                t.span(),
                format!(
                    "expected the plant's name after `{}`, as in `{} Servo( .. )`",
                    mac.name(),
                    mac.name()
                ),
            ));
        }
        None => {
            return Err(syn::Error::new(
                mac_span,
                format!(
                    "expected the plant's name after `{}`, as in `{} Servo( .. )`",
                    mac.name(),
                    mac.name()
                ),
            ));
        }
    };
    let body = match it.next() {
        Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Parenthesis => g,
        Some(t) => {
            return Err(syn::Error::new(
                t.span(),
                format!("expected `(` after the plant's name: {usage}"),
            ));
        }
        None => {
            return Err(syn::Error::new(
                name.span(),
                format!("expected `( .. )` after the plant's name: {usage}"),
            ));
        }
    };
    // One trailing comma or semicolon is harmless; anything else is not.
    let rest: Vec<TokenTree> = it.collect();
    let stray = match rest.as_slice() {
        [] => None,
        [TokenTree::Punct(p)] if p.as_char() == ',' || p.as_char() == ';' => None,
        [first, ..] => Some(first.span()),
    };
    if let Some(at) = stray {
        return Err(syn::Error::new(
            at,
            "a plant file holds one plant: nothing may follow its closing parenthesis",
        ));
    }

    let mut cx = Ctxt::new();
    let mut attr = TokenStream::new();
    let mut params: Option<Vec<Ident>> = None;
    let mut reaching_law = None;
    let mut float = quote!(f64);
    for item in split_items(body.stream()) {
        if ident_is(item.first(), PARAMS)
            && matches!(item.get(1), Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Parenthesis)
            && item.len() == 2
        {
            // params(a, b, …)
            let key = match &item[0] {
                TokenTree::Ident(i) => i.clone(),
                _ => unreachable!("checked above"),
            };
            let TokenTree::Group(g) = &item[1] else {
                unreachable!("checked above")
            };
            let args = syn::parse::Parser::parse2(
                syn::punctuated::Punctuated::<syn::Expr, syn::Token![,]>::parse_terminated,
                g.stream(),
            );
            let names = match args {
                Ok(a) if a.is_empty() => Vec::new(),
                Ok(a) => {
                    let a: Vec<syn::Expr> = a.into_iter().collect();
                    smc_codegen::parse::name_list(&key, &a, &mut cx)
                }
                Err(e) => {
                    cx.push(e);
                    Vec::new()
                }
            };
            if params.is_some() {
                cx.error_spanned(
                    &key,
                    "`params(..)` is given twice; list all parameters in one item",
                );
            } else {
                params = Some(names);
            }
            continue;
        }
        if ident_is(item.first(), REACHING_LAW)
            && matches!(item.get(1), Some(TokenTree::Punct(p)) if p.as_char() == '=')
        {
            // reaching_law = name
            let value: TokenStream = item[2..].iter().cloned().collect();
            let word = match item.as_slice() {
                [_, _, TokenTree::Ident(v)] => Some(v.clone()),
                _ => None,
            };
            let accepted: Vec<&str> = ReachingLaw::ALL.iter().map(|(n, _)| *n).collect();
            match word
                .as_ref()
                .and_then(|w| ReachingLaw::from_name(&w.to_string()))
            {
                Some(law) if mac == Macro::SlidingMode => {
                    reaching_law = Some((law, word.as_ref().map_or(item[0].span(), Ident::span)))
                }
                Some(_) => cx.error_spanned(
                    &item[0],
                    "`reaching_law` is for `sliding_mode` plants; backstepping has no reaching law",
                ),
                None => {
                    let hint = word
                        .as_ref()
                        .and_then(|w| did_you_mean(&w.to_string(), accepted.iter().copied()))
                        .map(|s| format!(" (did you mean `{s}`?)"))
                        .unwrap_or_default();
                    let at: TokenStream = if value.is_empty() {
                        item.iter().cloned().collect()
                    } else {
                        value
                    };
                    cx.error_spanned(
                        at,
                        format!(
                            "unknown reaching law{hint}: `reaching_law` must be one of {}",
                            smc_codegen::model::list(accepted.iter().map(|s| s.to_string()))
                        ),
                    );
                }
            }
            continue;
        }
        // float = f32 decides the type of the struct's fields.
        if let [
            TokenTree::Ident(k),
            TokenTree::Punct(eq),
            TokenTree::Ident(v),
        ] = item.as_slice()
            && k == "float"
            && eq.as_char() == '='
            && (v == "f32" || v == "f64")
        {
            float = quote!(#v);
        }
        attr.extend(item);
        attr.extend(quote!(,));
    }
    let fields = params.unwrap_or_default();
    let item_tokens = quote! {
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct #name { #(pub #fields: #float),* }
    };
    let item = syn::parse2::<syn::ItemStruct>(item_tokens).map_err(|e| {
        syn::Error::new(
            name.span(),
            format!("the plant's name must be an identifier: {e}"),
        )
    })?;
    cx.finish()?;
    Ok(PlantFile {
        mac,
        name,
        attr,
        item,
        reaching_law,
    })
}

/// A plant derived by the macro's pipeline.
pub struct Derived {
    /// The model.
    pub model: Model,
    /// The design.
    pub design: Design,
    /// The Rust the macro expands to (the struct included), formatted.
    pub rust: String,
    /// The controller's `DERIVATION`.
    pub derivation: String,
    /// The controller's `OPS`.
    pub ops: usize,
}

/// Runs the macro's pipeline on a plant file: its model and design, the Rust expansion, and the
/// `DERIVATION` and `OPS` constants read from that expansion (so they are the macro's, by
/// construction).
pub fn derive(pf: &PlantFile) -> Result<Derived, syn::Error> {
    let (model, design) = smc_codegen::derive(pf.attr.clone(), &pf.item, pf.mac)
        .map_err(|e| in_plant_file_terms(e, &pf.name.to_string()))?;
    let item = &pf.item;
    let tokens = smc_codegen::expand(pf.attr.clone(), quote!(#item), pf.mac);
    let file = syn::parse2::<syn::File>(tokens).map_err(|e| {
        syn::Error::new(
            pf.name.span(),
            format!("smc internal error: the expansion is not Rust: {e}"),
        )
    })?;
    let (mut derivation, mut ops) = (None, None);
    for it in &file.items {
        let syn::Item::Impl(imp) = it else { continue };
        for ii in &imp.items {
            let syn::ImplItem::Const(c) = ii else {
                continue;
            };
            let syn::Expr::Lit(syn::ExprLit { lit, .. }) = &c.expr else {
                continue;
            };
            match (c.ident.to_string().as_str(), lit) {
                ("DERIVATION", syn::Lit::Str(s)) => derivation = Some(s.value()),
                ("OPS", syn::Lit::Int(n)) => ops = n.base10_parse::<usize>().ok(),
                _ => {}
            }
        }
    }
    let (Some(derivation), Some(ops)) = (derivation, ops) else {
        return Err(syn::Error::new(
            pf.name.span(),
            "smc internal error: the expansion has no DERIVATION or OPS",
        ));
    };
    Ok(Derived {
        model,
        design,
        rust: prettyplease::unparse(&file),
        derivation,
        ops,
    })
}

/// The C export of a derived plant file.
pub fn export_c(pf: &PlantFile, d: &Derived, source: &str) -> Result<c::Export, syn::Error> {
    c::export(
        &d.model,
        &d.design,
        &c::Options {
            derivation: &d.derivation,
            source,
            reaching_law: pf.reaching_law,
        },
    )
}

/// The file stem of the outputs: the plant's name in snake case.
pub fn output_stem(pf: &PlantFile) -> String {
    c::snake_case(&pf.name.to_string())
}

/// Every error of `err` as rustc writes it: message, `--> file:line:column`, the line and a
/// caret under the offending tokens. Errors without a place in the file (`Span::call_site`)
/// point at the file's first token.
/// The macro's messages in the terms of a plant file: its struct is made of `params(..)`,
/// so "a field of `Pmsm`" reads "a parameter in `params(..)`", and an unknown name says that a
/// new parameter is declared there (a name left out of `params(..)` is the usual cause).
fn in_plant_file_terms(err: syn::Error, plant: &str) -> syn::Error {
    let field = format!("a field of `{plant}`");
    let mut out: Option<syn::Error> = None;
    for e in err {
        let mut msg = e.to_string().replace(&field, "a parameter in `params(..)`");
        if msg.starts_with("unknown name `") {
            msg.push_str("; a parameter is declared by listing it in `params(..)`");
        }
        let e = syn::Error::new(e.span(), msg);
        match &mut out {
            Some(all) => all.combine(e),
            None => out = Some(e),
        }
    }
    out.unwrap_or_else(|| syn::Error::new(proc_macro2::Span::call_site(), "no error"))
}

pub fn render_errors(path: &str, text: &str, err: &syn::Error) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::new();
    for e in err.clone() {
        let span = e.span();
        let (start, end) = (span.start(), span.end());
        // Errors at `Span::call_site()` (no tokens to point at) go to the plant's first token.
        let call_site = span.byte_range() == Span::call_site().byte_range();
        let (line, col, width) = if call_site || start.line == 0 {
            let first = lines
                .iter()
                .enumerate()
                .find_map(|(i, l)| {
                    let t = l.trim_start();
                    (!t.is_empty() && !t.starts_with("//")).then(|| (i + 1, l.len() - t.len()))
                })
                .unwrap_or((1, 0));
            let w = lines
                .get(first.0 - 1)
                .map(|l| {
                    l[first.1..]
                        .find(|c: char| !c.is_alphanumeric() && c != '_')
                        .unwrap_or(l.len() - first.1)
                })
                .unwrap_or(1);
            (first.0, first.1, w.max(1))
        } else if end.line == start.line {
            (
                start.line,
                start.column,
                end.column.saturating_sub(start.column).max(1),
            )
        } else {
            let len = lines.get(start.line - 1).map_or(0, |l| l.chars().count());
            (
                start.line,
                start.column,
                len.saturating_sub(start.column).max(1),
            )
        };
        let src = lines.get(line - 1).copied().unwrap_or("");
        let gutter = " ".repeat(line.to_string().len());
        let pad: String = src
            .chars()
            .take(col)
            .map(|c| if c == '\t' { '\t' } else { ' ' })
            .collect();
        let _ = writeln!(out, "error: {e}");
        let _ = writeln!(out, "{gutter}--> {path}:{line}:{}", col + 1);
        let _ = writeln!(out, "{gutter} |");
        let _ = writeln!(out, "{line} | {src}");
        let _ = writeln!(out, "{gutter} | {pad}{}", "^".repeat(width));
        out.push('\n');
    }
    let n = err.clone().into_iter().count();
    let _ = writeln!(
        out,
        "error: {path}: {n} error{} in the plant",
        if n == 1 { "" } else { "s" }
    );
    out
}

/// The command's usage.
pub const USAGE: &str = "\
usage: smc derive <plant.smc>
       smc export <plant.smc> --lang c|rust [-o <dir>]

  derive   prints the derived law (the controller's DERIVATION) and OPS
  export   writes <plant>.h and <plant>.c (--lang c) or <plant>.rs (--lang rust,
           the Rust the macro expands to) into <dir> (default: .; created if missing),
           <plant> being the plant's name in snake case (PmsmA: pmsm_a.h)

A plant file is `backstepping Name( .. )` or `sliding_mode Name( .. )` with the macro's
attribute items, `params(..)` (the struct's fields) and, for the C export of sliding mode,
`reaching_law = ..`; see the README.";

/// What a run printed and its exit code.
pub struct Outcome {
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// 0 on success, 1 for a plant with errors, 2 for a usage error.
    pub code: i32,
}

fn usage_error(msg: &str) -> Outcome {
    Outcome {
        stdout: String::new(),
        stderr: format!("error: {msg}\n\n{USAGE}\n"),
        code: 2,
    }
}

/// Runs `smc` with `args` (without the program name).
pub fn run(args: &[String]) -> Outcome {
    let mut positional = Vec::new();
    let (mut lang, mut out_dir) = (None, None);
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "-h" | "--help" => {
                return Outcome {
                    stdout: format!("{USAGE}\n"),
                    stderr: String::new(),
                    code: 0,
                };
            }
            "--lang" => {
                i += 1;
                lang = args.get(i).cloned();
                if lang.is_none() {
                    return usage_error("`--lang` needs `c` or `rust`");
                }
            }
            "-o" | "--out" => {
                i += 1;
                out_dir = args.get(i).cloned();
                if out_dir.is_none() {
                    return usage_error("`-o` needs a directory");
                }
            }
            a if a.starts_with('-') => return usage_error(&format!("unknown option `{a}`")),
            a => positional.push(a.to_string()),
        }
        i += 1;
    }
    let (cmd, path) = match positional.as_slice() {
        [c, p] => (c.as_str(), p.as_str()),
        [] => return usage_error("no command"),
        [c] => return usage_error(&format!("`{c}` needs a plant file")),
        _ => return usage_error("one command and one plant file"),
    };
    if !matches!(cmd, "derive" | "export") {
        return usage_error(&format!("unknown command `{cmd}`"));
    }
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            return Outcome {
                stdout: String::new(),
                stderr: format!("error: cannot read {path}: {e}\n"),
                code: 1,
            };
        }
    };
    let failed = |e: &syn::Error| Outcome {
        stdout: String::new(),
        stderr: render_errors(path, &text, e),
        code: 1,
    };
    let pf = match parse_plant(&text) {
        Ok(pf) => pf,
        Err(e) => return failed(&e),
    };
    let d = match derive(&pf) {
        Ok(d) => d,
        Err(e) => return failed(&e),
    };
    if cmd == "derive" {
        return Outcome {
            stdout: format!("{}OPS = {}\n", d.derivation, d.ops),
            stderr: String::new(),
            code: 0,
        };
    }
    let dir = std::path::PathBuf::from(out_dir.unwrap_or_else(|| ".".to_string()));
    let stem = output_stem(&pf);
    let source_name = std::path::Path::new(path)
        .file_name()
        .map_or_else(|| path.to_string(), |f| f.to_string_lossy().into_owned());
    let files: Vec<(String, String)> = match lang.as_deref() {
        Some("c") => match export_c(&pf, &d, &source_name) {
            Ok(x) => vec![
                (format!("{stem}.h"), x.header),
                (format!("{stem}.c"), x.source),
            ],
            Err(e) => return failed(&e),
        },
        Some("rust") => vec![(
            format!("{stem}.rs"),
            format!(
                "// Generated by `smc export --lang rust` from {source_name}: what `#[{}]` expands to. Do not edit.\n\n{}",
                pf.mac.name(),
                d.rust
            ),
        )],
        Some(other) => return usage_error(&format!("unknown language `{other}`: `c` or `rust`")),
        None => return usage_error("`export` needs `--lang c` or `--lang rust`"),
    };
    let mut stdout = String::new();
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return Outcome {
            stdout,
            stderr: format!("error: cannot create {}: {e}\n", dir.display()),
            code: 1,
        };
    }
    for (name, body) in files {
        let at = dir.join(&name);
        if let Err(e) = std::fs::write(&at, body) {
            return Outcome {
                stdout,
                stderr: format!("error: cannot write {}: {e}\n", at.display()),
                code: 1,
            };
        }
        let _ = writeln!(stdout, "wrote {}", at.display());
    }
    Outcome {
        stdout,
        stderr: String::new(),
        code: 0,
    }
}
