//! Test-side writers of the measured formats, made from the layouts in the crate docs
//! independently of the crate's writers.
#![allow(dead_code)]

use std::path::PathBuf;

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("btf-measured-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Asserts that the error message `msg` names every one of `parts`.
#[track_caller]
pub fn assert_mentions(msg: &str, parts: &[&str]) {
    for part in parts {
        assert!(msg.contains(part), "{msg}");
    }
}

/// Scalar encodings of a factor block.
#[derive(Clone, Copy)]
pub enum Scalar {
    F16,
    F32,
    F64,
}

impl Scalar {
    pub fn size(self) -> u8 {
        match self {
            Scalar::F16 => 2,
            Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    pub fn put(self, out: &mut Vec<u8>, x: f32) {
        match self {
            Scalar::F16 => out.extend_from_slice(&half::f16::from_f32(x).to_le_bytes()),
            Scalar::F32 => out.extend_from_slice(&x.to_le_bytes()),
            Scalar::F64 => out.extend_from_slice(&f64::from(x).to_le_bytes()),
        }
    }
}

/// A hand-built DFMF file.
pub struct HandDfmf {
    pub views: Vec<(f32, f32)>,
    pub lights: Vec<(f32, f32)>,
    pub width: u32,
    pub height: u32,
    pub color_model: i32,
    /// Per channel: scalar kind, k, U (rows × k), SV (cols × k).
    pub channels: Vec<(Scalar, usize, Vec<f32>, Vec<f32>)>,
    /// Header size written (264 is right for version 1).
    pub header_size: u32,
    /// Rows written in each channel header (None: views · lights).
    pub rows_override: Option<u32>,
    /// Header version (1..=4): > 1 adds a cosine flag, > 2 XML, > 3 channel names.
    pub version: u32,
    /// Rotation matrices (signature suffix `R` when `Some`).
    pub rotations: Option<Vec<[f32; 9]>>,
}

pub fn u32le(out: &mut Vec<u8>, x: u32) {
    out.extend_from_slice(&x.to_le_bytes());
}
pub fn f32le(out: &mut Vec<u8>, x: f32) {
    out.extend_from_slice(&x.to_le_bytes());
}

impl HandDfmf {
    /// A small RGB file: 2 views × 3 lights, 4 × 2 texels, k = 2, factors in quarters (exact
    /// in f16 and in every f32 sum), channel 0 in f16, 1 in f32, 2 in f64.
    pub fn small() -> Self {
        let views = vec![(0.0, 0.0), (0.5, 1.0)];
        let lights = vec![(0.0, 0.0), (0.25, 2.0), (0.75, 4.0)];
        let (w, h) = (4u32, 2u32);
        let rows = views.len() * lights.len();
        let cols = (w * h) as usize;
        let k = 2;
        let channels = [Scalar::F16, Scalar::F32, Scalar::F64]
            .into_iter()
            .enumerate()
            .map(|(ch, s)| {
                let u = (0..rows * k)
                    .map(|i| ((i * 7 + ch * 3) % 9) as f32 * 0.25 - 1.0)
                    .collect();
                let sv = (0..cols * k)
                    .map(|i| ((i * 5 + ch) % 7) as f32 * 0.25)
                    .collect();
                (s, k, u, sv)
            })
            .collect();
        HandDfmf {
            views,
            lights,
            width: w,
            height: h,
            color_model: 0,
            channels,
            header_size: 264,
            rows_override: None,
            version: 1,
            rotations: None,
        }
    }

    /// The dense values the file encodes: `[v][l][row][col][ch]` with file column
    /// `row · width + col` (the project's row r = file column block r).
    pub fn dense(&self) -> Vec<f32> {
        let (nl, w, h) = (self.lights.len(), self.width as usize, self.height as usize);
        let mut out = Vec::new();
        for v in 0..self.views.len() {
            for l in 0..nl {
                for r in 0..h {
                    for c in 0..w {
                        for (_, k, u, sv) in &self.channels {
                            let row = v * nl + l;
                            let col = r * w + c;
                            let mut s = 0.0f32;
                            for j in 0..*k {
                                s += u[row * k + j] * sv[col * k + j];
                            }
                            out.push(s);
                        }
                    }
                }
            }
        }
        out
    }

    /// The signature, common header (with the version's extra fields) and geometry.
    pub fn common(&self, signature: &[u8]) -> Vec<u8> {
        let mut b = signature.to_vec();
        if self.rotations.is_some() {
            b.push(b'R');
        }
        let start = b.len();
        u32le(&mut b, self.header_size);
        u32le(&mut b, self.version);
        for _ in 0..3 {
            b.extend_from_slice(&[b'x'; 80]);
        }
        f32le(&mut b, 10.0);
        for _ in 0..3 {
            f32le(&mut b, 1.0);
        }
        if self.version > 1 {
            u32le(&mut b, 1); // cosine flag
        }
        if self.version > 2 {
            let xml = b"<btf/>";
            u32le(&mut b, xml.len() as u32);
            b.extend_from_slice(xml);
        }
        if self.version > 3 {
            u32le(&mut b, 3);
            for name in ["Y", "U", "V"] {
                u32le(&mut b, 1);
                b.extend_from_slice(name.as_bytes());
            }
        }
        if self.header_size == 0 {
            // 0: write the right size.
            let n = (b.len() - start) as u32;
            b[start..start + 4].copy_from_slice(&n.to_le_bytes());
        }
        u32le(&mut b, self.views.len() as u32);
        for &(t, p) in &self.views {
            f32le(&mut b, t);
            f32le(&mut b, p);
            u32le(&mut b, self.lights.len() as u32);
            for &(t, p) in &self.lights {
                f32le(&mut b, t);
                f32le(&mut b, p);
            }
        }
        u32le(&mut b, self.width);
        u32le(&mut b, self.height);
        if let Some(rot) = &self.rotations {
            u32le(&mut b, rot.len() as u32);
            for m in rot {
                for &x in m {
                    f32le(&mut b, x);
                }
            }
        }
        b
    }

    pub fn bytes(&self) -> Vec<u8> {
        let mut b = self.common(b"!DFMF08FC");
        u32le(&mut b, self.channels[0].1 as u32);
        b.extend_from_slice(&self.color_model.to_le_bytes());
        for _ in 0..12 {
            f32le(&mut b, 0.0);
        }
        let rows = self
            .rows_override
            .unwrap_or((self.views.len() * self.lights.len()) as u32);
        for (s, k, u, sv) in &self.channels {
            b.push(s.size());
            u32le(&mut b, *k as u32);
            u32le(&mut b, rows);
            u32le(&mut b, self.width * self.height);
            for j in 0..*k {
                s.put(&mut b, (k - j) as f32);
            }
            for &x in u {
                s.put(&mut b, x);
            }
            for &x in sv {
                s.put(&mut b, x);
            }
        }
        b
    }
}
