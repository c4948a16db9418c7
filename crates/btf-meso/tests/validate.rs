//! One test per bad-input class of `validate`: a tiny OBJ (or mesh) that is wrong in exactly
//! one way, and the message naming the index and the expectation.

use btf_meso::Mesh;
use btf_meso::obj::parse_obj;
use btf_meso::validate::{MeshError, validate};

/// A valid 2 x 2-cell tile: 9 vertices, the centre raised to z = 0.2.
fn vertices() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            v.push([0.5 * i as f64, 0.5 * j as f64, 0.0]);
        }
    }
    v[4][2] = 0.2;
    v
}

fn faces() -> Vec<[i64; 3]> {
    let mut f = Vec::new();
    for j in 0..2 {
        for i in 0..2 {
            let a = j * 3 + i + 1;
            f.push([a, a + 1, a + 4]);
            f.push([a, a + 4, a + 3]);
        }
    }
    f
}

fn obj(v: &[[f64; 3]], f: &[[i64; 3]]) -> String {
    let mut s = String::new();
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in f {
        s += &format!("f {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

/// Parses the OBJ and validates it, expecting an error.
fn fails(v: &[[f64; 3]], f: &[[i64; 3]]) -> (MeshError, String) {
    let mesh = parse_obj(&obj(v, f)).unwrap();
    let e = validate(&mesh).unwrap_err();
    let msg = e.to_string();
    (e, msg)
}

fn has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message `{msg}` lacks `{p}`");
    }
}

#[test]
fn the_fixture_is_a_valid_tile() {
    let mesh = parse_obj(&obj(&vertices(), &faces())).unwrap();
    let r = validate(&mesh).unwrap();
    assert_eq!(
        (r.vertices, r.faces, r.edges, r.boundary_vertices),
        (9, 8, 16, 8)
    );
    assert_eq!((r.z_min, r.z_max), (0.0, 0.2));
    // Four faces with cross product (0, 0.1, 0.25), two with (0.1, 0.1, 0.25), two flat.
    let expected = 4.0 * 0.5 * 0.0725f64.sqrt() + 2.0 * 0.5 * 0.0825f64.sqrt() + 2.0 * 0.125;
    assert!(
        (r.surface_area - expected).abs() < 1e-12,
        "{} vs {expected}",
        r.surface_area
    );
    assert_eq!(r.normals_against_orientation, 0);
}

#[test]
fn non_finite_coordinates() {
    let mut v = vertices();
    v[4][2] = f64::NAN;
    let (e, msg) = fails(&v, &faces());
    assert!(matches!(e, MeshError::NonFinite { vertex: 4, .. }), "{e:?}");
    has(
        &msg,
        &["vertex 4", "non-finite position", "expected finite"],
    );
}

#[test]
fn degenerate_face_of_zero_area() {
    let mut v = vertices();
    v[4] = [0.5, 0.0, 0.0]; // face 0 = (v0, v1, v4) becomes a segment
    let (e, msg) = fails(&v, &faces());
    assert!(matches!(e, MeshError::ZeroArea { face: 0, .. }), "{e:?}");
    has(
        &msg,
        &["face 0", "degenerate", "expected an area above 1e-12"],
    );
}

#[test]
fn degenerate_face_with_a_repeated_index() {
    let mut f = faces();
    f[3] = [2, 6, 6];
    let (e, msg) = fails(&vertices(), &f);
    assert_eq!(e, MeshError::RepeatedIndex { face: 3, vertex: 5 });
    has(
        &msg,
        &[
            "face 3",
            "vertex 5 twice",
            "expected three distinct vertices",
        ],
    );
}

#[test]
fn duplicate_faces() {
    let mut f = faces();
    f.push([5, 1, 2]); // face 0 rotated
    let (e, msg) = fails(&vertices(), &f);
    assert_eq!(
        e,
        MeshError::DuplicateFace {
            face: 8,
            first: 0,
            vertices: [0, 1, 4]
        }
    );
    has(
        &msg,
        &["face 8 duplicates face 0", "expected each triangle once"],
    );
}

#[test]
fn non_manifold_edge() {
    let mut v = vertices();
    v.push([0.25, 0.1, 0.3]);
    v.push([0.25, 0.1, 0.5]);
    let mut f = faces();
    f.push([2, 1, 10]);
    f.push([1, 2, 11]);
    let (e, msg) = fails(&v, &f);
    assert_eq!(
        e,
        MeshError::NonManifoldEdge {
            a: 0,
            b: 1,
            faces: vec![0, 8, 9]
        }
    );
    has(&msg, &["edge (0, 1)", "3 faces", "expected at most 2"]);
}

#[test]
fn inconsistent_orientation() {
    let mut f = faces();
    f[0] = [1, 5, 2]; // flipped: shares 1 -> 5 with face 1
    let (e, msg) = fails(&vertices(), &f);
    assert_eq!(
        e,
        MeshError::InconsistentOrientation {
            a: 0,
            b: 4,
            first: 0,
            second: 1
        }
    );
    has(
        &msg,
        &[
            "faces 0 and 1",
            "edge 0 -> 4",
            "expected opposite directions",
        ],
    );
}

#[test]
fn not_exactly_one_boundary_loop() {
    let v = [
        [0.0, 0.0, 0.0],
        [0.4, 0.0, 0.0],
        [0.0, 0.4, 0.0],
        [1.0, 1.0, 0.0],
        [0.6, 1.0, 0.0],
        [1.0, 0.6, 0.0],
    ];
    let (e, msg) = fails(&v, &[[1, 2, 3], [4, 5, 6]]);
    assert_eq!(e, MeshError::BoundaryLoops { loops: 2 });
    has(&msg, &["2 boundary loops", "expected exactly one"]);
    // A closed tetrahedron has none.
    let t = [
        [0.2, 0.2, 0.0],
        [0.8, 0.2, 0.0],
        [0.5, 0.8, 0.0],
        [0.5, 0.4, 0.5],
    ];
    let (e, msg) = fails(&t, &[[1, 3, 2], [1, 2, 4], [2, 3, 4], [3, 1, 4]]);
    assert_eq!(e, MeshError::BoundaryLoops { loops: 0 });
    has(&msg, &["0 boundary loops"]);
}

#[test]
fn one_loop_but_not_a_disk() {
    let mut v = vertices();
    v.extend([
        [0.2, 0.2, 0.3],
        [0.8, 0.2, 0.3],
        [0.5, 0.8, 0.3],
        [0.5, 0.4, 0.6],
    ]);
    let mut f = faces();
    f.extend([[10, 12, 11], [10, 11, 13], [11, 12, 13], [12, 10, 13]]);
    let (e, msg) = fails(&v, &f);
    assert_eq!(
        e,
        MeshError::NotADisk {
            components: 2,
            euler: 3
        }
    );
    has(
        &msg,
        &[
            "2 connected components",
            "Euler characteristic 3",
            "expected 1 component",
        ],
    );
}

#[test]
fn non_manifold_boundary_vertex() {
    // Two triangles touching at vertex 0 only (a bow tie).
    let v = [
        [0.5, 0.5, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let (e, msg) = fails(&v, &[[1, 2, 3], [1, 4, 5]]);
    assert_eq!(
        e,
        MeshError::NonManifoldVertex {
            vertex: 0,
            edges: 4
        }
    );
    has(
        &msg,
        &["boundary vertex 0", "4 boundary edges", "expected 2"],
    );
}

#[test]
fn boundary_vertex_off_the_tile_box() {
    let v = [[0.2, 0.2, 0.0], [0.8, 0.2, 0.0], [0.5, 0.8, 0.0]];
    let (e, msg) = fails(&v, &[[1, 2, 3]]);
    assert!(
        matches!(e, MeshError::BoundaryOffBox { vertex: 0, .. }),
        "{e:?}"
    );
    has(
        &msg,
        &[
            "boundary vertex 0",
            "(0.2, 0.2, 0)",
            "expected x or y equal to 0 or 1",
        ],
    );
}

#[test]
fn geometry_below_the_base() {
    let mut v = vertices();
    v[4][2] = -0.1;
    let (e, msg) = fails(&v, &faces());
    assert_eq!(e, MeshError::BelowBase { vertex: 4, z: -0.1 });
    has(&msg, &["vertex 4", "z = -0.1", "expected z >= 0"]);
}

#[test]
fn geometry_outside_the_tile() {
    let mut v = vertices();
    v[4][0] = 1.5;
    let (e, msg) = fails(&v, &faces());
    assert!(
        matches!(e, MeshError::OutsideTile { vertex: 4, .. }),
        "{e:?}"
    );
    has(
        &msg,
        &["vertex 4", "(1.5, 0.5, 0.2)", "expected 0 <= x <= 1"],
    );
}

#[test]
fn opposite_sides_that_do_not_match() {
    let mut v = vertices();
    v[5][2] = 0.1; // (1, 0.5) raised, (0, 0.5) not
    let (e, msg) = fails(&v, &faces());
    assert!(
        matches!(
            e,
            MeshError::UnmatchedSide {
                vertex: 3,
                side: "x=0",
                opposite: "x=1",
                ..
            }
        ),
        "{e:?}"
    );
    has(
        &msg,
        &[
            "boundary vertex 3",
            "side x=0",
            "no partner on side x=1",
            "expected a boundary vertex at (1, 0.5, 0)",
        ],
    );
    let mut v = vertices();
    v[7][2] = 0.1;
    let (e, msg) = fails(&v, &faces());
    assert!(
        matches!(
            e,
            MeshError::UnmatchedSide {
                vertex: 1,
                side: "y=0",
                opposite: "y=1",
                ..
            }
        ),
        "{e:?}"
    );
    has(&msg, &["boundary vertex 1", "side y=0", "(0.5, 1, 0)"]);
}

#[test]
fn boundary_missing_a_tile_corner() {
    // An octagon with its corners cut: every boundary vertex is on a side, sides match.
    let v = [
        [0.3, 0.0, 0.0],
        [0.7, 0.0, 0.0],
        [1.0, 0.3, 0.0],
        [1.0, 0.7, 0.0],
        [0.7, 1.0, 0.0],
        [0.3, 1.0, 0.0],
        [0.0, 0.7, 0.0],
        [0.0, 0.3, 0.0],
        [0.5, 0.5, 0.1],
    ];
    let f: Vec<[i64; 3]> = (0..8).map(|k| [k + 1, (k + 1) % 8 + 1, 9]).collect();
    let (e, msg) = fails(&v, &f);
    assert_eq!(e, MeshError::MissingCorner { x: 0.0, y: 0.0 });
    has(
        &msg,
        &[
            "corner (0, 0)",
            "expected the boundary loop to pass through all four corners",
        ],
    );
}

#[test]
fn unused_vertex() {
    let mut v = vertices();
    v.push([0.3, 0.3, 0.3]);
    let (e, msg) = fails(&v, &faces());
    assert_eq!(e, MeshError::UnusedVertex { vertex: 9 });
    has(&msg, &["vertex 9", "used by no face"]);
}

#[test]
fn out_of_range_vertex_index() {
    // In an OBJ it is a parse error naming the line and the token ...
    let mut f = faces();
    f[2] = [2, 3, 12];
    let err = parse_obj(&obj(&vertices(), &f)).unwrap_err().to_string();
    has(&err, &["line 12", "`12`", "expected 1..=9"]);
    // ... and in a mesh built in code a validation error naming the face.
    let mut mesh = parse_obj(&obj(&vertices(), &faces())).unwrap();
    mesh.triangles[2][2] = 9;
    let e = validate(&mesh).unwrap_err();
    assert_eq!(
        e,
        MeshError::IndexOutOfRange {
            face: 2,
            index: 9,
            count: 9
        }
    );
    has(
        &e.to_string(),
        &["face 2", "vertex 9", "expected an index below 9"],
    );
}

#[test]
fn normals_count_mismatch_and_non_unit_normals() {
    let mut mesh = parse_obj(&obj(&vertices(), &faces())).unwrap();
    mesh.normals.pop();
    let e = validate(&mesh).unwrap_err();
    assert_eq!(
        e,
        MeshError::NormalsCount {
            normals: 8,
            vertices: 9
        }
    );
    has(
        &e.to_string(),
        &["8 normals for 9 vertices", "expected one normal per vertex"],
    );

    let mut mesh = parse_obj(&obj(&vertices(), &faces())).unwrap();
    mesh.normals[6] = [0.0, 0.0, 2.0];
    let e = validate(&mesh).unwrap_err();
    assert_eq!(
        e,
        MeshError::NonUnitNormal {
            vertex: 6,
            length: 2.0
        }
    );
    has(
        &e.to_string(),
        &["vertex 6", "length 2", "expected unit length"],
    );

    let mut mesh = parse_obj(&obj(&vertices(), &faces())).unwrap();
    mesh.uvs = Some(vec![[0.0; 2]; 3]);
    let e = validate(&mesh).unwrap_err();
    assert_eq!(
        e,
        MeshError::UvsCount {
            uvs: 3,
            vertices: 9
        }
    );

    let e = validate(&Mesh::default()).unwrap_err();
    assert_eq!(e, MeshError::Empty);
}
