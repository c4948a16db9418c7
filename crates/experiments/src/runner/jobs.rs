//! Jobs of a run and the store that lets `--resume`, shards and `merge` share finished work.
//!
//! Each job writes its rows to `OUT/.NAME.jobs/ID.csv` atomically when it finishes; the folder
//! also holds the fingerprint of the plan it belongs to (`PLAN`), so a resume, a shard or a
//! merge never mixes rows of two different plans. The final `NAME.csv` is assembled from the
//! fragments in plan order, so an interrupted-then-resumed or a sharded-then-merged run writes
//! the same CSV as an uninterrupted one (up to the timing metrics).
//!
//! Architecture invariant: no file of the store is written by two processes with different
//! contents. A job file is written by the one shard the job belongs to; `ID.running` markers
//! likewise; `PLAN` and the model inputs in `inputs/` are written atomically with contents
//! that depend on the plan alone, so two shards writing them at once write the same bytes.

use super::rows::{Row, from_csv, to_csv, write_atomic};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// How [`JobStore::open`] treats what is already in the store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StoreMode {
    /// Discard earlier fragments (a plain run).
    Fresh,
    /// Keep earlier fragments of the same plan, discard those of another (`--resume`).
    Resume,
    /// Keep everything; a store of another plan is an error (`--shard`: shards share the store
    /// and never clear it).
    Shared,
}

/// Where the finished jobs of one run are kept.
pub struct JobStore {
    dir: PathBuf,
}

/// The state of one job in a store, for `experiments status`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JobState {
    /// Its rows are in the store.
    Done,
    /// A process said it started it and has not finished it (the marker's text: pid and host).
    Running(String),
    /// Its marker names a process that is gone from this machine (see [`marker_is_stale`]).
    Stale(String),
    /// Neither.
    Pending,
}

impl JobStore {
    /// Opens the store of experiment `name` under `out` (see [`StoreMode`]). The store's
    /// `PLAN` file holds the fingerprint on its first line and the plan's canonical text (what
    /// was hashed) after it, for people comparing two stores. Returns the store and whether
    /// earlier fragments of the same plan were kept.
    pub fn open(
        out: &Path,
        name: &str,
        fingerprint: &str,
        canonical: &str,
        mode: StoreMode,
    ) -> Result<(Self, bool)> {
        let dir = Self::dir_of(out, name);
        let print = dir.join("PLAN");
        let found = std::fs::read_to_string(&print)
            .ok()
            .and_then(|s| s.lines().next().map(str::to_string));
        let same_plan = found.as_deref() == Some(fingerprint);
        match mode {
            StoreMode::Shared => {
                if let Some(other) = found.as_deref().filter(|f| *f != fingerprint) {
                    bail!(
                        "{} holds the jobs of another plan (fingerprint {other}, this plan's is \
                         {fingerprint}): shards of one sweep must run the same file at the same \
                         scale; use another --out or remove that folder",
                        dir.display()
                    );
                }
            }
            StoreMode::Fresh | StoreMode::Resume => {
                if dir.exists() && !(mode == StoreMode::Resume && same_plan) {
                    std::fs::remove_dir_all(&dir)
                        .with_context(|| format!("cannot clear {}", dir.display()))?;
                }
            }
        }
        let kept = same_plan && mode != StoreMode::Fresh;
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        if !same_plan {
            write_atomic(&print, format!("{fingerprint}\n{canonical}\n").as_bytes())?;
        }
        Ok((Self { dir }, kept))
    }

    /// Opens an existing store of the plan `fingerprint` without changing it (`merge`,
    /// `status`): an error when there is none or it holds another plan's jobs.
    pub fn existing(out: &Path, name: &str, fingerprint: &str) -> Result<Self> {
        let dir = Self::dir_of(out, name);
        let print = dir.join("PLAN");
        let text = std::fs::read_to_string(&print).with_context(|| {
            format!(
                "{} has no job store of {name} (expected {}: run the shards with --out {} first)",
                out.display(),
                print.display(),
                out.display()
            )
        })?;
        let found = text.lines().next().unwrap_or("");
        if found != fingerprint {
            bail!(
                "{} holds the jobs of another plan (fingerprint {found}, this plan's is \
                 {fingerprint}): the file or --scale differs from the one the shards ran",
                dir.display()
            );
        }
        Ok(Self { dir })
    }

    fn dir_of(out: &Path, name: &str) -> PathBuf {
        out.join(format!(".{name}.jobs"))
    }

    fn path(&self, id: &str, ext: &str) -> PathBuf {
        self.dir.join(format!("{}.{ext}", file_stem(id)))
    }

    /// The folder where experiments cache their per-model inputs (`inputs/`).
    pub fn inputs_dir(&self) -> PathBuf {
        self.dir.join("inputs")
    }

    /// The rows of a finished job, if it finished in an earlier run of the same plan.
    pub fn finished(&self, id: &str) -> Result<Option<Vec<Row>>> {
        let p = self.path(id, "csv");
        if !p.exists() {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Ok(Some(from_csv(&text).with_context(|| {
            format!("corrupt job file {}", p.display())
        })?))
    }

    /// Whether a job is finished, running (or stale) or pending.
    pub fn state(&self, id: &str) -> JobState {
        if self.path(id, "csv").exists() {
            JobState::Done
        } else if let Ok(who) = std::fs::read_to_string(self.path(id, "running")) {
            let who = who.trim().to_string();
            if marker_is_stale(&who) {
                JobState::Stale(who)
            } else {
                JobState::Running(who)
            }
        } else {
            JobState::Pending
        }
    }

    /// Marks a job as started by this process (removed by [`JobStore::save`]).
    pub fn start(&self, id: &str) -> Result<()> {
        let who = marker_text(std::process::id());
        write_atomic(&self.path(id, "running"), who.as_bytes())
    }

    /// Records a finished job.
    pub fn save(&self, id: &str, rows: &[Row]) -> Result<()> {
        if rows.is_empty() {
            bail!("job {id} produced no rows");
        }
        write_atomic(&self.path(id, "csv"), to_csv(rows)?.as_bytes())?;
        let _ = std::fs::remove_file(self.path(id, "running"));
        Ok(())
    }

    /// Removes the store once the run's outputs are written.
    pub fn close(self) -> Result<()> {
        std::fs::remove_dir_all(&self.dir)
            .with_context(|| format!("cannot remove {}", self.dir.display()))
    }
}

/// A job id as a file name: `/` and spaces become `_`, and `=` `;` `,` are kept (ids are made
/// of model names, codec names and settings, which hold no other special characters).
pub fn file_stem(id: &str) -> String {
    id.replace(['/', ' '], "_")
}

/// This machine's host name (`?` where the kernel does not say), as `running` markers hold it;
/// read once per process.
fn this_host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|_| "?".into())
    })
}

/// The text of a `running` marker for process `pid` of this machine.
pub fn marker_text(pid: u32) -> String {
    format!("pid {pid} on {}\n", this_host())
}

/// Whether the process of a `running` marker (`pid N on HOST`) is known to be gone: the marker
/// names this machine, which has `/proc`, and no process `N` runs here (a shard killed from
/// outside, e.g. by the OOM killer). A marker of another machine, or one that does not parse,
/// is not known to be stale; a pid reused since reads as running.
pub fn marker_is_stale(who: &str) -> bool {
    let Some((pid, host)) = who
        .trim()
        .strip_prefix("pid ")
        .and_then(|r| r.split_once(" on "))
    else {
        return false;
    };
    let Ok(pid) = pid.parse::<u32>() else {
        return false;
    };
    host == this_host()
        && Path::new("/proc/self").exists()
        && !Path::new(&format!("/proc/{pid}")).exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_marker_is_stale_only_when_its_process_is_gone_from_this_machine() {
        let host = this_host();
        let alive = marker_text(std::process::id());
        assert!(!marker_is_stale(&alive), "{alive}");
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let gone = child.id();
        child.wait().unwrap();
        assert!(marker_is_stale(&marker_text(gone)));
        assert!(!marker_is_stale(&format!("pid {gone} on {host}-elsewhere")));
        for odd in ["", "pid x on h", "pid 12", "someone"] {
            assert!(!marker_is_stale(odd), "{odd:?}");
        }
    }
}
