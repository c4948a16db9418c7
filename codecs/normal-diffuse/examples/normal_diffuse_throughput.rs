//! Encode and decode throughput of the `normal-diffuse` codec on a synthetic input.
//!
//! ```text
//! cargo run --release -p codec-normal-diffuse --example normal_diffuse_throughput -- [VIEWS LIGHTS ROWS COLS] [--phong]
//! ```
//!
//! Defaults: 81 × 81 × 64 × 64 (`btf_codec::fixtures::smooth`), diffuse only. Decoding goes
//! view by view (one buffer per thread), as the runner streams it.

use btf_codec::{Codec, EncodeInput, view_len};
use btf_core::BtfShape;
use codec_normal_diffuse::{NormalDiffuse, NormalDiffuseParams, Specular};
use rayon::prelude::*;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let phong = args.iter().any(|a| a == "--phong");
    let dims: Vec<usize> = args
        .iter()
        .filter(|a| !a.starts_with("--"))
        .map(|a| a.parse::<usize>())
        .collect::<Result<_, _>>()?;
    let [views, lights, rows, cols] = match dims.as_slice() {
        [] => [81, 81, 64, 64],
        &[v, l, r, c] => [v, l, r, c],
        _ => return Err("expected VIEWS LIGHTS ROWS COLS (four integers) or nothing".into()),
    };
    let shape = BtfShape::new(views, lights, rows, cols)?;
    let t = Instant::now();
    let f = btf_codec::fixtures::smooth(shape);
    println!(
        "fixture {views} × {lights} × {rows} × {cols}: {:.2} s to build",
        t.elapsed().as_secs_f64()
    );
    let input = EncodeInput::new(&f.values, &f.views, &f.lights)?;
    let params = NormalDiffuseParams {
        specular: if phong {
            Specular::Phong
        } else {
            Specular::None
        },
        ..NormalDiffuseParams::default()
    };
    let codec = NormalDiffuse::new(params)?;
    let mb = (shape.values() * 4) as f64 / 1e6;

    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let enc = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let decoded = NormalDiffuse::open(&stream)?;
    let len = view_len(shape);
    let sum: f64 = (0..views)
        .into_par_iter()
        .map_init(
            || vec![0.0f32; len],
            |buf, v| -> Result<f64, btf_codec::CodecError> {
                decoded.decode_view(v, buf)?;
                Ok(buf.iter().map(|&x| f64::from(x)).sum())
            },
        )
        .sum::<Result<f64, _>>()?;
    let dec = t.elapsed().as_secs_f64();
    println!(
        "normal-diffuse ({}): {} bytes ({:.1} MB f32 input, ratio {:.0}:1)",
        if phong { "phong" } else { "diffuse" },
        stream.len(),
        mb,
        mb * 1e6 / stream.len() as f64
    );
    println!("  encode {enc:.2} s ({:.1} MB/s of input)", mb / enc);
    println!(
        "  decode {dec:.2} s ({:.1} MB/s of output), checksum {sum:.3e}",
        mb / dec
    );
    Ok(())
}
