//! Wavefront OBJ reading and writing of tile meshes.
//!
//! Reading accepts `v`, `vt`, `vn` and `f` statements (polygons are triangulated as fans,
//! corners may be `v`, `v/vt`, `v//vn` or `v/vt/vn`, indices may be negative, i.e. relative to
//! the end of the list so far). `o`, `g`, `s`, `usemtl`, `mtllib` and comments are ignored;
//! any other statement is an error. A [`Mesh`] has one attribute per vertex, so a vertex must
//! get the same `vt` and `vn` values at every corner that uses it. Vertices without a `vn`
//! get area-weighted normals; given normals are normalized.
//!
//! Writing uses Rust's shortest round-trip formatting, so reading a written file gives back
//! exactly the same numbers, and writes atomically (`PATH.tmp`, then rename).

use crate::mesh::Mesh;
use crate::vec3::normalize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Why an OBJ file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ObjError {
    /// A file system error.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A parse error inside a file.
    #[error("{}: {source}", .path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// The parse error.
        source: Box<ObjError>,
    },
    /// A malformed token.
    #[error("line {line}: invalid token `{token}` (expected {expected})")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// The offending token (or statement).
        token: String,
        /// What was expected.
        expected: String,
    },
    /// An index outside the list it refers to.
    #[error(
        "line {line}: {kind} index `{token}` is out of range (expected 1..={count} or -{count}..=-1)"
    )]
    IndexOutOfRange {
        /// 1-based line number.
        line: usize,
        /// The offending token.
        token: String,
        /// `vertex`, `texture coordinate` or `normal`.
        kind: &'static str,
        /// Size of that list at this line.
        count: usize,
    },
    /// A vertex given two different texture coordinates or normals by different corners.
    #[error(
        "line {line}: vertex {vertex} gets a second, different {kind} (expected one {kind} per vertex)"
    )]
    ConflictingAttribute {
        /// 1-based line number.
        line: usize,
        /// 1-based vertex index.
        vertex: usize,
        /// `texture coordinate` or `normal`.
        kind: &'static str,
    },
    /// Some faces give texture coordinates and others do not.
    #[error(
        "vertex {vertex} has no texture coordinate while other vertices do (expected `vt` on every face corner or on none)"
    )]
    MissingTextureCoordinate {
        /// 1-based vertex index.
        vertex: usize,
    },
}

fn syntax(line: usize, token: &str, expected: &str) -> ObjError {
    ObjError::Syntax {
        line,
        token: token.to_string(),
        expected: expected.to_string(),
    }
}

/// Reads an OBJ file (see the module docs for what is accepted).
pub fn read_obj(path: impl AsRef<Path>) -> Result<Mesh, ObjError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ObjError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_obj(&text).map_err(|e| ObjError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

fn numbers<const N: usize>(
    line: usize,
    tokens: &[&str],
    what: &str,
    min: usize,
) -> Result<[f64; N], ObjError> {
    if tokens.len() < min {
        let got = tokens.join(" ");
        return Err(syntax(
            line,
            &got,
            &format!("at least {min} numbers for {what}"),
        ));
    }
    let mut out = [0.0; N];
    for (k, tok) in tokens.iter().enumerate() {
        let v: f64 = tok
            .parse()
            .map_err(|_| syntax(line, tok, &format!("a number for {what}")))?;
        if k < N {
            out[k] = v;
        }
    }
    Ok(out)
}

fn resolve(
    line: usize,
    token: &str,
    raw: &str,
    count: usize,
    kind: &'static str,
) -> Result<usize, ObjError> {
    let i: i64 = raw
        .parse()
        .map_err(|_| syntax(line, token, &format!("an integer {kind} index")))?;
    let out_of_range = || ObjError::IndexOutOfRange {
        line,
        token: token.to_string(),
        kind,
        count,
    };
    if i > 0 && (i as usize) <= count {
        Ok(i as usize - 1)
    } else if i < 0 && i.unsigned_abs() as usize <= count {
        Ok(count - i.unsigned_abs() as usize)
    } else {
        Err(out_of_range())
    }
}

/// Sets `slot` to `value`, or checks it equals a value set before.
fn assign<T: PartialEq + Copy>(
    slot: &mut Option<T>,
    value: T,
    line: usize,
    vertex: usize,
    kind: &'static str,
) -> Result<(), ObjError> {
    match slot {
        Some(old) if *old != value => Err(ObjError::ConflictingAttribute {
            line,
            vertex: vertex + 1,
            kind,
        }),
        _ => {
            *slot = Some(value);
            Ok(())
        }
    }
}

/// Parses OBJ text (see the module docs for what is accepted).
pub fn parse_obj(text: &str) -> Result<Mesh, ObjError> {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut texcoords: Vec<[f64; 2]> = Vec::new();
    let mut normals_in: Vec<[f64; 3]> = Vec::new();
    let mut uv_of: Vec<Option<[f64; 2]>> = Vec::new();
    let mut normal_of: Vec<Option<[f64; 3]>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for (n, raw_line) in text.lines().enumerate() {
        let line = n + 1;
        let content = raw_line.split('#').next().unwrap_or("");
        let tokens: Vec<&str> = content.split_whitespace().collect();
        let Some((&keyword, args)) = tokens.split_first() else {
            continue;
        };
        match keyword {
            "v" => {
                let p = numbers::<3>(line, args, "a vertex position (x y z)", 3)?;
                positions.push(p);
                uv_of.push(None);
                normal_of.push(None);
            }
            "vt" => texcoords.push(numbers::<2>(line, args, "a texture coordinate (s t)", 1)?),
            "vn" => {
                let v = numbers::<3>(line, args, "a normal (x y z)", 3)?;
                let unit = normalize(v).ok_or_else(|| {
                    syntax(line, &args.join(" "), "a normal of non-zero finite length")
                })?;
                normals_in.push(unit);
            }
            "f" => {
                if args.len() < 3 {
                    return Err(syntax(
                        line,
                        content.trim(),
                        "a face with at least 3 corners",
                    ));
                }
                let mut corners = Vec::with_capacity(args.len());
                for &tok in args {
                    let parts: Vec<&str> = tok.split('/').collect();
                    if parts.len() > 3 || parts[0].is_empty() {
                        return Err(syntax(line, tok, "a face corner v, v/vt, v//vn or v/vt/vn"));
                    }
                    let v = resolve(line, tok, parts[0], positions.len(), "vertex")?;
                    if let Some(t) = parts.get(1).filter(|s| !s.is_empty()) {
                        let t = resolve(line, tok, t, texcoords.len(), "texture coordinate")?;
                        assign(&mut uv_of[v], texcoords[t], line, v, "texture coordinate")?;
                    }
                    if let Some(nn) = parts.get(2).filter(|s| !s.is_empty()) {
                        let nn = resolve(line, tok, nn, normals_in.len(), "normal")?;
                        assign(&mut normal_of[v], normals_in[nn], line, v, "normal")?;
                    }
                    corners.push(v as u32);
                }
                for k in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            "o" | "g" | "s" | "usemtl" | "mtllib" => {}
            other => {
                return Err(syntax(
                    line,
                    other,
                    "an OBJ statement v, vt, vn, f, o, g, s, usemtl or mtllib",
                ));
            }
        }
    }
    let uvs = if uv_of.iter().any(Option::is_some) {
        let mut used = vec![false; positions.len()];
        for t in &triangles {
            for &i in t {
                used[i as usize] = true;
            }
        }
        let mut out = Vec::with_capacity(positions.len());
        for (v, uv) in uv_of.iter().enumerate() {
            match uv {
                Some(uv) => out.push(*uv),
                None if used[v] => {
                    return Err(ObjError::MissingTextureCoordinate { vertex: v + 1 });
                }
                None => out.push([0.0, 0.0]),
            }
        }
        Some(out)
    } else {
        None
    };
    let mut mesh = Mesh {
        positions,
        normals: Vec::new(),
        uvs,
        triangles,
    };
    if normal_of.iter().all(Option::is_some) {
        mesh.normals = normal_of.into_iter().flatten().collect();
    } else {
        let computed = mesh.area_weighted_normals();
        mesh.normals = normal_of
            .into_iter()
            .zip(computed)
            .map(|(given, c)| given.unwrap_or(c))
            .collect();
    }
    Ok(mesh)
}

/// Formats an f64 so that parsing gives back exactly the same value.
fn num(out: &mut String, x: f64) {
    // Display and LowerExp both print the shortest round-trip digits; exponent form keeps
    // tiny values short.
    if x != 0.0 && x.abs() < 1e-4 {
        let _ = write!(out, "{x:e}");
    } else {
        let _ = write!(out, "{x}");
    }
}

/// The OBJ text of `mesh`: `v`, `vt` (when it has uvs), `vn`, then `f a/a/a ...` (1-based;
/// `a//a` without uvs).
pub fn to_obj_string(mesh: &Mesh) -> String {
    let mut s = String::with_capacity(64 * (mesh.positions.len() + mesh.triangles.len()));
    let _ = writeln!(
        s,
        "# flatbtf tile mesh: {} vertices, {} triangles",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let row = |s: &mut String, key: &str, values: &[f64]| {
        s.push_str(key);
        for &v in values {
            s.push(' ');
            num(s, v);
        }
        s.push('\n');
    };
    for p in &mesh.positions {
        row(&mut s, "v", p);
    }
    if let Some(uvs) = &mesh.uvs {
        for t in uvs {
            row(&mut s, "vt", t);
        }
    }
    for n in &mesh.normals {
        row(&mut s, "vn", n);
    }
    let with_uv = mesh.uvs.is_some();
    for t in &mesh.triangles {
        s.push('f');
        for &i in t {
            let i = i as usize + 1;
            if with_uv {
                let _ = write!(s, " {i}/{i}/{i}");
            } else {
                let _ = write!(s, " {i}//{i}");
            }
        }
        s.push('\n');
    }
    s
}

/// Writes `mesh` as OBJ to `path` atomically (to `PATH.tmp`, then renamed over `path`).
pub fn write_obj(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), ObjError> {
    let path = path.as_ref();
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ObjError::Io { path: p, source }
    };
    let text = to_obj_string(mesh);
    {
        let mut file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
        file.write_all(text.as_bytes()).map_err(io(&tmp))?;
        file.sync_all().map_err(io(&tmp))?;
    }
    std::fs::rename(&tmp, path).map_err(io(path))
}
