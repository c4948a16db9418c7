//! Jobs of a run and the store that lets `--resume` skip the finished ones.
//!
//! Each job writes its rows to `OUT/.NAME.jobs/ID.csv` atomically when it finishes; the folder
//! also holds the fingerprint of the plan it belongs to, so a resume never mixes rows of two
//! different plans. The final `NAME.csv` is assembled from the fragments in plan order, so an
//! interrupted-then-resumed run writes the same CSV as an uninterrupted one.

use super::rows::{Row, from_csv, to_csv, write_atomic};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// Where the finished jobs of one run are kept.
pub struct JobStore {
    dir: PathBuf,
}

impl JobStore {
    /// Opens the store of experiment `name` under `out`. Without `resume`, earlier fragments are
    /// discarded; with it, they are kept only when they belong to the same plan `fingerprint`.
    /// The store's `PLAN` file holds the fingerprint on its first line and the plan's canonical
    /// text (what was hashed) after it, for people comparing two stores.
    pub fn open(
        out: &Path,
        name: &str,
        fingerprint: &str,
        canonical: &str,
        resume: bool,
    ) -> Result<(Self, bool)> {
        let dir = out.join(format!(".{name}.jobs"));
        let print = dir.join("PLAN");
        let same_plan = std::fs::read_to_string(&print)
            .map(|s| s.lines().next() == Some(fingerprint))
            .unwrap_or(false);
        if dir.exists() && !(resume && same_plan) {
            std::fs::remove_dir_all(&dir)
                .with_context(|| format!("cannot clear {}", dir.display()))?;
        }
        let resumed = resume && same_plan;
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        write_atomic(&print, format!("{fingerprint}\n{canonical}\n").as_bytes())?;
        Ok((Self { dir }, resumed))
    }

    fn path(&self, id: &str) -> PathBuf {
        self.dir
            .join(format!("{}.csv", id.replace(['/', ' '], "_")))
    }

    /// The rows of a finished job, if it finished in an earlier run of the same plan.
    pub fn finished(&self, id: &str) -> Result<Option<Vec<Row>>> {
        let p = self.path(id);
        if !p.exists() {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Ok(Some(from_csv(&text).with_context(|| {
            format!("corrupt job file {}", p.display())
        })?))
    }

    /// Records a finished job.
    pub fn save(&self, id: &str, rows: &[Row]) -> Result<()> {
        if rows.is_empty() {
            bail!("job {id} produced no rows");
        }
        write_atomic(&self.path(id), to_csv(rows)?.as_bytes())
    }

    /// Removes the store once the run's outputs are written.
    pub fn close(self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir)
            .with_context(|| format!("cannot remove {}", self.dir.display()))
    }
}
