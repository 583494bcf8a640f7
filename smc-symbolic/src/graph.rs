//! The hash-consed expression DAG and its simplifying constructors.
//!
//! Every node is interned: building the same expression twice gives the same [`Id`], so equal
//! subexpressions are shared by construction. Children always have smaller ids than their
//! parents, so ascending id order is a topological order.
//!
//! Canonical forms kept by the constructors (local, terminating rules):
//! - `Add(c, [(t, k)…])` is `c + Σ k·t`, terms sorted by id, no zero coefficient, no numeric
//!   term. A scaled node `k·t` is an `Add` with one term and `c = 0`.
//! - `Mul([(b, e)…])` is `Π bᵉ` with rational exponents, sorted by id, no zero exponent and
//!   no numeric factor (numeric factors become the coefficient of a scaled node).
//! - Sums inside sums and products inside products are flattened when that lets terms or
//!   factors combine (`(x + y) − x → y`, `(p·x)·x → p·x²`); otherwise an inner sum stays a
//!   shared node, so a large sum used in several places is computed once.
//! - `x·x → x²`, `x/x → 1` (valid for x ≠ 0), `S·sin²a + S·cos²a → S`, `(xᵃ)ᵏ → x^(a·k)` for integer k, constants
//!   folded exactly, `0·x → 0`, `1·x → x`, `x + 0 → x`, `x⁰ → 1`.

use crate::func::Func;
use crate::hash::FxHashMap;
use crate::num::{Num, Rat};
use core::ops::{Add, Div, Mul};

/// A node of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub(crate) u32);

impl Id {
    /// Position in the graph (creation order).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A symbol (state, input, parameter, gain, reference derivative, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Sym(pub(crate) u32);

impl Sym {
    /// Position in the symbol table (creation order).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The content of a node.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant.
    Num(Num),
    /// A symbol.
    Sym(Sym),
    /// `c + Σ k·t`.
    Add(Num, Box<[(Id, Num)]>),
    /// `Π bᵉ`.
    Mul(Box<[(Id, Rat)]>),
    /// A function application.
    Func(Func, Box<[Id]>),
}

/// The expression store.
#[derive(Default, Clone)]
pub struct Graph {
    nodes: Vec<Node>,
    intern: FxHashMap<Node, Id>,
    symbols: Vec<String>,
    symbol_ids: FxHashMap<String, Sym>,
    sym_nodes: Vec<Id>,
    pub(crate) diff_memo: FxHashMap<(Id, Sym), Id>,
}

/// How many factors [`Graph::flat_factors`] visits before it gives up (a product nested
/// deeper or wider than any a plant writes; the simplifications that need the flattening are
/// then not tried).
const FLAT_FACTORS_MAX: usize = 512;

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// `true` when no node exists.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.index()]
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.intern.get(&node) {
            return id;
        }
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(node.clone());
        self.intern.insert(node, id);
        id
    }

    // ----- leaves -------------------------------------------------------------------------

    /// The symbol named `name` (created on first use) as a node.
    pub fn symbol(&mut self, name: &str) -> Id {
        let s = self.sym(name);
        self.sym_node(s)
    }

    /// The symbol named `name`, created on first use.
    pub fn sym(&mut self, name: &str) -> Sym {
        if let Some(&s) = self.symbol_ids.get(name) {
            return s;
        }
        let s = Sym(self.symbols.len() as u32);
        self.symbols.push(name.to_string());
        self.symbol_ids.insert(name.to_string(), s);
        let id = self.intern(Node::Sym(s));
        self.sym_nodes.push(id);
        s
    }

    /// An existing symbol by name.
    pub fn find_sym(&self, name: &str) -> Option<Sym> {
        self.symbol_ids.get(name).copied()
    }

    /// The node of a symbol.
    pub fn sym_node(&self, s: Sym) -> Id {
        self.sym_nodes[s.index()]
    }

    /// The name of a symbol.
    pub fn sym_name(&self, s: Sym) -> &str {
        &self.symbols[s.index()]
    }

    /// Number of symbols.
    pub fn sym_count(&self) -> usize {
        self.symbols.len()
    }

    /// A constant.
    pub fn num(&mut self, n: impl Into<Num>) -> Id {
        let n = n.into();
        let n = if n.is_zero() { Num::ZERO } else { n };
        self.intern(Node::Num(n))
    }

    /// The integer constant `k`.
    pub fn int(&mut self, k: i64) -> Id {
        self.num(Num::from(k))
    }

    /// A double constant (made exact when it is an integer).
    pub fn float(&mut self, x: f64) -> Id {
        self.num(Num::from_f64(x))
    }

    /// 0
    pub fn zero(&mut self) -> Id {
        self.num(Num::ZERO)
    }

    /// 1
    pub fn one(&mut self) -> Id {
        self.num(Num::ONE)
    }

    // ----- queries ------------------------------------------------------------------------

    /// The constant value of a node, if it is a constant.
    pub fn as_num(&self, id: Id) -> Option<Num> {
        match self.node(id) {
            Node::Num(n) => Some(*n),
            _ => None,
        }
    }

    /// `true` when the node is the exact constant 0.
    pub fn is_zero(&self, id: Id) -> bool {
        self.as_num(id).is_some_and(Num::is_zero)
    }

    /// `true` when the node is the exact constant 1.
    pub fn is_one(&self, id: Id) -> bool {
        self.as_num(id).is_some_and(Num::is_one)
    }

    /// The symbol of a symbol node.
    pub fn as_sym(&self, id: Id) -> Option<Sym> {
        match self.node(id) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    /// Children of a node, in their stored order.
    pub fn children(&self, id: Id) -> Vec<Id> {
        match self.node(id) {
            Node::Num(_) | Node::Sym(_) => Vec::new(),
            Node::Add(_, ts) => ts.iter().map(|t| t.0).collect(),
            Node::Mul(fs) => fs.iter().map(|f| f.0).collect(),
            Node::Func(_, args) => args.to_vec(),
        }
    }

    /// Every node reachable from `roots`, in ascending id (topological) order.
    pub fn reachable(&self, roots: &[Id]) -> Vec<Id> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<Id> = roots.to_vec();
        let mut out = Vec::new();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            out.push(id);
            match self.node(id) {
                Node::Num(_) | Node::Sym(_) => {}
                Node::Add(_, ts) => stack.extend(ts.iter().map(|t| t.0)),
                Node::Mul(fs) => stack.extend(fs.iter().map(|f| f.0)),
                Node::Func(_, args) => stack.extend(args.iter().copied()),
            }
        }
        // Ascending order: read off `seen` when that is cheaper than sorting (a large part
        // of the graph), sort otherwise; the same list either way.
        if out.len().saturating_mul(16) >= seen.len() {
            out.clear();
            out.extend(
                seen.iter()
                    .enumerate()
                    .filter(|s| *s.1)
                    .map(|s| Id(s.0 as u32)),
            );
        } else {
            out.sort_unstable();
        }
        out
    }

    /// `true` when a constant in `e` (a number, a sum's constant or coefficient) is NaN or
    /// infinite, as after folding a division by zero.
    pub fn has_nonfinite_constant(&self, e: Id) -> bool {
        self.reachable(&[e])
            .into_iter()
            .any(|id| match self.node(id) {
                Node::Num(n) => !n.is_finite(),
                Node::Add(c, ts) => !c.is_finite() || ts.iter().any(|t| !t.1.is_finite()),
                _ => false,
            })
    }

    /// `true` when a constant reachable from `roots` left f64's range while folding (NaN,
    /// ±∞, or an underflow: see [`Num::out_of_f64_range`]).
    pub fn has_constant_out_of_f64_range(&self, roots: &[Id]) -> bool {
        self.reachable(roots)
            .into_iter()
            .any(|id| match self.node(id) {
                Node::Num(n) => n.out_of_f64_range(),
                Node::Add(c, ts) => {
                    c.out_of_f64_range() || ts.iter().any(|t| t.1.out_of_f64_range())
                }
                _ => false,
            })
    }

    /// The symbols an expression depends on, in symbol order.
    pub fn free_symbols(&self, e: Id) -> Vec<Sym> {
        let mut syms: Vec<Sym> = self
            .reachable(&[e])
            .into_iter()
            .filter_map(|id| self.as_sym(id))
            .collect();
        syms.sort_unstable();
        syms
    }

    /// `true` when `e` mentions symbol `s`.
    pub fn depends_on(&self, e: Id, s: Sym) -> bool {
        self.reachable(&[e])
            .into_iter()
            .any(|id| self.as_sym(id) == Some(s))
    }

    // ----- sums ---------------------------------------------------------------------------

    /// a + b
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.add_terms(Num::ZERO, &[(a, Num::ONE), (b, Num::ONE)])
    }

    /// a − b
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        self.add_terms(Num::ZERO, &[(a, Num::ONE), (b, Num::MINUS_ONE)])
    }

    /// −a
    pub fn neg(&mut self, a: Id) -> Id {
        self.scale(a, Num::MINUS_ONE)
    }

    /// k·a for a constant k.
    pub fn scale(&mut self, a: Id, k: impl Into<Num>) -> Id {
        self.add_terms(Num::ZERO, &[(a, k.into())])
    }

    /// Σ of several nodes.
    pub fn sum(&mut self, items: &[Id]) -> Id {
        let terms: Vec<(Id, Num)> = items.iter().map(|&t| (t, Num::ONE)).collect();
        self.add_terms(Num::ZERO, &terms)
    }

    /// `c + Σ k·t`, simplified.
    pub fn add_terms(&mut self, c: Num, terms: &[(Id, Num)]) -> Id {
        let mut constant = c;
        // Terms that are not sums, and sums that may or may not be flattened.
        let mut direct: Vec<(Id, Num)> = Vec::with_capacity(terms.len());
        let mut sums: Vec<(Id, Num)> = Vec::new();
        for &(t, k) in terms {
            self.classify_term(t, k, &mut constant, &mut direct, &mut sums);
        }
        merge_like(&mut sums);
        // Flatten an inner sum when one of its terms (or its constant) meets another term.
        loop {
            let mut changed = false;
            let mut i = 0;
            while i < sums.len() {
                if self.sum_overlaps(i, &sums, &direct, constant) {
                    let (s, k) = sums.swap_remove(i);
                    if let Node::Add(c0, ts) = self.node(s).clone() {
                        constant = constant.add(c0.mul(k));
                        for (t, kt) in ts.iter() {
                            self.classify_term(
                                *t,
                                kt.mul(k),
                                &mut constant,
                                &mut direct,
                                &mut sums,
                            );
                        }
                    }
                    merge_like(&mut sums);
                    changed = true;
                } else {
                    i += 1;
                }
            }
            if !changed {
                break;
            }
        }
        direct.extend(sums);
        merge_like(&mut direct);
        self.merge_like_products(&mut direct);
        self.pythagoras(&mut direct);
        if constant.is_zero()
            && let Some(e) = self.factor_common(&direct)
        {
            return e;
        }
        self.build_add(constant, direct)
    }

    /// `Σ k_i t_i` with a factor `bᵉ` common to every product `t_i` (a shared denominator,
    /// above all): `bᵉ · Σ k_i (t_i / bᵉ)`, so `Σ a_i/D` costs one division and cancels
    /// against a `D` that multiplies the sum.
    fn factor_common(&mut self, terms: &[(Id, Num)]) -> Option<Id> {
        if terms.len() < 2 || !terms.iter().all(|t| matches!(self.node(t.0), Node::Mul(_))) {
            return None;
        }
        // Most sums share nothing: the first two terms decide that cheaply.
        let first = self.flat_factors(terms[0].0)?;
        let second = self.flat_factors(terms[1].0)?;
        if !first.iter().any(|f| second.iter().any(|g| g.0 == f.0)) {
            return None;
        }
        let mut flat = vec![first, second];
        for t in &terms[2..] {
            flat.push(self.flat_factors(t.0)?);
        }
        let mut common: Vec<(Id, Rat)> = Vec::new();
        for &(b, e) in &flat[0] {
            if !e.is_integer() {
                continue;
            }
            let mut f = e;
            let all = flat[1..]
                .iter()
                .all(|fs| match fs.iter().find(|x| x.0 == b) {
                    Some(&(_, x)) if x.is_integer() && (x.numer() > 0) == (e.numer() > 0) => {
                        if x.numer().abs() < f.numer().abs() {
                            f = x;
                        }
                        true
                    }
                    _ => false,
                });
            if all {
                common.push((b, f));
            }
        }
        if common.is_empty() {
            return None;
        }
        let inverse: Vec<(Id, Rat)> = common.iter().map(|&(b, f)| (b, -f)).collect();
        let mut inner: Vec<(Id, Num)> = Vec::with_capacity(terms.len());
        for &(t, k) in terms {
            let mut fs = vec![(t, Rat::ONE)];
            fs.extend(&inverse);
            let q = self.mul_factors(&fs);
            // `flat_factors` sees through every level of nesting, `mul_factors` cancels only
            // to `leaf_bases`' depth: where the division did not cancel, factoring would put
            // `b·(…/b)` in place of the term, a removable singularity (NaN where b = 0).
            if let Node::Mul(qs) = self.node(q)
                && qs.iter().any(|&(b, e)| {
                    inverse
                        .iter()
                        .any(|&(c, f)| c == b && (e.numer() > 0) == (f.numer() > 0))
                })
            {
                return None;
            }
            inner.push((q, k));
        }
        let sum = self.add_terms(Num::ZERO, &inner);
        let mut fs = vec![(sum, Rat::ONE)];
        fs.extend(common);
        Some(self.mul_factors(&fs))
    }

    /// Like terms that are the same product grouped differently (`a·(b·c)` and `b·(a·c)`):
    /// their coefficients are merged onto the first, so `a·(b·c) − b·(a·c) = 0`.
    fn merge_like_products(&self, terms: &mut Vec<(Id, Num)>) {
        let nested = |g: &Graph, t: Id| match g.node(t) {
            Node::Mul(fs) => fs
                .iter()
                .any(|&(b, e)| e.is_integer() && matches!(g.node(b), Node::Mul(_))),
            _ => false,
        };
        let candidates: Vec<usize> = (0..terms.len())
            .filter(|&i| nested(self, terms[i].0))
            .collect();
        if candidates.len() < 2 {
            return;
        }
        let keys: Vec<(usize, Vec<(Id, Rat)>)> = candidates
            .iter()
            .filter_map(|&i| self.flat_factors(terms[i].0).map(|f| (i, f)))
            .collect();
        let mut changed = false;
        for a in 0..keys.len() {
            for b in a + 1..keys.len() {
                let (i, j) = (keys[a].0, keys[b].0);
                if !terms[j].1.is_zero() && !terms[i].1.is_zero() && keys[a].1 == keys[b].1 {
                    terms[i].1 = terms[i].1.add(terms[j].1);
                    terms[j].1 = Num::ZERO;
                    changed = true;
                }
            }
        }
        if changed {
            terms.retain(|t| !t.1.is_zero());
        }
    }

    /// The factors of a product with nested integer-power products multiplied out, sorted;
    /// `None` when that visits more than [`FLAT_FACTORS_MAX`] factors. The callers only look
    /// for simplifications (common factors, like terms), which such products forgo: flattening
    /// them every time is what made a nested chain quadratic (each adjoint of a 5000-deep
    /// `sin` chain is a product nested one level deeper than the last).
    fn flat_factors(&self, p: Id) -> Option<Vec<(Id, Rat)>> {
        let mut out: Vec<(Id, Rat)> = Vec::new();
        let mut stack = vec![(p, Rat::ONE)];
        let mut visited = 0usize;
        while let Some((q, e)) = stack.pop() {
            visited += 1;
            if visited > FLAT_FACTORS_MAX {
                return None;
            }
            match self.node(q) {
                Node::Mul(fs) if e.is_integer() => {
                    for &(b, x) in fs.iter() {
                        match x.checked_mul(e) {
                            Some(xe) => stack.push((b, xe)),
                            None => out.push((b, x)),
                        }
                    }
                }
                _ => out.push((q, e)),
            }
        }
        merge_exponents(&mut out);
        Some(out)
    }

    /// `k·S·sin²a + k·S·cos²a → k·S` for terms that differ only by those factors.
    fn pythagoras(&mut self, terms: &mut Vec<(Id, Num)>) {
        // (argument, term index) of every term with a sin² or cos² factor.
        let square_of = |g: &Graph, t: Id, f: Func| -> Option<Id> {
            let factors: &[(Id, Rat)] = match g.node(t) {
                Node::Mul(fs) => fs,
                _ => return None,
            };
            factors.iter().find_map(|&(b, e)| match g.node(b) {
                Node::Func(h, args) if *h == f && e == Rat::int(2) => Some(args[0]),
                _ => None,
            })
        };
        let sines: Vec<(usize, Id)> = (0..terms.len())
            .filter_map(|i| square_of(self, terms[i].0, Func::Sin).map(|a| (i, a)))
            .collect();
        if sines.is_empty() {
            return;
        }
        let cosines: Vec<(usize, Id)> = (0..terms.len())
            .filter_map(|i| square_of(self, terms[i].0, Func::Cos).map(|a| (i, a)))
            .collect();
        let mut used = vec![false; terms.len()];
        let mut merged: Vec<(Id, Num)> = Vec::new();
        for &(i, a) in &sines {
            let sa = self.sin(a);
            let rest_s = self.without_factor(terms[i].0, sa, 2);
            for &(j, b) in &cosines {
                if used[j] || used[i] || a != b || terms[i].1 != terms[j].1 {
                    continue;
                }
                let ca = self.cos(a);
                if self.without_factor(terms[j].0, ca, 2) == rest_s {
                    used[i] = true;
                    used[j] = true;
                    merged.push((rest_s, terms[i].1));
                }
            }
        }
        if merged.is_empty() {
            return;
        }
        let mut kept: Vec<(Id, Num)> = terms
            .iter()
            .zip(&used)
            .filter(|(_, u)| !**u)
            .map(|(t, _)| *t)
            .collect();
        kept.extend(merged);
        merge_like(&mut kept);
        *terms = kept;
    }

    /// The product `t` without its factor `b^e`.
    fn without_factor(&mut self, t: Id, b: Id, e: i64) -> Id {
        let Node::Mul(fs) = self.node(t).clone() else {
            return t;
        };
        let rest: Vec<(Id, Rat)> = fs
            .iter()
            .copied()
            .filter(|&(f, x)| !(f == b && x == Rat::int(e)))
            .collect();
        self.mul_factors(&rest)
    }

    fn classify_term(
        &self,
        t: Id,
        k: Num,
        constant: &mut Num,
        direct: &mut Vec<(Id, Num)>,
        sums: &mut Vec<(Id, Num)>,
    ) {
        if k.is_zero() {
            return;
        }
        match self.node(t) {
            Node::Num(v) => *constant = constant.add(v.mul(k)),
            Node::Add(c0, ts) if c0.is_zero() && ts.len() == 1 => {
                let (inner, k0) = ts[0];
                self.classify_term(inner, k0.mul(k), constant, direct, sums);
            }
            Node::Add(..) => sums.push((t, k)),
            _ => direct.push((t, k)),
        }
    }

    fn sum_overlaps(
        &self,
        i: usize,
        sums: &[(Id, Num)],
        direct: &[(Id, Num)],
        constant: Num,
    ) -> bool {
        let Node::Add(c0, mine) = self.node(sums[i].0) else {
            return false;
        };
        if !c0.is_zero() {
            let other_const = sums
                .iter()
                .enumerate()
                .any(|(j, s)| j != i && matches!(self.node(s.0), Node::Add(c, _) if !c.is_zero()));
            if !constant.is_zero() || other_const {
                return true;
            }
        }
        // A term of the inner sum meets another term. (Looking deeper, through sums nested
        // in it, finds more cancellations but flattens shared sums into every user: on the
        // benchmark chain that costs 43 % more operations at n = 8.)
        let terms_of = |s: Id| match self.node(s) {
            Node::Add(_, ts) => ts.iter().map(|t| t.0).collect::<Vec<Id>>(),
            _ => Vec::new(),
        };
        mine.iter().any(|&(t, _)| {
            direct.iter().any(|d| d.0 == t)
                || sums
                    .iter()
                    .enumerate()
                    .any(|(j, s)| j != i && terms_of(s.0).contains(&t))
        })
    }

    fn build_add(&mut self, constant: Num, terms: Vec<(Id, Num)>) -> Id {
        match terms.len() {
            0 => self.num(constant),
            1 if constant.is_zero() && terms[0].1.is_one() => terms[0].0,
            1 if constant.is_zero() => self.intern(Node::Add(constant, terms.into_boxed_slice())),
            _ => match common_magnitude(constant, &terms) {
                // A sum without unit coefficients is m·(sum with some unit ones): the same
                // cost once, and a multiple of it (2·(½a − ½b) = a − b) becomes free.
                Some(m) => {
                    let inner: Vec<(Id, Num)> = terms.iter().map(|&(t, k)| (t, k.div(m))).collect();
                    let s = self.intern(Node::Add(constant.div(m), inner.into_boxed_slice()));
                    self.intern(Node::Add(Num::ZERO, vec![(s, m)].into_boxed_slice()))
                }
                None => self.intern(Node::Add(constant, terms.into_boxed_slice())),
            },
        }
    }

    /// `e` with every sum fully flattened into its parent sums and like terms collected: the
    /// form a reader wants (`x − ((x − a) + b) = a − b`), not the one that evaluates
    /// cheapest, since shared sums are no longer shared. For display.
    pub fn flatten_sums(&mut self, e: Id) -> Id {
        let mut memo: FxHashMap<Id, Id> = FxHashMap::default();
        for id in self.reachable(&[e]) {
            let r = match self.node(id).clone() {
                Node::Num(_) | Node::Sym(_) => id,
                Node::Add(c, ts) => {
                    let mut constant = c;
                    let mut terms: Vec<(Id, Num)> = Vec::new();
                    let mut stack: Vec<(Id, Num)> = ts.iter().map(|(t, k)| (memo[t], *k)).collect();
                    while let Some((t, k)) = stack.pop() {
                        match self.node(t) {
                            Node::Add(c0, inner) => {
                                constant = constant.add(c0.mul(k));
                                stack.extend(inner.iter().map(|(u, ku)| (*u, ku.mul(k))));
                            }
                            Node::Num(v) => constant = constant.add(v.mul(k)),
                            _ => terms.push((t, k)),
                        }
                    }
                    merge_like(&mut terms);
                    self.build_add(constant, terms)
                }
                Node::Mul(fs) => {
                    let f: Vec<(Id, Rat)> = fs.iter().map(|(b, x)| (memo[b], *x)).collect();
                    self.mul_factors(&f)
                }
                Node::Func(f, args) => {
                    let a: Vec<Id> = args.iter().map(|x| memo[x]).collect();
                    self.func(f, &a)
                }
            };
            memo.insert(id, r);
        }
        memo[&e]
    }

    // ----- products -----------------------------------------------------------------------

    /// a · b
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.mul_factors(&[(a, Rat::ONE), (b, Rat::ONE)])
    }

    /// Π of several nodes.
    pub fn product(&mut self, items: &[Id]) -> Id {
        let fs: Vec<(Id, Rat)> = items.iter().map(|&f| (f, Rat::ONE)).collect();
        self.mul_factors(&fs)
    }

    /// a / b (simplifies `x/x` to 1, valid where x ≠ 0).
    pub fn div(&mut self, a: Id, b: Id) -> Id {
        self.mul_factors(&[(a, Rat::ONE), (b, Rat::MINUS_ONE)])
    }

    /// 1 / a
    pub fn recip(&mut self, a: Id) -> Id {
        self.pow(a, Rat::MINUS_ONE)
    }

    /// aᵏ for an integer k.
    pub fn powi(&mut self, a: Id, k: i64) -> Id {
        self.pow(a, Rat::int(k))
    }

    /// aᵉ for a rational e (e = ½ is the square root).
    pub fn pow(&mut self, a: Id, e: Rat) -> Id {
        self.mul_factors(&[(a, e)])
    }

    /// √a
    pub fn sqrt(&mut self, a: Id) -> Id {
        self.pow(a, Rat::HALF)
    }

    /// `Π bᵉ`, simplified.
    pub fn mul_factors(&mut self, factors: &[(Id, Rat)]) -> Id {
        let mut coef = Num::ONE;
        let mut direct: Vec<(Id, Rat)> = Vec::with_capacity(factors.len());
        let mut prods: Vec<(Id, Rat)> = Vec::new();
        for &(b, e) in factors {
            self.classify_factor(b, e, &mut coef, &mut direct, &mut prods);
        }
        if coef.is_zero() {
            return self.zero();
        }
        merge_exponents(&mut prods);
        loop {
            let mut changed = false;
            let mut i = 0;
            while i < prods.len() {
                if self.product_overlaps(i, &prods, &direct) {
                    let (p, e) = prods.swap_remove(i);
                    if let Node::Mul(fs) = self.node(p).clone() {
                        for (b, eb) in fs.iter() {
                            let ee = eb.checked_mul(e).unwrap_or(*eb);
                            self.classify_factor(*b, ee, &mut coef, &mut direct, &mut prods);
                        }
                    }
                    merge_exponents(&mut prods);
                    changed = true;
                } else {
                    i += 1;
                }
            }
            if !changed {
                break;
            }
        }
        direct.extend(prods);
        merge_exponents(&mut direct);
        if coef.is_zero() {
            return self.zero();
        }
        let node = match direct.len() {
            0 => return self.num(coef),
            1 if direct[0].1.is_one() => direct[0].0,
            _ => self.intern(Node::Mul(direct.into_boxed_slice())),
        };
        if coef.is_one() {
            node
        } else {
            self.build_add(Num::ZERO, vec![(node, coef)])
        }
    }

    fn classify_factor(
        &self,
        b: Id,
        e: Rat,
        coef: &mut Num,
        direct: &mut Vec<(Id, Rat)>,
        prods: &mut Vec<(Id, Rat)>,
    ) {
        if e.is_zero() {
            return;
        }
        match self.node(b) {
            Node::Num(v) => *coef = coef.mul(v.pow(e)),
            Node::Add(c0, ts) if c0.is_zero() && ts.len() == 1 => {
                let (inner, k) = ts[0];
                if e.is_integer() || !k.is_negative() {
                    *coef = coef.mul(k.pow(e));
                    self.classify_factor(inner, e, coef, direct, prods);
                } else {
                    direct.push((b, e));
                }
            }
            Node::Mul(fs) if fs.len() == 1 && e.is_integer() => {
                let (inner, ei) = fs[0];
                match ei.checked_mul(e) {
                    Some(ee) => self.classify_factor(inner, ee, coef, direct, prods),
                    None => direct.push((b, e)),
                }
            }
            Node::Mul(_) if e.is_integer() => prods.push((b, e)),
            _ => direct.push((b, e)),
        }
    }

    fn product_overlaps(&self, i: usize, prods: &[(Id, Rat)], direct: &[(Id, Rat)]) -> bool {
        let Node::Mul(fs) = self.node(prods[i].0) else {
            return false;
        };
        // A factor of this product, or a factor of its nested products, meets another
        // factor: a direct one, another product itself (`P·(P·x)⁻¹ = x⁻¹`), or a factor of
        // another product at any depth (`(a/(b·c))·((b·c)/a)`… after flattening).
        let _ = fs;
        let mine = self.leaf_bases(prods[i].0);
        let others = |b: &Id| {
            direct.iter().any(|d| d.0 == *b)
                || prods
                    .iter()
                    .enumerate()
                    .any(|(j, p)| j != i && (p.0 == *b || self.leaf_bases(p.0).contains(b)))
        };
        mine.iter().any(others)
    }

    /// The bases of a product and of the integer-power products nested in it (to a fixed
    /// depth), and the nested products themselves.
    fn leaf_bases(&self, p: Id) -> Vec<Id> {
        const DEPTH: usize = 4;
        let mut out = Vec::new();
        let mut stack = vec![(p, 0usize)];
        while let Some((q, d)) = stack.pop() {
            if let Node::Mul(fs) = self.node(q) {
                for &(b, e) in fs.iter() {
                    out.push(b);
                    if d + 1 < DEPTH && e.is_integer() && matches!(self.node(b), Node::Mul(_)) {
                        stack.push((b, d + 1));
                    }
                }
            }
        }
        out
    }

    // ----- functions ----------------------------------------------------------------------

    /// A function application with exact folding (`sin 0 = 0`, `cos 0 = 1`, `exp 0 = 1`,
    /// `ln 1 = 0`, `|c|`, parity: `sin(−a) = −sin a`, `cos(−a) = cos a`, `|−a| = |a|`).
    pub fn func(&mut self, f: Func, args: &[Id]) -> Id {
        debug_assert_eq!(args.len(), f.arity());
        let a = args[0];
        if let Some(v) = self.as_num(a)
            && args.len() == 1
            && let Some(r) = fold_exact(f, v)
        {
            return self.num(r);
        }
        if f == Func::Min || f == Func::Max {
            if args[0] == args[1] {
                return a;
            }
            if let (Some(x), Some(y)) = (self.as_num(args[0]), self.as_num(args[1])) {
                let pick = if (f == Func::Min) == (x.to_f64() <= y.to_f64()) {
                    x
                } else {
                    y
                };
                return self.num(pick);
            }
        }
        if f == Func::Powf
            && let Some(Num::Rat(e)) = self.as_num(args[1])
        {
            return self.pow(a, e);
        }
        if let Some(inner) = self.negated(a) {
            match f {
                Func::Sin | Func::Tan | Func::Tanh | Func::Atan => {
                    let r = self.func(f, &[inner]);
                    return self.neg(r);
                }
                Func::Cos | Func::Abs => return self.func(f, &[inner]),
                _ => {}
            }
        }
        let mut sorted = args.to_vec();
        if f == Func::Min || f == Func::Max {
            sorted.sort_unstable();
        }
        self.intern(Node::Func(f, sorted.into_boxed_slice()))
    }

    /// `Some(b)` when `a` is `−b`.
    pub fn negated(&self, a: Id) -> Option<Id> {
        match self.node(a) {
            Node::Add(c, ts) if c.is_zero() && ts.len() == 1 && ts[0].1.is_minus_one() => {
                Some(ts[0].0)
            }
            _ => None,
        }
    }

    /// sin a
    pub fn sin(&mut self, a: Id) -> Id {
        self.func(Func::Sin, &[a])
    }
    /// cos a
    pub fn cos(&mut self, a: Id) -> Id {
        self.func(Func::Cos, &[a])
    }
    /// eᵃ
    pub fn exp(&mut self, a: Id) -> Id {
        self.func(Func::Exp, &[a])
    }
    /// ln a
    pub fn ln(&mut self, a: Id) -> Id {
        self.func(Func::Ln, &[a])
    }
    /// |a|
    pub fn abs(&mut self, a: Id) -> Id {
        self.func(Func::Abs, &[a])
    }
    /// signum a
    pub fn signum(&mut self, a: Id) -> Id {
        self.func(Func::Signum, &[a])
    }
}

fn fold_exact(f: Func, v: Num) -> Option<Num> {
    let zero = v.is_zero();
    match f {
        Func::Sin | Func::Tan | Func::Tanh | Func::Atan if zero => Some(Num::ZERO),
        Func::Cos | Func::Exp if zero => Some(Num::ONE),
        Func::Ln if v.is_one() => Some(Num::ZERO),
        Func::Abs => Some(v.abs()),
        Func::Signum if v.is_finite() => Some(if v.to_f64() < 0.0 {
            Num::MINUS_ONE
        } else {
            Num::ONE
        }),
        _ => None,
    }
}

/// The coefficient magnitude to factor out of a sum none of whose coefficients (constant
/// included) is ±1: the most frequent exact magnitude, the first one on a tie.
fn common_magnitude(constant: Num, terms: &[(Id, Num)]) -> Option<Num> {
    let mut mags: Vec<Num> = terms.iter().map(|t| t.1.abs()).collect();
    if !constant.is_zero() {
        mags.push(constant.abs());
    }
    if mags.iter().any(|m| m.is_one() || m.as_rat().is_none()) {
        return None;
    }
    let mut best: Option<(usize, Num)> = None;
    for &m in &mags {
        let count = mags.iter().filter(|&&x| x == m).count();
        if best.is_none_or(|(c, _)| count > c) {
            best = Some((count, m));
        }
    }
    best.map(|b| b.1)
}

fn merge_like(v: &mut Vec<(Id, Num)>) {
    v.sort_by_key(|t| t.0);
    let mut out: Vec<(Id, Num)> = Vec::with_capacity(v.len());
    for &(t, k) in v.iter() {
        match out.last_mut() {
            Some(last) if last.0 == t => last.1 = last.1.add(k),
            _ => out.push((t, k)),
        }
    }
    out.retain(|t| !t.1.is_zero());
    *v = out;
}

fn merge_exponents(v: &mut Vec<(Id, Rat)>) {
    v.sort_by_key(|t| t.0);
    let mut out: Vec<(Id, Rat)> = Vec::with_capacity(v.len());
    for &(b, e) in v.iter() {
        match out.last_mut() {
            Some(last) if last.0 == b => {
                // An exponent sum that overflows i64 keeps the factors apart.
                match last.1.checked_add(e) {
                    Some(s) => last.1 = s,
                    None => out.push((b, e)),
                }
            }
            _ => out.push((b, e)),
        }
    }
    out.retain(|t| !t.1.is_zero());
    *v = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Products nested deeper than `FLAT_FACTORS_MAX` are not searched for common factors
    /// (that search made a 5000-deep chain's gradient quadratic), and sums of them keep their
    /// value; shallow ones still share their denominator.
    #[test]
    fn deep_products_are_not_flattened_for_common_factors() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let xs = g.as_sym(x).unwrap();
        let ys = g.as_sym(y).unwrap();
        // p_k = cos(x + k)·p_{k−1}, each level a product nested in the next.
        let mut p = y;
        for k in 0..(2 * FLAT_FACTORS_MAX) {
            let xk = g.add_terms(Num::from(k as i64), &[(x, Num::ONE)]);
            let c = g.cos(xk);
            p = g.mul(c, p);
        }
        assert!(g.flat_factors(p).is_none());
        let a = g.mul(p, x);
        let b = g.mul(p, y);
        let s = g.add(a, b);
        let env = |v: Sym| {
            if v == xs {
                0.3
            } else if v == ys {
                0.7
            } else {
                0.0
            }
        };
        let want = g.eval(p, &env) * (0.3 + 0.7);
        assert!((g.eval(s, &env) - want).abs() <= 1e-12 * want.abs().max(1e-300));
        // Shallow: (x/y + 1/y) = (x + 1)/y, one division.
        let inv = g.powi(y, -1);
        let t1 = g.mul(x, inv);
        let s2 = g.add(t1, inv);
        let Node::Mul(fs) = g.node(s2) else {
            panic!("a shared denominator is factored out: {:?}", g.node(s2))
        };
        assert!(fs.iter().any(|&(b, e)| b == y && e == Rat::MINUS_ONE));
        assert!(g.flat_factors(s2).is_some());
    }

    #[test]
    fn hash_consing_shares_equal_expressions() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let a = g.add(x, y);
        let b = g.add(y, x);
        assert_eq!(a, b);
        let p = g.mul(x, y);
        let q = g.mul(y, x);
        assert_eq!(p, q);
    }

    #[test]
    fn like_terms_and_factors_collect() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let two_x = g.add(x, x);
        assert_eq!(
            g.node(two_x),
            &Node::Add(Num::ZERO, vec![(x, Num::from(2))].into())
        );
        let xx = g.mul(x, x);
        assert_eq!(xx, g.powi(x, 2));
        let s = g.add(x, y);
        let back = g.sub(s, x);
        assert_eq!(back, y, "(x + y) − x flattens and cancels");
        let d = g.div(xx, x);
        assert_eq!(d, x);
        let zero = g.sub(x, x);
        assert!(g.is_zero(zero));
        let one = g.div(s, s);
        assert!(g.is_one(one));
    }

    #[test]
    fn sums_without_overlap_stay_shared() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let z = g.symbol("z");
        let s = g.add(x, y);
        let t = g.add(s, z);
        assert_eq!(
            g.node(t),
            &Node::Add(Num::ZERO, vec![(z, Num::ONE), (s, Num::ONE)].into())
        );
    }

    #[test]
    fn coefficients_come_out_of_products() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let two = g.int(2);
        let tx = g.mul(two, x);
        let three = g.int(3);
        let ty = g.mul(three, y);
        let p = g.mul(tx, ty);
        let xy = g.mul(x, y);
        assert_eq!(
            g.node(p),
            &Node::Add(Num::ZERO, vec![(xy, Num::from(6))].into())
        );
        let zero = g.zero();
        let z = g.mul(zero, x);
        assert!(g.is_zero(z));
    }

    #[test]
    fn functions_fold_and_respect_parity() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let zero = g.zero();
        let s0 = g.sin(zero);
        assert!(g.is_zero(s0));
        let c0 = g.cos(zero);
        assert!(g.is_one(c0));
        let mx = g.neg(x);
        let s = g.sin(mx);
        let sx = g.sin(x);
        assert_eq!(s, g.neg(sx));
        assert_eq!(g.cos(mx), g.cos(x));
    }

    #[test]
    fn pythagoras_collects_sin_and_cos_squares_with_the_same_rest() {
        let mut g = Graph::new();
        let a = g.symbol("a");
        let r = g.symbol("r");
        let s = g.sin(a);
        let c = g.cos(a);
        let s2 = g.powi(s, 2);
        let c2 = g.powi(c, 2);
        let rs2 = g.mul(r, s2);
        let rc2 = g.mul(r, c2);
        let e = g.add_terms(Num::ZERO, &[(rs2, Num::from(3)), (rc2, Num::from(3))]);
        assert_eq!(e, g.scale(r, Num::from(3)));
        // Different coefficients or rests stay.
        let f = g.add_terms(Num::ZERO, &[(rs2, Num::from(3)), (rc2, Num::from(2))]);
        assert!(matches!(g.node(f), Node::Add(..)) && !g.is_zero(f));
        let b = g.symbol("b");
        let bc2 = g.mul(b, c2);
        let h = g.add(rs2, bc2);
        assert_eq!(g.children(h).len(), 2);
    }

    #[test]
    fn regrouped_products_are_like_terms() {
        let mut g = Graph::new();
        let [a, b, c, d] = ["a", "b", "c", "d"].map(|n| g.symbol(n));
        // a·(b/d) and b·(a/d), built so that neither flattens on its own.
        let bd = g.div(b, d);
        let ad = g.div(a, d);
        let p = g.mul(a, bd);
        let q = g.mul(b, ad);
        let zero = g.sub(p, q);
        assert!(g.is_zero(zero), "{:?}", g.node(zero));
        let _ = c;
    }

    #[test]
    fn nested_products_cancel_through_depth() {
        let mut g = Graph::new();
        let [a, b, c, x] = ["a", "b", "c", "x"].map(|n| g.symbol(n));
        // x·(1/(a·b)) / ((1/(b·c))/a) = x·c
        let ab = g.mul(a, b);
        let p = g.recip(ab);
        let bc = g.mul(b, c);
        let q0 = g.recip(bc);
        let q = g.div(q0, a);
        let xp = g.mul(x, p);
        let e = g.div(xp, q);
        assert_eq!(e, g.mul(x, c));
    }

    #[test]
    fn a_common_denominator_is_factored_out_and_cancels() {
        let mut g = Graph::new();
        let [a, b, d] = ["a", "b", "d"].map(|n| g.symbol(n));
        let ad = g.div(a, d);
        let bd = g.div(b, d);
        let s = g.add(ad, bd); // (a + b)/d
        let ab = g.add(a, b);
        assert_eq!(s, g.div(ab, d));
        assert_eq!(g.mul(s, d), ab, "((a + b)/d)·d = a + b");
        // Nothing in common: unchanged.
        let e = g.add(ad, b);
        assert_eq!(g.children(e).len(), 2);
    }

    #[test]
    fn a_common_factor_nested_too_deep_to_cancel_is_not_factored_out() {
        let mut g = Graph::new();
        let [a, b, c, d, e, w, y] = ["a", "b", "c", "d", "e", "w", "y"].map(|n| g.symbol(n));
        // w five products deep in one term, at the top of the other: factoring w out would
        // leave (a·(b·(c·(d·(e·w)))))/w inside, 0/0 at w = 0.
        let mut deep = g.mul(e, w);
        for f in [d, c, b, a] {
            deep = g.mul(f, deep);
        }
        let shallow = g.mul(w, y);
        let s = g.sub(deep, shallow);
        let at = |v: f64| -> f64 {
            g.eval(s, &|sym| match g.sym_name(sym) {
                "w" => v,
                _ => 2.0,
            })
        };
        assert_eq!(at(0.0), 0.0);
        assert_eq!(at(1.0), 32.0 - 2.0);
    }

    #[test]
    fn sqrt_of_square_is_not_simplified_to_x() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let x2 = g.powi(x, 2);
        let r = g.sqrt(x2);
        assert_ne!(r, x, "√(x²) = |x|, not x");
    }
}
