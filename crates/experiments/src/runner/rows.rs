//! Tidy result rows (DESIGN §6): `table,model,representation,codec,setting,metric,value`.

use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The CSV's `setting` column (DESIGN §6): `key=value` pairs in a fixed order, written joined
/// by `;`. A key is never empty and neither a key nor a value contains `=` or `;` (such
/// characters in a value become `_`, so the column always parses back).
#[derive(Debug, Clone, PartialEq, Eq, Default, Hash)]
pub struct Setting(Vec<(String, String)>);

impl Setting {
    /// No pairs (an empty column).
    pub fn new() -> Self {
        Self::default()
    }

    /// One pair, `key=value`.
    pub fn of(key: &str, value: impl std::fmt::Display) -> Self {
        Self::new().with(key, value)
    }

    /// This setting with `key=value` appended.
    pub fn with(mut self, key: &str, value: impl std::fmt::Display) -> Self {
        let clean = |t: String| t.replace(['=', ';'], "_");
        self.0
            .push((clean(key.to_string()), clean(value.to_string())));
        self
    }

    /// A codec's parameter table: keys sorted, strings unquoted.
    pub fn of_params(table: &toml::Table) -> Self {
        let mut keys: Vec<&String> = table.keys().collect();
        keys.sort();
        keys.into_iter()
            .fold(Self::new(), |s, k| match &table[k.as_str()] {
                toml::Value::String(v) => s.with(k, v),
                other => s.with(k, other),
            })
    }

    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.0
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Whether `key=value` is one of the pairs.
    pub fn has(&self, key: &str, value: &str) -> bool {
        self.get(key) == Some(value)
    }

    /// Whether there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Parses the column's text (`""`, `k=v`, `k=v;k2=v2`).
    pub fn parse(text: &str) -> Result<Self> {
        if text.is_empty() {
            return Ok(Self::new());
        }
        text.split(';')
            .map(|pair| match pair.split_once('=') {
                Some((k, v)) if !k.is_empty() && !v.contains('=') => {
                    Ok((k.to_string(), v.to_string()))
                }
                _ => anyhow::bail!(
                    "setting {text:?}: pair {pair:?} is not key=value (expected k=v pairs joined by ';')"
                ),
            })
            .collect::<Result<Vec<_>>>()
            .map(Self)
    }
}

impl std::fmt::Display for Setting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, (k, v)) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(";")?;
            }
            write!(f, "{k}={v}")?;
        }
        Ok(())
    }
}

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
    /// The setting of this number (parameters, stage, direction, …).
    pub setting: Setting,
    /// Metric name: `bytes`, `de_mean`, `seconds`, …
    pub metric: String,
    /// The value (seconds, bytes, ΔE, …).
    pub value: f64,
}

impl Row {
    /// A row of experiment `table` for `model`.
    pub fn new(
        table: &str,
        model: &str,
        representation: &str,
        codec: &str,
        setting: Setting,
        metric: &str,
        value: f64,
    ) -> Row {
        Row {
            table: table.into(),
            model: model.into(),
            representation: representation.into(),
            codec: codec.into(),
            setting,
            metric: metric.into(),
            value,
        }
    }
}

/// Appends the two header lines of a Markdown table: `first` (the leading cells, e.g.
/// `"| model |"`) then one cell per column, and the separator line: `align` (the leading cells'
/// separators, e.g. `"| --- |"`) then one right-aligned cell per column.
pub fn markdown_header<T: std::fmt::Display>(
    out: &mut String,
    first: &str,
    align: &str,
    columns: impl IntoIterator<Item = T>,
) {
    let mut sep = format!("\n{align}");
    out.push_str(first);
    for c in columns {
        let _ = write!(out, " {c} |");
        sep.push_str(" ---: |");
    }
    out.push_str(&sep);
    out.push('\n');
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
        let setting = r.setting.to_string();
        w.write_record([
            &r.table,
            &r.model,
            &r.representation,
            &r.codec,
            &setting,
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
            setting: Setting::parse(&get(4)).with_context(|| format!("row {}", k + 2))?,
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
    let mut keys: Vec<(&str, &str, &str, &Setting)> = Vec::new();
    for r in rows {
        if !metrics.contains(&r.metric.as_str()) {
            metrics.push(&r.metric);
        }
        let k = (
            r.model.as_str(),
            r.representation.as_str(),
            r.codec.as_str(),
            &r.setting,
        );
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut out = String::new();
    markdown_header(
        &mut out,
        "| model | representation | codec | setting |",
        "| --- | --- | --- | --- |",
        &metrics,
    );
    for k in &keys {
        let _ = write!(out, "| {} | {} | {} | {} |", k.0, k.1, k.2, k.3);
        for m in &metrics {
            let v = rows.iter().find(|r| {
                (
                    r.model.as_str(),
                    r.representation.as_str(),
                    r.codec.as_str(),
                    &r.setting,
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
            setting: Setting::of("texel", 1).with("q", "\"x,y\""),
            metric: "bytes".into(),
            value: 0.1 + 0.2,
        };
        let back = from_csv(&to_csv(std::slice::from_ref(&r)).unwrap()).unwrap();
        assert_eq!(back, vec![r]);
        assert_eq!(format_value(3400.0), "3400");
        // A value that would break the column is made safe, and the column parses back.
        let s = Setting::of("a", "x=y;z").with("b", 2);
        assert_eq!(s.to_string(), "a=x_y_z;b=2");
        assert_eq!(Setting::parse(&s.to_string()).unwrap(), s);
        assert_eq!(s.get("b"), Some("2"));
        assert!(Setting::parse("a=1;b").is_err() && Setting::parse("=1").is_err());
        assert!(Setting::parse("").unwrap().is_empty());
    }

    #[test]
    fn markdown_pivots_metrics_into_columns() {
        let row = |m: &str, v| Row {
            table: "t".into(),
            model: "m".into(),
            representation: "btf".into(),
            codec: String::new(),
            setting: Setting::new(),
            metric: m.into(),
            value: v,
        };
        let md = markdown_table(&[row("a", 1.0), row("b", 2.5)]);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[2], "| m | btf |  |  | 1 | 2.5000 |");
    }
}
