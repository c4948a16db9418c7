//! Tidy result rows (DESIGN §6): `table,model,representation,codec,setting,metric,value`.

use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// One measured number.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The experiment's table name, e.g. `table3`.
    pub table: String,
    /// Model name.
    pub model: String,
    /// Representation: `btf`, `fbtf`, `fbtf-vdim`, `fbtf-filled`, `fbtf-visible`, …
    pub representation: String,
    /// Codec name (empty when none).
    pub codec: String,
    /// `key=value` pairs joined by `;` (empty when none).
    pub setting: String,
    /// Metric name: `bytes`, `de_mean`, `seconds`, …
    pub metric: String,
    /// The value (seconds, bytes, ΔE, …).
    pub value: f64,
}

/// The CSV header.
pub const HEADER: &str = "table,model,representation,codec,setting,metric,value";

/// Formats a value with the shortest representation that reads back exactly.
pub fn format_value(v: f64) -> String {
    if v.is_finite() && v == v.trunc() && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

/// All rows as a CSV document with header.
pub fn to_csv(rows: &[Row]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(HEADER.split(','))?;
    for r in rows {
        let value = format_value(r.value);
        w.write_record([
            &r.table,
            &r.model,
            &r.representation,
            &r.codec,
            &r.setting,
            &r.metric,
            &value,
        ])?;
    }
    Ok(String::from_utf8(
        w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?,
    )?)
}

/// Parses a CSV document written by [`to_csv`].
pub fn from_csv(text: &str) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    for (k, record) in reader.records().enumerate() {
        let rec = record?;
        let get = |i: usize| rec.get(i).unwrap_or_default().to_string();
        let value = get(6)
            .parse()
            .with_context(|| format!("row {}: value {:?} is not a number", k + 2, get(6)))?;
        rows.push(Row {
            table: get(0),
            model: get(1),
            representation: get(2),
            codec: get(3),
            setting: get(4),
            metric: get(5),
            value,
        });
    }
    Ok(rows)
}

/// Writes `contents` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create folder {}", dir.display()))?;
    }
    let tmp = path.with_extension(format!("{}.tmp", std::process::id()));
    std::fs::write(&tmp, contents).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} into place", path.display()))?;
    Ok(())
}

/// A Markdown pivot table: one line per (model, representation, codec, setting), one column per
/// metric, in first-seen order.
pub fn markdown_table(rows: &[Row]) -> String {
    let mut metrics: Vec<&str> = Vec::new();
    let mut keys: Vec<(&str, &str, &str, &str)> = Vec::new();
    for r in rows {
        if !metrics.contains(&r.metric.as_str()) {
            metrics.push(&r.metric);
        }
        let k = (
            r.model.as_str(),
            r.representation.as_str(),
            r.codec.as_str(),
            r.setting.as_str(),
        );
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut out = String::from("| model | representation | codec | setting |");
    for m in &metrics {
        let _ = write!(out, " {m} |");
    }
    out.push_str("\n| --- | --- | --- | --- |");
    for _ in &metrics {
        out.push_str(" ---: |");
    }
    out.push('\n');
    for k in &keys {
        let _ = write!(out, "| {} | {} | {} | {} |", k.0, k.1, k.2, k.3);
        for m in &metrics {
            let v = rows.iter().find(|r| {
                (
                    r.model.as_str(),
                    r.representation.as_str(),
                    r.codec.as_str(),
                    r.setting.as_str(),
                ) == *k
                    && r.metric == *m
            });
            match v {
                Some(r) => {
                    let _ = write!(out, " {} |", pretty(r.value));
                }
                None => out.push_str(" |"),
            }
        }
        out.push('\n');
    }
    out
}

fn pretty(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e12 {
        format!("{}", v as i64)
    } else if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.4}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip_with_quotes_and_separators() {
        let r = Row {
            table: "t".into(),
            model: "button".into(),
            representation: "fbtf".into(),
            codec: "png".into(),
            setting: "texel=1;q=\"x,y\"".into(),
            metric: "bytes".into(),
            value: 0.1 + 0.2,
        };
        let back = from_csv(&to_csv(std::slice::from_ref(&r)).unwrap()).unwrap();
        assert_eq!(back, vec![r]);
        assert_eq!(format_value(3400.0), "3400");
    }

    #[test]
    fn markdown_pivots_metrics_into_columns() {
        let row = |m: &str, v| Row {
            table: "t".into(),
            model: "m".into(),
            representation: "btf".into(),
            codec: String::new(),
            setting: String::new(),
            metric: m.into(),
            value: v,
        };
        let md = markdown_table(&[row("a", 1.0), row("b", 2.5)]);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[2], "| m | btf |  |  | 1 | 2.5000 |");
    }
}
