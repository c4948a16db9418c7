//! `experiments run` with a codec the workspace does not know, registered by this crate's own
//! binary through `experiments::main_with`.

use std::ffi::OsStr;
use std::process::Command;

const EXPERIMENT: &str = r#"experiment = "rd"
models = ["pulli"]
resolution = 16
flat_resolution = 16
mesh_resolution = 16
views = "grid:3x6@60"
lights = "grid:3x6@60"
vdim_spp = 1

[[codecs]]
name = "texel-mean"
sweep = { bits = [2, 16] }
"#;

#[test]
fn an_external_codec_runs_through_experiments_run() {
    let dir = std::env::temp_dir().join(format!("flatbtf-external-codec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("rd_texel_mean.toml");
    std::fs::write(&file, EXPERIMENT).unwrap();

    // The workspace's own registry does not know the codec: the plan is refused by name.
    let e = experiments::runner::schema::load(
        &file,
        experiments::runner::schema::Scale::Paper,
        &experiments::codecs::registry(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("unknown codec \"texel-mean\""), "{e}");

    // This crate's binary registers it, and the whole run goes through.
    let out = dir.join("results");
    let output = Command::new(env!("CARGO_BIN_EXE_external-codec"))
        .args([
            OsStr::new("run"),
            file.as_os_str(),
            OsStr::new("--out"),
            out.as_os_str(),
        ])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut reader = csv::Reader::from_path(out.join("rd_texel_mean.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let get = |rep: &str, setting: &str, metric: &str| -> f64 {
        rows.iter()
            .find(|r| &r[2] == rep && &r[3] == "texel-mean" && &r[4] == setting && &r[5] == metric)
            .unwrap_or_else(|| panic!("no row {rep} {setting} {metric}"))[6]
            .parse()
            .unwrap()
    };
    for rep in ["btf", "fbtf-vdim"] {
        // 16 x 16 texels x 3 channels x 2 bytes, plus the container: the stream is measured.
        let codec_16 = get(rep, "bits=16", "codec_bytes");
        assert!(codec_16 > 1536.0 && codec_16 < 1700.0, "{rep}: {codec_16}");
        let (coarse, fine) = (
            get(rep, "bits=2", "de_mean"),
            get(rep, "bits=16", "de_mean"),
        );
        assert!(fine.is_finite() && fine > 0.0, "{rep}: {fine}");
        assert!(coarse > fine, "{rep}: 2 bits {coarse} vs 16 bits {fine}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
