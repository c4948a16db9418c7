//! Encode / decode throughput of `pca-global` on the smooth fixture.
//!
//! `cargo run --release -p codec-pca-global --example pca_global_throughput -- [views lights rows cols [k]]`
//! (default 81 81 64 64, k = 16).

use btf_codec::{Codec, EncodeInput, fixtures, view_len};
use btf_core::BtfShape;
use codec_pca_global::{PcaGlobal, PcaGlobalParams};
use rayon::prelude::*;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let dims = if a.len() >= 4 {
        [a[0], a[1], a[2], a[3]]
    } else {
        [81, 81, 64, 64]
    };
    let k = a.get(4).copied().unwrap_or(16);
    let shape = BtfShape::new(dims[0], dims[1], dims[2], dims[3])?;
    let t = Instant::now();
    let f = fixtures::smooth(shape);
    println!("fixture {shape:?}: {:.2} s", t.elapsed().as_secs_f64());
    let input = EncodeInput::new(&f.values, &f.views, &f.lights)?;
    let codec = PcaGlobal::new(PcaGlobalParams {
        components: k,
        ..Default::default()
    })?;
    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let enc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let d = PcaGlobal::open(&stream)?;
    let len = view_len(shape);
    (0..shape.views)
        .into_par_iter()
        .try_for_each_init(|| vec![0.0f32; len], |buf, v| d.decode_view(v, buf))?;
    let dec = t.elapsed().as_secs_f64();
    let mb = (shape.values() * 4) as f64 / 1e6;
    println!(
        "pca-global k={k} f16: encode {enc:.3} s ({:.1} MB/s of f32 input), decode all views {dec:.3} s ({:.1} MB/s), {} bytes (ratio {:.1})",
        mb / enc,
        mb / dec,
        stream.len(),
        mb * 1e6 / stream.len() as f64
    );
    Ok(())
}
