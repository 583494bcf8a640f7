//! A [`Program`] as C99 text, laid out exactly as the Rust printer lays it out
//! ([`crate::emit()`]): the same bindings, the same inlined expressions, the same operation
//! order, so the C computes what the Rust computes, operation for operation, and
//! [`Program::ops`] counts both.
//!
//! Calls go to `<math.h>` (`sin`/`sinf`, …); `signum` (Rust semantics) to a helper the caller
//! names. `sin a` and `cos a` of one `sincos` instruction are written as two adjacent calls on
//! the same argument, which GCC and Clang fuse into one `sincos` call at `-O1` and above.

use crate::emit::FloatTy;
use crate::graph::Sym;
use crate::layout::{BinOp, Syntax, layout, math_name};
use crate::program::{Call, Program};

/// How to write the program in C.
pub struct CConfig<'a> {
    /// Scalar type (`double` or `float`).
    pub float: FloatTy,
    /// How each symbol reads, e.g. `x[0]` or `p->m`.
    pub symbol: &'a dyn Fn(Sym) -> String,
    /// Name of a function `T signum(T)` with Rust's `signum` semantics.
    pub signum: &'a str,
    /// Prefix of temporaries (`t` gives `t0`, `t1`, …).
    pub prefix: &'a str,
    /// Indentation of each statement.
    pub indent: &'a str,
}

/// The emitted declarations and one expression per output.
pub struct CEmitted {
    /// `const T tN = …;` lines, in order.
    pub stmts: String,
    /// Output expressions, valid after `stmts`.
    pub outputs: Vec<String>,
}

/// The C type name of `f`.
pub fn c_type(f: FloatTy) -> &'static str {
    match f {
        FloatTy::F32 => "float",
        FloatTy::F64 => "double",
    }
}

/// A C literal of type `f` for `v`: the shortest decimal that reads back as the same value
/// (suffixed `f` for `float`), parenthesised when negative; `NAN`, `INFINITY` from `<math.h>`
/// (cast to `double` in `double` code).
pub fn c_literal(f: FloatTy, v: f64) -> String {
    // `NAN` and `INFINITY` are `float` constants: in `double` code they are cast, so that
    // no float → double promotion is left to the compiler (`-Wdouble-promotion` clean).
    let special = match f {
        FloatTy::F64 => ["((double)NAN)", "((double)INFINITY)", "(-(double)INFINITY)"],
        FloatTy::F32 => ["NAN", "INFINITY", "(-INFINITY)"],
    };
    if v.is_nan() {
        return special[0].to_string();
    }
    if v.is_infinite() {
        return if v > 0.0 { special[1] } else { special[2] }.to_string();
    }
    let text = match f {
        FloatTy::F64 => format!("{v:?}"),
        FloatTy::F32 => format!("{:?}f", v as f32),
    };
    if text.starts_with('-') {
        format!("({text})")
    } else {
        text
    }
}

/// The `<math.h>` name of a call (`signum` is the caller's helper).
pub fn c_math_name(c: Call, f: FloatTy) -> &'static str {
    math_name(c, f)
}

struct CSyntax<'c, 'a> {
    cfg: &'c CConfig<'a>,
    stmts: String,
}

impl Syntax for CSyntax<'_, '_> {
    type Code = String;

    fn register(&self, r: usize) -> String {
        format!("{}{}", self.cfg.prefix, r)
    }
    fn constant(&self, v: f64) -> String {
        c_literal(self.cfg.float, v)
    }
    fn symbol(&self, s: Sym) -> String {
        (self.cfg.symbol)(s)
    }
    fn paren(&self, a: String) -> String {
        format!("({a})")
    }
    fn binary(&self, op: BinOp, mut a: String, b: String) -> String {
        a.push(' ');
        a.push_str(op.symbol());
        a.push(' ');
        a.push_str(&b);
        a
    }
    fn neg(&self, a: String) -> String {
        // The layout parenthesises every operand that is not an atom, so `a` never starts
        // with `-` (no `--`).
        format!("-{a}")
    }
    fn call(&self, c: Call, args: Vec<String>) -> String {
        let f = if c == Call::Signum {
            self.cfg.signum
        } else {
            math_name(c, self.cfg.float)
        };
        format!("{f}({})", args.join(", "))
    }
    fn bind(&mut self, r: usize, value: String, used: bool) {
        let (ind, ty, n) = (self.cfg.indent, c_type(self.cfg.float), self.register(r));
        self.stmts
            .push_str(&format!("{ind}const {ty} {n} = {value};\n"));
        if !used {
            self.stmts.push_str(&format!("{ind}(void){n};\n"));
        }
    }
    fn bind_sincos(&mut self, s: usize, a: String) {
        let (ind, ty) = (self.cfg.indent, c_type(self.cfg.float));
        let (sin, cos) = (
            math_name(Call::Sin, self.cfg.float),
            math_name(Call::Cos, self.cfg.float),
        );
        let (sn, cn) = (self.register(s), self.register(s + 1));
        self.stmts.push_str(&format!(
            "{ind}const {ty} {sn} = {sin}({a});\n{ind}const {ty} {cn} = {cos}({a});\n"
        ));
    }
}

/// Writes `program` as C.
pub fn emit_c(program: &Program, cfg: &CConfig<'_>) -> CEmitted {
    let mut out = CSyntax {
        cfg,
        stmts: String::new(),
    };
    let outputs = layout(program, &mut out);
    CEmitted {
        stmts: out.stmts,
        outputs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Graph;

    #[test]
    fn c_text_keeps_the_rust_layout() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let s = g.sin(x);
        let c = g.cos(x);
        let sc = g.mul(s, c);
        let xy = g.mul(x, y);
        let ny = g.neg(xy);
        let e = g.add(sc, ny);
        let e2 = g.mul(e, e);
        let p = Program::build(&g, &[e2, ny]);
        let name = |s: Sym| format!("v[{}]", g.sym_name(s));
        let cfg = CConfig {
            float: FloatTy::F64,
            symbol: &name,
            signum: "sgn",
            prefix: "t",
            indent: "",
        };
        let out = emit_c(&p, &cfg);
        assert!(out.stmts.contains("= sin(v[x]);\n"), "{}", out.stmts);
        assert!(out.stmts.contains("= cos(v[x]);\n"), "{}", out.stmts);
        assert_eq!(out.outputs.len(), 2);
        assert!(!out.stmts.contains("--") && !out.outputs[1].contains("--"));
    }

    #[test]
    fn literals_read_back_exactly() {
        for v in [0.1, 1.0, 1e-300, 6.02e23, 2.0f64.sqrt()] {
            let t = c_literal(FloatTy::F64, v);
            assert_eq!(t.parse::<f64>().unwrap(), v);
        }
        assert_eq!(c_literal(FloatTy::F64, -0.5), "(-0.5)");
        assert_eq!(c_literal(FloatTy::F32, 0.1), "0.1f");
        assert_eq!(c_literal(FloatTy::F32, 1.0), "1.0f");
        assert_eq!(
            c_literal(FloatTy::F64, f64::NEG_INFINITY),
            "(-(double)INFINITY)"
        );
        assert_eq!(c_literal(FloatTy::F32, f64::NEG_INFINITY), "(-INFINITY)");
    }
}
