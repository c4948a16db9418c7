//! `experiments view` / `fit` command lines: help, and bad input as one line with exit code 2
//! (no window or adapter needed).
#![cfg(feature = "gpu")]

use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .args(args)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn one_line_error(args: &[&str], needle: &str) {
    let (code, _, err) = run(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(lines.len(), 1, "{args:?}: {err}");
    assert!(lines[0].contains(needle), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

#[test]
fn help_lists_the_options_and_keys() {
    let (code, out, _) = run(&["view", "--help"]);
    assert_eq!(code, 0);
    for s in [
        "--model",
        "--stream",
        "--mesh",
        "--resolution",
        "--screenshot",
        "Keys: V VDIM",
    ] {
        assert!(out.contains(s), "{s}: {out}");
    }
    let (code, out, _) = run(&["fit", "--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("--out") && out.contains("--model"), "{out}");
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    one_line_error(&["view", "--model", "velvet"], "unknown model `velvet`");
    one_line_error(
        &["view", "--stream", "/nonexistent/x.fbview"],
        "/nonexistent/x.fbview",
    );
    one_line_error(
        &["view", "--resolution", "3"],
        "invalid resolution 3 (expected 8..=1024)",
    );
    one_line_error(
        &["view", "--exit-after-frames", "0"],
        "--exit-after-frames 0",
    );
    one_line_error(
        &["fit", "--model", "velvet", "--out", "x.fbview"],
        "unknown model",
    );
    one_line_error(
        &[
            "fit",
            "--model",
            "pulli",
            "--resolution",
            "5000",
            "--out",
            "x.fbview",
        ],
        "invalid resolution 5000",
    );
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let bad = dir.join("view-cli-bad.fbview");
    std::fs::write(&bad, b"FBVW not really").unwrap();
    one_line_error(
        &["view", "--stream", bad.to_str().unwrap()],
        "not a viewer stream",
    );
    // no display: the window cannot open (before any fitting)
    one_line_error(&["view", "--model", "pulli"], "window");
}
