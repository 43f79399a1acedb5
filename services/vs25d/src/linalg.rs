//! Small SVD helpers on nalgebra, with failure as `None` instead of a panic.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Relative convergence tolerance and iteration cap of every SVD here.
const SVD_EPS: f64 = 5.0 * f64::EPSILON;
const SVD_MAX_ITER: usize = 10_000;

/// Full SVD of a 3x3 matrix, a = U diag(s) V^T with s descending, by the
/// Golub-Kahan path of the dynamic SVD (nalgebra's fixed 3x3 SVD goes
/// through the eigenvectors of a^T a, which squares the conditioning and
/// costs the decomposition digits when singular values are close).
pub fn svd3(a: &Matrix3<f64>) -> Option<(Matrix3<f64>, Vector3<f64>, Matrix3<f64>)> {
    if !a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let dynamic = DMatrix::from_column_slice(3, 3, a.as_slice());
    let svd = nalgebra::SVD::try_new(dynamic, true, true, SVD_EPS, SVD_MAX_ITER)?;
    let u = svd.u?;
    let v_t = svd.v_t?;
    let u = Matrix3::from_column_slice(u.as_slice());
    let v = Matrix3::from_column_slice(v_t.as_slice()).transpose();
    let s = Vector3::from_column_slice(svd.singular_values.as_slice());
    Some((u, s, v))
}

/// Unit right null vector of `a` (the right singular vector of its smallest
/// singular value) and the ratio smallest / second-smallest singular value
/// (0 for exact data; near 1 when the null space is not one-dimensional).
/// Rows are padded with zeros up to the column count, so that the thin SVD
/// still holds the whole right basis. `None` on non-finite input, no SVD, or
/// a second-smallest singular value at rounding level (rank deficient by two
/// or more: the solution is not unique).
pub fn null_vector(a: &DMatrix<f64>) -> Option<(DVector<f64>, f64)> {
    let cols = a.ncols();
    if cols < 2 || !a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let padded = if a.nrows() < cols {
        let mut p = DMatrix::zeros(cols, cols);
        p.view_mut((0, 0), (a.nrows(), cols)).copy_from(a);
        p
    } else {
        a.clone()
    };
    let svd = nalgebra::SVD::try_new(padded, false, true, SVD_EPS, SVD_MAX_ITER)?;
    let v_t = svd.v_t?;
    let s = &svd.singular_values;
    let n = s.len();
    let (largest, second, smallest) = (s[0], s[n - 2], s[n - 1]);
    if !(largest.is_finite() && largest > 0.0) || second <= 1e-12 * largest {
        return None;
    }
    Some((v_t.row(n - 1).transpose(), smallest / second))
}
