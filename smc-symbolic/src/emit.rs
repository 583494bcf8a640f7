//! A [`Program`] as Rust tokens: `let` bindings in execution order for values used more than
//! once, single-use values inlined into the expression that reads them (with the
//! parentheses that keep the same evaluation order), calls routed through a math-library
//! path (libm in the generated code, so it builds without `std`).

use proc_macro2::{Delimiter, Group, Literal, Punct, Spacing, TokenStream, TokenTree};
use quote::{format_ident, quote};

use crate::graph::Sym;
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

struct RustSyntax<'c, 'a> {
    cfg: &'c EmitConfig<'a>,
    stmts: TokenStream,
}

impl Syntax for RustSyntax<'_, '_> {
    type Code = TokenStream;

    fn register(&self, r: usize) -> TokenStream {
        let n = format_ident!("{}{}", self.cfg.prefix, r, span = self.cfg.span);
        quote!(#n)
    }
    fn constant(&self, v: f64) -> TokenStream {
        self.cfg.float.literal(v)
    }
    fn symbol(&self, s: Sym) -> TokenStream {
        (self.cfg.symbol)(s)
    }
    fn paren(&self, a: TokenStream) -> TokenStream {
        TokenTree::Group(Group::new(Delimiter::Parenthesis, a)).into()
    }
    fn binary(&self, op: BinOp, mut a: TokenStream, b: TokenStream) -> TokenStream {
        // `quote!(#a + #b)` without copying `a`: a chain of single-use sums grows in place.
        let c = match op {
            BinOp::Add => '+',
            BinOp::Sub => '-',
            BinOp::Mul => '*',
            BinOp::Div => '/',
        };
        a.extend([TokenTree::Punct(Punct::new(c, Spacing::Alone))]);
        a.extend([b]);
        a
    }
    fn neg(&self, a: TokenStream) -> TokenStream {
        quote!(-#a)
    }
    fn call(&self, c: Call, args: Vec<TokenStream>) -> TokenStream {
        let f = format_ident!("{}", math_name(c, self.cfg.float));
        let path = if c == Call::Signum {
            &self.cfg.helpers
        } else {
            &self.cfg.libm
        };
        let mut list = TokenStream::new();
        for (j, a) in args.into_iter().enumerate() {
            if j > 0 {
                list.extend([TokenTree::Punct(Punct::new(',', Spacing::Alone))]);
            }
            list.extend([a]);
        }
        let mut call = quote!(#path::#f);
        call.extend([TokenTree::Group(Group::new(Delimiter::Parenthesis, list))]);
        call
    }
    fn bind(&mut self, r: usize, value: TokenStream, _used: bool) {
        let n = self.register(r);
        let ty = self.cfg.float.tokens();
        self.stmts.extend(quote!(let #n: #ty =));
        self.stmts.extend([value]);
        self.stmts.extend(quote!(;));
    }
    fn bind_sincos(&mut self, s: usize, a: TokenStream) {
        let f = format_ident!(
            "{}",
            if self.cfg.float == FloatTy::F32 {
                "sincosf"
            } else {
                "sincos"
            }
        );
        let (libm, ty) = (&self.cfg.libm, self.cfg.float.tokens());
        let (sn, cn) = (self.register(s), self.register(s + 1));
        self.stmts
            .extend(quote!(let (#sn, #cn): (#ty, #ty) = #libm::#f(#a);));
    }
}

/// Writes `program`.
pub fn emit(program: &Program, cfg: &EmitConfig<'_>) -> Emitted {
    let mut out = RustSyntax {
        cfg,
        stmts: TokenStream::new(),
    };
    let outputs = layout(program, &mut out);
    Emitted {
        stmts: out.stmts,
        outputs,
    }
}
