//! Rate control by target error (`target = { de_mean, knob, range }` in a `[[codecs]]` entry):
//! the chosen point meets its target, the knob one step smaller does not, a target nothing in
//! the range meets is a row saying so, and a knob the codec does not declare monotone is
//! refused.

use experiments::codecs::registry;
use experiments::runner::rows::Row;
use experiments::runner::{RunOptions, run_file};
use std::path::{Path, PathBuf};

fn fresh_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flatbtf-rate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const HEAD: &str = "experiment = \"rd\"\nmodels = [\"pulli\"]\nresolution = 8\n\
    flat_resolution = 8\nmesh_resolution = 8\nviews = \"grid:2x4@60\"\nlights = \"grid:2x4@60\"\n\
    vdim_spp = 1\n";

fn run(dir: &Path, name: &str, codecs: &str) -> Vec<Row> {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, format!("{HEAD}{codecs}")).unwrap();
    let mut options = RunOptions::new(dir.join("out"));
    options.print_report = false;
    run_file(&file, &options, &registry()).unwrap().1
}

/// The value of `metric` of the codec point with representation `btf` whose setting has
/// `key = value`, if there is one.
fn metric(rows: &[Row], key: &str, value: &str, metric: &str) -> Option<f64> {
    rows.iter()
        .find(|r| {
            r.representation == "btf"
                && r.codec == "pca-view"
                && r.metric == metric
                && r.setting.has(key, value)
        })
        .map(|r| r.value)
}

#[test]
fn the_chosen_point_meets_its_target_and_one_step_smaller_does_not() {
    let dir = fresh_dir("search");
    // The sweep that the search must agree with.
    let sweep = run(
        &dir,
        "sweep",
        "[[codecs]]\nname = \"pca-view\"\nrepresentations = [\"btf\"]\n\
         sweep = { components = [1, 2, 3, 4, 5, 6, 7, 8] }\n",
    );
    let de: Vec<f64> = (1..=8)
        .map(|k| metric(&sweep, "components", &k.to_string(), "de_mean").unwrap())
        .collect();
    assert!(de.windows(2).all(|w| w[1] <= w[0]), "not monotone: {de:?}");
    // A target between k = 3 and k = 2: the smallest k that meets it is 3.
    assert!(de[1] > de[2], "k = 2 and 3 tie: {de:?}");
    let target = 0.5 * (de[1] + de[2]);
    let rows = run(
        &dir,
        "target",
        &format!(
            "[[codecs]]\nname = \"pca-view\"\nrepresentations = [\"btf\"]\n\
             target = {{ de_mean = {target}, knob = \"components\", range = [1, 8] }}\n"
        ),
    );
    let chosen: Vec<&Row> = rows
        .iter()
        .filter(|r| r.codec == "pca-view" && r.metric == "de_mean")
        .collect();
    assert_eq!(chosen.len(), 1, "{chosen:?}");
    let setting = &chosen[0].setting;
    assert_eq!(setting.get("components"), Some("3"), "{setting}");
    assert_eq!(
        setting.get("target_de_mean"),
        Some(target.to_string().as_str())
    );
    assert!(chosen[0].value <= target);
    assert_eq!(chosen[0].value, de[2], "the search's point is the sweep's");
    assert!(de[1] > target, "one step smaller meets the target too");
    let evaluations = metric(&rows, "components", "3", "evaluations").unwrap();
    // hi = 8, then bisection over (0, 8]: 4, 2, 3 — four encodes, not eight.
    assert_eq!(evaluations, 4.0);
    assert_eq!(metric(&rows, "components", "3", "target_met"), Some(1.0));

    // A target that no k in the range meets: the largest k's point, marked as not met.
    let rows = run(
        &dir,
        "unmet",
        "[[codecs]]\nname = \"pca-view\"\nrepresentations = [\"btf\"]\n\
         target = { de_mean = 1e-9, knob = \"components\", range = [1, 4] }\n",
    );
    assert_eq!(metric(&rows, "components", "4", "target_met"), Some(0.0));
    assert_eq!(metric(&rows, "components", "4", "de_mean"), Some(de[3]));
    assert_eq!(metric(&rows, "components", "4", "evaluations"), Some(1.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_knob_that_is_not_monotone_is_refused_with_one_line() {
    let dir = fresh_dir("refuse");
    let file = dir.join("bad.toml");
    let check = |codecs: &str| {
        std::fs::write(&file, format!("{HEAD}{codecs}")).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_experiments"))
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(!dir.join("out").join("bad.csv").exists());
        String::from_utf8_lossy(&out.stderr).trim().to_string()
    };
    let e = check(
        "[[codecs]]\nname = \"pca-view\"\n\
         target = { de_mean = 2.0, knob = \"precision\", range = [1, 8] }\n",
    );
    assert!(
        e.contains("bad.toml:") && e.contains("\"precision\"") && e.contains("components"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
    let e = check(
        "[[codecs]]\nname = \"raw\"\ntarget = { de_mean = 2.0, knob = \"precision\", range = [1, 2] }\n",
    );
    assert!(e.contains("declares no monotone knob"), "{e}");
    let e = check(
        "[[codecs]]\nname = \"pca-view\"\nsweep = { components = [1] }\n\
         target = { de_mean = 2.0, knob = \"components\", range = [1, 8] }\n",
    );
    assert!(e.contains("exclude each other"), "{e}");
    let e = check(
        "[[codecs]]\nname = \"pca-view\"\n\
         target = { de_mean = 2.0, knob = \"components\", range = [8, 1] }\n",
    );
    assert!(e.contains("LOW <= HIGH"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
