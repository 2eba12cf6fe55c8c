//! Orthogonal arrays for matrix experiments (Taguchi's L-arrays).
//!
//! The two- and three-level arrays are built from linear forms over GF(2) and GF(3) in the
//! column order of Taguchi's tables (L4, L8, L9 and L16 match the published tables row by
//! row); L18 is Taguchi's mixed 2¹×3⁷ table. Levels are 0-based here and 1-based in reports.

/// An orthogonal array: `rows[r][c]` is the level (0-based) of column `c` in run `r`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OrthogonalArray {
    /// Its name, such as `L9`.
    pub name: &'static str,
    /// The number of levels of each column.
    pub levels: Vec<usize>,
    /// The runs.
    pub rows: Vec<Vec<usize>>,
}

/// Taguchi's L18 (2¹ × 3⁷), 1-based levels.
const L18: [[usize; 8]; 18] = [
    [1, 1, 1, 1, 1, 1, 1, 1],
    [1, 1, 2, 2, 2, 2, 2, 2],
    [1, 1, 3, 3, 3, 3, 3, 3],
    [1, 2, 1, 1, 2, 2, 3, 3],
    [1, 2, 2, 2, 3, 3, 1, 1],
    [1, 2, 3, 3, 1, 1, 2, 2],
    [1, 3, 1, 2, 1, 3, 2, 3],
    [1, 3, 2, 3, 2, 1, 3, 1],
    [1, 3, 3, 1, 3, 2, 1, 2],
    [2, 1, 1, 3, 3, 2, 2, 1],
    [2, 1, 2, 1, 1, 3, 3, 2],
    [2, 1, 3, 2, 2, 1, 1, 3],
    [2, 2, 1, 2, 3, 1, 3, 2],
    [2, 2, 2, 3, 1, 2, 1, 3],
    [2, 2, 3, 1, 2, 3, 2, 1],
    [2, 3, 1, 3, 2, 3, 1, 2],
    [2, 3, 2, 1, 3, 1, 2, 3],
    [2, 3, 3, 2, 1, 2, 3, 1],
];

/// A two-level array over `bits` basic factors: column `c` (1-based) is the XOR of the basic
/// factors whose bits are set in `c`, so columns 1, 2, 4, 8 are the basic ones.
fn two_level(name: &'static str, bits: u32) -> OrthogonalArray {
    let n = 1usize << bits;
    let columns = n - 1;
    let rows = (0..n)
        .map(|r| {
            (1..=columns)
                .map(|c| {
                    let mut v = 0;
                    for b in 0..bits {
                        // bit b of c (from the bottom) selects row bit b from the top:
                        // column 1 is the slowest-varying basic factor.
                        if c >> b & 1 == 1 {
                            v ^= r >> (bits - 1 - b) & 1;
                        }
                    }
                    v
                })
                .collect()
        })
        .collect();
    OrthogonalArray {
        name,
        levels: vec![2; columns],
        rows,
    }
}

/// A `p`-level array (p prime) from linear forms `Σ coef_k x_k mod p` over the rows
/// `x ∈ GF(p)^k` in lexicographic order.
fn linear(name: &'static str, p: usize, basic: usize, forms: &[&[usize]]) -> OrthogonalArray {
    let n = p.pow(basic as u32);
    let rows = (0..n)
        .map(|r| {
            let digits: Vec<usize> = (0..basic)
                .map(|k| r / p.pow((basic - 1 - k) as u32) % p)
                .collect();
            forms
                .iter()
                .map(|f| f.iter().zip(&digits).map(|(c, d)| c * d).sum::<usize>() % p)
                .collect()
        })
        .collect();
    OrthogonalArray {
        name,
        levels: vec![p; forms.len()],
        rows,
    }
}

/// The names of the arrays [`OrthogonalArray::standard`] knows.
pub const STANDARD_ARRAYS: [&str; 7] = ["L4", "L8", "L9", "L16", "L18", "L25", "L27"];

impl OrthogonalArray {
    /// A standard array by name (`L4`, `L8`, `L9`, `L16`, `L18`, `L25`, `L27`; case
    /// insensitive), or `None`.
    #[must_use]
    pub fn standard(name: &str) -> Option<Self> {
        Some(match name.to_ascii_uppercase().as_str() {
            "L4" => two_level("L4", 2),
            "L8" => two_level("L8", 3),
            "L16" => two_level("L16", 4),
            "L9" => linear("L9", 3, 2, &[&[1, 0], &[0, 1], &[1, 1], &[2, 1]]),
            "L25" => linear(
                "L25",
                5,
                2,
                &[&[1, 0], &[0, 1], &[1, 1], &[2, 1], &[3, 1], &[4, 1]],
            ),
            "L27" => linear(
                "L27",
                3,
                3,
                &[
                    &[1, 0, 0],
                    &[0, 1, 0],
                    &[1, 1, 0],
                    &[2, 1, 0],
                    &[0, 0, 1],
                    &[1, 0, 1],
                    &[2, 0, 1],
                    &[0, 1, 1],
                    &[1, 1, 1],
                    &[2, 1, 1],
                    &[0, 2, 1],
                    &[1, 2, 1],
                    &[2, 2, 1],
                ],
            ),
            "L18" => OrthogonalArray {
                name: "L18",
                levels: [2, 3, 3, 3, 3, 3, 3, 3].to_vec(),
                rows: L18
                    .iter()
                    .map(|r| r.iter().map(|v| v - 1).collect())
                    .collect(),
            },
            _ => return None,
        })
    }

    /// Number of runs.
    #[must_use]
    pub fn runs(&self) -> usize {
        self.rows.len()
    }

    /// Number of columns.
    #[must_use]
    pub fn columns(&self) -> usize {
        self.levels.len()
    }

    /// Whether every pair of columns holds every combination of their levels equally often
    /// (strength 2), and every column every level equally often.
    #[must_use]
    pub fn is_orthogonal(&self) -> bool {
        let n = self.runs();
        for a in 0..self.columns() {
            let la = self.levels[a];
            if !n.is_multiple_of(la) {
                return false;
            }
            for level in 0..la {
                if self.rows.iter().filter(|r| r[a] == level).count() != n / la {
                    return false;
                }
            }
            for b in a + 1..self.columns() {
                let lb = self.levels[b];
                if !n.is_multiple_of(la * lb) {
                    return false;
                }
                let mut counts = vec![0usize; la * lb];
                for r in &self.rows {
                    counts[r[a] * lb + r[b]] += 1;
                }
                if counts.iter().any(|&c| c != n / (la * lb)) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_standard_array_is_orthogonal() {
        for name in STANDARD_ARRAYS {
            let a = OrthogonalArray::standard(name).unwrap();
            assert!(a.is_orthogonal(), "{name}");
            let expected_runs: usize = name[1..].parse().unwrap();
            assert_eq!(a.runs(), expected_runs, "{name}");
        }
        assert!(OrthogonalArray::standard("L7").is_none());
    }

    /// L4, L8 and L9 row by row as published (1-based).
    #[test]
    fn arrays_match_taguchis_tables() {
        let one_based = |a: &OrthogonalArray| -> Vec<Vec<usize>> {
            a.rows
                .iter()
                .map(|r| r.iter().map(|v| v + 1).collect())
                .collect()
        };
        assert_eq!(
            one_based(&OrthogonalArray::standard("L4").unwrap()),
            [[1, 1, 1], [1, 2, 2], [2, 1, 2], [2, 2, 1]]
        );
        assert_eq!(
            one_based(&OrthogonalArray::standard("L8").unwrap()),
            [
                [1, 1, 1, 1, 1, 1, 1],
                [1, 1, 1, 2, 2, 2, 2],
                [1, 2, 2, 1, 1, 2, 2],
                [1, 2, 2, 2, 2, 1, 1],
                [2, 1, 2, 1, 2, 1, 2],
                [2, 1, 2, 2, 1, 2, 1],
                [2, 2, 1, 1, 2, 2, 1],
                [2, 2, 1, 2, 1, 1, 2],
            ]
        );
        assert_eq!(
            one_based(&OrthogonalArray::standard("L9").unwrap()),
            [
                [1, 1, 1, 1],
                [1, 2, 2, 2],
                [1, 3, 3, 3],
                [2, 1, 2, 3],
                [2, 2, 3, 1],
                [2, 3, 1, 2],
                [3, 1, 3, 2],
                [3, 2, 1, 3],
                [3, 3, 2, 1],
            ]
        );
    }

    #[test]
    fn a_broken_array_is_not_orthogonal() {
        let mut a = OrthogonalArray::standard("L9").unwrap();
        a.rows[0][1] = 1;
        assert!(!a.is_orthogonal());
    }
}
