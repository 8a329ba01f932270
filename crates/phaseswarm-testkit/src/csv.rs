//! CSV files as phaseswarm writes them, read back: plain ones (run directories, `runs.csv` of a
//! reproduction) as a header and rows, and the sweep's (quoted cells) as maps from the header.

use crate::files::read;
use std::collections::HashMap;
use std::path::Path;

/// A CSV file without quoting: header and rows of cells, every row as wide as the header, the
/// file ending with a newline.
pub struct Csv {
    /// The header line.
    pub header: String,
    /// The rows, as cells.
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    /// Read `path`.
    pub fn read(path: &Path) -> Csv {
        let s = read(path);
        assert!(
            s.ends_with('\n'),
            "{} does not end with a newline",
            path.display()
        );
        let mut lines = s.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .to_string();
        let width = header.split(',').count();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.len(),
                width,
                "{} row {} has {} cells, the header {width}",
                path.display(),
                i + 1,
                r.len()
            );
        }
        Csv { header, rows }
    }

    /// The index of column `name`.
    pub fn col(&self, name: &str) -> usize {
        self.header
            .split(',')
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {}", self.header))
    }

    /// Column `name` as numbers; empty cells (inf/NaN) as infinity.
    pub fn floats(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                if r[c].is_empty() {
                    f64::INFINITY
                } else {
                    r[c].parse()
                        .unwrap_or_else(|e| panic!("{name} = {:?} is not a number: {e}", r[c]))
                }
            })
            .collect()
    }
}

/// Rows of a CSV with quoted cells as the sweep writes them
/// ([`phaseswarm_runs::sweep::records::split`]), as maps from header to cell; every row as
/// wide as the header.
pub fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let t = read(path);
    let mut lines = t.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_else(|| panic!("{} is empty", path.display()))
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            let cells = phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().cloned().zip(cells).collect()
        })
        .collect()
}

/// The number in cell `k` of a row of [`rows`].
pub fn float(row: &HashMap<String, String>, k: &str) -> f64 {
    row[k]
        .parse()
        .unwrap_or_else(|_| panic!("{k} = {:?}", row[k]))
}

/// The data rows of the file at `path` (its lines but the header; 0 when it is missing).
pub fn data_rows(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.matches('\n').count().saturating_sub(1))
        .unwrap_or(0)
}
