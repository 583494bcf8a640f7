//! Error accumulation: every mistake is reported at once, each on its own tokens
//! (the pattern of serde_derive's `Ctxt`).

use std::fmt::Display;

use proc_macro2::{Span, TokenStream};
use quote::ToTokens;

/// Collects errors; [`Ctxt::finish`] combines them into one `syn::Error`. Warnings (see
/// [`Ctxt::warn_unused`]) go out with the compile errors.
#[derive(Default)]
pub struct Ctxt {
    errors: Vec<syn::Error>,
    warnings: TokenStream,
}

impl Ctxt {
    /// An empty context.
    pub fn new() -> Ctxt {
        Ctxt::default()
    }
    /// An error on the tokens of `t`.
    pub fn error_spanned(&mut self, t: impl ToTokens, msg: impl Display) {
        self.errors
            .push(syn::Error::new_spanned(t.into_token_stream(), msg));
    }
    /// An error at `span`.
    pub fn error_at(&mut self, span: Span, msg: impl Display) {
        self.errors.push(syn::Error::new(span, msg));
    }
    /// A ready-made error.
    pub fn push(&mut self, e: syn::Error) {
        self.errors.push(e);
    }
    /// Warns that the user's name `name` is never used, through rustc's own
    /// `unused_variables` lint on a binding that carries the user's span (a stable proc macro
    /// cannot emit warnings itself): "unused variable: `h`", with rustc's advice to write
    /// `_h` for a name meant to be unused.
    pub fn warn_unused(&mut self, name: &proc_macro2::Ident) {
        self.warnings.extend(quote::quote! {
            const _: () = {
                let #name = ();
            };
        });
    }
    /// `true` when nothing went wrong so far.
    pub fn ok(&self) -> bool {
        self.errors.is_empty()
    }
    /// All errors combined, or `Ok` when there are none.
    pub fn finish(self) -> Result<(), syn::Error> {
        let mut it = self.errors.into_iter();
        match it.next() {
            None => Ok(()),
            Some(mut first) => {
                for e in it {
                    first.combine(e);
                }
                Err(first)
            }
        }
    }
    /// The errors as `compile_error!` tokens, and the warnings.
    pub fn into_compile_errors(mut self) -> TokenStream {
        let mut out = std::mem::take(&mut self.warnings);
        if let Err(e) = self.finish() {
            out.extend(e.to_compile_error());
        }
        out
    }
}

/// The closest candidate by edit distance, if close enough to be a plausible typo.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    // Ranked by the distance ignoring case, then by the distance itself: `Tl` means `tl`
    // (one edit each from `l` and `tl` with case counted, and `l` came first).
    let lower = name.to_lowercase();
    let mut best: Option<((usize, usize), &str)> = None;
    for c in candidates {
        let d = (levenshtein(&lower, &c.to_lowercase()), levenshtein(name, c));
        // One edit per three characters, at least one; a one-letter name suggests nothing
        // (every other one-letter name is one edit away).
        let len = name.chars().count().max(c.chars().count());
        let limit = if len < 2 { 0 } else { (len / 3).max(1) };
        if d.0 <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|b| b.1)
}

/// Edit distance with adjacent transpositions (optimal string alignment), so `flaot` is one
/// edit from `float`.
fn levenshtein(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[n][m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions_are_close_names_only() {
        assert_eq!(did_you_mean("thrust", ["thrst", "m", "g"]), Some("thrst"));
        assert_eq!(did_you_mean("mass", ["m", "g"]), None);
        assert_eq!(did_you_mean("l", ["u", "m"]), None);
        assert_eq!(did_you_mean("x2", ["x1", "x3", "u"]), Some("x1"));
        assert_eq!(did_you_mean("flaot", ["float", "state"]), Some("float"));
        assert_eq!(did_you_mean("dcs", ["dsc", "analytic"]), Some("dsc"));
        // Case is the cheapest difference.
        assert_eq!(did_you_mean("Tl", ["l", "tl", "kt"]), Some("tl"));
        assert_eq!(did_you_mean("KT", ["k", "kt"]), Some("kt"));
    }
}
