//! End-to-end tests of sharded sweeps: `experiments plan`, `run --shard I/N`, `status`,
//! `merge`, their bad input, and the same sweep as an array job on a local SLURM cluster
//! (scripts/slurm/; skipped with a note when no SLURM answers, failed under `CI=true`).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `experiments SUBCOMMAND FILE --out OUT EXTRA…`, ready to run.
fn exp(sub: &str, file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_experiments"));
    c.arg(sub).arg(file).arg("--out").arg(out).args(extra);
    c
}

/// A fresh folder for one test.
fn fresh_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatbtf-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small rd sweep: two models, three codec settings, both inputs: 2 + 2 · 6 = 14 jobs.
const RD: &str = "experiment = \"rd\"\nmodels = [\"pulli\", \"sponge\"]\nresolution = 8\n\
    flat_resolution = 8\nmesh_resolution = 8\nviews = \"grid:2x4@60\"\nlights = \"grid:2x4@60\"\n\
    vdim_spp = 1\n\n[[codecs]]\nname = \"raw\"\nsweep = { precision = [\"u8\", \"f16\"] }\n\n\
    [[codecs]]\nname = \"pca-global\"\nsweep = { components = [2] }\n";

fn write_plan(dir: &Path) -> PathBuf {
    let file = dir.join("sw.toml");
    std::fs::write(&file, RD).unwrap();
    file
}

fn ok(o: &Output) -> String {
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{stderr}");
    stderr
}

/// The CSV without its timing metrics (every one's name ends in `seconds`), which differ
/// between runs.
fn without_timings(csv: &str) -> Vec<String> {
    csv.lines()
        .filter(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            fields.len() < 2 || !fields[fields.len() - 2].ends_with("seconds")
        })
        .map(str::to_string)
        .collect()
}

fn unsharded(file: &Path, out: &Path) -> Vec<String> {
    ok(&exp("run", file, out, &[]).output().unwrap());
    let csv = std::fs::read_to_string(out.join("sw.csv")).unwrap();
    assert!(!out.join(".sw.jobs").exists());
    without_timings(&csv)
}

#[test]
fn plan_lists_every_job_with_a_balanced_split() {
    let dir = fresh_dir("plan");
    let file = write_plan(&dir);
    let o = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .arg("plan")
        .arg(&file)
        .args(["--shards", "3"])
        .output()
        .unwrap();
    ok(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 14, "{text}");
    assert_eq!(lines[0]["id"], "sw/pulli");
    assert_eq!(lines[1]["id"], "sw/pulli/raw/precision=u8/btf");
    assert_eq!(lines[1]["codec"], "raw");
    assert_eq!(lines[1]["setting"], "precision=u8");
    let mut ids: Vec<&str> = lines.iter().map(|l| l["id"].as_str().unwrap()).collect();
    ids.dedup();
    assert_eq!(ids.len(), 14, "ids are unique");
    // What each shard computes: its jobs, plus the inputs of every model whose points it runs
    // without that model's own job (it builds them again).
    let mut load = [0.0f64; 3];
    let shard = |l: &serde_json::Value| l["shard"].as_u64().unwrap() as usize;
    let model_job = |m: &serde_json::Value| {
        lines
            .iter()
            .find(|l| l["model"] == *m && l["codec"] == "")
            .unwrap()
    };
    let mut rebuilt = std::collections::BTreeSet::new();
    for l in &lines {
        load[shard(l)] += l["cost"].as_f64().unwrap();
        let home = model_job(&l["model"]);
        if l["codec"] != ""
            && shard(home) != shard(l)
            && rebuilt.insert((shard(l), home["id"].to_string()))
        {
            load[shard(l)] += home["cost"].as_f64().unwrap();
        }
    }
    let (max, min) = (
        load.iter().cloned().fold(0.0, f64::max),
        load.iter().cloned().fold(f64::INFINITY, f64::min),
    );
    assert!(min > 0.0 && max / min < 2.5, "unbalanced split {load:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn three_shards_merged_equal_the_unsharded_run() {
    let dir = fresh_dir("shards");
    let file = write_plan(&dir);
    let expected = unsharded(&file, &dir.join("whole"));
    assert!(expected.len() > 40, "{expected:?}");
    let out = dir.join("sharded");
    // The three shards at once into one folder, as on a cluster's shared file system.
    let children: Vec<_> = (0..3)
        .map(|i| {
            exp(
                "run",
                &file,
                &out,
                &["--shard", &format!("{i}/3"), "--threads", "1"],
            )
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
        })
        .collect();
    for child in children {
        let o = child.wait_with_output().unwrap();
        let stderr = ok(&o);
        // One line per finished job with the count and an ETA (stderr is not a terminal).
        assert!(
            stderr.contains("[1/") && stderr.contains(" done in "),
            "{stderr}"
        );
    }
    assert!(!out.join("sw.csv").exists(), "a shard writes no outputs");
    let o = exp("status", &file, &out, &[]).output().unwrap();
    ok(&o);
    let status = String::from_utf8_lossy(&o.stdout);
    assert!(
        status.contains("14 job(s): 14 done, 0 running, 0 pending"),
        "{status}"
    );
    ok(&exp("merge", &file, &out, &[]).output().unwrap());
    let merged = std::fs::read_to_string(out.join("sw.csv")).unwrap();
    assert_eq!(without_timings(&merged), expected);
    assert!(out.join("sw.md").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_shards_and_incomplete_or_foreign_stores_are_refused() {
    let dir = fresh_dir("bad");
    let file = write_plan(&dir);
    let out = dir.join("r");
    for bad in ["0/0", "3/3", "x/2", "-1/2"] {
        let o = exp("run", &file, &out, &[])
            .arg(format!("--shard={bad}"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains(bad) && stderr.contains("I/N"), "{stderr}");
        assert!(!out.exists(), "{bad}: nothing may be written");
    }
    // One shard of two: merge names what is missing and writes nothing.
    ok(&exp("run", &file, &out, &["--shard", "0/2"])
        .output()
        .unwrap());
    let o = exp("merge", &file, &out, &[]).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("of the 14 jobs") && stderr.contains("sw/"),
        "{stderr}"
    );
    assert!(!out.join("sw.csv").exists());
    let o = exp("status", &file, &out, &[]).output().unwrap();
    let status = String::from_utf8_lossy(&o.stdout);
    assert!(status.contains("pending  sw/"), "{status}");
    // A job whose shard died (its process gone from this machine) reads as stale, not running.
    let id = status
        .lines()
        .find_map(|l| l.strip_prefix("pending  "))
        .unwrap()
        .to_string();
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let gone = child.id();
    child.wait().unwrap();
    let marker = out.join(".sw.jobs").join(format!(
        "{}.running",
        experiments::runner::jobs::file_stem(&id)
    ));
    std::fs::write(&marker, experiments::runner::jobs::marker_text(gone)).unwrap();
    let o = exp("status", &file, &out, &[]).output().unwrap();
    let status = String::from_utf8_lossy(&o.stdout);
    assert!(
        status.contains(&format!("stale    {id} (pid {gone}")),
        "{status}"
    );
    assert!(
        status.lines().next().unwrap().ends_with(", 1 stale"),
        "{status}"
    );
    std::fs::remove_file(&marker).unwrap();
    // Another plan: the same file with another seed.
    std::fs::write(&file, format!("seed = 2\n{RD}")).unwrap();
    for cmd in ["merge", "status"] {
        let o = exp(cmd, &file, &out, &[]).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {stderr}");
        assert!(stderr.contains("another plan"), "{cmd}: {stderr}");
    }
    let o = exp("run", &file, &out, &["--shard", "1/2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another plan"));
    assert!(!out.join("sw.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Whether a SLURM controller answers (`sinfo` reports a node).
fn slurm_answers() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map(|o| o.status.success() && !o.stdout.is_empty())
        .unwrap_or(false)
}

#[test]
fn a_slurm_array_of_three_shards_merges_to_the_unsharded_run() {
    if !slurm_answers() {
        let msg = "SLURM test did not run: no SLURM controller answers (start one with \
                   scripts/slurm/local-cluster.sh; .ci/run does)";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "{msg}");
        eprintln!("note: {msg}");
        return;
    }
    let dir = fresh_dir("slurm");
    let file = write_plan(&dir);
    let expected = unsharded(&file, &dir.join("whole"));
    let out = dir.join("array");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let o = Command::new("sbatch")
        .current_dir(&root)
        .env("EXPERIMENTS_BIN", env!("CARGO_BIN_EXE_experiments"))
        .args(["--parsable", "--array=0-2", "-o"])
        .arg(logs.join("%A_%a.out"))
        .arg("scripts/slurm/sweep.sbatch")
        .arg(&file)
        .arg(&out)
        .args(["--threads", "1"])
        .output()
        .unwrap();
    let id = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert!(
        o.status.success() && !id.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let start = std::time::Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-j", &id, "-o", "%i"])
            .output()
            .unwrap();
        if q.stdout.iter().all(|b| b.is_ascii_whitespace()) {
            break;
        }
        assert!(
            start.elapsed().as_secs() < 600,
            "the array job {id} did not finish in 10 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(300));
    }
    let mut log_text = String::new();
    for e in std::fs::read_dir(&logs).unwrap().flatten() {
        log_text += &std::fs::read_to_string(e.path()).unwrap_or_default();
    }
    assert_eq!(
        std::fs::read_dir(&logs).unwrap().count(),
        3,
        "three tasks: {log_text}"
    );
    let o = exp("merge", &file, &out, &[]).output().unwrap();
    assert!(
        o.status.success(),
        "{}\n{log_text}",
        String::from_utf8_lossy(&o.stderr)
    );
    let merged = std::fs::read_to_string(out.join("sw.csv")).unwrap();
    assert_eq!(without_timings(&merged), expected);
    std::fs::remove_dir_all(&dir).ok();
}
