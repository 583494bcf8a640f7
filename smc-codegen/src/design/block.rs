//! Backstepping for block strict-feedback plants with several inputs (Krstić, Kanellakopoulos
//! & Kokotović 1995, §6.1 in vector form; the cross term as in Lemma 2.8):
//!
//! ```text
//! ẋ_i = f_i(x_1..x_i) + G_i(x_1..x_i) x_{i+1},   x_i ∈ ℝᵐ,  x_{B+1} = u ∈ ℝᵐ
//! z_1 = x_1 − yd_0,   α_0 = yd_0
//! α_i = G_i⁻¹ ( −K_i z_i − G_{i−1}ᵀ z_{i−1} − f_i + α̇_{i−1} ),   z_{i+1} = x_{i+1} − α_i
//! u = α_B,   V = ½ Σ |z_i|²  ⇒  V̇ = −Σ z_iᵀ K_i z_i     (K_i = diag of block i's gains)
//! ```
//!
//! As in the scalar design (see [`super::backstepping::derive`]) every α̇ is exact and shared:
//! the errors are Taylor series along the plant's field, computed through the identity that
//! defines the law, `G_i z_{i+1} = ż_i + K_i z_i + G_{i−1}ᵀ z_{i−1}`, solved order by order
//! (`G_{i,0} q_j = n_j − Σ_{l=1..j} G_{i,l} q_{j−l}`) with the closed-form inverse
//! `G⁻¹ = adj G / det G` ([`super::matrix`]). One block of one state is the scalar case, which
//! goes to [`super::backstepping`].

use smc_symbolic::{DiffError, FxHashMap, Graph, Id, Lie, Num, Rate, Sym, Taylor, VectorField};

use super::backstepping::subscript;
use super::{Design, certificate, matrix};
use crate::check;
use crate::ctxt::Ctxt;
use crate::model::Model;

/// A plant in block strict-feedback form.
#[derive(Clone, Debug)]
pub struct BlockStrictFeedback {
    /// Inputs per block, m.
    pub m: usize,
    /// States by block, `x[i][r]` (block i, row r).
    pub x: Vec<Vec<Sym>>,
    /// The inputs.
    pub u: Vec<Sym>,
    /// `ẋ` as written, by block.
    pub der: Vec<Vec<Id>>,
    /// Drift `f_i`, by block.
    pub f: Vec<Vec<Id>>,
    /// Input matrices `G_i` (m×m, rows of entries), by block.
    pub g: Vec<Vec<Vec<Id>>>,
}

/// The derived law and its certificate, as DAG nodes (vectors in state order).
#[derive(Clone, Debug)]
pub struct BlockLaw {
    /// Gains in state order (K_i = diag of block i's).
    pub k: Vec<Sym>,
    /// Reference derivatives per output: `yd[j][k]`, k = 0..=B.
    pub yd: Vec<Vec<Sym>>,
    /// Tracking errors in state order.
    pub z: Vec<Id>,
    /// Virtual controls α_1..α_{B−1}, flattened.
    pub alpha: Vec<Id>,
    /// Their exact time derivatives.
    pub alpha_dot: Vec<Id>,
    /// The control u = α_B.
    pub u: Vec<Id>,
    /// `V = ½ Σ |z_i|²`.
    pub v: Id,
    /// `V̇` along the model with the inputs free.
    pub v_dot: Id,
    /// `det G_i` per block: where it vanishes the law is singular.
    pub det: Vec<Id>,
}

/// Symbols of the gains (state order: `k₁..k_N`) and of the references, output by output
/// (`yd[j]ₖ`, output j's k-th derivative), laid out flat as `[y1, ẏ1, …, y1⁽ᴮ⁾, y2, …]`.
pub fn symbols(g: &mut Graph, n: usize, m: usize, blocks: usize) -> (Vec<Sym>, Vec<Vec<Sym>>) {
    let k = (1..=n)
        .map(|i| g.sym(&format!("k{}", subscript(i))))
        .collect();
    let yd = (1..=m)
        .map(|j| {
            (0..=blocks)
                .map(|i| g.sym(&format!("yd[{j}]{}", subscript(i))))
                .collect()
        })
        .collect();
    (k, yd)
}

/// The plant's field with the reference shift `yd_{j,k} → yd_{j,k+1}`; inputs and the last
/// reference derivatives have unknown rates.
pub fn field(p: &BlockStrictFeedback, g: &Graph, yd: &[Vec<Sym>]) -> VectorField {
    let mut field = VectorField::new(Rate::Zero);
    for (xs, ds) in p.x.iter().zip(&p.der) {
        for (&x, &d) in xs.iter().zip(ds) {
            field.set_expr(x, d);
        }
    }
    for ys in yd {
        for w in ys.windows(2) {
            field.set_expr(w[0], g.sym_node(w[1]));
        }
        if let Some(last) = ys.last() {
            field.set(*last, Rate::Unknown);
        }
    }
    for &u in &p.u {
        field.set(u, Rate::Unknown);
    }
    field
}

/// Solves `G Q = N` for series: `gs[r][c]` and `ns[r]` are series to order ≥ `order`,
/// `q_j = G_0⁻¹ (n_j − Σ_{l=1..j} G_l q_{j−l})` with `G_0⁻¹ = adj G_0 / det G_0`.
fn solve_series(
    g: &mut Graph,
    gs: &[Vec<Vec<Id>>],
    ns: &[Vec<Id>],
    order: usize,
) -> (Vec<Vec<Id>>, Id) {
    let m = ns.len();
    let g0: Vec<Vec<Id>> = gs
        .iter()
        .map(|r| r.iter().map(|s| s[0]).collect())
        .collect();
    let det = matrix::det(g, &g0);
    let adj = matrix::adjugate(g, &g0);
    let inv_det = g.recip(det);
    let mut q: Vec<Vec<Id>> = vec![Vec::with_capacity(order + 1); m];
    for j in 0..=order {
        let rhs: Vec<Id> = (0..m)
            .map(|r| {
                let mut terms = vec![(ns[r][j], Num::ONE)];
                for l in 1..=j {
                    for c in 0..m {
                        let p = g.mul(gs[r][c][l], q[c][j - l]);
                        terms.push((p, Num::MINUS_ONE));
                    }
                }
                g.add_terms(Num::ZERO, &terms)
            })
            .collect();
        let adj_rhs = matrix::mul_vec(g, &adj, &rhs);
        for (r, e) in adj_rhs.into_iter().enumerate() {
            q[r].push(g.mul(e, inv_det));
        }
    }
    (q, det)
}

/// Derives the law (see the module docs).
pub fn derive(
    g: &mut Graph,
    p: &BlockStrictFeedback,
    k: &[Sym],
    yd: &[Vec<Sym>],
) -> Result<BlockLaw, DiffError> {
    let (m, nb) = (p.m, p.x.len());
    let mut field0 = field(p, g, yd);
    for (&x, &f) in p.x[nb - 1].iter().zip(&p.f[nb - 1]) {
        field0.set_expr(x, f);
    }
    let mut tay = Taylor::new(field0);
    let gain = |g: &Graph, b: usize, r: usize| g.sym_node(k[b * m + r]);
    // zs[i][r]: series of block i's error, to order B − i.
    let mut zs: Vec<Vec<Vec<Id>>> = Vec::with_capacity(nb);
    let mut first = Vec::with_capacity(m);
    for r in 0..m {
        let xs = tay.series(g, g.sym_node(p.x[0][r]), nb)?;
        let ys = tay.series(g, g.sym_node(yd[r][0]), nb)?;
        first.push(super::series::sub(g, &xs, &ys));
    }
    zs.push(first);
    let mut dets = Vec::with_capacity(nb);
    // gs[i][r][c]: series of G_i, to the order block i + 1 needs.
    let mut gs: Vec<Vec<Vec<Vec<Id>>>> = Vec::with_capacity(nb);
    for i in 0..nb {
        let order = nb - i - 1;
        let mut gi = Vec::with_capacity(m);
        for r in 0..m {
            let mut row = Vec::with_capacity(m);
            for c in 0..m {
                row.push(tay.series(g, p.g[i][r][c], order)?);
            }
            gi.push(row);
        }
        gs.push(gi);
        if i + 1 == nb {
            break;
        }
        // N = Ż_i + K_i Z_i + G_{i−1}ᵀ Z_{i−1}, to order B − i − 1.
        let mut ns = Vec::with_capacity(m);
        for r in 0..m {
            let zd = super::series::derivative(g, &zs[i][r]);
            let kr = gain(g, i, r);
            let mut s = Vec::with_capacity(order + 1);
            for j in 0..=order {
                let kz = g.mul(kr, zs[i][r][j]);
                let mut terms = vec![(zd[j], Num::ONE), (kz, Num::ONE)];
                if i > 0 {
                    for c in 0..m {
                        // (G_{i−1}ᵀ z_{i−1})_r = Σ_c G_{i−1}[c][r] z_{i−1}[c]
                        let t = super::series::mul_at(g, &gs[i - 1][c][r], &zs[i - 1][c], j);
                        terms.push((t, Num::ONE));
                    }
                }
                s.push(g.add_terms(Num::ZERO, &terms));
            }
            ns.push(s);
        }
        let (q, det) = solve_series(g, &gs[i], &ns, order);
        dets.push(det);
        zs.push(q);
    }
    // u = −G_B⁻¹ (K_B z_B + G_{B−1}ᵀ z_{B−1} + ż_B|u=0)
    let last = nb - 1;
    let z_last: Vec<Id> = zs[last].iter().map(|s| s[0]).collect();
    let prev: Option<Vec<Id>> = (nb > 1).then(|| zs[last - 1].iter().map(|s| s[0]).collect());
    let g_prev: Option<Vec<Vec<Id>>> = (nb > 1).then(|| p.g[last - 1].clone());
    let cross = match (&g_prev, &prev) {
        (Some(gp), Some(zp)) => matrix::transpose_mul_vec(g, gp, zp),
        _ => Vec::new(),
    };
    let mut r = Vec::with_capacity(m);
    for row in 0..m {
        let kr = gain(g, last, row);
        let kz = g.mul(kr, z_last[row]);
        let mut terms = vec![(kz, Num::MINUS_ONE), (zs[last][row][1], Num::MINUS_ONE)];
        if let Some(c) = cross.get(row) {
            terms.push((*c, Num::MINUS_ONE));
        }
        r.push(g.add_terms(Num::ZERO, &terms));
    }
    let det_last = matrix::det(g, &p.g[last]);
    let adj_last = matrix::adjugate(g, &p.g[last]);
    let inv_det = g.recip(det_last);
    let adj_r = matrix::mul_vec(g, &adj_last, &r);
    let u: Vec<Id> = adj_r.into_iter().map(|e| g.mul(e, inv_det)).collect();
    dets.push(det_last);
    // Errors, virtual controls and their rates.
    let z: Vec<Id> = zs.iter().flat_map(|b| b.iter().map(|s| s[0])).collect();
    let mut alpha = Vec::with_capacity((nb - 1) * m);
    let mut alpha_dot = Vec::with_capacity((nb - 1) * m);
    for i in 1..nb {
        for r in 0..m {
            let xi = g.sym_node(p.x[i][r]);
            alpha.push(g.sub(xi, zs[i][r][0]));
            let xd = tay.coeff(g, xi, 1)?;
            alpha_dot.push(g.sub(xd, zs[i][r][1]));
        }
    }
    // V and V̇ with the inputs free: ż_B = ż_B|u=0 + G_B u.
    let inputs: Vec<Id> = p.u.iter().map(|&s| g.sym_node(s)).collect();
    let gu = matrix::mul_vec(g, &p.g[last], &inputs);
    let mut z_dot: Vec<Id> = zs.iter().flat_map(|b| b.iter().map(|s| s[1])).collect();
    for row in 0..m {
        let at = last * m + row;
        z_dot[at] = g.add(z_dot[at], gu[row]);
    }
    let half = Num::Rat(smc_symbolic::Rat::HALF);
    let sq: Vec<(Id, Num)> = z.iter().map(|&zi| (g.powi(zi, 2), half)).collect();
    let v = g.add_terms(Num::ZERO, &sq);
    let prods: Vec<Id> = z.iter().zip(&z_dot).map(|(&a, &b)| g.mul(a, b)).collect();
    let v_dot = g.sum(&prods);
    Ok(BlockLaw {
        k: k.to_vec(),
        yd: yd.to_vec(),
        z,
        alpha,
        alpha_dot,
        u,
        v,
        v_dot,
        det: dets,
    })
}

/// `V̇ + Σ z_iᵀ K_i z_i` in closed loop, V̇ from an independent Lie derivative of V along the
/// plant with `u := α_B`: it vanishes identically exactly when the certificate holds.
pub fn certificate_residual(
    g: &mut Graph,
    p: &BlockStrictFeedback,
    law: &BlockLaw,
) -> Result<Id, DiffError> {
    let mut lie = Lie::new(field(p, g, &law.yd));
    let vdot = lie.apply(g, law.v)?;
    let mut map = FxHashMap::default();
    for (&u, &e) in p.u.iter().zip(&law.u) {
        map.insert(g.sym_node(u), e);
    }
    let closed = g.substitute(vdot, &map);
    let claimed = super::backstepping::claimed_v_dot(g, &law.k, &law.z);
    Ok(g.sub(closed, claimed))
}

/// `#[backstepping(state([..], [..]), input(u1, u2, ..))]`.
pub fn design(m: &mut Model, cx: &mut Ctxt) -> Option<Design> {
    let scalar = m.inputs.len() == 1 && m.blocks.as_ref().is_none_or(|b| b.iter().all(|&s| s == 1));
    if scalar {
        return super::backstepping::design(m, cx);
    }
    for (key, value) in &m.options {
        if key == crate::parse::METHOD
            && !matches!(
                crate::parse::as_ident(value)
                    .map(|i| i.to_string())
                    .as_deref(),
                Some("analytic")
            )
        {
            cx.error_spanned(
                value,
                "multi-input (block) backstepping is analytic only: `method = dsc | command_filter` filter scalar \
                 virtual controls; remove `method` or write `method = analytic`",
            );
        }
    }
    if m.inputs.len() > matrix::MAX_DIM {
        cx.error_spanned(
            &m.inputs[matrix::MAX_DIM].ident,
            format!(
                "block backstepping inverts each m×m input matrix in closed form, for m ≤ {}; this plant has {} inputs",
                matrix::MAX_DIM,
                m.inputs.len()
            ),
        );
        return None;
    }
    let plant = check::block_strict_feedback(m, cx)?;
    if !cx.ok() {
        return None;
    }
    let (n, mm, nb) = (m.states.len(), plant.m, plant.x.len());
    let (k, yd) = symbols(&mut m.graph, n, mm, nb);
    let law = match derive(&mut m.graph, &plant, &k, &yd) {
        Ok(l) => l,
        Err(e) => {
            cx.error_at(
                proc_macro2::Span::call_site(),
                format!("smc could not derive the law: {e}"),
            );
            return None;
        }
    };
    let mut smp = check::sampler(m);
    for &ki in &k {
        smp.set_range(ki, 0.5, 3.0);
    }
    for &y in yd.iter().flatten() {
        smp.set_range(y, -1.0, 1.0);
    }
    let residual = certificate_residual(&mut m.graph, &plant, &law).map(|r| vec![r]);
    let what = "V̇ + Σ z_iᵀ K_i z_i";
    if !certificate::require(&m.graph, residual, &smp, "derived block law", what, cx) {
        return None;
    }
    Some(Design::Block { plant, law })
}
