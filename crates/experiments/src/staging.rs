//! Output directories that appear whole or not at all.
//!
//! Every command writes into a hidden staging folder beside its target; only when all files are
//! written are they moved into place, so a failure leaves no partial results behind.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// A staging folder for the files of one command.
pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    created_target: bool,
    committed: bool,
}

impl Staging {
    /// Creates `target/.staging-PID` (and `target` itself when missing).
    pub fn new(target: &Path) -> Result<Self> {
        let created_target = !target.exists();
        std::fs::create_dir_all(target)
            .with_context(|| format!("cannot create output folder {}", target.display()))?;
        let dir = target.join(format!(".staging-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create staging folder {}", dir.display()))?;
        Ok(Self {
            target: target.to_path_buf(),
            dir,
            created_target,
            committed: false,
        })
    }

    /// Where a file named `name` is written while staging.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Moves every staged file into the target folder, replacing older files of the same name.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut moved = Vec::new();
        let entries = std::fs::read_dir(&self.dir)
            .with_context(|| format!("cannot list staging folder {}", self.dir.display()))?;
        for entry in entries {
            let entry = entry?;
            let to = self.target.join(entry.file_name());
            std::fs::rename(entry.path(), &to)
                .with_context(|| format!("cannot move {} into place", to.display()))?;
            moved.push(to);
        }
        std::fs::remove_dir(&self.dir).ok();
        self.committed = true;
        moved.sort();
        Ok(moved)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            std::fs::remove_dir_all(&self.dir).ok();
            if self.created_target {
                // Only succeeds while the folder is empty: nothing of anyone else's is removed.
                std::fs::remove_dir(&self.target).ok();
            }
        }
    }
}
