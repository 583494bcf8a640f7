//! Reverse-mode (adjoint) symbolic differentiation: the gradient of one expression with
//! respect to many symbols in a single sweep over its DAG (Griewank & Walther, *Evaluating
//! Derivatives*, 2nd ed., §3.2), so its cost does not grow with the number of symbols as
//! forward mode ([`Graph::diff`], one pass per symbol) does.
//!
//! ```text
//! ē = 1,   v̄ = Σ_{parents p of v} p̄ · ∂p/∂v        (parents before children)
//! ∂e/∂s = s̄
//! ```

use crate::diff::DiffError;
use crate::graph::{Graph, Id, Node, Sym};
use crate::hash::FxHashMap;
use crate::num::{Num, Rat};

impl Graph {
    /// `[∂e/∂s for s in wrt]`, by one reverse sweep. Agrees with [`Graph::diff`] (the same
    /// chain rule; only the order in which it is applied differs): a discontinuous function
    /// whose argument depends on a symbol of `wrt` is an error, one that does not is not.
    pub fn gradient(&mut self, e: Id, wrt: &[Sym]) -> Result<Vec<Id>, DiffError> {
        Ok(self.gradient_and_adjoints(e, wrt, &[])?.0)
    }

    /// [`Graph::gradient`], and the adjoints `∂e/∂v` of the inner nodes `inner` of `e`'s DAG
    /// (each taken as a variable of its own, its every occurrence counted; zero where `v` is
    /// not in the DAG or depends on no symbol of `wrt`).
    pub fn gradient_and_adjoints(
        &mut self,
        e: Id,
        wrt: &[Sym],
        inner: &[Id],
    ) -> Result<(Vec<Id>, Vec<Id>), DiffError> {
        let order = self.reachable(&[e]);
        // Nodes that depend on a symbol of `wrt`: only their adjoints are needed.
        let mut active: FxHashMap<Id, ()> = FxHashMap::default();
        for &id in &order {
            let on = match self.node(id) {
                Node::Num(_) => false,
                Node::Sym(s) => wrt.contains(s),
                _ => self.children(id).iter().any(|c| active.contains_key(c)),
            };
            if on {
                active.insert(id, ());
            }
        }
        let mut contributions: FxHashMap<Id, Vec<(Id, Num)>> = FxHashMap::default();
        let mut adjoint: FxHashMap<Id, Id> = FxHashMap::default();
        if active.contains_key(&e) {
            let one = self.one();
            contributions.insert(e, vec![(one, Num::ONE)]);
        }
        for &id in order.iter().rev() {
            let Some(terms) = contributions.remove(&id) else {
                continue;
            };
            let bar = self.add_terms(Num::ZERO, &terms);
            adjoint.insert(id, bar);
            if self.is_zero(bar) {
                continue;
            }
            let node = self.node(id).clone();
            let mut push = |g: &mut Graph, child: Id, partial: Id, k: Num| {
                let t = g.mul(bar, partial);
                contributions.entry(child).or_default().push((t, k));
            };
            match &node {
                Node::Num(_) | Node::Sym(_) => {}
                Node::Add(_, ts) => {
                    for &(t, k) in ts.iter() {
                        if active.contains_key(&t) {
                            contributions.entry(t).or_default().push((bar, k));
                        }
                    }
                }
                Node::Mul(fs) => {
                    // ∂(Π bᵉ)/∂b_i = e_i b_i^(e_i − 1) Π_{j≠i} b_jᵉʲ, times the adjoint as a
                    // factor of its own: the cofactor is a function of the forward values
                    // alone, which products of other adjoints (and the next level's sweep of
                    // a nested derivation) share.
                    for (i, &(b, ex)) in fs.iter().enumerate() {
                        if !active.contains_key(&b) {
                            continue;
                        }
                        let mut factors: Vec<(Id, Rat)> = fs.to_vec();
                        factors[i].1 = ex.checked_add(Rat::MINUS_ONE).unwrap_or(ex);
                        let cofactor = self.mul_factors(&factors);
                        let t = self.mul(bar, cofactor);
                        contributions.entry(b).or_default().push((t, Num::Rat(ex)));
                    }
                }
                Node::Func(_, args) => {
                    let zero = self.zero();
                    let one = self.one();
                    for (i, &a) in args.iter().enumerate() {
                        if !active.contains_key(&a) {
                            continue;
                        }
                        let unit: Vec<Id> = (0..args.len())
                            .map(|j| if j == i { one } else { zero })
                            .collect();
                        let partial = self.chain_rule(id, &node, &unit)?;
                        push(self, a, partial, Num::ONE);
                    }
                }
            }
        }
        let grad = wrt
            .iter()
            .map(|&s| {
                let sn = self.sym_node(s);
                adjoint.get(&sn).copied().unwrap_or_else(|| self.zero())
            })
            .collect();
        let inner = inner
            .iter()
            .map(|v| adjoint.get(v).copied().unwrap_or_else(|| self.zero()))
            .collect();
        Ok((grad, inner))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::func::Func;
    use crate::rng::SplitMix64;

    #[test]
    fn gradient_agrees_with_forward_mode_at_random_points() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let y = g.symbol("y");
        let p = g.symbol("p");
        // e = p·sin(x·y) + x²/y + atan2(y, x) − exp(x)·y³
        let xy = g.mul(x, y);
        let s = g.sin(xy);
        let ps = g.mul(p, s);
        let x2 = g.powi(x, 2);
        let q = g.div(x2, y);
        let at = g.func(crate::func::Func::Atan2, &[y, x]);
        let ex = g.exp(x);
        let y3 = g.powi(y, 3);
        let t = g.mul(ex, y3);
        let e = g.add_terms(
            Num::ZERO,
            &[
                (ps, Num::ONE),
                (q, Num::ONE),
                (at, Num::ONE),
                (t, Num::MINUS_ONE),
            ],
        );
        let syms: Vec<Sym> = [x, y, p].iter().map(|&n| g.as_sym(n).unwrap()).collect();
        let rev = g.gradient(e, &syms).unwrap();
        let fwd: Vec<Id> = syms.iter().map(|&s| g.diff(e, s).unwrap()).collect();
        let mut rng = SplitMix64::new(7);
        for _ in 0..50 {
            let pt = [
                rng.uniform(0.3, 2.0),
                rng.uniform(0.3, 2.0),
                rng.uniform(-2.0, 2.0),
            ];
            let env = |s: Sym| pt[syms.iter().position(|&t| t == s).unwrap()];
            for (r, f) in rev.iter().zip(&fwd) {
                let (a, b) = (g.eval(*r, &env), g.eval(*f, &env));
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn discontinuities_only_matter_where_the_argument_moves() {
        let mut g = Graph::new();
        let x = g.symbol("x");
        let p = g.symbol("p");
        let sp = g.signum(p);
        let e = g.mul(sp, x);
        let xs = g.as_sym(x).unwrap();
        let ps = g.as_sym(p).unwrap();
        assert_eq!(g.gradient(e, &[xs]).unwrap(), vec![sp]);
        assert!(g.gradient(e, &[ps]).is_err());
    }

    /// Reverse mode against forward mode at random points, on expressions with sums, powers,
    /// products, quotients and every smooth function of two arguments or one.
    #[test]
    fn gradient_matches_forward_mode_on_every_smooth_function() {
        let mut g = Graph::new();
        let (x, y, z) = (g.symbol("x"), g.symbol("y"), g.symbol("z"));
        let syms: Vec<Sym> = [x, y, z].iter().map(|&v| g.as_sym(v).unwrap()).collect();
        let mut exprs = Vec::new();
        let xy = g.mul(x, y);
        let s = g.sin(xy);
        let c = g.cos(z);
        let sc = g.mul(s, c);
        let x3 = g.powi(x, 3);
        let q = g.div(x3, y);
        exprs.push(g.add(sc, q));
        let a = g.func(Func::Atan2, &[y, x]);
        let e = g.exp(z);
        let t = g.func(Func::Tanh, &[xy]);
        let p = g.product(&[a, e, t, x]);
        exprs.push(g.add(p, x3));
        let pw = g.func(Func::Powf, &[y, z]);
        let l = g.ln(y);
        let r = g.sqrt(xy);
        let sum = g.sum(&[pw, l, r, sc]);
        exprs.push(g.mul(sum, sum));
        let mut rng = crate::SplitMix64::new(7);
        for &ex in &exprs {
            let rev = g.gradient(ex, &syms).unwrap();
            let fwd: Vec<Id> = syms.iter().map(|&s| g.diff(ex, s).unwrap()).collect();
            for _ in 0..20 {
                let vals = [
                    rng.uniform(0.2, 2.0),
                    rng.uniform(0.2, 2.0),
                    rng.uniform(-1.0, 1.0),
                ];
                let env = |s: Sym| syms.iter().position(|&t| t == s).map_or(0.0, |i| vals[i]);
                for (a, b) in rev.iter().zip(&fwd) {
                    let (ra, fb) = (g.eval(*a, &env), g.eval(*b, &env));
                    assert!((ra - fb).abs() <= 1e-12 * fb.abs().max(1.0), "{ra} vs {fb}");
                }
            }
        }
        // Independent of a symbol: zero; through signum: an error, as forward mode.
        let w = g.sym("w");
        let gw = g.gradient(exprs[0], &[w]).unwrap()[0];
        assert!(g.is_zero(gw));
        let sg = g.signum(x);
        let f = g.mul(sg, y);
        assert!(g.gradient(f, &syms[..1]).is_err());
        assert!(g.gradient(f, &syms[1..2]).is_ok());
    }
}
