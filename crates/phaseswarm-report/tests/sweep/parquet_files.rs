//! The Parquet outputs (feature `parquet`): the same rows and fault columns as the CSV files.

use super::*;
use tempfile::TempDir;

#[test]
fn parquet_files_hold_the_csv_rows() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("p");
    let parquet = Flags {
        parquet: true,
        ..Flags::default()
    };
    ok_sweep(&fixture("errors.toml"), &dir, parquet);
    for (f, n) in [("runs.parquet", 8), ("summary.parquet", 4)] {
        let r = SerializedFileReader::new(fs::File::open(dir.join(f)).unwrap()).unwrap();
        assert_eq!(r.metadata().file_metadata().num_rows(), n, "{f}");
    }
    let r = SerializedFileReader::new(fs::File::open(dir.join("runs.parquet")).unwrap()).unwrap();
    let first = r
        .get_row_iter(None)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .to_string();
    assert!(
        first.contains("method: \"cbf-cos\"") && first.contains("success: true"),
        "{first}"
    );
    parquet_matches_csv(&dir.join("runs.parquet"), &dir.join("runs.csv"));
    parquet_matches_csv(&dir.join("summary.parquet"), &dir.join("summary.csv"));
}

/// A sweep with every optional fault block (input limit; lost messages and a failed robot):
/// `runs.parquet` and `summary.parquet` have the columns of the CSV files, in their order, and
/// the same values.
#[test]
fn parquet_files_have_the_fault_columns_of_the_csv_files() {
    let tmp = TempDir::new().unwrap();
    let dir = tmp.path().join("f");
    let parquet = Flags {
        parquet: true,
        ..Flags::default()
    };
    ok_sweep(&fixture("faults.toml"), &dir, parquet);
    let header = read(&dir.join("runs.csv"));
    for c in ["input_limited_count", "messages_lost", "failure_cause"] {
        assert!(header.lines().next().unwrap().contains(c), "{c}");
    }
    let summary = read(&dir.join("summary.csv"));
    for c in ["input_limited_count", "robots_failed_mean", "success_rule"] {
        assert!(summary.lines().next().unwrap().contains(c), "{c}");
    }
    parquet_matches_csv(&dir.join("runs.parquet"), &dir.join("runs.csv"));
    parquet_matches_csv(&dir.join("summary.parquet"), &dir.join("summary.csv"));
}

/// Every row of the Parquet file is the CSV file's row: the same column names in the same
/// order; null for an empty cell; integers, strings and flags (`1`/`0`) equal; doubles equal
/// to the cell read as a number.
fn parquet_matches_csv(parquet_path: &Path, csv_path: &Path) {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let csv = read(csv_path);
    let mut lines = csv.lines();
    let cells = |l: &str| phaseswarm_runs::sweep::records::split(l).expect("a CSV row");
    let header = cells(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(cells).collect();
    let r = SerializedFileReader::new(fs::File::open(parquet_path).unwrap()).unwrap();
    let got: Vec<_> = r
        .get_row_iter(None)
        .unwrap()
        .map(|row| row.unwrap())
        .collect();
    assert_eq!(got.len(), rows.len(), "{}", parquet_path.display());
    for (k, (row, cells)) in got.iter().zip(&rows).enumerate() {
        let names: Vec<&String> = row.get_column_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            header.iter().collect::<Vec<_>>(),
            "{}",
            parquet_path.display()
        );
        for ((name, field), cell) in row.get_column_iter().zip(cells) {
            let at = format!("{} row {k} column {name}", parquet_path.display());
            match field {
                Field::Null => assert!(cell.is_empty(), "{at}: null against {cell:?}"),
                Field::Long(v) => assert_eq!(v.to_string(), *cell, "{at}"),
                Field::ULong(v) => assert_eq!(v.to_string(), *cell, "{at}"),
                Field::Str(v) => assert_eq!(v, cell, "{at}"),
                Field::Bool(v) => assert_eq!(if *v { "1" } else { "0" }, cell, "{at}"),
                Field::Double(v) => {
                    let c: f64 = cell.parse().unwrap_or_else(|_| panic!("{at}: {cell:?}"));
                    assert_eq!(v.to_bits(), c.to_bits(), "{at}");
                }
                other => panic!("{at}: unexpected field {other:?}"),
            }
        }
    }
}
