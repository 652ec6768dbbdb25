//! Descriptive statistics and the paired test the experiments report.

/// Mean, quartiles and extremes of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Describe {
    pub n: usize,
    pub mean: f64,
    pub median: f64,
    pub q1: f64,
    pub q3: f64,
    pub min: f64,
    pub max: f64,
}

/// The `p`-quantile of sorted values, by linear interpolation between order statistics.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let position = p.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let low = position.floor() as usize;
    let high = position.ceil() as usize;
    sorted[low] + (sorted[high] - sorted[low]) * (position - low as f64)
}

/// The `p`-quantile of the finite ones among `values`, in any order; `None` if there is
/// none (a figure a repeat or an episode could not give is left out, not counted as 0).
pub fn finite_quantile(values: impl IntoIterator<Item = f64>, p: f64) -> Option<f64> {
    let mut sorted: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    Some(quantile(&sorted, p))
}

pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

pub fn describe(values: &[f64]) -> Describe {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    Describe {
        n: sorted.len(),
        mean: mean(&sorted),
        median: quantile(&sorted, 0.5),
        q1: quantile(&sorted, 0.25),
        q3: quantile(&sorted, 0.75),
        min: sorted.first().copied().unwrap_or(f64::NAN),
        max: sorted.last().copied().unwrap_or(f64::NAN),
    }
}

/// The Wilcoxon signed-rank test of paired samples `a` and `b` (is `a − b` centred on 0?).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedRank {
    /// Pairs with a non-zero difference.
    pub n: usize,
    /// The sum of the ranks of the positive differences.
    pub w_plus: f64,
    /// The normal approximation's z (with the tie correction).
    pub z: f64,
    /// The two-sided p-value of that approximation.
    pub p: f64,
}

/// Zero differences are dropped; tied absolute differences share their mean rank.
pub fn signed_rank(a: &[f64], b: &[f64]) -> SignedRank {
    let mut differences: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .filter(|d| *d != 0.0)
        .collect();
    differences.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
    let n = differences.len();
    let (mut w_plus, mut tie_term) = (0.0, 0.0);
    let mut i = 0;
    while i < n {
        let mut j = i;
        while j + 1 < n && differences[j + 1].abs() == differences[i].abs() {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        let ties = (j - i + 1) as f64;
        tie_term += ties * ties * ties - ties;
        w_plus += differences[i..=j].iter().filter(|d| **d > 0.0).count() as f64 * rank;
        i = j + 1;
    }
    let nf = n as f64;
    let expected = nf * (nf + 1.0) / 4.0;
    let variance = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term / 48.0;
    let z = if variance > 0.0 {
        (w_plus - expected) / variance.sqrt()
    } else {
        0.0
    };
    SignedRank {
        n,
        w_plus,
        z,
        p: if n == 0 {
            1.0
        } else {
            erfc(z.abs() / 2f64.sqrt())
        },
    }
}

/// The complementary error function (Numerical Recipes' erfcc, relative error < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quartiles_of_a_known_sample() {
        let d = describe(&[5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!(
            (d.min, d.q1, d.median, d.q3, d.max),
            (1.0, 2.0, 3.0, 4.0, 5.0)
        );
        assert_eq!(d.mean, 3.0);
    }

    #[test]
    fn erfc_matches_known_values() {
        assert!((erfc(0.0) - 1.0).abs() < 1e-7);
        assert!((erfc(1.0) - 0.157_299_207).abs() < 1e-7);
        assert!((erfc(-1.0) - 1.842_700_793).abs() < 1e-7);
    }

    #[test]
    fn signed_rank_sees_a_consistent_shift_and_not_noise() {
        let a: Vec<f64> = (0..30).map(|i| i as f64).collect();
        let shifted: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, x)| x + 1.0 + (i % 3) as f64)
            .collect();
        let test = signed_rank(&shifted, &a);
        assert_eq!(test.w_plus, (30 * 31 / 2) as f64);
        assert!(test.p < 1e-5, "{test:?}");
        let alternating: Vec<f64> = a
            .iter()
            .enumerate()
            .map(|(i, x)| if i % 2 == 0 { x + 1.0 } else { x - 1.0 })
            .collect();
        assert!(signed_rank(&alternating, &a).p > 0.5);
        assert_eq!(signed_rank(&a, &a).p, 1.0);
    }
}
