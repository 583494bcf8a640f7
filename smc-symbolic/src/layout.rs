//! The layout both printers of a [`Program`] share (Rust tokens in [`crate::emit()`], C text in
//! [`crate::emit_c()`]): values used more than once are bound to a name in execution order,
//! single-use values are inlined into the expression that reads them, with the parentheses
//! that keep the same evaluation order, and no inline nest grows deeper than [`MAX_DEPTH`].
//! A printer only says how an atom, an operator, a call and a binding are written.

use crate::graph::Sym;
use crate::program::{Call, Instr, Operand, Program};

const ATOM: u8 = 3;
const UNARY: u8 = 2;
const PRODUCT: u8 = 1;
const SUM: u8 = 0;
/// Deeper inline nests are bound to a name, so no expression nests without bound.
const MAX_DEPTH: u32 = 24;

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

impl BinOp {
    /// The operator as both languages write it.
    pub(crate) fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }
}

/// How one language writes the pieces of a program.
pub(crate) trait Syntax {
    /// Written code: tokens or text. Operands are handed over, not borrowed, so a printer
    /// can append to the left operand in place (a chain of k single-use values costs O(k)).
    type Code;
    /// The name bound to register `r`.
    fn register(&self, r: usize) -> Self::Code;
    /// A constant.
    fn constant(&self, v: f64) -> Self::Code;
    /// An input of the program.
    fn symbol(&self, s: Sym) -> Self::Code;
    /// `(a)`
    fn paren(&self, a: Self::Code) -> Self::Code;
    /// `a op b` (operands already parenthesised as needed).
    fn binary(&self, op: BinOp, a: Self::Code, b: Self::Code) -> Self::Code;
    /// `-a`
    fn neg(&self, a: Self::Code) -> Self::Code;
    /// `f(args)`
    fn call(&self, c: Call, args: Vec<Self::Code>) -> Self::Code;
    /// Binds register `r` to `value`; `used` is false for a value nothing reads.
    fn bind(&mut self, r: usize, value: Self::Code, used: bool);
    /// Binds `sin a` to register `s` and `cos a` to register `s + 1`.
    fn bind_sincos(&mut self, s: usize, a: Self::Code);
}

struct Expr<C> {
    code: C,
    prec: u8,
    depth: u32,
}

/// Writes `program` through `out` (bindings go to `out`); returns one expression per output,
/// valid after the bindings.
pub(crate) fn layout<S: Syntax>(program: &Program, out: &mut S) -> Vec<S::Code> {
    let uses = program.uses();
    let mut exprs: Vec<Option<Expr<S::Code>>> = (0..program.instrs.len()).map(|_| None).collect();
    let atom = |code| Expr {
        code,
        prec: ATOM,
        depth: 0,
    };
    // A value kept inline is used once: its reader takes it.
    let operand = |out: &S, exprs: &mut [Option<Expr<S::Code>>], o: &Operand| -> Expr<S::Code> {
        match o {
            Operand::Reg(r) => match exprs[*r as usize].take() {
                Some(e) => e,
                None => atom(out.register(*r as usize)),
            },
            Operand::Const(n) => atom(out.constant(n.to_f64())),
            Operand::Sym(s) => atom(out.symbol(*s)),
        }
    };
    // `e`, parenthesised when it binds less tightly than `min`.
    let paren = |out: &S, e: Expr<S::Code>, min: u8| {
        if e.prec < min {
            out.paren(e.code)
        } else {
            e.code
        }
    };
    let mut i = 0;
    while i < program.instrs.len() {
        let ins = &program.instrs[i];
        let e = match ins {
            Instr::Add(a, b) | Instr::Sub(a, b) | Instr::Mul(a, b) | Instr::Div(a, b) => {
                let ea = operand(out, &mut exprs, a);
                let eb = operand(out, &mut exprs, b);
                let (op, prec) = match ins {
                    Instr::Add(..) => (BinOp::Add, SUM),
                    Instr::Sub(..) => (BinOp::Sub, SUM),
                    Instr::Mul(..) => (BinOp::Mul, PRODUCT),
                    _ => (BinOp::Div, PRODUCT),
                };
                // Left operand: parenthesise a looser one; right operand: also an equally
                // tight one, so `a − (b + c)` and `a + (b + c)` keep their grouping.
                let depth = ea.depth.max(eb.depth) + 1;
                let ta = paren(out, ea, prec);
                let tb = paren(out, eb, prec + 1);
                Expr {
                    code: out.binary(op, ta, tb),
                    prec,
                    depth,
                }
            }
            Instr::Neg(a) => {
                let ea = operand(out, &mut exprs, a);
                let depth = ea.depth + 1;
                let ta = paren(out, ea, ATOM);
                Expr {
                    code: out.neg(ta),
                    prec: UNARY,
                    depth,
                }
            }
            Instr::Call(c, args) => {
                let es: Vec<Expr<S::Code>> =
                    args.iter().map(|o| operand(out, &mut exprs, o)).collect();
                let depth = es.iter().map(|e| e.depth).max().unwrap_or(0) + 1;
                let codes: Vec<S::Code> = es.into_iter().map(|e| e.code).collect();
                Expr {
                    code: out.call(*c, codes),
                    prec: ATOM,
                    depth,
                }
            }
            Instr::SinCos(a) => {
                let ea = operand(out, &mut exprs, a);
                out.bind_sincos(i, ea.code);
                i += 2;
                continue;
            }
            Instr::CosOfPrevious => {
                i += 1;
                continue;
            }
        };
        if uses[i] == 1 && e.depth < MAX_DEPTH {
            exprs[i] = Some(e);
        } else {
            out.bind(i, e.code, uses[i] > 0);
        }
        i += 1;
    }
    program
        .outputs
        .iter()
        .map(|o| operand(out, &mut exprs, o).code)
        .collect()
}

/// The math-library name of a call (libm's names, which are C's; `signum` is a helper).
pub(crate) fn math_name(c: Call, f: crate::FloatTy) -> &'static str {
    let (d, s) = match c {
        Call::Sin => ("sin", "sinf"),
        Call::Cos => ("cos", "cosf"),
        Call::Tan => ("tan", "tanf"),
        Call::Exp => ("exp", "expf"),
        Call::Ln => ("log", "logf"),
        Call::Sqrt => ("sqrt", "sqrtf"),
        Call::Abs => ("fabs", "fabsf"),
        Call::Signum => ("signum", "signum"),
        Call::Tanh => ("tanh", "tanhf"),
        Call::Atan => ("atan", "atanf"),
        Call::Atan2 => ("atan2", "atan2f"),
        Call::Pow => ("pow", "powf"),
        Call::Min => ("fmin", "fminf"),
        Call::Max => ("fmax", "fmaxf"),
    };
    match f {
        crate::FloatTy::F64 => d,
        crate::FloatTy::F32 => s,
    }
}
