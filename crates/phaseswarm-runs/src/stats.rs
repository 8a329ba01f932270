//! Small statistics for reports.

/// A proportion with its 95% Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proportion {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// Lower end of the 95% interval.
    pub lo: f64,
    /// Upper end of the 95% interval.
    pub hi: f64,
}

impl Proportion {
    /// `k` of `n`, with the Wilson interval at z = 1.959964.
    pub fn wilson(k: usize, n: usize) -> Proportion {
        if n == 0 {
            return Proportion {
                k,
                n,
                lo: 0.0,
                hi: 1.0,
            };
        }
        let z = 1.959_963_984_540_054_f64;
        let nf = n as f64;
        let p = k as f64 / nf;
        let denom = 1.0 + z * z / nf;
        let centre = (p + z * z / (2.0 * nf)) / denom;
        let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
        Proportion {
            k,
            n,
            lo: (centre - half).max(0.0),
            hi: (centre + half).min(1.0),
        }
    }

    /// `k/n` as a fraction.
    pub fn rate(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.k as f64 / self.n as f64
        }
    }
}

impl std::fmt::Display for Proportion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}/{} = {:.0}% [{:.0}%, {:.0}%]",
            self.k,
            self.n,
            100.0 * self.rate(),
            100.0 * self.lo,
            100.0 * self.hi
        )
    }
}

/// Median of the values (NaN when empty).
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_reference_values() {
        // Reference: Wilson (1927) interval, e.g. 8/20 → [0.2188, 0.6134]; 0/20 → [0, 0.1611].
        let p = Proportion::wilson(8, 20);
        assert!(
            (p.lo - 0.2188).abs() < 1e-4 && (p.hi - 0.6134).abs() < 1e-4,
            "{p:?}"
        );
        let p = Proportion::wilson(0, 20);
        assert!(p.lo == 0.0 && (p.hi - 0.1611).abs() < 1e-4, "{p:?}");
        let p = Proportion::wilson(20, 20);
        assert!((p.lo - 0.8389).abs() < 1e-4 && p.hi == 1.0, "{p:?}");
    }

    #[test]
    fn median_even_odd() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
