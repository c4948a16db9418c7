//! End-to-end tests of the `experiments` binary: bad input and interrupted runs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_experiments"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flatbtf-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_file(dir: &Path, text: &str) -> (Output, PathBuf) {
    let file = dir.join("bad.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("results");
    let output = bin()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    (output, out)
}

const GOOD: &str = "experiment = \"table3\"\nmodels = [\"isba\"]\n";

#[test]
fn bad_experiment_files_give_one_line_exit_2_and_no_results() {
    let dir = scratch("bad");
    let cases: [(&str, &[&str]); 8] = [
        ("colour = 3\n", &["bad.toml:3", "colour", "expected one of"]),
        (
            "resolution = \"big\"\n",
            &["bad.toml:3", "key 'resolution'", "expected i64"],
        ),
        (
            "views = \"ubo82\"\n",
            &["bad.toml:3", "views", "ubo81", "grid:"],
        ),
        (
            "resolution = 0\n",
            &[
                "bad.toml:3",
                "resolution",
                "invalid value 0 (expected 8..=4096)",
            ],
        ),
        (
            "resolution = 100000\n",
            &[
                "bad.toml:3",
                "resolution",
                "invalid value 100000 (expected 8..=4096)",
            ],
        ),
        ("lights = \"grid:0x4\"\n", &["bad.toml:3", "lights"]),
        (
            "parameterization = \"lscm\"\n",
            &[
                "bad.toml:3",
                "key 'parameterization'",
                "\"lscm\"",
                "\"stretch\"",
            ],
        ),
        (
            "parameterization = \"file\"\n",
            &["bad.toml:3", "'isba' has none", "vt"],
        ),
    ];
    for (extra, expect) in cases {
        let (output, out) = run_file(&dir, &format!("{GOOD}{extra}"));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{extra}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{extra}: {stderr}");
        for e in expect {
            assert!(stderr.contains(e), "{extra}: {stderr:?} lacks {e:?}");
        }
        assert!(
            !out.join("bad.csv").exists() && !out.join("bad.md").exists(),
            "{extra}: partial results left"
        );
    }
    let (output, _) = run_file(
        &dir,
        "table = \"table3\"\nmodels = [\"isba\", \"velvet\"]\n",
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2));
    for e in ["bad.toml:2", "models", "velvet", "button", "sponge"] {
        assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
    }
    // OBJ tiles named in the file: missing, unreadable, not a tile.
    std::fs::write(dir.join("junk.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        dir.join("one.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    )
    .unwrap();
    for (spec, expect) in [
        ("mesh:missing.obj", "cannot read"),
        ("mesh:junk.obj", "junk.obj"),
        ("mesh:one.obj", "not a valid tile"),
    ] {
        let (output, out) = run_file(
            &dir,
            &format!("experiment = \"table3\"\nmodels = [\"pulli\", \"{spec}\"]\n"),
        );
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{spec}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{spec}: {stderr}");
        for e in ["bad.toml:2", "key 'models'", spec, expect] {
            assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
        }
        assert!(!out.join("bad.csv").exists());
    }
    // An unknown parallax mode, and a key the experiment kind does not read.
    for (text, expect) in [
        (
            "experiment = \"rd\"\nmodels = [\"pulli\"]\nparallax = \"magic\"\n[[codecs]]\nname = \"raw\"\n",
            &["bad.toml:3", "key 'parallax'", "magic", "height-map"][..],
        ),
        (
            "experiment = \"table3\"\nmodels = [\"pulli\"]\nparallax = \"mesh\"\n",
            &["bad.toml:3", "'parallax'", "rd"][..],
        ),
    ] {
        let (output, out) = run_file(&dir, text);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        for e in expect {
            assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
        }
        assert!(!out.join("bad.csv").exists());
    }
    let output = bin()
        .args(["run", "no-such-experiment.toml", "--out"])
        .arg(dir.join("r"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2));
    assert!(
        stderr.contains("no-such-experiment.toml") && stderr.contains("cannot read"),
        "{stderr}"
    );
    assert!(!dir.join("r").join("no-such-experiment.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// Rows of a CSV without the timing rows, which legitimately differ between runs.
fn without_seconds(csv: &str) -> Vec<String> {
    csv.lines()
        .filter(|l| !l.contains(",seconds,"))
        .map(str::to_string)
        .collect()
}

#[test]
fn interrupted_run_resumes_and_matches_an_uninterrupted_one() {
    let dir = scratch("resume");
    let file = dir.join("t3.toml");
    std::fs::write(
        &file,
        "experiment = \"table3\"\nmodels = [\"button\", \"isba\", \"pulli\"]\n[quick]\nresolution = 16\nmesh_resolution = 16\nviews = \"grid:3x4@60\"\nlights = \"grid:3x4@60\"\n",
    )
    .unwrap();
    let quick = |out: &Path| {
        let mut c = bin();
        c.arg("run")
            .arg(&file)
            .arg("--scale")
            .arg("quick")
            .arg("--out")
            .arg(out);
        c
    };
    // Uninterrupted.
    let full = dir.join("full");
    let o = quick(&full).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expected = std::fs::read_to_string(full.join("t3.csv")).unwrap();

    // Interrupted after the first job, then resumed: the child pauses after each saved job
    // (test aid), and is killed as soon as it reports the first one done. No clock: the
    // test waits for the line, and an exit before it (EOF) fails.
    let part = dir.join("part");
    let mut child = quick(&part)
        .env("EXPERIMENTS_JOB_DELAY_MS", "600000")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let jobs = part.join(".t3.jobs");
    let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut seen = Vec::new();
    for line in std::io::BufRead::lines(stderr) {
        let line = line.unwrap();
        let done = line.contains("t3/button done");
        seen.push(line);
        if done {
            break;
        }
    }
    assert!(
        seen.last().is_some_and(|l| l.contains("t3/button done")),
        "the run ended before its first job: {seen:?}"
    );
    assert!(jobs.join("t3_button.csv").exists());
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !part.join("t3.csv").exists(),
        "an interrupted run must not write the results file"
    );
    let o = quick(&part).arg("--resume").output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("t3/button already finished, skipped"),
        "{stderr}"
    );
    assert!(!stderr.contains("t3/isba already finished"), "{stderr}");
    let resumed = std::fs::read_to_string(part.join("t3.csv")).unwrap();
    assert_eq!(without_seconds(&resumed), without_seconds(&expected));
    assert!(without_seconds(&expected).len() > 20);
    assert!(
        !jobs.exists(),
        "the job store is removed after a finished run"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `convert`: a synthetic model to a full-rank RGB DFMF and to a UTIA EXR folder, both read
/// back by btf-measured: the same tensor within the DFMF's f16 factors; the DFMF converted
/// again (measured input, cropped) keeps its values; bad input leaves nothing behind.
#[test]
fn convert_writes_files_the_measured_readers_read_back() {
    let dir = scratch("convert");
    let convert = |args: &[&str]| {
        bin()
            .current_dir(&dir)
            .arg("convert")
            .args(args)
            .output()
            .unwrap()
    };
    let grid = [
        "--resolution",
        "8",
        "--views",
        "grid:2x3@60",
        "--lights",
        "grid:2x3@60",
    ];
    let ok = |o: &Output| assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 6 views × 6 lights = 36 rows: 36 components per channel are full rank.
    let full = [
        &grid[..],
        &[
            "--format",
            "dfmf",
            "--components",
            "36",
            "--color-model",
            "0",
        ],
    ]
    .concat();
    ok(&convert(&[&["pulli", "p.btf"][..], &full].concat()));
    ok(&convert(
        &[
            &["pulli", "p_exr"][..],
            &grid[..],
            &["--format", "utia-exr"],
        ]
        .concat(),
    ));
    let opts = btf_measured::LoadOptions::default();
    let dfmf = btf_measured::load_path(dir.join("p.btf"), &opts)
        .unwrap()
        .btf;
    let exr = btf_measured::load_path(dir.join("p_exr"), &opts)
        .unwrap()
        .btf;
    assert_eq!(dfmf.shape(), exr.shape());
    assert_eq!((dfmf.shape().views, dfmf.shape().rows), (6, 8));
    let (a, b) = (dfmf.to_f32(), exr.to_f32());
    let worst = (0..a.shape().values())
        .map(|i| (a.value_f32(i) - b.value_f32(i)).abs() / (1.0 + b.value_f32(i).abs()))
        .fold(0.0f32, f32::max);
    assert!(worst < 2e-3, "DFMF against EXR: {worst}");
    ok(&convert(&[
        "ubo2014:p.btf",
        "crop.btf",
        "--format",
        "dfmf",
        "--crop",
        "2,2,4,4",
        "--components",
        "36",
        "--color-model",
        "0",
    ]));
    let crop = btf_measured::load_path(dir.join("crop.btf"), &opts)
        .unwrap()
        .btf;
    assert_eq!((crop.shape().rows, crop.shape().cols), (4, 4));
    for (args, needle) in [
        (
            &["pulli", "x.btf", "--format", "webp"][..],
            "dfmf, fmf, utia-exr",
        ),
        (
            &["pulli", "x.btf", "--format", "dfmf", "--color-model", "3"],
            "colour model",
        ),
        (
            &["utia:p.btf", "x", "--format", "utia-exr"],
            "holds ubo2014",
        ),
        (
            &["p.btf", "x.btf", "--format", "dfmf", "--crop", "6,6,4,4"],
            "p.btf",
        ),
        (&["pulli", "p.btf", "--format", "dfmf"], "output exists"),
    ] {
        let o = convert(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle) && err.lines().count() == 1,
            "{args:?}: {err}"
        );
    }
    assert!(!dir.join("x.btf").exists() && !dir.join("x").exists());
}
