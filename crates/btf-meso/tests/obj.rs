//! OBJ reading and writing.

use btf_meso::models::{Model, ModelParams, build};
use btf_meso::obj::{ObjError, parse_obj, read_obj, to_obj_string, write_obj};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("btf-meso-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn write_then_read_gives_back_every_number() {
    let dir = temp_dir("roundtrip");
    for model in Model::ALL {
        let mut mesh = build(model, &ModelParams::new(16, 9)).unwrap().mesh;
        // Some awkward values: tiny, negative zero, many digits.
        mesh.uvs = Some(
            mesh.positions
                .iter()
                .map(|p| [p[0] / 3.0, 1e-7 * p[1] - 0.0])
                .collect(),
        );
        mesh.positions[0][2] = 1.234_567_890_123_456_7e-9;
        let path = dir.join(format!("{model}.obj"));
        write_obj(&path, &mesh).unwrap();
        assert!(!dir.join(format!("{model}.obj.tmp")).exists());
        let back = read_obj(&path).unwrap();
        assert_eq!(back.triangles, mesh.triangles);
        let uv = mesh.uvs.as_ref().unwrap();
        let uv_back = back.uvs.as_ref().unwrap();
        let mut worst: f64 = 0.0;
        for v in 0..mesh.positions.len() {
            for k in 0..3 {
                worst = worst.max((back.positions[v][k] - mesh.positions[v][k]).abs());
                worst = worst.max((back.normals[v][k] - mesh.normals[v][k]).abs());
            }
            for k in 0..2 {
                worst = worst.max((uv_back[v][k] - uv[v][k]).abs());
            }
        }
        assert!(worst <= 1e-12, "{model}: round trip error {worst}");
        assert_eq!(
            back.positions, mesh.positions,
            "{model}: positions are not bit-exact"
        );
        // Without uvs: `f a//a` and no `vt`.
        mesh.uvs = None;
        let text = to_obj_string(&mesh);
        assert!(!text.contains("\nvt ") && text.contains("f 1//1 2//2"));
        assert_eq!(parse_obj(&text).unwrap().uvs, None);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn polygons_negative_indices_and_corner_forms() {
    let text = "# a unit square as one quad\n\
                o square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
                vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 3\n\
                f -4/1/1 -3/2/1 -2/3/1 -1/4/1\n";
    let m = parse_obj(text).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.uvs.as_ref().unwrap()[2], [1.0, 1.0]);
    assert_eq!(m.normals, vec![[0.0, 0.0, 1.0]; 4]); // normalized

    // v//vn and bare v mixed: vertices without normals get area-weighted ones.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0.5\nvn 0 0 1\nf 1//1 2 3 4\n";
    let m = parse_obj(text).unwrap();
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.normals[0], [0.0, 0.0, 1.0]);
    // The quad is the plane z = y / 2: normal (0, -1/2, 1) normalized.
    let s = (1.25f64).sqrt();
    for v in 1..4 {
        for (a, b) in m.normals[v].iter().zip([0.0, -0.5 / s, 1.0 / s]) {
            assert!((a - b).abs() < 1e-15, "{:?}", m.normals[v]);
        }
    }
}

#[test]
fn parse_errors_name_the_line_and_the_token() {
    let cases: [(&str, &[&str]); 8] = [
        (
            "v 0 0 0\nv 0 x 0\n",
            &["line 2", "`x`", "expected a number"],
        ),
        ("v 0 0\n", &["line 1", "at least 3 numbers"]),
        (
            "v 0 0 0\nv 1 0 0\nf 1 2\n",
            &["line 3", "at least 3 corners"],
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
            &["line 4", "`0`", "out of range", "1..=3"],
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
            &["line 4", "`-4`", "-3..=-1"],
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n",
            &["line 4", "`1/a`", "integer texture coordinate index"],
        ),
        (
            "v 0 0 0\ncurv 0 1\n",
            &["line 2", "`curv`", "expected an OBJ statement"],
        ),
        ("vn 0 0 0\n", &["line 1", "non-zero"]),
    ];
    for (text, parts) in cases {
        let msg = parse_obj(text).unwrap_err().to_string();
        for p in parts {
            assert!(msg.contains(p), "`{msg}` lacks `{p}` for {text:?}");
        }
    }
    // One attribute per vertex.
    let text =
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 0.5 0\nf 1/1 2/1 3/1\nf 2/2 4/1 3/1\n";
    let e = parse_obj(text).unwrap_err();
    assert!(
        matches!(
            e,
            ObjError::ConflictingAttribute {
                line: 8,
                vertex: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 2 4 3\n";
    let msg = parse_obj(text).unwrap_err().to_string();
    assert!(msg.contains("vertex 4 has no texture coordinate"), "{msg}");
}

#[test]
fn io_errors_name_the_path() {
    let path = std::env::temp_dir().join("btf-meso-no-such-dir/none.obj");
    let msg = read_obj(&path).unwrap_err().to_string();
    assert!(msg.contains("btf-meso-no-such-dir/none.obj"), "{msg}");
    let msg = write_obj(&path, &btf_meso::Mesh::default())
        .unwrap_err()
        .to_string();
    assert!(msg.contains("none.obj.tmp"), "{msg}");
    // A parse error inside a file names the file and the line.
    let dir = temp_dir("bad");
    let bad = dir.join("bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 nope\n").unwrap();
    let msg = read_obj(&bad).unwrap_err().to_string();
    assert!(
        msg.contains("bad.obj") && msg.contains("line 2") && msg.contains("`nope`"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
