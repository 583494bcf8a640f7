//! Structure checks: is the model in the form a design needs?

use proc_macro2::Span;
use smc_symbolic::{Func, FxHashMap, Graph, Id, Node, Sampler, Smoothness, Sym, ZeroTest};

use crate::ctxt::Ctxt;
use crate::design::backstepping::StrictFeedback;
use crate::model::{Model, list};

/// Random points for "identically zero" questions: states and inputs in [−1.5, 1.5],
/// parameters in [0.5, 2] (physical constants are usually positive).
pub fn sampler(m: &Model) -> Sampler {
    let mut s = Sampler::default().default_range(-1.5, 1.5);
    for p in &m.params {
        s.set_range(p.sym, 0.5, 2.0);
    }
    s
}

/// `true` when `e` vanishes identically (exactly, or at every sampled point).
///
/// Where the expression is undefined almost everywhere on the sample (`ln(x − 3)` on
/// [−1.5, 1.5], say), wider and positive ranges are tried before deciding, so a model defined
/// on part of the state space is still checked.
pub fn vanishes(g: &Graph, e: Id, s: &Sampler) -> bool {
    const RETRIES: [(f64, f64); 4] = [(0.1, 2.0), (0.5, 10.0), (-10.0, 10.0), (1.0, 100.0)];
    match g.zero_test(e, s) {
        ZeroTest::Exact | ZeroTest::Numeric { .. } => return true,
        ZeroTest::NonZero { .. } => return false,
        ZeroTest::Inconclusive { .. } => {}
    }
    for (lo, hi) in RETRIES {
        match g.zero_test(e, &s.clone().default_range(lo, hi)) {
            ZeroTest::Exact | ZeroTest::Numeric { .. } => return true,
            ZeroTest::NonZero { .. } => return false,
            ZeroTest::Inconclusive { .. } => {}
        }
    }
    false
}

/// Non-smooth function applications in `e`, with their smoothness.
fn nonsmooth(g: &Graph, e: Id) -> Vec<(Id, Func)> {
    g.reachable(&[e])
        .into_iter()
        .filter_map(|id| match g.node(id) {
            Node::Func(f, _) if f.smoothness() != Smoothness::Smooth => Some((id, *f)),
            _ => None,
        })
        .collect()
}

/// Reports functions that a design would need to differentiate more often than they allow.
/// `order[i]` is how many times `der(x_i)` is differentiated along the field; states with
/// `checked[i] == false` already have a structural error and are skipped.
pub fn smoothness(m: &Model, order: &[usize], checked: &[bool], design: &str, cx: &mut Ctxt) {
    for (i, &d) in m.der.iter().enumerate() {
        if !checked[i] {
            continue;
        }
        for (node, f) in nonsmooth(&m.graph, d) {
            let allowed = match f.smoothness() {
                Smoothness::Discontinuous => 0,
                Smoothness::PiecewiseSmooth => 1,
                Smoothness::Smooth => usize::MAX,
            };
            if order[i] > allowed {
                let src = m
                    .src
                    .get(&node)
                    .map(|r| r.tokens())
                    .unwrap_or_else(|| m.der_src[i].clone());
                let state = &m.states[i].ident;
                let (why, hint) = if allowed == 0 {
                    (
                        format!(
                            "`{f}` is discontinuous, so its derivative does not exist where its argument changes sign"
                        ),
                        "a smooth approximation such as `(x / eps).tanh()` for `x.signum()`",
                    )
                } else {
                    (
                        format!(
                            "`{f}` has a kink, so its derivative jumps there and the next one does not exist"
                        ),
                        "a smooth approximation such as `(x * x + eps * eps).sqrt()` for `x.abs()`",
                    )
                };
                let times = match order[i] {
                    1 => "once".to_string(),
                    2 => "twice".to_string(),
                    k => format!("{k} times"),
                };
                cx.error_spanned(
                    &src,
                    format!(
                        "{design} differentiates `der({state})` {times} along the plant, but {why}; the derived \
                         law would be wrong there. Write {hint}"
                    ),
                );
            }
        }
    }
}

/// The span of the first occurrence of `s` in `der(x_i)`, else the whole right-hand side.
fn occurrence(m: &Model, i: usize, s: Sym) -> Span {
    m.occurrences[i]
        .get(&s)
        .copied()
        .unwrap_or_else(|| syn::spanned::Spanned::span(&m.der_src[i]))
}

/// The names the messages give the drift and the input gain of `f + g·x_{i+1}`: `f` and `g`,
/// unless the plant itself uses those names (then `f₀`, `g₀`), so that `f + g·f` never reads
/// as the plant's own symbols.
pub(crate) fn placeholders(m: &Model) -> (&'static str, &'static str) {
    let used = |name: &str| {
        m.states
            .iter()
            .chain(&m.inputs)
            .chain(&m.params)
            .any(|s| s.ident == name)
    };
    if used("f") || used("g") {
        ("f₀", "g₀")
    } else {
        ("f", "g")
    }
}

/// The order of the states in which the plant would be a chain, when the listed order is not:
/// the last state is the only one whose derivative contains the input, each earlier one the
/// only remaining state whose derivative contains the next. `None` when no such unique
/// order exists or it is the listed one.
fn chain_order(m: &Model, u: Sym) -> Option<Vec<usize>> {
    let n = m.states.len();
    let deps: Vec<Vec<Sym>> = m.der.iter().map(|&d| m.graph.free_symbols(d)).collect();
    let mut chain = Vec::with_capacity(n);
    let mut driver = u;
    let mut left: Vec<usize> = (0..n).collect();
    while !left.is_empty() {
        let mut driven = left.iter().filter(|&&j| deps[j].contains(&driver));
        let (Some(&j), None) = (driven.next(), driven.next()) else {
            return None;
        };
        chain.push(j);
        left.retain(|&k| k != j);
        driver = m.states[j].sym;
    }
    chain.reverse();
    (chain != (0..n).collect::<Vec<_>>()).then_some(chain)
}

/// Checks strict-feedback form and extracts `f_i`, `g_i`:
/// `der(x_i)` may depend on `x_1..x_{i+1}` only and is affine in `x_{i+1}` (the input for
/// the last state) with a coefficient `g_i` that is not identically zero.
pub fn strict_feedback(m: &mut Model, cx: &mut Ctxt) -> Option<StrictFeedback> {
    let n = m.states.len();
    if m.inputs.len() != 1 {
        cx.error_spanned(
            &m.inputs[1].ident,
            "`#[backstepping]` takes exactly one input; a plant with several inputs goes to `#[sliding_mode]`",
        );
        return None;
    }
    let u = m.inputs[0].sym;
    let uname = m.inputs[0].ident.to_string();
    let (pf, pg) = placeholders(m);
    let smp = sampler(m);
    let mut f = Vec::with_capacity(n);
    let mut gs = Vec::with_capacity(n);
    let mut all_ok = true;
    let mut passed = vec![false; n];
    for i in 0..n {
        // Each state is checked on its own, so every mistake is reported at once.
        let mut ok = true;
        let d = m.der[i];
        let state = m.states[i].ident.to_string();
        let allowed: Vec<String> = m.states[..(i + 2).min(n)]
            .iter()
            .map(|s| s.ident.to_string())
            .collect();
        // Dependence on later states, or on the input before the last state.
        for s in m.graph.free_symbols(d) {
            if let Some(j) = m.state_index(s) {
                if j > i + 1 {
                    // j > i + 1 means i + 1 < n: there is a next state.
                    let later = m.states[j].ident.to_string();
                    let form = format!(
                        "`der({state})` may depend on {} only ({} affinely)",
                        list(allowed.clone()),
                        m.states[i + 1].ident
                    );
                    cx.error_at(
                        occurrence(m, i, s),
                        format!("`der({state})` depends on `{later}`, a later state in the chain: in strict-feedback form {form}"),
                    );
                    ok = false;
                }
            } else if s == u && i + 1 < n {
                cx.error_at(
                    occurrence(m, i, s),
                    format!(
                        "the input `{uname}` appears in `der({state})`: in strict-feedback form it enters only the last \
                         derivative, `der({})`",
                        m.states[n - 1].ident
                    ),
                );
                ok = false;
            }
        }
        if !ok {
            all_ok = false;
            f.push(d);
            gs.push(d);
            continue;
        }
        let (next, next_name) = if i + 1 < n {
            (m.states[i + 1].sym, m.states[i + 1].ident.to_string())
        } else {
            (u, uname.clone())
        };
        let what = if i + 1 < n {
            "the next state in the chain"
        } else {
            "the input"
        };
        let g = &mut m.graph;
        let gi = match g.diff(d, next) {
            Ok(x) => x,
            Err(_) => {
                cx.error_at(
                    occurrence(m, i, next),
                    format!("`der({state})` must be affine in `{next_name}` ({what}), but `{next_name}` enters through a discontinuous function"),
                );
                all_ok = false;
                f.push(d);
                gs.push(d);
                continue;
            }
        };
        let curvature = g.diff(gi, next);
        let affine = match curvature {
            Ok(c) => vanishes(g, c, &smp),
            Err(_) => false,
        };
        if !affine {
            cx.error_at(
                occurrence(m, i, next),
                format!(
                    "`der({state})` must be affine in `{next_name}` ({what}): write it as {pf} + {pg}·{next_name} with {pf} and {pg} \
                     depending on {} only, but `{next_name}` enters nonlinearly here",
                    list(m.states[..=i].iter().map(|s| s.ident.to_string()))
                ),
            );
            all_ok = false;
            f.push(d);
            gs.push(d);
            continue;
        }
        let mut zero_next = FxHashMap::default();
        let zero = g.zero();
        zero_next.insert(g.sym_node(next), zero);
        let fi = g.substitute(d, &zero_next);
        let gi = g.substitute(gi, &zero_next);
        if vanishes(g, gi, &smp) {
            let msg = if i + 1 < n {
                format!(
                    "`der({state})` does not depend on `{next_name}`: in strict-feedback form each derivative is driven by the \
                     next state, `der({state}) = {pf} + {pg}·{next_name}` with {pg} not identically zero"
                )
            } else {
                format!(
                    "the input `{uname}` does not enter `der({state})`: the last derivative must read {pf} + {pg}·{uname} with {pg} not \
                     identically zero"
                )
            };
            cx.error_spanned(&m.der_src[i], msg);
            ok = false;
        }
        all_ok &= ok;
        passed[i] = ok;
        f.push(fi);
        gs.push(gi);
    }
    if !all_ok && let Some(chain) = chain_order(m, u) {
        let names: Vec<String> = chain
            .iter()
            .map(|&j| m.states[j].ident.to_string())
            .collect();
        let names = format!("`state({})`", names.join(", "));
        cx.error_spanned(
                &m.states[0].ident,
                format!(
                    "the states may be listed out of chain order: the derivatives read as the chain {names} (each \
                     derivative driven by the next state, the input `{uname}` in the last); list them in that order \
                     in `state(..)`"
                ),
            );
    }
    // der(x_i) is differentiated n − i times (1-based i) by the design.
    let order: Vec<usize> = (0..n).map(|i| n - 1 - i).collect();
    smoothness(m, &order, &passed, "backstepping", cx);
    if !all_ok || !cx.ok() {
        return None;
    }
    Some(StrictFeedback {
        x: m.states.iter().map(|s| s.sym).collect(),
        u,
        der: m.der.clone(),
        f,
        g: gs,
    })
}

/// Checks that every `der(x_i)` is affine in the inputs (`f_i + Σ_k g_ik u_k` with `f`, `g`
/// free of inputs).
pub fn affine_in_inputs(
    m: &mut Model,
    cx: &mut Ctxt,
) -> Option<crate::design::sliding_mode::AffinePlant> {
    let smp = sampler(m);
    let mut ok = true;
    for i in 0..m.states.len() {
        let d = m.der[i];
        let state = m.states[i].ident.to_string();
        for (jk, uj) in m.inputs.clone().iter().enumerate() {
            if !m.graph.depends_on(d, uj.sym) {
                continue;
            }
            let g1 = match m.graph.diff(d, uj.sym) {
                Ok(x) => x,
                Err(_) => {
                    cx.error_at(
                        occurrence(m, i, uj.sym),
                        format!("`der({state})` must be affine in the input `{}`, but it enters through a discontinuous function", uj.ident),
                    );
                    ok = false;
                    continue;
                }
            };
            let mut affine = true;
            for uk in &m.inputs[jk..] {
                match m.graph.diff(g1, uk.sym) {
                    Ok(c) if vanishes(&m.graph, c, &smp) => {}
                    _ => affine = false,
                }
            }
            if !affine {
                let inputs: Vec<String> = m.inputs.iter().map(|u| u.ident.to_string()).collect();
                cx.error_at(
                    occurrence(m, i, uj.sym),
                    format!(
                        "`der({state})` must be affine in the inputs: write it as f(x) + {} with f and g depending on the \
                         states only, but `{}` enters nonlinearly here",
                        inputs
                            .iter()
                            .enumerate()
                            .map(|(k, u)| if inputs.len() == 1 { format!("g·{u}") } else { format!("g{}·{u}", k + 1) })
                            .collect::<Vec<_>>()
                            .join(" + "),
                        uj.ident
                    ),
                );
                ok = false;
            }
        }
    }
    ok.then(|| crate::design::sliding_mode::AffinePlant {
        x: m.states.iter().map(|s| s.sym).collect(),
        u: m.inputs.iter().map(|s| s.sym).collect(),
        der: m.der.clone(),
    })
}

/// The first piecewise-smooth or discontinuous function the user wrote in a derivative, with
/// its tokens, for messages about differentiating it.
pub fn first_nonsmooth(m: &Model) -> Option<(proc_macro2::TokenStream, Func)> {
    m.der.iter().find_map(|&d| {
        nonsmooth(&m.graph, d)
            .into_iter()
            .find_map(|(node, f)| m.src.get(&node).map(|r| (r.tokens(), f)))
    })
}

/// `true` when the matrix `b` (square, entries DAG nodes) is singular at every sampled point
/// where it is finite: its Hadamard ratio |det B|/Π‖B_j‖ stays below 1e-12.
pub fn singular_everywhere(g: &Graph, b: &[Vec<Id>], smp: &Sampler) -> bool {
    let m = b.len();
    let roots: Vec<Id> = b.iter().flatten().copied().collect();
    let mut syms: Vec<smc_symbolic::Sym> = roots.iter().flat_map(|&r| g.free_symbols(r)).collect();
    syms.sort_unstable();
    syms.dedup();
    let mut rng = smc_symbolic::SplitMix64::new(smp.seed);
    let mut finite_points = 0;
    for _ in 0..smp.points * 4 {
        let point: Vec<(smc_symbolic::Sym, f64)> =
            syms.iter().map(|&s| (s, rng.uniform(-1.5, 1.5))).collect();
        let env = |s: smc_symbolic::Sym| point.iter().find(|p| p.0 == s).map_or(0.5, |p| p.1);
        let v = g.eval_many(&roots, &env);
        if v.iter().any(|x| !x.is_finite()) {
            continue;
        }
        finite_points += 1;
        let mut a: Vec<Vec<f64>> = (0..m).map(|i| v[i * m..(i + 1) * m].to_vec()).collect();
        let norms: f64 = a
            .iter()
            .map(|r| r.iter().map(|x| x * x).sum::<f64>().sqrt())
            .product();
        let mut det = 1.0;
        for k in 0..m {
            let p = (k..m)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            if p != k {
                a.swap(p, k);
                det = -det;
            }
            let pivot = a[k][k];
            det *= pivot;
            if pivot == 0.0 {
                break;
            }
            for i in k + 1..m {
                let l = a[i][k] / pivot;
                for j in k..m {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        if norms > 0.0 && det.abs() / norms > 1e-12 {
            return false;
        }
    }
    finite_points > 0
}

/// The states of block `b` (0-based) of a block strict-feedback plant, as indices.
fn block_range(sizes: &[usize], b: usize) -> core::ops::Range<usize> {
    let start: usize = sizes[..b].iter().sum();
    start..start + sizes[b]
}

/// Checks block strict-feedback form, `ẋ_i = f_i(x_1..x_i) + G_i(x_1..x_i) x_{i+1}` with
/// `x_i ∈ ℝᵐ` (m = number of inputs), `x_{B+1} = u`, each `G_i` square and not singular
/// everywhere, and extracts `f_i` and `G_i`.
pub fn block_strict_feedback(
    m: &mut Model,
    cx: &mut Ctxt,
) -> Option<crate::design::block::BlockStrictFeedback> {
    let mm = m.inputs.len();
    let n = m.states.len();
    let Some(sizes) = m.blocks.clone() else {
        let names = list(m.states.iter().map(|s| s.ident.to_string()));
        let states: Vec<&syn::Ident> = m.states.iter().map(|s| &s.ident).collect();
        cx.error_spanned(
            quote::quote!(#(#states)*),
            format!(
                "with {mm} inputs, `#[backstepping]` needs the states in blocks of {mm}, one block per level of \
                 the chain, as in `state([q1, q2], [w1, w2])`; the states {names} are not grouped"
            ),
        );
        return None;
    };
    let mut ok = true;
    for (b, &size) in sizes.iter().enumerate() {
        if size != mm {
            let first = &m.states[block_range(&sizes, b).start].ident;
            cx.error_spanned(
                first,
                format!(
                    "block {} has {size} state(s) but the plant has {mm} input(s): in block strict-feedback form every \
                     block has as many states as there are inputs",
                    b + 1
                ),
            );
            ok = false;
        }
    }
    if !ok || sizes.iter().sum::<usize>() != n {
        return None;
    }
    let nb = sizes.len();
    let block_of = |i: usize| i / mm;
    let smp = sampler(m);
    let inputs: Vec<Sym> = m.inputs.iter().map(|u| u.sym).collect();
    let mut f = vec![Vec::with_capacity(mm); nb];
    let mut gm = vec![Vec::with_capacity(mm); nb];
    let mut passed = vec![false; n];
    for i in 0..n {
        let b = block_of(i);
        let d = m.der[i];
        let state = m.states[i].ident.to_string();
        let next: Vec<Sym> = if b + 1 < nb {
            block_range(&sizes, b + 1)
                .map(|j| m.states[j].sym)
                .collect()
        } else {
            inputs.clone()
        };
        let mut row_ok = true;
        for s in m.graph.free_symbols(d) {
            let later = match m.state_index(s) {
                Some(j) if block_of(j) > b + 1 => Some(format!(
                    "`{}`, a state of block {}",
                    m.states[j].ident,
                    block_of(j) + 1
                )),
                None if inputs.contains(&s) && b + 1 < nb => Some(format!(
                    "the input `{}`",
                    m.inputs.iter().find(|u| u.sym == s).expect("input").ident
                )),
                _ => None,
            };
            if let Some(what) = later {
                cx.error_at(
                    occurrence(m, i, s),
                    format!(
                        "`der({state})` (block {}) depends on {what}: in block strict-feedback form the derivatives \
                         of block i depend on blocks 1..i and, affinely, on block i + 1 (the inputs enter only the \
                         last block)",
                        b + 1
                    ),
                );
                row_ok = false;
            }
        }
        if !row_ok {
            ok = false;
            continue;
        }
        let g = &mut m.graph;
        let mut row = Vec::with_capacity(mm);
        // The symbol of block i + 1 (or input) that does not enter affinely, for the span.
        let mut culprit = None;
        for &c in &next {
            let gic = match g.diff(d, c) {
                Ok(x) => x,
                Err(_) => {
                    row_ok = false;
                    culprit = Some(c);
                    break;
                }
            };
            // Affine: ∂G_ic/∂(block i + 1) ≡ 0.
            let affine = next.iter().all(|&c2| match g.diff(gic, c2) {
                Ok(cc) => vanishes(g, cc, &smp),
                Err(_) => false,
            });
            if !affine {
                row_ok = false;
                culprit = Some(c);
                break;
            }
            row.push(gic);
        }
        if !row_ok {
            let names = list(next.iter().map(|&s| g.sym_name(s).to_string()));
            let (what, x_next) = if b + 1 < nb {
                (format!("block {}", b + 2), "x_next")
            } else {
                ("the inputs".to_string(), "u")
            };
            let upto = if b == 0 {
                "block 1".to_string()
            } else {
                format!("blocks 1..{}", b + 1)
            };
            // On the first occurrence of the symbol that enters non-affinely (the element of a
            // vector `der([..]) = [..]`, not the whole vector).
            let at = culprit.map_or_else(
                || syn::spanned::Spanned::span(&m.der_src[i]),
                |c| occurrence(m, i, c),
            );
            cx.error_at(
                at,
                format!(
                    "`der({state})` must be affine in {names} ({what}): write it as f + G·{x_next} with f and G \
                     depending on {upto} only"
                ),
            );
            ok = false;
            continue;
        }
        let mut zero_next = FxHashMap::default();
        let zero = g.zero();
        for &c in &next {
            zero_next.insert(g.sym_node(c), zero);
        }
        f[b].push(g.substitute(d, &zero_next));
        gm[b].push(
            row.iter()
                .map(|&e| g.substitute(e, &zero_next))
                .collect::<Vec<Id>>(),
        );
        passed[i] = true;
    }
    if ok {
        for b in 0..nb {
            if singular_everywhere(&m.graph, &gm[b], &smp) {
                let r = block_range(&sizes, b);
                let srcs: Vec<proc_macro2::TokenStream> = r.map(|i| m.der_src[i].clone()).collect();
                let what = if b + 1 < nb {
                    format!("block {}", b + 2)
                } else {
                    "the inputs".to_string()
                };
                cx.error_spanned(
                    quote::quote!(#(#srcs)*),
                    format!(
                        "the input matrix G_{} = ∂der(block {})/∂({what}) is singular at every sampled state: \
                         {what} cannot steer block {} independently; backstepping divides by G_{}",
                        b + 1,
                        b + 1,
                        b + 1,
                        b + 1
                    ),
                );
                ok = false;
            }
        }
    }
    let order: Vec<usize> = (0..n).map(|i| nb - 1 - block_of(i)).collect();
    smoothness(m, &order, &passed, "backstepping", cx);
    if !ok || !cx.ok() {
        return None;
    }
    Some(crate::design::block::BlockStrictFeedback {
        m: mm,
        x: (0..nb)
            .map(|b| block_range(&sizes, b).map(|i| m.states[i].sym).collect())
            .collect(),
        u: inputs,
        der: (0..nb)
            .map(|b| block_range(&sizes, b).map(|i| m.der[i]).collect())
            .collect(),
        f,
        g: gm,
    })
}
