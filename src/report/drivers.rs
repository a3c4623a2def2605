//! What drives an output: for every input, the Spearman rank correlation and the standardized
//! regression coefficient (SRC) of a linear fit of the output on all inputs at once, with the
//! fit's R^2. For independent inputs SRC^2 is the share of the output's variance the input
//! explains (the shares add up to R^2); R^2 well below 1 says the response is not linear and
//! the rank correlations are the better guide.

use super::stats::{rank_correlation, ranks};
use nalgebra::{DMatrix, DVector};

/// One input's influence on one output.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Driver {
    pub input: String,
    pub spearman: f64,
    pub src: f64,
    /// SRC^2, the variance share under independent inputs.
    pub variance_share: f64,
}

/// The drivers of an output, ranked by variance share (then |rho|), and the fit's R^2.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Drivers {
    pub output: String,
    pub r_squared: f64,
    pub drivers: Vec<Driver>,
}

fn standardize(v: &[f64]) -> Option<Vec<f64>> {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (s > 0.0 && s.is_finite()).then(|| v.iter().map(|x| (x - m) / s).collect())
}

/// An input of `drivers`: its name, its values (one per run) and their ranks, taken once for
/// every output it may drive.
pub struct Input {
    pub name: String,
    pub values: Vec<f64>,
    ranks: Vec<f64>,
}

impl Input {
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        let ranks = ranks(&values);
        Input {
            name: name.into(),
            values,
            ranks,
        }
    }
}

/// Drivers of `y` among `inputs`, over the rows where y and every input are finite. Constant
/// inputs (not dispersed) are left out.
pub fn drivers(output: &str, y: &[f64], inputs: &[Input]) -> Drivers {
    let rows: Vec<usize> = (0..y.len())
        .filter(|&i| y[i].is_finite() && inputs.iter().all(|x| x.values[i].is_finite()))
        .collect();
    // Every row kept: the inputs' own ranks are those of the rows.
    let all_rows = rows.len() == y.len();
    let ys: Vec<f64> = rows.iter().map(|&i| y[i]).collect();
    let mut cols = Vec::new();
    for x in inputs {
        let xs: Vec<f64> = rows.iter().map(|&i| x.values[i]).collect();
        if let Some(z) = standardize(&xs) {
            cols.push((x, xs, z));
        }
    }
    let empty = Drivers {
        output: output.into(),
        r_squared: f64::NAN,
        drivers: vec![],
    };
    let Some(zy) = standardize(&ys) else {
        return empty;
    };
    let (n, k) = (rows.len(), cols.len());
    if k == 0 || n <= k + 1 {
        return empty;
    }
    let a = DMatrix::from_fn(n, k, |i, j| cols[j].2[i]);
    let b = DVector::from_vec(zy.clone());
    // Least squares through the normal equations of standardized data (well conditioned for
    // independent inputs; k is at most a few dozen).
    let ata = a.transpose() * &a;
    let atb = a.transpose() * &b;
    let beta = ata
        .cholesky()
        .map(|c| c.solve(&atb))
        .unwrap_or_else(|| DVector::from_element(k, f64::NAN));
    let resid = &b - &a * &beta;
    let r_squared = 1.0 - resid.norm_squared() / b.norm_squared();
    // The output ranked once for every input's rank correlation.
    let ry = ranks(&ys);
    let mut drivers: Vec<Driver> = cols
        .iter()
        .enumerate()
        .map(|(j, (x, xs, _))| Driver {
            input: x.name.clone(),
            spearman: if all_rows {
                rank_correlation(&x.ranks, &ry)
            } else {
                rank_correlation(&ranks(xs), &ry)
            },
            src: beta[j],
            variance_share: beta[j] * beta[j],
        })
        .collect();
    drivers.sort_by(|a, b| {
        b.variance_share
            .total_cmp(&a.variance_share)
            .then(b.spearman.abs().total_cmp(&a.spearman.abs()))
    });
    Drivers {
        output: output.into(),
        r_squared,
        drivers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_response_is_split_by_its_coefficients() {
        // y = 3 a + 1 b + 0 c with a, b, c independent of equal spread: SRC = 3/sqrt(10),
        // 1/sqrt(10), 0 and R^2 = 1.
        let n = 2000;
        let mut s = 12345u64;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (a, b, c): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (0..n)
                .map(|_| (u(), u(), u()))
                .fold((vec![], vec![], vec![]), |mut acc, (x, y, z)| {
                    acc.0.push(x);
                    acc.1.push(y);
                    acc.2.push(z);
                    acc
                });
        let y: Vec<f64> = (0..n).map(|i| 3.0 * a[i] + b[i]).collect();
        let d = drivers(
            "y",
            &y,
            &[
                Input::new("a", a),
                Input::new("b", b),
                Input::new("c", c),
                Input::new("k", vec![1.0; n]),
            ],
        );
        assert!((d.r_squared - 1.0).abs() < 1e-9);
        assert_eq!(d.drivers.len(), 3, "the constant input is left out");
        assert_eq!(d.drivers[0].input, "a");
        // Sample correlations between a, b, c are O(1/sqrt(n)); SRC within 0.05 of theory.
        assert!((d.drivers[0].src - 3.0 / 10f64.sqrt()).abs() < 0.05);
        assert!((d.drivers[1].src - 1.0 / 10f64.sqrt()).abs() < 0.05);
        assert!(d.drivers[2].src.abs() < 0.01);
    }

    #[test]
    fn rows_left_out_are_left_out_of_the_ranks_too() {
        // y = a^3 + b / 100 over 200 rows, two of them NaN: the drivers equal those of the 198
        // rows alone (the inputs' ranks over every row would shift every rank past a NaN's).
        let n = 200;
        let a: Vec<f64> = (0..n)
            .map(|i| ((i * 37) % n) as f64 / n as f64 - 0.5)
            .collect();
        let b: Vec<f64> = (0..n)
            .map(|i| ((i * 91 + 7) % n) as f64 / n as f64)
            .collect();
        let mut y: Vec<f64> = (0..n).map(|i| a[i].powi(3) + 0.01 * b[i]).collect();
        y[3] = f64::NAN;
        y[150] = f64::NAN;
        let kept: Vec<usize> = (0..n).filter(|&i| y[i].is_finite()).collect();
        let pick = |v: &[f64]| kept.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let with_nan = drivers(
            "y",
            &y,
            &[Input::new("a", a.clone()), Input::new("b", b.clone())],
        );
        let without = drivers(
            "y",
            &pick(&y),
            &[Input::new("a", pick(&a)), Input::new("b", pick(&b))],
        );
        assert_eq!(with_nan.drivers.len(), 2);
        for (p, q) in with_nan.drivers.iter().zip(&without.drivers) {
            assert_eq!(p.input, q.input);
            assert_eq!(p.spearman.to_bits(), q.spearman.to_bits(), "{}", p.input);
            assert_eq!(p.src.to_bits(), q.src.to_bits(), "{}", p.input);
        }
        assert!(with_nan.drivers[0].spearman > 0.9, "a drives y");
    }
}
