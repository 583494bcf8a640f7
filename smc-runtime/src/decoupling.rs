//! The decoupling matrix of multi-input sliding mode: solving `B(x) u = r` at run time on
//! fixed-size `nalgebra` matrices, with a conditioning check.
//!
//! For `m` surfaces with `ṡ = a(x) + B(x) u`, `B_jk = ∂ṡ_j/∂u_k = L_{g_k} L_f^{r_j−1} h_j` is
//! the decoupling matrix (Isidori, *Nonlinear Control Systems*, 3rd ed. 1995, §5.1). The
//! equivalent control solves `B u_eq = −a`; it exists where `B` is invertible. Near a
//! singularity the solution grows without bound, so the solve refuses matrices whose
//! Hadamard ratio
//!
//! ```text
//! η(B) = |det B| / Π_j ‖B_j‖₂  ∈ [0, 1]
//! ```
//!
//! (1 for orthogonal rows, 0 for singular `B`; invariant to scaling each row, i.e. to the
//! units of each surface) is below a threshold.

use nalgebra::{SMatrix, SVector};

use crate::observer::MatrixFloat;
use crate::{ControlError, Float};

/// The default conditioning threshold: `√ε` of the float type (1.5·10⁻⁸ for `f64`,
/// 3.5·10⁻⁴ for `f32`).
pub fn default_min_ratio<F: Float>() -> F {
    F::EPSILON.sqrt()
}

/// `η(B)` and the LU factorisation's solution of `B u = r` by Gaussian elimination with
/// partial pivoting. Fixed loop bounds (`M`), no allocation.
fn eliminate<F: MatrixFloat, const M: usize>(
    b: &SMatrix<F, M, M>,
    r: &SVector<F, M>,
) -> (F, SVector<F, M>) {
    let mut a = *b;
    let mut x = *r;
    // Row norms for the Hadamard ratio, before elimination.
    let mut norms = F::ONE;
    for i in 0..M {
        let mut s = F::ZERO;
        for j in 0..M {
            s += a[(i, j)] * a[(i, j)];
        }
        norms *= s.sqrt();
    }
    let mut det = F::ONE;
    for k in 0..M {
        // Pivot: the largest magnitude in column k at or below row k.
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..M {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if p != k {
            a.swap_rows(p, k);
            x.swap_rows(p, k);
            det = -det;
        }
        let pivot = a[(k, k)];
        det *= pivot;
        if pivot == F::ZERO || !pivot.is_finite() {
            return (F::ZERO, x);
        }
        for i in (k + 1)..M {
            let l = a[(i, k)] / pivot;
            for j in k..M {
                let v = a[(k, j)];
                a[(i, j)] -= l * v;
            }
            let v = x[k];
            x[i] -= l * v;
        }
    }
    // Back substitution.
    for k in (0..M).rev() {
        let mut s = x[k];
        for j in (k + 1)..M {
            s -= a[(k, j)] * x[j];
        }
        x[k] = s / a[(k, k)];
    }
    let ratio = if norms > F::ZERO {
        det.abs() / norms
    } else {
        F::ZERO
    };
    (ratio, x)
}

/// The Hadamard ratio `η(B)` (see the module docs).
pub fn hadamard_ratio<F: MatrixFloat, const M: usize>(b: &SMatrix<F, M, M>) -> F {
    eliminate(b, &SVector::<F, M>::zeros()).0
}

/// [`hadamard_ratio`] of a plain array, for generated code: `b[j][k] = B_jk`.
pub fn hadamard_ratio_arrays<F: MatrixFloat, const M: usize>(b: &[[F; M]; M]) -> F {
    hadamard_ratio(&SMatrix::<F, M, M>::from_fn(|i, j| b[i][j]))
}

/// The 1-based row of `b` nearest to a combination of the others: the least distance from
/// its unit vector to the span of the other rows' unit vectors (invariant to each row's scale,
/// as `η` is). A row that is zero or not finite is the weakest at once (the first such).
/// Where rows are collinear, one of them is named, not a healthy row of small norm (a
/// gimbal-locked attitude loop's two collinear rows grow to 1e18 while the third stays 110).
/// The span is built by modified Gram–Schmidt, skipping vectors within `16 ε` of it; ties go
/// to the first row. `O(M⁴)` with fixed bounds, no allocation.
pub fn weakest_row<F: MatrixFloat, const M: usize>(b: &SMatrix<F, M, M>) -> usize {
    let mut n = [[F::ZERO; M]; M];
    for i in 0..M {
        let mut s = F::ZERO;
        for j in 0..M {
            s += b[(i, j)] * b[(i, j)];
        }
        let norm = s.sqrt();
        if !(norm.is_finite() && norm > F::ZERO) {
            return i + 1;
        }
        for j in 0..M {
            n[i][j] = b[(i, j)] / norm;
        }
    }
    let tol = F::EPSILON * F::from_f64(16.0);
    let mut weakest = 0;
    let mut smallest = F::INFINITY;
    for i in 0..M {
        let mut q = [[F::ZERO; M]; M];
        let mut k = 0;
        for (o, row) in n.iter().enumerate() {
            if o == i {
                continue;
            }
            let mut v = *row;
            // `get`, not indexing: k < M always (M − 1 other rows), which the compiler cannot
            // see, and the generated step functions are checked to contain no panic path.
            let len = project_out(q.get(..k).unwrap_or(&[]), &mut v);
            if len > tol
                && let Some(slot) = q.get_mut(k)
            {
                for j in 0..M {
                    slot[j] = v[j] / len;
                }
                k += 1;
            }
        }
        let mut r = n[i];
        let residual = project_out(q.get(..k).unwrap_or(&[]), &mut r);
        if residual < smallest {
            smallest = residual;
            weakest = i;
        }
    }
    weakest + 1
}

/// `v` less its components along the orthonormal rows `q` (one modified Gram–Schmidt step),
/// and the length of what is left.
fn project_out<F: MatrixFloat, const M: usize>(q: &[[F; M]], v: &mut [F; M]) -> F {
    for qp in q {
        let mut d = F::ZERO;
        for j in 0..M {
            d += qp[j] * v[j];
        }
        for j in 0..M {
            v[j] -= d * qp[j];
        }
    }
    let mut s = F::ZERO;
    for vj in v.iter() {
        s += *vj * *vj;
    }
    s.sqrt()
}

/// Solves `B u = r`; `Err(SingularGain { index })` when `η(B) < min_ratio` (or `B` is not
/// finite), with `index` the [`weakest_row`]; `Err(NonFiniteOutput)` if the solution
/// overflows.
pub fn solve<F: MatrixFloat, const M: usize>(
    b: &SMatrix<F, M, M>,
    r: &SVector<F, M>,
    min_ratio: F,
) -> Result<SVector<F, M>, ControlError> {
    let (ratio, x) = eliminate(b, r);
    // NaN ratios and thresholds refuse too.
    let accepted = ratio.is_finite()
        && matches!(
            ratio.partial_cmp(&min_ratio),
            Some(core::cmp::Ordering::Greater | core::cmp::Ordering::Equal)
        );
    if !accepted {
        return Err(ControlError::SingularGain {
            index: weakest_row(b),
        });
    }
    for i in 0..M {
        if !x[i].is_finite() {
            return Err(ControlError::NonFiniteOutput);
        }
    }
    Ok(x)
}

/// [`solve`] on plain arrays, for generated code: `b[j][k] = B_jk`.
pub fn solve_arrays<F: MatrixFloat, const M: usize>(
    b: &[[F; M]; M],
    r: &[F; M],
    min_ratio: F,
) -> Result<[F; M], ControlError> {
    let bm = SMatrix::<F, M, M>::from_fn(|i, j| b[i][j]);
    let rv = SVector::<F, M>::from_fn(|i, _| r[i]);
    solve(&bm, &rv, min_ratio).map(|x| core::array::from_fn(|i| x[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weakest row is a collinear one, whatever the rows' scale: at gimbal lock a ZYX
    /// attitude loop's decoupling matrix has two collinear rows of norm ~1e18 and a healthy
    /// third of norm ~110, which the smallest-norm rule named.
    #[test]
    fn weakest_row_is_a_dependent_row_not_a_small_one() {
        let b = SMatrix::<f64, 3, 3>::new(
            1.0e18, 2.0e18, 0.5e18, //
            30.0, -80.0, 70.0, //
            -2.0e18, -4.0e18, -1.0e18,
        );
        let w = weakest_row(&b);
        assert!(w == 1 || w == 3, "{w}");
        assert_eq!(
            solve(&b, &SVector::<f64, 3>::zeros(), 1e-8),
            Err(ControlError::SingularGain { index: w })
        );
        // Scaling a row changes nothing; a zero or non-finite row is named at once.
        let mut scaled = b;
        for j in 0..3 {
            scaled[(0, j)] *= 1e-30;
        }
        assert_eq!(weakest_row(&scaled), w);
        let mut zero = b;
        for j in 0..3 {
            zero[(1, j)] = 0.0;
        }
        assert_eq!(weakest_row(&zero), 2);
        let mut nan = b;
        nan[(2, 1)] = f64::NAN;
        assert_eq!(weakest_row(&nan), 3);
        // Independent rows: the row nearest the others' span.
        let c = SMatrix::<f64, 3, 3>::new(
            1.0, 0.0, 0.0, //
            0.0, 1.0, 0.0, //
            1.0, 1.0, 0.01,
        );
        assert_eq!(weakest_row(&c), 3);
    }

    #[test]
    fn solves_a_well_conditioned_system() {
        let b = [[2.0f64, 1.0], [1.0, 3.0]];
        let r = [3.0, 5.0];
        let x = solve_arrays(&b, &r, 1e-8).unwrap();
        // 2x + y = 3, x + 3y = 5 → x = 0.8, y = 1.4
        assert!((x[0] - 0.8).abs() < 1e-15 && (x[1] - 1.4).abs() < 1e-15);
    }

    #[test]
    fn pivoting_handles_a_zero_leading_entry() {
        let b = [[0.0f64, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]];
        let x = solve_arrays(&b, &[1.0, 2.0, 4.0], 1e-8).unwrap();
        assert_eq!(x, [2.0, 1.0, 2.0]);
    }

    #[test]
    fn hadamard_ratio_is_one_for_orthogonal_rows_and_scale_free() {
        let b = SMatrix::<f64, 2, 2>::new(3.0, 0.0, 0.0, 1e-6);
        assert!((hadamard_ratio(&b) - 1.0).abs() < 1e-12);
        let rot = SMatrix::<f64, 2, 2>::new(0.6, -0.8, 0.8, 0.6);
        assert!((hadamard_ratio(&rot) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn singular_and_ill_conditioned_matrices_are_refused() {
        let b = [[1.0f64, 2.0], [2.0, 4.0]];
        assert_eq!(
            solve_arrays(&b, &[1.0, 1.0], 1e-8),
            Err(ControlError::SingularGain { index: 1 })
        );
        let nearly = [[1.0f64, 1.0], [1.0, 1.0 + 1e-10]];
        assert!(matches!(
            solve_arrays(&nearly, &[1.0, 1.0], 1e-8),
            Err(ControlError::SingularGain { .. })
        ));
        assert!(solve_arrays(&nearly, &[1.0, 1.0], 1e-12).is_ok());
        let nan = [[f64::NAN, 0.0], [0.0, 1.0]];
        assert!(solve_arrays(&nan, &[1.0, 1.0], 1e-8).is_err());
    }

    #[test]
    fn f32_works() {
        let x = solve_arrays(
            &[[4.0f32, 0.0], [0.0, 2.0]],
            &[2.0, 2.0],
            default_min_ratio(),
        )
        .unwrap();
        assert_eq!(x, [0.5, 1.0]);
    }
}
