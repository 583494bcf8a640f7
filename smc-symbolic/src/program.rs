//! Common-subexpression elimination: the DAG of several outputs lowered to one straight-line
//! program of binary operations, calls and nothing else.
//!
//! Each DAG node is computed once (hash-consing already merged equal subexpressions). The
//! lowering then
//! - writes integer powers as multiplication chains by squaring, shared between products,
//! - computes a product from the largest product already computed among its factors
//!   (`γ·x⁴ = (γ·x²)·x²`, `a·b·c·d = a·(b·c·d)`), seeing through nested products,
//! - computes `sin a` and `cos a` with one `sincos` call when both are needed,
//! - computes `1/b` once when `b` divides in several places,
//! - factors a common coefficient out of the terms of a sum that share it, and multiplies a
//!   coefficient into a product like any factor (`2·x·y = (2·x)·y` when `2·x` is computed),
//! - computes a sum from the largest sum already computed among its terms, or its negation
//!   (`a + b + c + d + e = (a + b + c + d) + e`),
//! - carries signs lazily, so `x − (a + b)` costs what it reads and negations are only
//!   materialised where a value leaves the arithmetic (a call, an output; an output
//!   `−(a − b)/c` that alone reads its sum is computed as `(b − a)/c`),
//! - drops what no output reads,
//! - and then pairs leaves across the program's products and sums (Paar's greedy algorithm):
//!   while two operands are multiplied (or added, or subtracted) together in two trees of
//!   products (sums) or more, that pair gets a register of its own, which those trees use.
//!
//! [`Program::ops`] counts exactly the operations the emitted Rust performs: `+ − × ÷`, unary
//! negations, and each call (`sincos` counts once).

use crate::func::Func;
use crate::graph::{Graph, Id, Node, Sym};
use crate::hash::FxHashMap;
use crate::num::{Num, Rat};
use core::ops::Neg;

/// A value used by an instruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Operand {
    /// The result of instruction `i`.
    Reg(u32),
    /// A constant; negative only where a negative value leaves the arithmetic (a call
    /// argument or an output), since sums and products carry signs themselves.
    Const(Num),
    /// A symbol (an input of the program).
    Sym(Sym),
}

/// A math library call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Call {
    /// sin
    Sin,
    /// cos
    Cos,
    /// tan
    Tan,
    /// exp
    Exp,
    /// natural log
    Ln,
    /// √
    Sqrt,
    /// |·|
    Abs,
    /// signum (Rust semantics)
    Signum,
    /// tanh
    Tanh,
    /// atan
    Atan,
    /// atan2(y, x)
    Atan2,
    /// powf
    Pow,
    /// fmin
    Min,
    /// fmax
    Max,
}

impl Call {
    /// Evaluates with f64 semantics.
    pub fn eval(self, a: &[f64]) -> f64 {
        let x = a[0];
        match self {
            Call::Sin => x.sin(),
            Call::Cos => x.cos(),
            Call::Tan => x.tan(),
            Call::Exp => x.exp(),
            Call::Ln => x.ln(),
            Call::Sqrt => x.sqrt(),
            Call::Abs => x.abs(),
            Call::Signum => x.signum(),
            Call::Tanh => x.tanh(),
            Call::Atan => x.atan(),
            Call::Atan2 => x.atan2(a[1]),
            Call::Pow => x.powf(a[1]),
            Call::Min => x.min(a[1]),
            Call::Max => x.max(a[1]),
        }
    }
}

/// One instruction; instruction `i` defines register `i`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Instr {
    /// a + b
    Add(Operand, Operand),
    /// a − b
    Sub(Operand, Operand),
    /// a · b
    Mul(Operand, Operand),
    /// a / b
    Div(Operand, Operand),
    /// −a
    Neg(Operand),
    /// f(args)
    Call(Call, Vec<Operand>),
    /// `sin a` here and `cos a` in the next register (which holds [`Instr::CosOfPrevious`]).
    SinCos(Operand),
    /// The cosine half of the preceding `SinCos`; costs nothing.
    CosOfPrevious,
}

impl Instr {
    /// Operations this instruction costs.
    pub fn cost(&self) -> usize {
        match self {
            Instr::CosOfPrevious => 0,
            _ => 1,
        }
    }

    /// Operands read.
    pub fn operands(&self) -> Vec<Operand> {
        match self {
            Instr::Add(a, b) | Instr::Sub(a, b) | Instr::Mul(a, b) | Instr::Div(a, b) => {
                vec![*a, *b]
            }
            Instr::Neg(a) | Instr::SinCos(a) => vec![*a],
            Instr::Call(_, args) => args.clone(),
            Instr::CosOfPrevious => Vec::new(),
        }
    }
}

/// A straight-line program computing several outputs.
#[derive(Clone, Debug, Default)]
pub struct Program {
    /// Instructions in execution order.
    pub instrs: Vec<Instr>,
    /// The outputs, in the order requested.
    pub outputs: Vec<Operand>,
}

/// A lowered value: an operand and whether the node's value is its negation.
#[derive(Clone, Copy, Debug)]
struct Signed {
    op: Operand,
    neg: bool,
}

struct Lowering<'g> {
    g: &'g Graph,
    p: Program,
    value: FxHashMap<Id, Signed>,
    materialized: FxHashMap<Id, Operand>,
    powers: FxHashMap<(Operand, u64), Operand>,
    /// Value numbering: an instruction already issued is not issued again.
    issued: FxHashMap<Instr, Operand>,
    calls: FxHashMap<(Call, Vec<Operand>), Operand>,
    sincos: FxHashMap<Operand, (Operand, Operand)>,
    /// Bases whose reciprocal is computed once and multiplied.
    shared_recip: FxHashMap<Id, ()>,
    /// Arguments of which both sin and cos are needed.
    paired: FxHashMap<Id, ()>,
    /// Products already computed, by their factors (sorted, with exponents).
    monos: FxHashMap<Mono, Operand>,
    /// The factors of the register holding each product.
    mono_of: FxHashMap<Operand, Mono>,
    /// The products already computed that have a given factor (in `mono_list`), newest last.
    with_factor: FxHashMap<Operand, Vec<u32>>,
    /// Every product registered, in order (what `with_factor` indexes), with its signature.
    mono_list: Vec<(Mono, u64)>,
    /// Sums already computed, by their signed terms (sorted), and the value holding each.
    sums: FxHashMap<Terms, Signed>,
    /// The sums already computed that have a given term (in `sum_list`), newest last.
    with_term: FxHashMap<Operand, Vec<u32>>,
    /// Every sum registered, in order (what `with_term` indexes), with its signature.
    sum_list: Vec<(Terms, u64)>,
    /// The terms of the sum each register holds.
    terms_of: FxHashMap<Operand, Terms>,
    /// How many instructions and outputs read each register (kept while outputs are added).
    reads: Vec<usize>,
    /// Whether products and sums look for parts computed before (small enough DAGs).
    reuse: bool,
}

/// A sum `Σ ±t` of operands: (operand, subtracted), sorted.
type Terms = Vec<(Operand, bool)>;

/// A product `Π bᵏ` of operands with positive integer exponents, sorted by operand.
type Mono = Vec<(Operand, u64)>;

/// How many products containing one factor are tried as a part of a new product.
const SUB_PRODUCT_CANDIDATES: usize = 64;

/// Products of more factors, and sums of more terms, are computed as they read, without
/// looking for parts computed before (which would cost time quadratic in their length).
const REUSE_MAX_LEN: usize = 48;

/// Programs of DAGs larger than this are lowered without looking for parts computed before:
/// the search costs a few times the rest of the lowering, which matters for a proc macro
/// (a 25 000-node linearisation takes 0.3 s instead of 0.13 s in the dev profile).
const REUSE_MAX_NODES: usize = 16_384;

/// The partial sums of a sum recorded for reuse: those of up to this many terms.
const PREFIXES: usize = 8;

impl Program {
    /// Lowers the DAG of `roots` to a program.
    pub fn build(g: &Graph, roots: &[Id]) -> Program {
        Program::lowered(g, roots).paired()
    }

    /// The lowering without the pairing pass.
    fn lowered(g: &Graph, roots: &[Id]) -> Program {
        let order = g.reachable(roots);
        let mut denominators: FxHashMap<Id, usize> = FxHashMap::default();
        let mut sins: FxHashMap<Id, u8> = FxHashMap::default();
        for &id in &order {
            match g.node(id) {
                Node::Mul(fs) => {
                    for (b, e) in fs.iter() {
                        if e.numer() < 0 && e.is_integer() {
                            *denominators.entry(*b).or_default() += 1;
                        }
                    }
                }
                Node::Func(Func::Sin, a) => *sins.entry(a[0]).or_default() |= 1,
                Node::Func(Func::Cos, a) => *sins.entry(a[0]).or_default() |= 2,
                _ => {}
            }
        }
        let mut l = Lowering {
            g,
            p: Program::default(),
            value: FxHashMap::default(),
            materialized: FxHashMap::default(),
            powers: FxHashMap::default(),
            issued: FxHashMap::default(),
            calls: FxHashMap::default(),
            sincos: FxHashMap::default(),
            shared_recip: denominators
                .into_iter()
                .filter(|d| d.1 >= 2)
                .map(|d| (d.0, ()))
                .collect(),
            paired: sins
                .into_iter()
                .filter(|s| s.1 == 3)
                .map(|s| (s.0, ()))
                .collect(),
            monos: FxHashMap::default(),
            mono_of: FxHashMap::default(),
            with_factor: FxHashMap::default(),
            mono_list: Vec::new(),
            sums: FxHashMap::default(),
            with_term: FxHashMap::default(),
            sum_list: Vec::new(),
            terms_of: FxHashMap::default(),
            reads: Vec::new(),
            reuse: order.len() <= REUSE_MAX_NODES,
        };
        for &id in &order {
            let v = l.lower(id);
            l.value.insert(id, v);
        }
        l.reads = l.p.uses();
        for &r in roots {
            let o = l.output(r);
            l.p.outputs.push(o);
            if let Operand::Reg(q) = o {
                l.reads[q as usize] += 1;
            }
        }
        l.p.without_dead_code()
    }

    /// Drops the instructions no output depends on (a product lowered as a node of the DAG
    /// and then multiplied into a larger product factor by factor), renumbering registers.
    fn without_dead_code(self) -> Program {
        let n = self.instrs.len();
        let mut live = vec![false; n];
        for o in &self.outputs {
            if let Operand::Reg(r) = o {
                live[*r as usize] = true;
            }
        }
        for i in (0..n).rev() {
            if matches!(self.instrs[i], Instr::CosOfPrevious) && live[i] {
                live[i - 1] = true;
            }
            if !live[i] {
                continue;
            }
            for o in self.instrs[i].operands() {
                if let Operand::Reg(r) = o {
                    live[r as usize] = true;
                }
            }
        }
        // The cosine half stays with its sine (it costs nothing).
        for i in 1..n {
            if matches!(self.instrs[i], Instr::CosOfPrevious) && live[i - 1] {
                live[i] = true;
            }
        }
        if live.iter().all(|&l| l) {
            return self;
        }
        let mut index = vec![u32::MAX; n];
        let mut next = 0u32;
        for i in 0..n {
            if live[i] {
                index[i] = next;
                next += 1;
            }
        }
        let map = |o: Operand| match o {
            Operand::Reg(r) => Operand::Reg(index[r as usize]),
            other => other,
        };
        let instrs = self
            .instrs
            .into_iter()
            .zip(&live)
            .filter(|(_, l)| **l)
            .map(|(ins, _)| match ins {
                Instr::Add(a, b) => Instr::Add(map(a), map(b)),
                Instr::Sub(a, b) => Instr::Sub(map(a), map(b)),
                Instr::Mul(a, b) => Instr::Mul(map(a), map(b)),
                Instr::Div(a, b) => Instr::Div(map(a), map(b)),
                Instr::Neg(a) => Instr::Neg(map(a)),
                Instr::Call(c, args) => Instr::Call(c, args.into_iter().map(map).collect()),
                Instr::SinCos(a) => Instr::SinCos(map(a)),
                Instr::CosOfPrevious => Instr::CosOfPrevious,
            })
            .collect();
        let outputs = self.outputs.into_iter().map(map).collect();
        Program { instrs, outputs }
    }

    /// Operations performed (`+ − × ÷`, negations, calls).
    pub fn ops(&self) -> usize {
        self.instrs.iter().map(Instr::cost).sum()
    }

    /// Runs the program in f64.
    pub fn eval(&self, env: &dyn Fn(Sym) -> f64) -> Vec<f64> {
        let mut regs = vec![0.0f64; self.instrs.len()];
        let val = |regs: &[f64], o: &Operand| match o {
            Operand::Reg(r) => regs[*r as usize],
            Operand::Const(n) => n.to_f64(),
            Operand::Sym(s) => env(*s),
        };
        for (i, ins) in self.instrs.iter().enumerate() {
            regs[i] = match ins {
                Instr::Add(a, b) => val(&regs, a) + val(&regs, b),
                Instr::Sub(a, b) => val(&regs, a) - val(&regs, b),
                Instr::Mul(a, b) => val(&regs, a) * val(&regs, b),
                Instr::Div(a, b) => val(&regs, a) / val(&regs, b),
                Instr::Neg(a) => -val(&regs, a),
                Instr::Call(c, args) => {
                    let a: Vec<f64> = args.iter().map(|o| val(&regs, o)).collect();
                    c.eval(&a)
                }
                Instr::SinCos(a) => val(&regs, a).sin(),
                Instr::CosOfPrevious => match &self.instrs[i - 1] {
                    Instr::SinCos(a) => val(&regs, a).cos(),
                    _ => f64::NAN,
                },
            };
        }
        self.outputs.iter().map(|o| val(&regs, o)).collect()
    }

    /// How many times each register is read (by instructions and outputs).
    pub fn uses(&self) -> Vec<usize> {
        let mut uses = vec![0usize; self.instrs.len()];
        for ins in &self.instrs {
            for o in ins.operands() {
                if let Operand::Reg(r) = o {
                    uses[r as usize] += 1;
                }
            }
        }
        for o in &self.outputs {
            if let Operand::Reg(r) = o {
                uses[*r as usize] += 1;
            }
        }
        uses
    }
}

fn operand_key(o: &Operand) -> (u8, u64) {
    match o {
        Operand::Const(n) => (0, n.to_f64().to_bits()),
        Operand::Sym(s) => (1, s.index() as u64),
        Operand::Reg(r) => (2, *r as u64),
    }
}

/// A 64-bit set of the operands (one bit each, by hash): a part's signature has no bit
/// that the whole's lacks, which rules most candidates out without comparing them.
fn signature<'a>(ops: impl Iterator<Item = &'a Operand>) -> u64 {
    ops.fold(0, |s, o| {
        let (kind, v) = operand_key(o);
        let h = (v ^ (u64::from(kind) << 61)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        s | 1 << (h >> 58)
    })
}

/// Factors sorted, exponents of equal ones added, constants multiplied into one (first).
fn normalized(mut m: Mono) -> Mono {
    let mut c = Num::ONE;
    m.retain(|&(o, k)| match o {
        Operand::Const(v) => {
            c = c * v.pow(Rat::int(k as i64));
            false
        }
        _ => true,
    });
    m.sort_by_key(|f| operand_key(&f.0));
    let mut out: Mono = Vec::with_capacity(m.len() + 1);
    if !c.is_one() {
        out.push((Operand::Const(c), 1));
    }
    for (o, k) in m {
        match out.last_mut() {
            Some(last) if last.0 == o => last.1 += k,
            _ => out.push((o, k)),
        }
    }
    out
}

/// Whether every factor of `p` is in `m` with at least its exponent (both sorted).
fn divides(p: &Mono, m: &Mono) -> bool {
    p.iter().all(|&(o, k)| {
        m.binary_search_by_key(&operand_key(&o), |f| operand_key(&f.0))
            .is_ok_and(|i| m[i].1 >= k)
    })
}

/// `m / p` (`p` divides `m`).
fn without(m: &Mono, p: &Mono) -> Mono {
    m.iter()
        .filter_map(|&(o, k)| {
            let j = p.iter().find(|f| f.0 == o).map_or(0, |f| f.1);
            (k > j).then_some((o, k - j))
        })
        .collect()
}

impl Lowering<'_> {
    fn push(&mut self, ins: Instr) -> Operand {
        let r = self.p.instrs.len() as u32;
        self.p.instrs.push(ins);
        Operand::Reg(r)
    }

    /// Issues a pure arithmetic instruction once: operands of commutative operations are put
    /// in a canonical order (exact in IEEE arithmetic) and a repeated instruction reuses the
    /// register of the first.
    fn binary(&mut self, ins: Instr) -> Operand {
        let ins = match ins {
            Instr::Add(a, b) if operand_key(&b) < operand_key(&a) => Instr::Add(b, a),
            Instr::Mul(a, b) if operand_key(&b) < operand_key(&a) => Instr::Mul(b, a),
            other => other,
        };
        if let Some(&o) = self.issued.get(&ins) {
            return o;
        }
        let o = self.push(ins.clone());
        self.issued.insert(ins, o);
        o
    }

    fn call(&mut self, c: Call, args: Vec<Operand>) -> Operand {
        if let Some(&o) = self.calls.get(&(c, args.clone())) {
            return o;
        }
        let o = self.push(Instr::Call(c, args.clone()));
        self.calls.insert((c, args), o);
        o
    }

    /// An output: as [`Lowering::materialize`], except that `−(Σ ±t)`, `−(Σ ±t)/d` or
    /// `−(Σ ±t)·d` whose sum (and quotient) nothing else reads is computed as `Σ ∓t`,
    /// `(Σ ∓t)/d`, without the negation.
    fn output(&mut self, id: Id) -> Operand {
        let v = self.value[&id];
        if let (Operand::Reg(r), true) = (v.op, v.neg)
            && !self.materialized.contains_key(&id)
            && let Some(o) = self.flipped_quotient(r as usize)
        {
            self.materialized.insert(id, o);
            return o;
        }
        let from = self.p.instrs.len();
        let o = self.materialize(id);
        self.count_reads_from(from);
        o
    }

    /// Adds the reads of the instructions from `from` on (pushed while outputs are added).
    fn count_reads_from(&mut self, from: usize) {
        self.reads.resize(self.p.instrs.len(), 0);
        for i in from..self.p.instrs.len() {
            for x in self.p.instrs[i].operands() {
                if let Operand::Reg(q) = x {
                    self.reads[q as usize] += 1;
                }
            }
        }
    }

    fn flipped_quotient(&mut self, r: usize) -> Option<Operand> {
        let (a, d, div) = match self.p.instrs[r] {
            Instr::Add(..) | Instr::Sub(..)
                if self.terms_of.contains_key(&Operand::Reg(r as u32)) =>
            {
                (Operand::Reg(r as u32), None, false)
            }
            Instr::Div(a @ Operand::Reg(_), d) => (a, Some(d), true),
            Instr::Mul(a @ Operand::Reg(_), d) | Instr::Mul(d, a @ Operand::Reg(_))
                if self.terms_of.contains_key(&a) =>
            {
                (a, Some(d), false)
            }
            _ => return None,
        };
        let terms = self.terms_of.get(&a)?.clone();
        if !terms.iter().any(|t| t.1) || !terms.iter().any(|t| !t.1) {
            return None;
        }
        // Read by nothing but the quotient, which is read by nothing (nor by an output);
        // the sum's own additions read by nothing else either, so all of them are freed.
        let uses = &self.reads;
        let reads = |o: &Operand| match o {
            Operand::Reg(q) => uses[*q as usize],
            _ => 0,
        };
        let Operand::Reg(ar) = a else { return None };
        let own = if d.is_some() { 1 } else { 0 };
        if d.is_some() && reads(&Operand::Reg(r as u32)) != 0 || reads(&a) != own {
            return None;
        }
        let mut private = 0usize;
        let mut stack = vec![ar as usize];
        while let Some(q) = stack.pop() {
            match self.p.instrs[q] {
                Instr::Add(x, y) | Instr::Sub(x, y) => {
                    private += 1;
                    for o in [x, y] {
                        if let Operand::Reg(c) = o
                            && reads(&o) == 1
                            && matches!(self.p.instrs[c as usize], Instr::Add(..) | Instr::Sub(..))
                        {
                            stack.push(c as usize);
                        }
                    }
                }
                _ => return None,
            }
        }
        if private + 1 < terms.len() {
            return None;
        }
        let items: Vec<Signed> = terms
            .iter()
            .map(|&(op, neg)| Signed { op, neg: !neg })
            .collect();
        let from = self.p.instrs.len();
        let s = self.plain_sum(&items, None);
        let o = match (s.neg, d) {
            (true, _) => None,
            (false, None) => Some(s.op),
            (false, Some(d)) if div => Some(self.binary(Instr::Div(s.op, d))),
            (false, Some(d)) => Some(self.binary(Instr::Mul(s.op, d))),
        };
        self.count_reads_from(from);
        o
    }

    fn materialize(&mut self, id: Id) -> Operand {
        if let Some(&o) = self.materialized.get(&id) {
            return o;
        }
        let v = self.value[&id];
        let o = match (v.op, v.neg) {
            (op, false) => op,
            // A negative constant stays a constant operand holding its true value.
            (Operand::Const(n), true) => Operand::Const(n.neg()),
            (op, true) => self.binary(Instr::Neg(op)),
        };
        self.materialized.insert(id, o);
        o
    }

    fn power(&mut self, base: Operand, k: u64) -> Operand {
        if k == 1 {
            return base;
        }
        if let Some(&o) = self.powers.get(&(base, k)) {
            return o;
        }
        let o = if k.is_multiple_of(2) {
            let h = self.power(base, k / 2);
            self.binary(Instr::Mul(h, h))
        } else {
            let h = self.power(base, k - 1);
            self.binary(Instr::Mul(h, base))
        };
        self.powers.insert((base, k), o);
        self.register(&vec![(base, k)], o);
        o
    }

    /// `Π bᵏ`, reusing the largest product already computed whose factors are among these
    /// (`a·b·c·d` after `a·b·c` costs one multiplication, `γ·x⁴` after `γ·x³` too).
    fn mono(&mut self, m: &Mono) -> Operand {
        if m.is_empty() {
            return Operand::Const(Num::ONE);
        }
        if m.len() == 1 {
            return self.power(m[0].0, m[0].1);
        }
        if let Some(&o) = self.monos.get(m) {
            return o;
        }
        if m.len() > REUSE_MAX_LEN || !self.reuse {
            let mut acc = self.power(m[0].0, m[0].1);
            for &(f, k) in &m[1..] {
                let p = self.power(f, k);
                acc = self.binary(Instr::Mul(acc, p));
            }
            return acc;
        }
        let o = match self.largest_part(m) {
            Some(part) => {
                let rest = without(m, &part);
                let a = self.monos[&part];
                let b = self.mono(&rest);
                self.binary(Instr::Mul(a, b))
            }
            None => {
                let (last, init) = m.split_last().expect("two factors or more");
                let a = self.mono(&init.to_vec());
                let b = self.power(last.0, last.1);
                self.binary(Instr::Mul(a, b))
            }
        };
        self.register(m, o);
        o
    }

    /// `k·a` as a product (so `2·x·y` reuses `2·x`, and `2·x` is found in `2·x·y`).
    fn scaled(&mut self, k: Num, a: Operand) -> Operand {
        let mut m: Mono = vec![(Operand::Const(k), 1)];
        match self.mono_of.get(&a) {
            Some(f) if f.len() <= REUSE_MAX_LEN => m.extend(f.iter().copied()),
            _ => m.push((a, 1)),
        }
        let m = normalized(m);
        self.mono(&m)
    }

    fn register(&mut self, m: &Mono, o: Operand) {
        self.monos.insert(m.clone(), o);
        if matches!(o, Operand::Reg(_)) {
            self.mono_of.entry(o).or_insert_with(|| m.clone());
        }
        let at = self.mono_list.len() as u32;
        for &(f, _) in m {
            self.with_factor.entry(f).or_default().push(at);
        }
        self.mono_list
            .push((m.clone(), signature(m.iter().map(|f| &f.0))));
    }

    /// The computed product of highest degree that divides `m` (and is not `m`).
    fn largest_part(&self, m: &Mono) -> Option<Mono> {
        let degree = |p: &Mono| p.iter().map(|f| f.1).sum::<u64>();
        let total = degree(m);
        if total <= 2 {
            return None;
        }
        let mut best: Option<(u64, &Mono)> = None;
        let sig = signature(m.iter().map(|f| &f.0));
        for &(f, _) in m {
            let Some(list) = self.with_factor.get(&f) else {
                continue;
            };
            for &at in list.iter().rev().take(SUB_PRODUCT_CANDIDATES) {
                let (p, psig) = &self.mono_list[at as usize];
                if psig & !sig != 0 {
                    continue;
                }
                let d = degree(p);
                if d < 2 || d >= total || best.is_some_and(|b| b.0 >= d) {
                    continue;
                }
                if divides(p, m) {
                    best = Some((d, p));
                }
            }
        }
        best.map(|b| b.1.clone())
    }

    fn product(&mut self, ops: &[Operand]) -> Option<Operand> {
        let mut it = ops.iter();
        let first = *it.next()?;
        Some(it.fold(first, |acc, &o| self.binary(Instr::Mul(acc, o))))
    }

    /// Σ ± items with as few operations as possible: the largest sum already computed among
    /// the items (or its negation) is reused; the rest is added positives first, then
    /// subtracted; an all-negative sum is computed positive and returned negated.
    fn signed_sum(&mut self, items: &[Signed]) -> Signed {
        if items.len() == 1 {
            return items[0];
        }
        let mut key: Terms = items.iter().map(|s| (s.op, s.neg)).collect();
        key.sort_by_key(|t| (operand_key(&t.0), t.1));
        if key.len() > REUSE_MAX_LEN || !self.reuse || key.windows(2).any(|w| w[0].0 == w[1].0) {
            // A repeated operand: no reuse (the keys are sets).
            return self.plain_sum(items, None);
        }
        if let Some(&v) = self.sums.get(&key) {
            return v;
        }
        let flipped: Terms = key.iter().map(|&(o, n)| (o, !n)).collect();
        if let Some(&v) = self.sums.get(&flipped) {
            return Signed {
                op: v.op,
                neg: !v.neg,
            };
        }
        let v = match self.largest_sub_sum(&key) {
            Some((part, flip)) => {
                let pv = self.sums[&part];
                let mut rest: Vec<Signed> = key
                    .iter()
                    .filter(|&&(o, n)| !part.iter().any(|&(p, m)| p == o && (m != n) == flip))
                    .map(|&(op, neg)| Signed { op, neg })
                    .collect();
                rest.push(Signed {
                    op: pv.op,
                    neg: pv.neg ^ flip,
                });
                self.signed_sum(&rest)
            }
            None => self.plain_sum(items, Some(())),
        };
        self.register_sum(key, v);
        v
    }

    /// The left fold of `items`; with `register`, each partial sum is recorded for reuse.
    fn plain_sum(&mut self, items: &[Signed], register: Option<()>) -> Signed {
        let pos: Vec<Operand> = items.iter().filter(|s| !s.neg).map(|s| s.op).collect();
        let negs: Vec<Operand> = items.iter().filter(|s| s.neg).map(|s| s.op).collect();
        let mut done: Terms = Vec::new();
        let note = |l: &mut Self, done: &mut Terms, t: (Operand, bool), v: Signed| {
            done.push(t);
            if register.is_some() && done.len() >= 2 && done.len() < items.len().min(PREFIXES) {
                let mut k = done.clone();
                k.sort_by_key(|t| (operand_key(&t.0), t.1));
                l.register_sum(k, v);
            }
        };
        if pos.is_empty() {
            let mut acc = negs[0];
            done.push((acc, true));
            for &o in &negs[1..] {
                acc = self.binary(Instr::Add(acc, o));
                note(self, &mut done, (o, true), Signed { op: acc, neg: true });
            }
            return Signed { op: acc, neg: true };
        }
        let mut acc = pos[0];
        done.push((acc, false));
        for &o in &pos[1..] {
            acc = self.binary(Instr::Add(acc, o));
            note(
                self,
                &mut done,
                (o, false),
                Signed {
                    op: acc,
                    neg: false,
                },
            );
        }
        for &o in &negs {
            acc = self.binary(Instr::Sub(acc, o));
            note(
                self,
                &mut done,
                (o, true),
                Signed {
                    op: acc,
                    neg: false,
                },
            );
        }
        Signed {
            op: acc,
            neg: false,
        }
    }

    fn register_sum(&mut self, key: Terms, v: Signed) {
        if let Operand::Reg(_) = v.op {
            let holds = if v.neg {
                key.iter().map(|&(o, n)| (o, !n)).collect()
            } else {
                key.clone()
            };
            self.terms_of.entry(v.op).or_insert(holds);
        }
        let at = self.sum_list.len() as u32;
        for &(o, _) in &key {
            self.with_term.entry(o).or_default().push(at);
        }
        self.sum_list
            .push((key.clone(), signature(key.iter().map(|t| &t.0))));
        self.sums.insert(key, v);
    }

    /// The computed sum with the most terms that is among `key`'s terms, as computed or
    /// negated (`true`), and not all of them.
    fn largest_sub_sum(&self, key: &Terms) -> Option<(Terms, bool)> {
        if key.len() <= 2 {
            return None;
        }
        let mut best: Option<(usize, &Terms, bool)> = None;
        let sig = signature(key.iter().map(|t| &t.0));
        for &(o, _) in key {
            let Some(list) = self.with_term.get(&o) else {
                continue;
            };
            for &at in list.iter().rev().take(SUB_PRODUCT_CANDIDATES) {
                let (part, psig) = &self.sum_list[at as usize];
                if psig & !sig != 0 {
                    continue;
                }
                let len = part.len();
                if len < 2 || len >= key.len() || best.is_some_and(|b| b.0 >= len) {
                    continue;
                }
                for flip in [false, true] {
                    let inside = part.iter().all(|&(p, m)| {
                        key.binary_search_by_key(&operand_key(&p), |t| operand_key(&t.0))
                            .is_ok_and(|i| (m != key[i].1) == flip)
                    });
                    if inside {
                        best = Some((len, part, flip));
                        break;
                    }
                }
            }
        }
        best.map(|b| (b.1.clone(), b.2))
    }

    fn lower(&mut self, id: Id) -> Signed {
        let g = self.g;
        match g.node(id) {
            Node::Num(n) => Signed {
                op: Operand::Const(n.abs()),
                neg: n.is_negative(),
            },
            Node::Sym(s) => Signed {
                op: Operand::Sym(*s),
                neg: false,
            },
            Node::Add(c, ts) => {
                // Group terms by |coefficient| so each distinct coefficient multiplies once.
                let mut groups: Vec<(Num, Vec<Signed>)> = Vec::new();
                for (t, k) in ts.iter() {
                    let v = self.value[t];
                    let s = Signed {
                        op: v.op,
                        neg: v.neg ^ k.is_negative(),
                    };
                    let mag = k.abs();
                    match groups.iter_mut().find(|g| g.0 == mag) {
                        Some(g) => g.1.push(s),
                        None => groups.push((mag, vec![s])),
                    }
                }
                let mut items: Vec<Signed> = Vec::new();
                if !c.is_zero() {
                    items.push(Signed {
                        op: Operand::Const(c.abs()),
                        neg: c.is_negative(),
                    });
                }
                for (mag, members) in groups {
                    let inner = if members.len() == 1 {
                        members[0]
                    } else {
                        self.signed_sum(&members)
                    };
                    if mag.is_one() {
                        items.push(inner);
                    } else {
                        let m = self.scaled(mag, inner.op);
                        items.push(Signed {
                            op: m,
                            neg: inner.neg,
                        });
                    }
                }
                if items.len() == 1 {
                    items[0]
                } else {
                    self.signed_sum(&items)
                }
            }
            Node::Mul(fs) => {
                let mut num: Mono = Vec::new();
                let mut den: Vec<Operand> = Vec::new();
                let mut neg = false;
                for &(b, e) in fs.iter() {
                    let bv = self.value[&b];
                    if e.is_integer() && e.numer() > 0 {
                        // Positive integer powers join the numerator's monomial, products
                        // that are already registers with their own factors.
                        let k = e.numer().unsigned_abs();
                        if bv.neg && k % 2 == 1 {
                            neg = !neg;
                        }
                        match self.mono_of.get(&bv.op) {
                            Some(m) if m.len() <= REUSE_MAX_LEN => {
                                num.extend(m.iter().map(|&(o, j)| (o, j * k)))
                            }
                            _ => num.push((bv.op, k)),
                        }
                        continue;
                    }
                    let (op, is_den) = self.factor(b, e, &mut neg);
                    if is_den {
                        den.push(op)
                    } else {
                        num.push((op, 1))
                    }
                }
                let n = (!num.is_empty()).then(|| {
                    let m = normalized(num);
                    self.mono(&m)
                });
                let d = self.product(&den);
                let op = match (n, d) {
                    (Some(n), None) => n,
                    (Some(n), Some(d)) => self.binary(Instr::Div(n, d)),
                    (None, Some(d)) => self.binary(Instr::Div(Operand::Const(Num::ONE), d)),
                    (None, None) => Operand::Const(Num::ONE),
                };
                Signed { op, neg }
            }
            Node::Func(f, args) => {
                let f = *f;
                let args = args.clone();
                self.lower_func(f, &args)
            }
        }
    }

    /// The operand of `bᵉ` in a product, and whether it divides.
    fn factor(&mut self, b: Id, e: Rat, neg: &mut bool) -> (Operand, bool) {
        let bv = self.value[&b];
        if e.is_integer() {
            let k = e.numer().unsigned_abs();
            if bv.neg && k % 2 == 1 {
                *neg = !*neg;
            }
            if e.numer() < 0 {
                if self.shared_recip.contains_key(&b) {
                    let r = self.recip(b);
                    return (self.power(r, k), false);
                }
                return (self.power(bv.op, k), true);
            }
            return (self.power(bv.op, k), false);
        }
        let base = self.materialize(b);
        if e.denom() == 2 {
            let root = self.call(Call::Sqrt, vec![base]);
            let k = e.numer().unsigned_abs();
            return (self.power(root, k), e.numer() < 0);
        }
        let mag = Num::Rat(Rat::new(e.numer().abs(), e.denom()).unwrap_or(e));
        let p = self.call(Call::Pow, vec![base, Operand::Const(mag)]);
        (p, e.numer() < 0)
    }

    fn recip(&mut self, b: Id) -> Operand {
        let base = self.value[&b].op;
        let key = (base, u64::MAX);
        if let Some(&o) = self.powers.get(&key) {
            return o;
        }
        let o = self.binary(Instr::Div(Operand::Const(Num::ONE), base));
        self.powers.insert(key, o);
        o
    }

    fn lower_func(&mut self, f: Func, args: &[Id]) -> Signed {
        let plain = |op| Signed { op, neg: false };
        match f {
            Func::Sin | Func::Cos if self.paired.contains_key(&args[0]) => {
                let a = self.materialize(args[0]);
                let (s, c) = match self.sincos.get(&a) {
                    Some(&p) => p,
                    None => {
                        let s = self.push(Instr::SinCos(a));
                        let c = self.push(Instr::CosOfPrevious);
                        self.sincos.insert(a, (s, c));
                        (s, c)
                    }
                };
                plain(if f == Func::Sin { s } else { c })
            }
            Func::Abs => {
                // |−a| = |a|: the sign of the argument is dropped for free.
                let a = self.value[&args[0]].op;
                plain(self.call(Call::Abs, vec![a]))
            }
            Func::Clamp => {
                let a: Vec<Operand> = args.iter().map(|x| self.materialize(*x)).collect();
                let m = self.call(Call::Max, vec![a[0], a[1]]);
                plain(self.call(Call::Min, vec![m, a[2]]))
            }
            _ => {
                let c = match f {
                    Func::Sin => Call::Sin,
                    Func::Cos => Call::Cos,
                    Func::Tan => Call::Tan,
                    Func::Exp => Call::Exp,
                    Func::Ln => Call::Ln,
                    Func::Signum => Call::Signum,
                    Func::Tanh => Call::Tanh,
                    Func::Atan => Call::Atan,
                    Func::Atan2 => Call::Atan2,
                    Func::Powf => Call::Pow,
                    Func::Min => Call::Min,
                    Func::Max => Call::Max,
                    Func::Abs | Func::Clamp => unreachable!(),
                };
                let a: Vec<Operand> = args.iter().map(|x| self.materialize(*x)).collect();
                plain(self.call(c, a))
            }
        }
    }
}

/// Programs of more instructions than this are not re-paired (the pass costs time roughly
/// linear in the program, but a proc macro lowers several programs per expansion: on the
/// 10 000-instruction law of three 2000-term `der`s it saved 0.5 % of the operations for
/// about a tenth of the dev-profile expansion).
const PAIRING_MAX_INSTRS: usize = 8_192;

/// A maximal tree of one kind of operation (products, or sums and differences), whose inner
/// registers are read once and by the tree alone: its leaves, with a sign for sums.
#[derive(Clone, Debug)]
struct Nary {
    root: u32,
    sum: bool,
    items: Vec<(Operand, bool)>,
    changed: bool,
}

/// A pair of leaves that several trees share: (sum, a, b, same sign), `a` ≤ `b` by
/// [`operand_key`]; its register holds `a·b`, `a + b` or `a − b`.
type PairKey = (bool, (u8, u64), (u8, u64), bool);

impl Program {
    /// Greedy pairing (Paar's algorithm for common subexpressions of n-ary operations): the
    /// program's products and sums are seen as n-ary trees over their leaves (registers read
    /// more than once, symbols, constants, other kinds of operation); while some pair of
    /// leaves occurs in two trees or more, it is computed once, in a register of its own,
    /// and each tree uses that register instead (a pair in c trees saves c − 1 operations).
    /// The lowering shares only parts computed *before* a node; this finds pairs that trees
    /// lowered in any order have in common.
    fn paired(self) -> Program {
        let n = self.instrs.len();
        if n > PAIRING_MAX_INSTRS {
            return self;
        }
        let uses = self.uses();
        let mut user = vec![u32::MAX; n];
        for (i, ins) in self.instrs.iter().enumerate() {
            for o in ins.operands() {
                if let Operand::Reg(r) = o {
                    user[r as usize] = i as u32;
                }
            }
        }
        let is_sum = |ins: &Instr| matches!(ins, Instr::Add(..) | Instr::Sub(..));
        let is_mul = |ins: &Instr| matches!(ins, Instr::Mul(..));
        // A register folded into its reader's tree.
        let inner = |r: usize| -> bool {
            if uses[r] != 1 || user[r] == u32::MAX {
                return false;
            }
            let (a, b) = (&self.instrs[r], &self.instrs[user[r] as usize]);
            (is_sum(a) && is_sum(b)) || (is_mul(a) && is_mul(b))
        };
        let mut trees: Vec<Nary> = Vec::new();
        for r in 0..n {
            let ins = &self.instrs[r];
            if !(is_sum(ins) || is_mul(ins)) || inner(r) {
                continue;
            }
            let mut items = Vec::new();
            let mut stack = vec![(Operand::Reg(r as u32), false)];
            while let Some((o, neg)) = stack.pop() {
                let q = match o {
                    Operand::Reg(q) if q as usize == r || inner(q as usize) => q as usize,
                    _ => {
                        items.push((o, neg));
                        continue;
                    }
                };
                match self.instrs[q] {
                    Instr::Add(a, b) | Instr::Mul(a, b) => {
                        stack.push((b, neg));
                        stack.push((a, neg));
                    }
                    Instr::Sub(a, b) => {
                        stack.push((b, !neg));
                        stack.push((a, neg));
                    }
                    _ => unreachable!("trees hold sums and products only"),
                }
            }
            if items.len() > REUSE_MAX_LEN {
                // Pairs cost time quadratic in the length: such trees stay as they are.
                continue;
            }
            trees.push(Nary {
                root: r as u32,
                sum: is_sum(ins),
                items,
                changed: false,
            });
        }
        // The pairs of each tree, counted once per tree.
        let mut count: FxHashMap<PairKey, u32> = FxHashMap::default();
        let mut holders: FxHashMap<PairKey, Vec<u32>> = FxHashMap::default();
        let mut ops_of: FxHashMap<(u8, u64), Operand> = FxHashMap::default();
        for t in &trees {
            for &(o, _) in &t.items {
                ops_of.insert(operand_key(&o), o);
            }
        }
        let mut heap: std::collections::BinaryHeap<(u32, core::cmp::Reverse<PairKey>)> =
            std::collections::BinaryHeap::new();
        for (ti, t) in trees.iter().enumerate() {
            for k in tree_pairs(t) {
                let c = count.entry(k).or_default();
                *c += 1;
                holders.entry(k).or_default().push(ti as u32);
            }
        }
        for (&k, &c) in &count {
            if c >= 2 {
                heap.push((c, core::cmp::Reverse(k)));
            }
        }
        // New registers: numbered from n on while pairing.
        let mut temps: Vec<Instr> = Vec::new();
        while let Some((c, core::cmp::Reverse(k))) = heap.pop() {
            if count.get(&k).copied().unwrap_or(0) != c || c < 2 {
                continue;
            }
            let (sum, ka, kb, same) = k;
            let (a, b) = (ops_of[&ka], ops_of[&kb]);
            let t = Operand::Reg((n + temps.len()) as u32);
            temps.push(match (sum, same) {
                (false, _) => Instr::Mul(a, b),
                (true, true) => Instr::Add(a, b),
                (true, false) => Instr::Sub(a, b),
            });
            ops_of.insert(operand_key(&t), t);
            let list = holders.remove(&k).unwrap_or_default();
            for ti in list {
                let tree = &mut trees[ti as usize];
                let before = tree_pairs(tree);
                if before.binary_search(&k).is_err() {
                    continue;
                }
                replace_pair(tree, a, b, same, t);
                tree.changed = true;
                let after = tree_pairs(tree);
                for x in &before {
                    if after.binary_search(x).is_err()
                        && let Some(v) = count.get_mut(x)
                    {
                        *v -= 1;
                        if *v >= 2 {
                            heap.push((*v, core::cmp::Reverse(*x)));
                        }
                    }
                }
                for x in &after {
                    if before.binary_search(x).is_err() {
                        *count.entry(*x).or_default() += 1;
                        holders.entry(*x).or_default().push(ti);
                        let v = count[x];
                        if v >= 2 {
                            heap.push((v, core::cmp::Reverse(*x)));
                        }
                    }
                }
            }
            count.remove(&k);
        }
        if temps.is_empty() {
            return self;
        }
        // Rebuild: the changed trees' inner registers are dropped, each changed tree is
        // computed from its items where its root was, the pairs just before their first use.
        let mut drop = vec![false; n];
        let mut tree_at: FxHashMap<u32, usize> = FxHashMap::default();
        for (ti, t) in trees.iter().enumerate() {
            if !t.changed {
                continue;
            }
            tree_at.insert(t.root, ti);
            let mut stack = vec![t.root as usize];
            while let Some(q) = stack.pop() {
                drop[q] = true;
                for o in self.instrs[q].operands() {
                    if let Operand::Reg(c) = o
                        && inner(c as usize)
                    {
                        stack.push(c as usize);
                    }
                }
            }
        }
        let mut out = Program::default();
        let mut map: Vec<Operand> = (0..n + temps.len())
            .map(|r| Operand::Reg(r as u32))
            .collect();
        let mut emitted = vec![false; temps.len()];
        fn operand(
            o: Operand,
            n: usize,
            temps: &[Instr],
            emitted: &mut [bool],
            map: &mut [Operand],
            out: &mut Program,
        ) -> Operand {
            let Operand::Reg(r) = o else { return o };
            let r = r as usize;
            if r >= n && !emitted[r - n] {
                let ins = match temps[r - n].clone() {
                    Instr::Add(a, b) => Instr::Add(
                        operand(a, n, temps, emitted, map, out),
                        operand(b, n, temps, emitted, map, out),
                    ),
                    Instr::Sub(a, b) => Instr::Sub(
                        operand(a, n, temps, emitted, map, out),
                        operand(b, n, temps, emitted, map, out),
                    ),
                    Instr::Mul(a, b) => Instr::Mul(
                        operand(a, n, temps, emitted, map, out),
                        operand(b, n, temps, emitted, map, out),
                    ),
                    _ => unreachable!("pairs are sums, differences and products"),
                };
                map[r] = Operand::Reg(out.instrs.len() as u32);
                out.instrs.push(ins);
                emitted[r - n] = true;
            }
            map[r]
        }
        for r in 0..n {
            if let Some(&ti) = tree_at.get(&(r as u32)) {
                let t = &trees[ti];
                let mut items: Vec<(Operand, bool)> = t
                    .items
                    .iter()
                    .map(|&(o, s)| (operand(o, n, &temps, &mut emitted, &mut map, &mut out), s))
                    .collect();
                // Positive terms first (every tree keeps one: see `tree_pairs`).
                items.sort_by_key(|i| i.1);
                let mut acc = items[0].0;
                for &(o, s) in &items[1..] {
                    out.instrs.push(match (t.sum, s) {
                        (false, _) => Instr::Mul(acc, o),
                        (true, false) => Instr::Add(acc, o),
                        (true, true) => Instr::Sub(acc, o),
                    });
                    acc = Operand::Reg(out.instrs.len() as u32 - 1);
                }
                map[r] = acc;
                continue;
            }
            if drop[r] {
                continue;
            }
            let m = |o: Operand| match o {
                Operand::Reg(q) => map[q as usize],
                other => other,
            };
            let ins = match self.instrs[r].clone() {
                Instr::Add(a, b) => Instr::Add(m(a), m(b)),
                Instr::Sub(a, b) => Instr::Sub(m(a), m(b)),
                Instr::Mul(a, b) => Instr::Mul(m(a), m(b)),
                Instr::Div(a, b) => Instr::Div(m(a), m(b)),
                Instr::Neg(a) => Instr::Neg(m(a)),
                Instr::Call(c, args) => Instr::Call(c, args.into_iter().map(m).collect()),
                Instr::SinCos(a) => Instr::SinCos(m(a)),
                Instr::CosOfPrevious => Instr::CosOfPrevious,
            };
            map[r] = Operand::Reg(out.instrs.len() as u32);
            out.instrs.push(ins);
        }
        out.outputs = self
            .outputs
            .iter()
            .map(|&o| match o {
                Operand::Reg(q) => map[q as usize],
                other => other,
            })
            .collect();
        out
    }
}

/// The distinct pairs of leaves of a tree that pairing may take (sorted). A sum keeps a
/// positive term: `b − a` in a tree whose only positive term is `b` is not taken as the
/// register `a − b` (the tree would need a negation).
fn tree_pairs(t: &Nary) -> Vec<PairKey> {
    let positives = t.items.iter().filter(|i| !i.1).count();
    let mut out = Vec::new();
    for i in 0..t.items.len() {
        for j in i + 1..t.items.len() {
            let (mut x, mut y) = (t.items[i], t.items[j]);
            if (operand_key(&y.0), y.1) < (operand_key(&x.0), x.1) {
                core::mem::swap(&mut x, &mut y);
            }
            if !t.sum {
                out.push((false, operand_key(&x.0), operand_key(&y.0), true));
                continue;
            }
            let same = x.1 == y.1;
            if x.0 == y.0 && !same {
                continue;
            }
            // Opposite signs: the register is x − y; here −x + y, so y's plus goes.
            if !same && x.1 && positives < 2 {
                continue;
            }
            out.push((true, operand_key(&x.0), operand_key(&y.0), same));
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Replaces one occurrence of the pair (a, b) in the tree by `t`.
fn replace_pair(tree: &mut Nary, a: Operand, b: Operand, same: bool, t: Operand) {
    let items = &mut tree.items;
    for i in 0..items.len() {
        if items[i].0 != a {
            continue;
        }
        let sa = items[i].1;
        let j = (0..items.len())
            .find(|&j| j != i && items[j].0 == b && (!tree.sum || (items[j].1 == sa) == same));
        if let Some(j) = j {
            let (hi, lo) = if i > j { (i, j) } else { (j, i) };
            items.remove(hi);
            items.remove(lo);
            items.push((t, if tree.sum { sa } else { false }));
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negations_are_absorbed_by_sums() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let a = g.symbol("a");
        let b = g.symbol("b");
        let s = g.add(a, b);
        let ns = g.neg(s);
        let e = g.add(x, ns); // x − (a + b): 2 ops, no negation
        let p = Program::build(&g, &[e]);
        assert_eq!(p.ops(), 2);
        let v = p.eval(&|s| match g.sym_name(s) {
            "x" => 5.0,
            "a" => 1.0,
            _ => 3.0,
        });
        assert_eq!(v[0], 1.0);
    }

    #[test]
    fn powers_are_chains_and_shared() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let x4 = g.powi(x, 4);
        let x4y = g.mul(x4, y);
        let x2 = g.powi(x, 2);
        let e = g.add(x4y, x2);
        // x² (1), x⁴ = x²·x² (1), ·y (1), + (1)
        let p = Program::build(&g, &[e]);
        assert_eq!(p.ops(), 4);
    }

    #[test]
    fn products_reuse_the_largest_product_computed() {
        let mut g = Graph::new();
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|n| g.symbol(n));
        let bcd = g.product(&[b, c, d]);
        let abcd = g.product(&[a, b, c, d]);
        // b·c (1), ·d (1), a·(b·c·d) (1)
        let p = Program::build(&g, &[bcd, abcd]);
        assert_eq!(p.ops(), 3);
        // γ·x² and then γ·x⁴ = (γ·x²)·x²: x² (1), γ·x² (1), ·x² (1)
        let x = g.symbol("x");
        let x2 = g.powi(x, 2);
        let gx2 = g.mul(a, x2);
        let x4 = g.powi(x, 4);
        let gx4 = g.mul(a, x4);
        let p = Program::build(&g, &[gx2, gx4]);
        assert_eq!(p.ops(), 3);
        let v = p.eval(&|s| if g.sym_name(s) == "x" { 1.5 } else { 2.0 });
        assert_eq!(v, vec![2.0 * 1.5 * 1.5, 2.0 * 1.5f64.powi(4)]);
    }

    #[test]
    fn products_flattened_into_larger_ones_leave_no_dead_code() {
        let mut g = Graph::new();
        let [a, b, c] = ["a", "b", "c"].map(|n| g.symbol(n));
        let ab = g.mul(a, b);
        let abc = g.mul(ab, c);
        let ac = g.mul(a, c);
        // (a·c)·b, with a·b lowered as a node of the DAG but not used
        let e = g.add(abc, ac);
        let p = Program::build(&g, &[e]);
        assert_eq!(p.ops(), p.instrs.len());
        assert!(p.uses().iter().all(|&u| u > 0));
    }

    #[test]
    fn sums_reuse_the_largest_sum_computed() {
        let mut g = Graph::new();
        let [a, b, c, d, e] = ["a", "b", "c", "d", "e"].map(|n| g.symbol(n));
        let s1 = g.sum(&[a, b, c, d]);
        let s2 = g.sum(&[a, b, c, d, e]);
        // a + b + c + d (3), then (…) + e (1)
        let p = Program::build(&g, &[s1, s2]);
        assert_eq!(p.ops(), 4);
        // e − a − b − c − d = e − (a + b + c + d) (1 more)
        let m = Num::MINUS_ONE;
        let s3 = g.add_terms(Num::ZERO, &[(a, m), (b, m), (c, m), (d, m), (e, Num::ONE)]);
        let p = Program::build(&g, &[s1, s3]);
        assert_eq!(p.ops(), 4);
        let v = p.eval(&|s| (s.index() + 1) as f64);
        assert_eq!(v, vec![10.0, -5.0]);
    }

    #[test]
    fn a_negated_quotient_flips_its_sum_instead() {
        let mut g = Graph::new();
        let [a, b, c] = ["a", "b", "c"].map(|n| g.symbol(n));
        let s = g.add_terms(Num::ZERO, &[(a, Num::ONE), (b, Num::MINUS_ONE)]);
        let q = g.div(s, c);
        let u = g.neg(q);
        // (b − a)/c: 2 operations, no negation
        let p = Program::build(&g, &[u]);
        assert_eq!(p.ops(), 2);
        let v = p.eval(&|s| (s.index() + 1) as f64);
        assert_eq!(v, vec![(2.0 - 1.0) / 3.0]);
        // With the sum read elsewhere too, the negation stays.
        let p = Program::build(&g, &[u, s]);
        assert_eq!(p.ops(), 3);
        // −(a − b) = b − a
        let ns = g.neg(s);
        let p = Program::build(&g, &[ns]);
        assert_eq!(p.ops(), 1);
        assert_eq!(p.eval(&|s| (s.index() + 1) as f64), vec![1.0]);
    }

    #[test]
    fn coefficients_join_products() {
        let mut g = Graph::new();
        let [x, y] = ["x", "y"].map(|n| g.symbol(n));
        let x2 = g.scale(x, 2);
        let xy = g.mul(x, y);
        let xy2 = g.scale(xy, 2);
        // 2·x (1), (2·x)·y (1)
        let p = Program::build(&g, &[x2, xy2]);
        assert_eq!(p.ops(), 2);
    }

    #[test]
    fn sin_and_cos_share_one_call() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let s = g.sin(x);
        let c = g.cos(x);
        let e = g.mul(s, c);
        let p = Program::build(&g, &[e]);
        assert_eq!(p.ops(), 2);
        let v = p.eval(&|_| 0.3)[0];
        assert!((v - 0.3f64.sin() * 0.3f64.cos()).abs() < 1e-15);
    }

    #[test]
    fn common_coefficients_multiply_once() {
        let mut g = Graph::new();
        let a = g.symbol("a");
        let b = g.symbol("b");
        let c = g.symbol("c");
        let e = g.add_terms(
            Num::ZERO,
            &[(a, Num::from(3)), (b, Num::from(3)), (c, Num::ONE)],
        );
        // 3·(a + b) + c
        let p = Program::build(&g, &[e]);
        assert_eq!(p.ops(), 3);
    }

    #[test]
    fn pairs_shared_by_trees_lowered_apart_are_computed_once() {
        let mut g = Graph::new();
        let [w, x, y, z] = ["w", "x", "y", "z"].map(|n| g.symbol(n));
        // x·y·z is lowered as (x·y)·z, so w·y·z finds no part of it; y·z is a pair of both.
        let p1 = g.product(&[x, y, z]);
        let p2 = g.product(&[w, y, z]);
        let p = Program::build(&g, &[p1, p2]);
        assert_eq!(p.ops(), 3);
        let env = |s: Sym| (s.index() + 2) as f64;
        let want: Vec<f64> = [p1, p2].iter().map(|&e| g.eval(e, &env)).collect();
        assert_eq!(p.eval(&env), want);
        // Sums: b − c in a + b − c and d + b − c.
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|n| g.symbol(n));
        let m = Num::MINUS_ONE;
        let s1 = g.add_terms(Num::ZERO, &[(a, Num::ONE), (b, Num::ONE), (c, m)]);
        let s2 = g.add_terms(Num::ZERO, &[(d, Num::ONE), (b, Num::ONE), (c, m)]);
        let p = Program::build(&g, &[s1, s2]);
        assert!(p.ops() <= 3, "{p:?}");
        let env = |s: Sym| ((s.index() * 7) % 5) as f64 + 0.5;
        let want: Vec<f64> = [s1, s2].iter().map(|&e| g.eval(e, &env)).collect();
        assert_eq!(p.eval(&env), want);
    }

    #[test]
    fn pairing_keeps_a_positive_term_in_every_sum() {
        let mut g = Graph::new();
        let [a, b, c] = ["a", "b", "c"].map(|n| g.symbol(n));
        let m = Num::MINUS_ONE;
        // b − a and a − b + c share a − b only up to sign: taking it would leave −(a − b).
        let s1 = g.add_terms(Num::ZERO, &[(b, Num::ONE), (a, m)]);
        let s2 = g.add_terms(Num::ZERO, &[(a, Num::ONE), (b, m), (c, Num::ONE)]);
        let p = Program::build(&g, &[s1, s2]);
        assert!(
            !p.instrs.iter().any(|i| matches!(i, Instr::Neg(_))),
            "{p:?}"
        );
        let env = |s: Sym| (s.index() * 3 + 1) as f64;
        let want: Vec<f64> = [s1, s2].iter().map(|&e| g.eval(e, &env)).collect();
        assert_eq!(p.eval(&env), want);
    }

    /// Random DAGs of sums, differences, products, quotients and calls: the paired program
    /// computes what the graph does, and never costs more than the lowering alone.
    #[test]
    fn pairing_preserves_values_and_never_costs_more() {
        let mut rng = crate::SplitMix64::new(11);
        for round in 0..40 {
            let mut g = Graph::new();
            let mut pool: Vec<Id> = ["a", "b", "c", "d", "e"]
                .iter()
                .map(|n| g.symbol(n))
                .collect();
            for _ in 0..30 {
                let pick = |rng: &mut crate::SplitMix64, len: usize| {
                    ((rng.uniform(0.0, 1.0) * len as f64) as usize).min(len - 1)
                };
                let x = pool[pick(&mut rng, pool.len())];
                let y = pool[pick(&mut rng, pool.len())];
                let z = pool[pick(&mut rng, pool.len())];
                let r = rng.uniform(0.0, 6.0) as u32;
                let v = match r {
                    0 => g.product(&[x, y, z]),
                    1 => g.add_terms(
                        Num::ZERO,
                        &[(x, Num::ONE), (y, Num::MINUS_ONE), (z, Num::ONE)],
                    ),
                    2 => g.mul(x, y),
                    3 => g.sub(x, y),
                    4 => g.sin(x),
                    _ => g.add_terms(Num::from(2), &[(x, Num::from(3)), (y, Num::ONE)]),
                };
                pool.push(v);
            }
            let roots: Vec<Id> = pool[pool.len() - 8..].to_vec();
            let p = Program::build(&g, &roots);
            assert!(p.ops() <= Program::lowered(&g, &roots).ops());
            for _ in 0..5 {
                let vals: Vec<f64> = (0..5).map(|_| rng.uniform(0.5, 1.5)).collect();
                let env = |s: Sym| vals[s.index() % 5];
                let got = p.eval(&env);
                for (k, &r) in roots.iter().enumerate() {
                    let want = g.eval(r, &env);
                    assert!(
                        (got[k] - want).abs() <= 1e-9 * want.abs().max(1.0),
                        "round {round}: {} vs {want}",
                        got[k]
                    );
                }
            }
        }
    }
}
