//! `smc-symbolic`: the symbolic engine behind smc's macros.
//!
//! A hash-consed expression DAG ([`Graph`]) with simplifying constructors; partial and total
//! time derivatives ([`Graph::diff`], [`Lie`]); Taylor-mode propagation of time derivatives
//! ([`Taylor`]); substitution and evaluation; zero tests for Lyapunov certificates
//! ([`Graph::zero_test`]); common-subexpression elimination to a straight-line
//! [`Program`] with an exact operation count; emission to Rust tokens ([`emit()`]) and to C
//! text ([`emit_c()`]), two printers of one layout; and readable math ([`definitions`],
//! [`inline`]) that [`math`] parses and evaluates back.
//!
//! It knows nothing of Rust syntax beyond the tokens it emits, and nothing of control: the
//! design algorithms live in `smc-codegen`.
//!
//! ```
//! use smc_symbolic::{Graph, Lie, Rate, VectorField};
//! let mut g = Graph::new();
//! let x = g.symbol("x");
//! let v = g.symbol("v");
//! let s = g.sin(x);
//! let e = g.mul(s, v); // v·sin x
//! // ẋ = v, v̇ = 0: d/dt (v sin x) = v² cos x
//! let mut field = VectorField::new(Rate::Zero);
//! field.set_expr(g.as_sym(x).unwrap(), v);
//! let mut lie = Lie::new(field);
//! let de = lie.apply(&mut g, e).unwrap();
//! let val = g.eval(de, &|s| if g.sym_name(s) == "x" { 0.5 } else { 2.0 });
//! assert!((val - 4.0 * 0.5f64.cos()).abs() < 1e-15);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// Recurrences read as in the literature: a_j from a_i, b_{j−i}.
#![allow(clippy::needless_range_loop)]

mod diff;
mod domain;
mod emit;
mod emit_c;
mod eval;
mod func;
mod gradient;
mod graph;
mod hash;
mod layout;
pub mod math;
mod num;
mod print;
mod program;
mod rng;
mod taylor;
mod wide;
mod zero;

pub use diff::{DiffError, Lie, Rate, VectorField};
pub use domain::Domain;
pub use emit::{EmitConfig, Emitted, FloatTy, emit};
pub use emit_c::{CConfig, CEmitted, c_literal, c_math_name, c_type, emit_c};
pub use eval::NonFinite;
pub use func::{Func, Smoothness};
pub use graph::{Graph, Id, Node, Sym};
pub use hash::{FxHashMap, FxHasher};
pub use num::{Num, Rat};
pub use print::{definitions, fresh_name, given_line, has_at_most_nodes, inline, subscript};
pub use program::{Call, Instr, Operand, Program};
pub use rng::SplitMix64;
pub use taylor::Taylor;
pub use zero::{Sampler, ZeroTest};
