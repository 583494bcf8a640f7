//! A [`Program`] as Rust tokens: `let` bindings in execution order for values used more than
//! once, single-use values inlined into the expression that reads them (with the
//! parentheses that keep the same evaluation order), calls routed through a math-library
//! path (libm in the generated code, so it builds without `std`).

use std::cell::RefCell;

use proc_macro2::{Delimiter, Group, Ident, Literal, Punct, Spacing, Span, TokenStream, TokenTree};
use quote::{format_ident, quote};

use crate::graph::Sym;
use crate::hash::FxHashMap;
use crate::layout::{BinOp, Syntax, layout, math_name};
use crate::program::{Call, Program};

/// The scalar type of the emitted code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FloatTy {
    /// `f32`, libm's `sinf`, `cosf`, …
    F32,
    /// `f64`, libm's `sin`, `cos`, …
    F64,
}

impl FloatTy {
    /// The type's tokens.
    pub fn tokens(self) -> TokenStream {
        match self {
            FloatTy::F32 => quote!(f32),
            FloatTy::F64 => quote!(f64),
        }
    }

    /// A literal of this type for `v` (non-finite values as associated constants).
    pub fn literal(self, v: f64) -> TokenStream {
        let ty = self.tokens();
        if v.is_nan() {
            return quote!(::core::primitive::#ty::NAN);
        }
        if v.is_infinite() {
            return if v > 0.0 {
                quote!(::core::primitive::#ty::INFINITY)
            } else {
                quote!(::core::primitive::#ty::NEG_INFINITY)
            };
        }
        let lit = match self {
            FloatTy::F32 => Literal::f32_unsuffixed(v as f32),
            FloatTy::F64 => Literal::f64_unsuffixed(v),
        };
        if v < 0.0 {
            quote!((#lit))
        } else {
            quote!(#lit)
        }
    }
}

/// How to write the program.
pub struct EmitConfig<'a> {
    /// Scalar type.
    pub float: FloatTy,
    /// Path of the libm crate, e.g. `::smc_runtime::__private::libm`.
    pub libm: TokenStream,
    /// Path of a module with `signum<F>(x: F) -> F` (Rust semantics), e.g.
    /// `::smc_runtime::__private`.
    pub helpers: TokenStream,
    /// How each symbol reads, e.g. `x1` or `self.gains[0]`.
    pub symbol: &'a dyn Fn(Sym) -> TokenStream,
    /// Prefix of binding names (`t` gives `t0`, `t1`, …).
    pub prefix: &'a str,
    /// Span of binding names; a macro passes `Span::mixed_site()` so they cannot meet the
    /// user's names.
    pub span: proc_macro2::Span,
}

/// The emitted statements and one expression per output.
pub struct Emitted {
    /// `let` statements, in order.
    pub stmts: TokenStream,
    /// Output expressions, valid after `stmts`.
    pub outputs: Vec<TokenStream>,
}

/// Code as a list of token trees: built without a token stream per operation (in a proc
/// macro every stream operation is a call into the compiler), streams made only for
/// parenthesised groups and at the end.
type Trees = Vec<TokenTree>;

struct RustSyntax<'c, 'a> {
    cfg: &'c EmitConfig<'a>,
    stmts: Trees,
    /// Each symbol's trees, made once.
    symbols: RefCell<FxHashMap<Sym, Trees>>,
    /// The trees of `cfg.libm` and `cfg.helpers`.
    libm: Trees,
    helpers: Trees,
}

fn punct(c: char) -> TokenTree {
    TokenTree::Punct(Punct::new(c, Spacing::Alone))
}

fn parens(inner: Trees) -> TokenTree {
    TokenTree::Group(Group::new(
        Delimiter::Parenthesis,
        inner.into_iter().collect(),
    ))
}

impl Syntax for RustSyntax<'_, '_> {
    type Code = Trees;

    fn register(&self, r: usize) -> Trees {
        let n = format_ident!("{}{}", self.cfg.prefix, r, span = self.cfg.span);
        vec![TokenTree::Ident(n)]
    }
    fn constant(&self, v: f64) -> Trees {
        if !v.is_finite() {
            return self.cfg.float.literal(v).into_iter().collect();
        }
        // As `FloatTy::literal`: a negative literal in parentheses.
        let lit = TokenTree::Literal(match self.cfg.float {
            FloatTy::F32 => Literal::f32_unsuffixed(v as f32),
            FloatTy::F64 => Literal::f64_unsuffixed(v),
        });
        if v < 0.0 {
            vec![parens(vec![lit])]
        } else {
            vec![lit]
        }
    }
    fn symbol(&self, s: Sym) -> Trees {
        self.symbols
            .borrow_mut()
            .entry(s)
            .or_insert_with(|| (self.cfg.symbol)(s).into_iter().collect())
            .clone()
    }
    fn paren(&self, a: Trees) -> Trees {
        vec![parens(a)]
    }
    fn binary(&self, op: BinOp, mut a: Trees, b: Trees) -> Trees {
        // `quote!(#a + #b)`, appending to `a` in place: a chain of single-use sums is built
        // in time linear in its length.
        a.push(punct(match op {
            BinOp::Add => '+',
            BinOp::Sub => '-',
            BinOp::Mul => '*',
            BinOp::Div => '/',
        }));
        a.extend(b);
        a
    }
    fn neg(&self, a: Trees) -> Trees {
        let mut t = Vec::with_capacity(a.len() + 1);
        t.push(punct('-'));
        t.extend(a);
        t
    }
    fn call(&self, c: Call, args: Vec<Trees>) -> Trees {
        // `#path::#f(#(#args),*)`
        let f = format_ident!("{}", math_name(c, self.cfg.float));
        let mut t = if c == Call::Signum {
            self.helpers.clone()
        } else {
            self.libm.clone()
        };
        t.push(TokenTree::Punct(Punct::new(':', Spacing::Joint)));
        t.push(punct(':'));
        t.push(TokenTree::Ident(f));
        let mut list = Vec::new();
        for (j, a) in args.into_iter().enumerate() {
            if j > 0 {
                list.push(punct(','));
            }
            list.extend(a);
        }
        t.push(parens(list));
        t
    }
    fn bind(&mut self, r: usize, value: Trees, _used: bool) {
        // `let #n: #ty = #value;`
        let n = self.register(r);
        self.stmts
            .push(TokenTree::Ident(Ident::new("let", Span::call_site())));
        self.stmts.extend(n);
        self.stmts.push(punct(':'));
        self.stmts.extend(self.cfg.float.tokens());
        self.stmts.push(punct('='));
        self.stmts.extend(value);
        self.stmts.push(punct(';'));
    }
    fn bind_sincos(&mut self, s: usize, a: Trees) {
        let f = format_ident!(
            "{}",
            if self.cfg.float == FloatTy::F32 {
                "sincosf"
            } else {
                "sincos"
            }
        );
        let (libm, ty) = (&self.cfg.libm, self.cfg.float.tokens());
        let sn: TokenStream = self.register(s).into_iter().collect();
        let cn: TokenStream = self.register(s + 1).into_iter().collect();
        let a: TokenStream = a.into_iter().collect();
        self.stmts
            .extend(quote!(let (#sn, #cn): (#ty, #ty) = #libm::#f(#a);));
    }
}

/// Writes `program`.
pub fn emit(program: &Program, cfg: &EmitConfig<'_>) -> Emitted {
    let mut out = RustSyntax {
        cfg,
        stmts: Vec::new(),
        symbols: RefCell::new(FxHashMap::default()),
        libm: cfg.libm.clone().into_iter().collect(),
        helpers: cfg.helpers.clone().into_iter().collect(),
    };
    let outputs = layout(program, &mut out);
    Emitted {
        stmts: out.stmts.into_iter().collect(),
        outputs: outputs
            .into_iter()
            .map(|o| o.into_iter().collect())
            .collect(),
    }
}
