//! The `lpca` codec: parameters checked, the payload written and parsed, views decoded.

use crate::fit::{FitSettings, LocalModel, fit};
use crate::params::{
    LpcaParams, MAX_CLUSTERS, MAX_COMPONENTS, MAX_ITERATIONS, MAX_REDUCED_DIMS, Precision,
};
use btf_codec::stream::{ByteReader, ByteWriter};
use btf_codec::transform::Transform;
use btf_codec::{Codec, CodecError, Decoded, EncodeInput, Result};
use btf_core::BtfShape;
use codec_pca_view::store::{read_header, read_vector, write_header, write_view_blocks};
use faer::{MatMut, MatRef};

/// Payload format version written and accepted.
pub const FORMAT: u8 = 1;

/// Local PCA (Müller, Meseth and Klein 2003).
#[derive(Debug, Clone)]
pub struct Lpca(LpcaParams);

/// Bytes per stored cluster index for `clusters` clusters.
fn index_bytes(clusters: usize) -> usize {
    if clusters <= 256 { 1 } else { 2 }
}

impl Codec for Lpca {
    type Params = LpcaParams;
    const NAME: &'static str = "lpca";
    const DESCRIPTION: &'static str =
        "local PCA: texels clustered by ABRDF, one mean + k components per cluster";
    /// More components per cluster never raise a cluster's PCA error (`clusters` is not
    /// listed: k-means can land differently for another count).
    const MONOTONE_KNOBS: &'static [&'static str] = &["components"];

    fn new(p: LpcaParams) -> Result<Self> {
        let check = |name: &'static str, x: usize, lo: usize, hi: usize| {
            CodecError::check_range(Self::NAME, name, x, lo, hi)
        };
        check("clusters", p.clusters, 1, MAX_CLUSTERS)?;
        check("components", p.components, 1, MAX_COMPONENTS)?;
        check("reduced_dims", p.reduced_dims, 1, MAX_REDUCED_DIMS)?;
        check("kmeans_iterations", p.kmeans_iterations, 0, MAX_ITERATIONS)?;
        check("iterations", p.iterations, 0, MAX_ITERATIONS)?;
        Ok(Lpca(p))
    }

    fn params(&self) -> &LpcaParams {
        &self.0
    }

    fn encode_payload(&self, input: &EncodeInput<'_>, out: &mut ByteWriter) -> Result<()> {
        let s = input.shape();
        let (n, cols) = (s.slice_texels(), s.views * s.lights * 3);
        let p = &self.0;
        // `new` checked the lower bounds; the input bounds the counts from above.
        let at_most = |name: &'static str, x: usize, max: usize, of: &str| {
            if x > max {
                let range = format!("1..={max} ({of} of the input)");
                return Err(CodecError::parameter(Self::NAME, name, x, range));
            }
            Ok(())
        };
        at_most("components", p.components, cols, "views · lights · 3")?;
        at_most("clusters", p.clusters, n, "the texels")?;
        let settings = FitSettings {
            clusters: p.clusters,
            components: p.components,
            mask: p.mask,
            reduced_dims: p.reduced_dims,
            kmeans_iterations: p.kmeans_iterations,
            iterations: p.iterations,
            seed: input.seed,
        };
        let model = p
            .transform
            .fit_on(input, |input| fit(input, settings))
            .map_err(|e| CodecError::backend(Self::NAME, "fitting the local PCA", e))?;
        write_model(out, &model, s, p.precision, p.transform);
        Ok(())
    }

    fn decode_payload(shape: BtfShape, payload: &[u8]) -> Result<Box<dyn Decoded>> {
        let mut r = ByteReader::new(payload);
        let (p, transform, _) = read_header(
            &mut r,
            FORMAT,
            ["lpca format", "lpca precision", "lpca transform"],
        )?;
        let (n, views, d) = (shape.slice_texels(), shape.views, 3 * shape.lights);
        let cols = views.saturating_mul(d);
        let nc = r.u32_in("lpca clusters", 1..=n.min(MAX_CLUSTERS) as u32)? as usize;
        let k = r.u32_in("lpca components", 1..=cols.min(MAX_COMPONENTS) as u32)? as usize;
        let ib = index_bytes(nc);
        let raw = r.take(n.saturating_mul(ib), "lpca cluster indices")?;
        let mut assignment = Vec::with_capacity(n);
        for t in 0..n {
            let c = if ib == 1 {
                usize::from(raw[t])
            } else {
                usize::from(u16::from_le_bytes([raw[2 * t], raw[2 * t + 1]]))
            };
            if c >= nc {
                return Err(CodecError::corrupt(
                    "lpca cluster index",
                    c,
                    format!("below {nc} (the clusters)"),
                ));
            }
            assignment.push(c);
        }
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); nc];
        for (t, &c) in assignment.iter().enumerate() {
            members[c].push(t as u32);
        }
        let per_cluster = views
            .saturating_mul(k)
            .saturating_mul(p.vector_bytes(d))
            .saturating_add(views.saturating_mul(p.of_means().vector_bytes(d)));
        let expected = members.iter().fold(0usize, |a, m| {
            a.saturating_add(per_cluster)
                .saturating_add(k.saturating_mul(p.vector_bytes(m.len())))
        });
        if r.remaining() != expected {
            return Err(CodecError::corrupt(
                "lpca payload length",
                r.remaining(),
                format!(
                    "{expected} bytes after the indices for {shape:?} with {nc} clusters of {k} components"
                ),
            ));
        }
        // Per (cluster, view): the mean row, then the k basis rows (`(k + 1) × lights · 3`).
        let kk = k + 1;
        let mut basis = vec![0.0f32; nc * cols * kk];
        let mut weights = vec![0.0f32; n * k];
        for (c, m) in members.iter().enumerate() {
            for v in 0..views {
                let at = (c * views + v) * kk * d;
                basis[at..at + d].copy_from_slice(&read_vector(
                    &mut r,
                    d,
                    p.of_means(),
                    "lpca mean",
                )?);
            }
            for q in 0..k {
                for v in 0..views {
                    let at = ((c * views + v) * kk + q + 1) * d;
                    basis[at..at + d].copy_from_slice(&read_vector(&mut r, d, p, "lpca basis")?);
                }
            }
            for q in 0..k {
                let part = read_vector(&mut r, m.len(), p, "lpca weights")?;
                for (&t, &w) in m.iter().zip(&part) {
                    weights[t as usize * k + q] = w;
                }
            }
        }
        r.finish("lpca payload")?;
        Ok(Box::new(LpcaDecoded {
            shape,
            k,
            clusters: nc,
            assignment: assignment.into_iter().map(|c| c as u32).collect(),
            basis,
            weights,
            transform,
        }))
    }
}

/// Writes a model: the header (`u8` format, `u8` precision, and the `u8` transform unless it is
/// linear), `u32` clusters, `u32` k, the cluster index of
/// every texel (u8 up to 256 clusters, else u16), then per cluster its mean per view, its
/// basis per (component, view) and its weights per component.
fn write_model(out: &mut ByteWriter, m: &LocalModel, s: BtfShape, p: Precision, t: Transform) {
    let d = 3 * s.lights;
    let nc = m.clusters.len();
    let k = m.clusters.first().map_or(0, |c| c.linear.components());
    write_header(out, FORMAT, p, t);
    out.u32(nc as u32);
    out.u32(k as u32);
    for &c in &m.assignment {
        if index_bytes(nc) == 1 {
            out.u8(c as u8);
        } else {
            out.u16(c as u16);
        }
    }
    for c in &m.clusters {
        write_view_blocks(out, &c.linear, (s.views, d), p);
    }
}

/// A parsed `lpca` stream, laid out for decoding one view: per (cluster, view) the mean row
/// and the k basis rows are one contiguous row-major `(k + 1) × lights · 3` matrix.
struct LpcaDecoded {
    shape: BtfShape,
    k: usize,
    clusters: usize,
    /// Cluster of every texel.
    assignment: Vec<u32>,
    /// `clusters × views × (k + 1) × lights · 3`.
    basis: Vec<f32>,
    /// `texels × k`.
    weights: Vec<f32>,
    /// Undone on every decoded view.
    transform: Transform,
}

/// Texels per block of [`LpcaDecoded::decode_view`]: grouped by cluster, one product per
/// cluster present, rows kept in cache while scattered into the view layout.
const DECODE_BLOCK: usize = 2048;

impl Decoded for LpcaDecoded {
    fn shape(&self) -> BtfShape {
        self.shape
    }

    fn decode_view(&self, v: usize, out: &mut [f32]) -> Result<()> {
        let s = self.shape;
        btf_codec::check_view_buffer(s, v, out)?;
        let (n, lights, views, k, nc) =
            (s.slice_texels(), s.lights, s.views, self.k, self.clusters);
        let (d, kk) = (3 * lights, self.k + 1);
        let block = DECODE_BLOCK.min(n);
        let mut rows = vec![0.0f32; block * d];
        let mut w = vec![0.0f32; block * kk];
        let mut sorted = vec![0usize; block];
        let mut start = vec![0usize; nc + 1];
        for t0 in (0..n).step_by(block) {
            let len = block.min(n - t0);
            // Counting sort of the block's texels by cluster.
            start.fill(0);
            for &c in &self.assignment[t0..t0 + len] {
                start[c as usize + 1] += 1;
            }
            for c in 0..nc {
                start[c + 1] += start[c];
            }
            let mut next = start.clone();
            for (i, &c) in self.assignment[t0..t0 + len].iter().enumerate() {
                let at = &mut next[c as usize];
                sorted[*at] = i;
                w[*at * kk] = 1.0;
                w[*at * kk + 1..(*at + 1) * kk]
                    .copy_from_slice(&self.weights[(t0 + i) * k..(t0 + i + 1) * k]);
                *at += 1;
            }
            // rows (sorted order) = [1 w] · [mean; basis] per cluster.
            for c in 0..nc {
                let (a, b) = (start[c], start[c + 1]);
                if a == b {
                    continue;
                }
                let at = (c * views + v) * kk * d;
                crate::linalg::gemm_f32(
                    MatMut::from_row_major_slice_mut(&mut rows[a * d..b * d], b - a, d),
                    false,
                    MatRef::from_row_major_slice(&w[a * kk..b * kk], b - a, kk),
                    MatRef::from_row_major_slice(&self.basis[at..at + kk * d], kk, d),
                );
            }
            for l in 0..lights {
                let dst = &mut out[3 * (l * n + t0)..3 * (l * n + t0 + len)];
                for (row, &i) in rows.chunks_exact(d).zip(&sorted[..len]) {
                    dst[3 * i..3 * i + 3].copy_from_slice(&row[3 * l..3 * l + 3]);
                }
            }
        }
        self.transform.inverse_in_place(out);
        Ok(())
    }
}
