//! Rust emission shared by the designs: function bodies from DAG outputs, with the inputs
//! (states, reference, gains, parameters) bound to readable local names.

pub mod adaptive;
pub mod backstepping;
pub mod block;
pub mod filtered;
pub mod linearization;
pub mod plant;
pub mod sliding_mode;

use proc_macro2::{Span, TokenStream};
use quote::{format_ident, quote};
use smc_symbolic::{EmitConfig, FloatTy, FxHashMap, Graph, Id, Operand, Program, Sym, emit};

use crate::design::Design;
use crate::model::Model;
use crate::parse::FloatChoice;

/// The Rust items of a design: the plant's `dynamics` and the controller.
pub fn expand(m: &mut Model, d: &Design) -> TokenStream {
    let jacobians = linearization::plant_jacobians(m);
    let items = match d {
        Design::Backstepping { plant, law } => backstepping::expand(m, plant, law),
        Design::Filtered { law, .. } => {
            let plant_items = plant::plant_items(m, "backstepping");
            let ctrl = filtered::expand(m, law);
            quote!(#plant_items #ctrl)
        }
        Design::Block { plant, law } => block::expand(m, plant, law),
        Design::Adaptive { plant, law } => adaptive::expand(m, plant, law),
        Design::SlidingMode { law, reaching } => sliding_mode::expand(m, law, *reaching),
    };
    quote!(#items #jacobians)
}

/// The symbolic float type of a model.
pub fn float_ty(f: FloatChoice) -> FloatTy {
    match f {
        FloatChoice::F32 => FloatTy::F32,
        FloatChoice::F64 => FloatTy::F64,
    }
}

/// An identifier of generated code, hygienic so it never meets a name of the user's.
pub fn local(name: &str) -> syn::Ident {
    format_ident!("{}", name, span = Span::mixed_site())
}

/// How a symbol reads in generated code.
#[derive(Clone)]
pub enum Binding {
    /// Element `index` of the array argument `array` (destructured into `name`).
    Array {
        /// The array argument (a reference, or a value when `by_value`).
        array: syn::Ident,
        /// `true` when `array` is an array value rather than a reference to one.
        by_value: bool,
        /// Position.
        index: usize,
        /// Local name.
        name: syn::Ident,
    },
    /// An expression read as is, e.g. `self.plant.m`, or a scalar argument.
    Expr(TokenStream),
}

/// A symbol table for one generated function.
#[derive(Default, Clone)]
pub struct Bindings {
    map: FxHashMap<Sym, Binding>,
    /// Array arguments in order, with their lengths and whether they are values.
    arrays: Vec<(syn::Ident, usize, bool)>,
}

impl Bindings {
    /// Binds the symbols `syms` to the elements of array argument `array`, named `names`.
    pub fn array(&mut self, array: &syn::Ident, syms: &[Sym], names: &[syn::Ident]) {
        self.bind_array(array, syms, names, false);
    }
    /// Like [`Bindings::array`] for an array passed by value.
    pub fn array_by_value(&mut self, array: &syn::Ident, syms: &[Sym], names: &[syn::Ident]) {
        self.bind_array(array, syms, names, true);
    }
    fn bind_array(
        &mut self,
        array: &syn::Ident,
        syms: &[Sym],
        names: &[syn::Ident],
        by_value: bool,
    ) {
        self.arrays.push((array.clone(), syms.len(), by_value));
        for (index, (&s, n)) in syms.iter().zip(names).enumerate() {
            let bind = Binding::Array {
                array: array.clone(),
                by_value,
                index,
                name: n.clone(),
            };
            self.map.insert(s, bind);
        }
    }
    /// Binds a symbol to an expression.
    pub fn expr(&mut self, s: Sym, e: TokenStream) {
        self.map.insert(s, Binding::Expr(e));
    }
}

/// The body of a function computing `outputs`: destructuring of the array arguments it
/// reads, the straight-line program, and the output expressions.
pub struct Body {
    /// Statements.
    pub stmts: TokenStream,
    /// One expression per output.
    pub outputs: Vec<TokenStream>,
    /// Operations performed.
    pub ops: usize,
}

/// Emits the computation of `outputs`.
pub fn body(g: &Graph, outputs: &[Id], b: &Bindings, float: FloatChoice) -> Body {
    let prog = Program::build(g, outputs);
    let mut used: Vec<Sym> = Vec::new();
    for ins in &prog.instrs {
        for o in ins.operands() {
            if let Operand::Sym(s) = o {
                used.push(s);
            }
        }
    }
    for o in &prog.outputs {
        if let Operand::Sym(s) = o {
            used.push(*s);
        }
    }
    let symbol = |s: Sym| -> TokenStream {
        match b.map.get(&s) {
            Some(Binding::Array { name, .. }) => quote!(#name),
            Some(Binding::Expr(e)) => e.clone(),
            None => {
                let msg = format!("smc internal error: unbound symbol `{}`", g.sym_name(s));
                quote!(::core::compile_error!(#msg))
            }
        }
    };
    let cfg = EmitConfig {
        float: float_ty(float),
        libm: quote!(::smc_runtime::__private::libm),
        helpers: quote!(::smc_runtime::__private),
        symbol: &symbol,
        prefix: "t",
        span: Span::mixed_site(),
    };
    let emitted = emit(&prog, &cfg);
    // Destructure only what is read, so no binding is unused.
    let mut destructure = TokenStream::new();
    for (array, len, by_value) in &b.arrays {
        let mut pats = Vec::with_capacity(*len);
        let mut any = false;
        for i in 0..*len {
            let hit = b.map.iter().find(|(s, bind)| {
                matches!(bind, Binding::Array { array: a, index, .. } if a == array && *index == i)
                    && used.contains(s)
            });
            match hit {
                Some((_, Binding::Array { name, .. })) => {
                    any = true;
                    pats.push(quote!(#name));
                }
                _ => pats.push(quote!(_)),
            }
        }
        if any {
            let src = if *by_value {
                quote!(#array)
            } else {
                quote!(*#array)
            };
            destructure.extend(quote!(let [#(#pats),*] = #src;));
        }
    }
    let stmts = emitted.stmts;
    Body {
        stmts: quote!(#destructure #stmts),
        outputs: emitted.outputs,
        ops: prog.ops(),
    }
}

/// `impl Controller<N, R>` and `impl LyapunovCertificate<N, R>` for a generated controller,
/// forwarding to its inherent `step`, `reset`, `lyapunov` and `lyapunov_dot`. `generics` is the
/// impl's parameter list with bounds (e.g. `<R: ReachingLaw<f64>>`) and `ty` the controller
/// type (e.g. `PSlidingMode<R>`).
pub fn trait_impls(
    generics: &TokenStream,
    ty: &TokenStream,
    n: usize,
    nyd: usize,
    float: FloatChoice,
    input: &TokenStream,
) -> TokenStream {
    forwarding_impls(generics, ty, n, nyd, float, input, false)
}

/// [`trait_impls`] for a controller whose inherent `lyapunov_dot` takes the input by
/// reference (`u: &[F; M]`).
pub fn trait_impls_by_ref(
    generics: &TokenStream,
    ty: &TokenStream,
    n: usize,
    nyd: usize,
    float: FloatChoice,
    input: &TokenStream,
) -> TokenStream {
    forwarding_impls(generics, ty, n, nyd, float, input, true)
}

fn forwarding_impls(
    generics: &TokenStream,
    ty: &TokenStream,
    n: usize,
    nyd: usize,
    float: FloatChoice,
    input: &TokenStream,
    by_ref: bool,
) -> TokenStream {
    let f = float_ty(float).tokens();
    let (nn, nr) = (
        proc_macro2::Literal::usize_unsuffixed(n),
        proc_macro2::Literal::usize_unsuffixed(nyd),
    );
    let (x, yd, u) = (local("x"), local("yd"), local("u"));
    let u_arg = if by_ref { quote!(&#u) } else { quote!(#u) };
    quote! {
        impl #generics ::smc_runtime::Controller<#nn, #nr> for #ty {
            type Float = #f;
            type Input = #input;
            #[inline]
            fn step(&mut self, #x: &[#f; #nn], #yd: &[#f; #nr], dt: #f) -> #input {
                <#ty>::step(self, #x, #yd, dt)
            }
            #[inline]
            fn reset(&mut self) {
                <#ty>::reset(self);
            }
        }

        impl #generics ::smc_runtime::LyapunovCertificate<#nn, #nr> for #ty {
            type Float = #f;
            type Input = #input;
            #[inline]
            fn lyapunov(&self, #x: &[#f; #nn], #yd: &[#f; #nr]) -> #f {
                <#ty>::lyapunov(self, #x, #yd)
            }
            #[inline]
            fn lyapunov_dot(&self, #x: &[#f; #nn], #yd: &[#f; #nr], #u: #input) -> #f {
                <#ty>::lyapunov_dot(self, #x, #yd, #u_arg)
            }
        }
    }
}

/// The `// given:` line that opens a `DERIVATION` (read by `smc_symbolic::math`): the states
/// as `x`, then `arrays` and `scalars` (argument name, symbols the text uses), then the
/// plant's fields (`plant.m`).
pub fn given(m: &Model, arrays: &[(&str, &[Sym])], scalars: &[(&str, Sym)]) -> String {
    let g = &m.graph;
    let names =
        |syms: &[Sym]| -> Vec<String> { syms.iter().map(|&s| g.sym_name(s).to_string()).collect() };
    let states: Vec<Sym> = m.states.iter().map(|s| s.sym).collect();
    let mut a = vec![("x", names(&states))];
    a.extend(arrays.iter().map(|(arg, syms)| (*arg, names(syms))));
    // A field the arrays already give (the true θ of an unknown, say) is not repeated.
    let given_syms: Vec<Sym> = arrays.iter().flat_map(|(_, s)| s.iter().copied()).collect();
    let fields: Vec<(String, String)> = m
        .params
        .iter()
        .filter(|p| !given_syms.contains(&p.sym))
        .map(|p| (format!("plant.{}", p.ident), p.ident.to_string()))
        .collect();
    let mut sc: Vec<(&str, String)> = scalars
        .iter()
        .map(|(arg, s)| (*arg, g.sym_name(*s).to_string()))
        .collect();
    sc.extend(fields.iter().map(|(a, f)| (a.as_str(), f.clone())));
    smc_symbolic::given_line(&a, &sc)
}

/// The derives of the user's struct among those a controller can mirror.
pub fn mirrored_derives(m: &Model) -> TokenStream {
    let mut found: Vec<&str> = Vec::new();
    for attr in &m.item.attrs {
        if !attr.path().is_ident("derive") {
            continue;
        }
        let _ = attr.parse_nested_meta(|meta| {
            for d in ["Clone", "Copy", "Debug", "PartialEq"] {
                if meta.path.is_ident(d) && !found.contains(&d) {
                    found.push(d);
                }
            }
            Ok(())
        });
    }
    if found.is_empty() {
        return TokenStream::new();
    }
    let ids: Vec<syn::Ident> = found.iter().map(|d| format_ident!("{}", d)).collect();
    quote!(#[derive(#(#ids),*)])
}

/// Lints that straight-line generated math trips and that say nothing to the user.
pub fn allow_lints() -> TokenStream {
    quote!(#[allow(
        unused_variables,
        unused_parens,
        non_snake_case,
        clippy::all,
        clippy::pedantic,
        clippy::nursery
    )])
}

/// The run-time test of the `len` design parameters of the array `array` (an expression such
/// as `self.gains`): unrolled, one integer comparison per entry and one branch on the good
/// path (`Float::is_finite_positive`); where one fails, `on_bad` runs with `bad` bound to the
/// 0-based position of the first (found by `smc_runtime::first_invalid_gain`, off that path).
pub fn gain_test(
    array: &TokenStream,
    len: usize,
    bad: &syn::Ident,
    on_bad: &TokenStream,
) -> TokenStream {
    if len == 0 {
        return TokenStream::new();
    }
    let idx: Vec<proc_macro2::Literal> = (0..len)
        .map(proc_macro2::Literal::usize_unsuffixed)
        .collect();
    quote! {
        if !(#(::smc_runtime::Float::is_finite_positive(#array[#idx]))&*) {
            if let ::core::option::Option::Some(#bad) = ::smc_runtime::first_invalid_gain(&#array) {
                #on_bad
            }
        }
    }
}
