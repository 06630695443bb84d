//! Least squares: linear (SVD of the column-scaled design matrix) and Levenberg–Marquardt, both
//! with nalgebra, both returning standard errors from the residual variance.
//!
//! The intervals assume independent residuals. Quantised CAN signals and a plant's smooth
//! errors are correlated from row to row, so the stated intervals are a lower bound on the real
//! uncertainty; the tests check the estimates against known parameters, not against the
//! intervals.

use nalgebra::{DMatrix, DVector};

use super::FitError;

/// Two-sided 95 % quantile of the normal distribution (the fits have thousands of rows).
pub const Z95: f64 = 1.959_964;

/// A solved least-squares problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Estimates, in the order of the columns.
    pub params: Vec<f64>,
    /// Standard errors.
    pub std_err: Vec<f64>,
    /// Root mean square of the residuals.
    pub residual_rms: f64,
    /// Rows used.
    pub rows: usize,
    /// Ratio of the largest to the smallest singular value after column scaling.
    pub condition: f64,
}

/// Largest condition number the fits accept: beyond it two parameters cannot be told apart.
pub const MAX_CONDITION: f64 = 1e8;

/// Solves `a·x ≈ b` for the named parameters. Columns are scaled to unit norm before the SVD,
/// so the condition number measures whether the data tell the parameters apart, not their units.
pub fn linear(a: &DMatrix<f64>, b: &DVector<f64>, names: &[&str], what: &str) -> Result<Solution, FitError> {
    let (n, p) = a.shape();
    if n <= p + 2 {
        return Err(FitError::NotExcited {
            what: what.to_string(),
            detail: format!("{n} usable rows for {p} parameters"),
        });
    }
    let mut scaled = a.clone();
    let mut scale = vec![1.0; p];
    for (j, s) in scale.iter_mut().enumerate() {
        let norm = a.column(j).norm();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(FitError::NotExcited {
                what: what.to_string(),
                detail: format!("{} has no excitation in the data (its column is zero)", names[j]),
            });
        }
        *s = norm;
        scaled.column_mut(j).scale_mut(1.0 / norm);
    }
    let svd = scaled.clone().svd(true, true);
    let sv = &svd.singular_values;
    let (smax, smin) = (sv.max(), sv.min());
    let condition = if smin > 0.0 { smax / smin } else { f64::INFINITY };
    if condition.is_nan() || condition >= MAX_CONDITION {
        // Name the parameters that the weakest direction mixes.
        let (k, _) =
            sv.iter().enumerate().fold((0, f64::INFINITY), |acc, (i, s)| if *s < acc.1 { (i, *s) } else { acc });
        let mixed: Vec<&str> = match &svd.v_t {
            Some(vt) => (0..p).filter(|&j| vt[(k, j)].abs() > 0.3).map(|j| names[j]).collect(),
            None => names.to_vec(),
        };
        return Err(FitError::NotExcited {
            what: what.to_string(),
            detail: format!(
                "the data cannot tell {} apart (condition number {condition:.3e}): the log needs more varied operation",
                mixed.join(" and ")
            ),
        });
    }
    let x_scaled =
        svd.solve(b, 0.0).map_err(|e| FitError::Numeric { what: what.to_string(), detail: e.to_string() })?;
    let residual = b - &scaled * &x_scaled;
    let dof = (n - p) as f64;
    let sigma2 = residual.norm_squared() / dof;
    let vt = svd
        .v_t
        .as_ref()
        .ok_or_else(|| FitError::Numeric { what: what.to_string(), detail: "no V from the SVD".into() })?;
    let mut std_err = Vec::with_capacity(p);
    for j in 0..p {
        // Cov(x_scaled) = σ²·V·S⁻²·Vᵀ; its diagonal, then back to the parameter's units.
        let var: f64 = (0..p).map(|k| (vt[(k, j)] / sv[k]).powi(2)).sum::<f64>() * sigma2;
        std_err.push(var.sqrt() / scale[j]);
    }
    let params: Vec<f64> = (0..p).map(|j| x_scaled[j] / scale[j]).collect();
    Ok(Solution { params, std_err, residual_rms: (residual.norm_squared() / n as f64).sqrt(), rows: n, condition })
}

/// Builds a design matrix from rows of regressors.
pub fn design(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let p = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), p, |i, j| rows[i][j])
}

/// Minimises Σ r(x)² from `x0` by Levenberg–Marquardt (Marquardt's diagonal scaling, a
/// central-difference Jacobian), keeping each parameter within `bounds`.
pub fn levenberg_marquardt(
    residuals: impl Fn(&[f64]) -> Vec<f64>,
    x0: &[f64],
    bounds: &[(f64, f64)],
    what: &str,
) -> Result<Solution, FitError> {
    let p = x0.len();
    let clamp = |x: &mut [f64]| {
        for (v, (lo, hi)) in x.iter_mut().zip(bounds) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let mut x = x0.to_vec();
    clamp(&mut x);
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut r = residuals(&x);
    let n = r.len();
    if n <= p + 2 {
        return Err(FitError::NotExcited {
            what: what.to_string(),
            detail: format!("{n} usable rows for {p} parameters"),
        });
    }
    let jacobian = |x: &[f64]| -> DMatrix<f64> {
        let mut j = DMatrix::zeros(n, p);
        for k in 0..p {
            let step = 1e-6 * x[k].abs().max(1e-6);
            let (mut up, mut down) = (x.to_vec(), x.to_vec());
            up[k] += step;
            down[k] -= step;
            let (ru, rd) = (residuals(&up), residuals(&down));
            for i in 0..n {
                j[(i, k)] = (ru[i] - rd[i]) / (2.0 * step);
            }
        }
        j
    };
    let mut lambda = 1e-3;
    let mut c = cost(&r);
    for _ in 0..200 {
        let j = jacobian(&x);
        let jtj = j.transpose() * &j;
        let g = j.transpose() * DVector::from_column_slice(&r);
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj.clone();
            for k in 0..p {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-300);
            }
            let Some(delta) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial: Vec<f64> = x.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
            clamp(&mut trial);
            let rt = residuals(&trial);
            let ct = cost(&rt);
            if ct.is_finite() && ct < c {
                let rel = (c - ct) / c.max(1e-300);
                x = trial;
                r = rt;
                c = ct;
                lambda = (lambda / 10.0).max(1e-12);
                improved = rel > 1e-12;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let j = jacobian(&x);
    let jtj = j.transpose() * &j;
    let sigma2 = c / (n - p) as f64;
    let inv = jtj.try_inverse().ok_or_else(|| FitError::NotExcited {
        what: what.to_string(),
        detail: "the residuals do not depend on every parameter (singular Jacobian)".into(),
    })?;
    let std_err = (0..p).map(|k| (inv[(k, k)] * sigma2).max(0.0).sqrt()).collect();
    let sv = j.svd(false, false).singular_values;
    let condition = sv.max() / sv.min().max(1e-300);
    Ok(Solution { params: x, std_err, residual_rms: (c / n as f64).sqrt(), rows: n, condition })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_recovers_a_line_and_refuses_collinear_columns() {
        let rows: Vec<Vec<f64>> = (0..50).map(|i| vec![1.0, f64::from(i)]).collect();
        let b = DVector::from_iterator(
            50,
            (0..50).map(|i| 3.0 + 0.5 * f64::from(i) + if i % 2 == 0 { 0.01 } else { -0.01 }),
        );
        let s = linear(&design(&rows), &b, &["a", "b"], "line").unwrap();
        assert!((s.params[0] - 3.0).abs() < 0.01 && (s.params[1] - 0.5).abs() < 1e-3, "{s:?}");
        assert!(s.std_err[1] > 0.0 && s.std_err[1] < 1e-3);
        let rows: Vec<Vec<f64>> = (0..50).map(|i| vec![f64::from(i), 2.0 * f64::from(i)]).collect();
        let e = linear(&design(&rows), &b, &["x", "y"], "collinear").unwrap_err().to_string();
        assert!(e.contains("cannot tell x and y apart"), "{e}");
    }

    #[test]
    fn levenberg_marquardt_fits_an_exponential() {
        let t: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.0 * (-t / 0.3).exp()).collect();
        let s = levenberg_marquardt(
            |x| t.iter().zip(&y).map(|(t, y)| x[0] * (-t / x[1]).exp() - y).collect(),
            &[1.0, 1.0],
            &[(0.0, 10.0), (1e-3, 10.0)],
            "exp",
        )
        .unwrap();
        assert!((s.params[0] - 2.0).abs() < 1e-6 && (s.params[1] - 0.3).abs() < 1e-6, "{s:?}");
    }
}
