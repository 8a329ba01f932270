//! `runs.parquet` and `summary.parquet` (feature `parquet`): the same columns as the CSV files,
//! typed — integers as INT64 (the seed as unsigned), rates, times and distances as DOUBLE,
//! `success`/`stall` as BOOLEAN, names and messages as UTF-8 strings; an empty CSV cell is null.
//! The optional fault blocks are there exactly when the CSV files have them
//! ([`super::records::FaultColumns`]).

use super::plan::Plan;
use super::records::{FAULT_TAIL, GATE_TAIL, LEAD, MESSAGE_FAILURE_TAIL, RunRecord, TAIL};
use super::summary::{
    ConfigStats, SUMMARY_FAULT_TAIL, SUMMARY_GATE_TAIL, SUMMARY_MESSAGE_FAILURE_TAIL, SUMMARY_TAIL,
};
use crate::atomic::AtomicFile;
use crate::error::{Context, Result, bail};
use parquet::basic::Compression;
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::path::Path;
use std::sync::Arc;

/// One typed column.
enum Data {
    Int(Vec<Option<i64>>),
    Unsigned(Vec<Option<u64>>),
    Float(Vec<Option<f64>>),
    Bool(Vec<Option<bool>>),
    Str(Vec<Option<String>>),
}

struct Column {
    name: String,
    data: Data,
}

impl Column {
    fn schema(&self) -> String {
        let (t, annotation) = match self.data {
            Data::Int(_) => ("INT64", ""),
            Data::Unsigned(_) => ("INT64", " (INTEGER(64, false))"),
            Data::Float(_) => ("DOUBLE", ""),
            Data::Bool(_) => ("BOOLEAN", ""),
            Data::Str(_) => ("BYTE_ARRAY", " (UTF8)"),
        };
        format!("OPTIONAL {t} {}{annotation};", self.name)
    }
}

fn levels<T: Clone>(v: &[Option<T>]) -> (Vec<T>, Vec<i16>) {
    let values = v.iter().flatten().cloned().collect();
    let def = v.iter().map(|x| i16::from(x.is_some())).collect();
    (values, def)
}

fn write(path: &Path, name: &str, columns: &[Column]) -> Result<()> {
    let message = format!(
        "message {name} {{ {} }}",
        columns
            .iter()
            .map(Column::schema)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let schema = Arc::new(parse_message_type(&message).context("parquet schema")?);
    let props = Arc::new(
        WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_created_by(format!("phaseswarm {}", env!("CARGO_PKG_VERSION")))
            .build(),
    );
    let mut file = AtomicFile::create(path)?;
    {
        let mut writer = SerializedFileWriter::new(file.writer(), schema, props)
            .with_context(|| format!("cannot write {}", path.display()))?;
        let mut rg = writer.next_row_group()?;
        let mut k = 0;
        while let Some(mut col) = rg.next_column()? {
            let c = &columns[k];
            k += 1;
            match (col.untyped(), &c.data) {
                (ColumnWriter::Int64ColumnWriter(w), Data::Int(v)) => {
                    let (vals, def) = levels(v);
                    w.write_batch(&vals, Some(&def), None)?;
                }
                (ColumnWriter::Int64ColumnWriter(w), Data::Unsigned(v)) => {
                    let (vals, def) = levels(v);
                    // Parquet keeps unsigned integers in INT64's bits.
                    let vals: Vec<i64> = vals.into_iter().map(|x| x as i64).collect();
                    w.write_batch(&vals, Some(&def), None)?;
                }
                (ColumnWriter::DoubleColumnWriter(w), Data::Float(v)) => {
                    let (vals, def) = levels(v);
                    w.write_batch(&vals, Some(&def), None)?;
                }
                (ColumnWriter::BoolColumnWriter(w), Data::Bool(v)) => {
                    let (vals, def) = levels(v);
                    w.write_batch(&vals, Some(&def), None)?;
                }
                (ColumnWriter::ByteArrayColumnWriter(w), Data::Str(v)) => {
                    let (vals, def) = levels(v);
                    let vals: Vec<ByteArray> = vals
                        .into_iter()
                        .map(|s| ByteArray::from(s.as_str()))
                        .collect();
                    w.write_batch(&vals, Some(&def), None)?;
                }
                _ => bail!("parquet column {} has an unexpected type", c.name),
            }
            col.close()?;
        }
        rg.close()?;
        writer
            .close()
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    file.commit()
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Typed configuration columns from their cells.
fn config_columns(plan: &Plan, cells: &[Vec<String>]) -> Vec<Column> {
    plan.columns
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let kind = super::file::kind_of(name);
            let col = cells.iter().map(|row| row[i].as_str());
            let data = match kind {
                Some(
                    super::file::Kind::Method
                    | super::file::Kind::Fault
                    | super::file::Kind::Numerics
                    | super::file::Kind::Leader,
                ) => Data::Str(col.map(|s| Some(s.to_string())).collect()),
                Some(super::file::Kind::Count) => Data::Int(col.map(|s| s.parse().ok()).collect()),
                _ => Data::Float(col.map(|s| s.parse().ok()).collect()),
            };
            Column {
                name: name.clone(),
                data,
            }
        })
        .collect()
}

/// Write `runs.parquet`: the columns of `runs.csv`, in the same order.
pub fn write_runs(path: &Path, plan: &Plan, recs: &[&RunRecord]) -> Result<()> {
    let ints =
        |f: &dyn Fn(&RunRecord) -> Option<i64>| Data::Int(recs.iter().map(|r| f(r)).collect());
    let floats =
        |f: &dyn Fn(&RunRecord) -> Option<f64>| Data::Float(recs.iter().map(|r| f(r)).collect());
    let strs =
        |f: &dyn Fn(&RunRecord) -> Option<String>| Data::Str(recs.iter().map(|r| f(r)).collect());
    let bools =
        |f: &dyn Fn(&RunRecord) -> Option<bool>| Data::Bool(recs.iter().map(|r| f(r)).collect());
    let mut cols = vec![
        Column {
            name: LEAD[0].into(),
            data: ints(&|r| Some(r.run as i64)),
        },
        Column {
            name: LEAD[1].into(),
            data: ints(&|r| Some(r.config as i64)),
        },
        Column {
            name: LEAD[2].into(),
            data: ints(&|r| Some(r.replicate as i64)),
        },
        Column {
            name: LEAD[3].into(),
            data: Data::Unsigned(recs.iter().map(|r| Some(r.seed)).collect()),
        },
    ];
    let cells: Vec<Vec<String>> = recs.iter().map(|r| r.labels.clone()).collect();
    cols.extend(config_columns(plan, &cells));
    let m = |r: &RunRecord| r.metrics.clone();
    let tail: Vec<Data> = vec![
        strs(&|r| Some(r.status.name().to_string())),
        strs(&|r| (!r.error.is_empty()).then(|| r.error.clone())),
        bools(&|r| m(r).map(|m| m.success_time.is_some())),
        bools(&|r| m(r).map(|m| m.stall_time.is_some())),
        floats(&|r| m(r).and_then(|m| m.success_time)),
        floats(&|r| m(r).and_then(|m| m.stall_time)),
        floats(&|r| m(r).and_then(|m| finite(m.min_pair_distance))),
        floats(&|r| m(r).and_then(|m| finite(m.min_pair_distance_time))),
        floats(&|r| m(r).and_then(|m| finite(m.min_obstacle_clearance))),
        floats(&|r| m(r).and_then(|m| finite(m.min_obstacle_clearance_time))),
        floats(&|r| m(r).and_then(|m| finite(m.final_center_distance))),
        ints(&|r| m(r).map(|m| m.qp_relaxed_count as i64)),
        floats(&|r| m(r).and_then(|m| finite(m.max_relaxation))),
        ints(&|r| m(r).map(|m| m.steps as i64)),
        strs(&|r| m(r).map(|m| m.termination)),
        strs(&|r| m(r).map(|m| m.ended)),
        floats(&|r| m(r).and_then(|m| finite(m.simulated_s))),
        ints(&|r| m(r).map(|m| m.final_components as i64)),
        ints(&|r| m(r).map(|m| m.max_components as i64)),
        ints(&|r| m(r).map(|m| m.robots_in_target as i64)),
        bools(&|r| m(r).map(|m| m.arrived_and_stayed)),
        strs(&|r| m(r).map(|m| m.failure_mode)),
        floats(&|r| m(r).and_then(|m| finite(m.end_followers_ahead_share))),
        floats(&|r| m(r).and_then(|m| finite(m.end_leader_blocked_share))),
        floats(&|r| m(r).and_then(|m| finite(m.constriction_width))),
        strs(&|r| m(r).map(|m| m.scenario)),
        floats(&|r| Some(r.wall_clock_s)),
    ];
    assert_eq!(tail.len(), TAIL.len(), "one column of data per TAIL name");
    cols.extend(TAIL.iter().zip(tail).map(|(n, data)| Column {
        name: (*n).into(),
        data,
    }));
    let mut extra: Vec<(&str, Data)> = Vec::new();
    if plan.fault_columns.limit {
        let data = [
            ints(&|r| Some(r.metrics.as_ref()?.input_limited_count? as i64)),
            ints(&|r| Some(r.metrics.as_ref()?.limit_relaxed_count? as i64)),
        ];
        extra.extend(FAULT_TAIL.into_iter().zip(data));
    }
    if plan.fault_columns.messages_failures {
        let f = |r: &RunRecord| r.metrics.as_ref().and_then(|m| m.faults.clone());
        let data = [
            strs(&|r| f(r).map(|f| f.success_rule)),
            ints(&|r| f(r).map(|f| f.report.robots_failed as i64)),
            floats(&|r| f(r).and_then(|f| f.report.first_failure_time)),
            floats(&|r| f(r).and_then(|f| f.report.leader_failed_time)),
            ints(&|r| f(r).and_then(|f| f.report.robots_cut_off.map(|k| k as i64))),
            ints(&|r| f(r).map(|f| f.report.messages_due as i64)),
            ints(&|r| f(r).map(|f| f.report.messages_lost as i64)),
            floats(&|r| f(r).and_then(|f| f.report.message_loss_fraction)),
            ints(&|r| f(r).map(|f| f.report.phase_age_max as i64)),
            floats(&|r| f(r).and_then(|f| f.report.phase_age_mean)),
            floats(&|r| f(r).and_then(|f| f.report.phase_unknown_fraction)),
            strs(&|r| f(r).and_then(|f| f.failure_cause)),
        ];
        extra.extend(MESSAGE_FAILURE_TAIL.into_iter().zip(data));
    }
    if plan.fault_columns.gate {
        let g = |r: &RunRecord| r.metrics.as_ref().and_then(|m| m.gate);
        let data = [
            ints(&|r| g(r).map(|g| g.crossed as i64)),
            floats(&|r| g(r).and_then(|g| g.first_time)),
            floats(&|r| g(r).and_then(|g| g.last_time)),
            floats(&|r| g(r).and_then(|g| g.flow)),
            floats(&|r| g(r).and_then(|g| g.speed)),
            ints(&|r| g(r).map(|g| g.lanes as i64)),
            floats(&|r| g(r).and_then(|g| g.bound)),
        ];
        extra.extend(GATE_TAIL.into_iter().zip(data));
    }
    cols.extend(extra.into_iter().map(|(n, data)| Column {
        name: n.into(),
        data,
    }));
    write(path, "runs", &cols)
}

/// Write `summary.parquet`: the columns of `summary.csv`, in the same order.
pub fn write_summary(path: &Path, plan: &Plan, stats: &[ConfigStats]) -> Result<()> {
    let ints =
        |f: &dyn Fn(&ConfigStats) -> i64| Data::Int(stats.iter().map(|s| Some(f(s))).collect());
    let floats =
        |f: &dyn Fn(&ConfigStats) -> f64| Data::Float(stats.iter().map(|s| finite(f(s))).collect());
    let rate = |f: &dyn Fn(&ConfigStats) -> crate::stats::Proportion, part: u8| {
        Data::Float(
            stats
                .iter()
                .map(|s| {
                    let p = f(s);
                    (p.n > 0).then_some(match part {
                        0 => p.rate(),
                        1 => p.lo,
                        _ => p.hi,
                    })
                })
                .collect(),
        )
    };
    let mut cols = vec![Column {
        name: "config".into(),
        data: ints(&|s| s.config as i64),
    }];
    let cells: Vec<Vec<String>> = stats.iter().map(|s| s.labels.clone()).collect();
    cols.extend(config_columns(plan, &cells));
    let tail: Vec<Data> = vec![
        ints(&|s| s.runs as i64),
        ints(&|s| s.errors as i64),
        ints(&|s| s.non_finite as i64),
        ints(&|s| s.decided as i64),
        floats(&|s| s.simulated_s_mean),
        ints(&|s| s.success.n as i64),
        ints(&|s| s.success.k as i64),
        rate(&|s| s.success, 0),
        rate(&|s| s.success, 1),
        rate(&|s| s.success, 2),
        ints(&|s| s.stall.k as i64),
        rate(&|s| s.stall, 0),
        rate(&|s| s.stall, 1),
        rate(&|s| s.stall, 2),
        ints(&|s| s.split.k as i64),
        rate(&|s| s.split, 0),
        rate(&|s| s.split, 1),
        rate(&|s| s.split, 2),
        floats(&|s| s.success_time_median),
        floats(&|s| s.success_time_q1),
        floats(&|s| s.success_time_q3),
        floats(&|s| s.success_time_q3 - s.success_time_q1),
        floats(&|s| s.min_pair_distance),
        floats(&|s| s.min_obstacle_clearance),
        ints(&|s| s.qp_relaxed_count as i64),
        ints(&|s| s.qp_relaxed_runs as i64),
        ints(&|s| s.deadlock.k as i64),
        rate(&|s| s.deadlock, 0),
        rate(&|s| s.deadlock, 1),
        rate(&|s| s.deadlock, 2),
        ints(&|s| s.below_rs.k as i64),
        rate(&|s| s.below_rs, 0),
    ];
    let mut tail = tail;
    for k in 0..7 {
        let p = move |s: &ConfigStats| {
            if k == 0 { s.arrived } else { s.modes[k - 1] }
        };
        tail.push(ints(&|s| p(s).k as i64));
        tail.push(rate(&p, 0));
        tail.push(rate(&p, 1));
        tail.push(rate(&p, 2));
    }
    assert_eq!(
        tail.len(),
        SUMMARY_TAIL.len(),
        "one column of data per SUMMARY_TAIL name"
    );
    cols.extend(SUMMARY_TAIL.iter().zip(tail).map(|(n, data)| Column {
        name: (*n).into(),
        data,
    }));
    let mut extra: Vec<(&str, Data)> = Vec::new();
    if plan.fault_columns.limit {
        let data = [
            ints(&|s| s.input_limited_count as i64),
            ints(&|s| s.limit_relaxed_count as i64),
        ];
        extra.extend(SUMMARY_FAULT_TAIL.into_iter().zip(data));
    }
    if plan.fault_columns.messages_failures {
        let rule = stats
            .iter()
            .map(|s| Some(s.faults.success_rule.clone()).filter(|r| !r.is_empty()));
        let data = [
            Data::Str(rule.collect()),
            floats(&|s| s.faults.robots_failed_mean),
            floats(&|s| s.faults.message_loss_fraction),
            floats(&|s| s.faults.phase_age_max),
            floats(&|s| s.faults.phase_age_mean),
            floats(&|s| s.faults.phase_unknown_fraction),
            floats(&|s| s.faults.cut_off_runs),
        ];
        extra.extend(SUMMARY_MESSAGE_FAILURE_TAIL.into_iter().zip(data));
    }
    if plan.fault_columns.gate {
        let data = [
            floats(&|s| s.gate.crossed_mean),
            floats(&|s| s.gate.flow_median),
            floats(&|s| s.gate.speed_median),
            floats(&|s| s.gate.bound_median),
            floats(&|s| s.gate.efficiency_median),
        ];
        extra.extend(SUMMARY_GATE_TAIL.into_iter().zip(data));
    }
    cols.extend(extra.into_iter().map(|(n, data)| Column {
        name: n.into(),
        data,
    }));
    write(path, "summary", &cols)
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};

    #[test]
    fn columns_are_typed_and_nullable() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let cols = vec![
            Column {
                name: "a".into(),
                data: Data::Int(vec![Some(1), None, Some(3)]),
            },
            Column {
                name: "seed".into(),
                data: Data::Unsigned(vec![Some(u64::MAX), Some(0), Some(5)]),
            },
            Column {
                name: "x".into(),
                data: Data::Float(vec![None, Some(0.5), Some(1.0)]),
            },
            Column {
                name: "ok".into(),
                data: Data::Bool(vec![Some(true), Some(false), None]),
            },
            Column {
                name: "s".into(),
                data: Data::Str(vec![Some("cbf, cos".into()), None, Some("ü".into())]),
            },
        ];
        write(&path, "t", &cols).unwrap();
        let r = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
        assert_eq!(r.metadata().file_metadata().num_rows(), 3);
        let rows: Vec<String> = r
            .get_row_iter(None)
            .unwrap()
            .map(|row| row.unwrap().to_string())
            .collect();
        assert!(
            rows[0].contains("a: 1") && rows[0].contains("\"cbf, cos\""),
            "{rows:?}"
        );
        assert!(rows[0].contains(&u64::MAX.to_string()), "{rows:?}");
        assert!(
            rows[1].contains("a: null") && rows[1].contains("x: 0.5"),
            "{rows:?}"
        );
    }
}
