//! Encode / decode throughput of the `lafortune` codec on the smooth fixture.
//!
//! `cargo run --release -p codec-lafortune --example lafortune_throughput -- [views lights rows cols]
//! [lobes] [fit] [precision]` (default 81 81 64 64 1 all f16). Prints seconds, MB/s of f32
//! input, texels per second, bytes, the relative RMSE and an estimate for the paper scale
//! (65536 texels × 81 × 81).

use btf_codec::{Codec, EncodeInput, compare, decode_all, fixtures};
use btf_core::BtfShape;
use codec_lafortune::{FitMode, Lafortune, LafortuneParams, Precision};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: usize| -> Result<usize, Box<dyn std::error::Error>> {
        Ok(args.get(i).map(|s| s.parse()).transpose()?.unwrap_or(d))
    };
    let shape = BtfShape::new(num(0, 81)?, num(1, 81)?, num(2, 64)?, num(3, 64)?)?;
    let params = LafortuneParams {
        lobes: num(4, 1)?,
        fit: match args.get(5).map(String::as_str) {
            Some("per-view") => FitMode::PerView,
            _ => FitMode::All,
        },
        precision: match args.get(6).map(String::as_str) {
            Some("f32") => Precision::F32,
            _ => Precision::F16,
        },
        ..LafortuneParams::default()
    };
    println!(
        "shape {shape:?}, {params:?}, {} threads",
        rayon::current_num_threads()
    );
    let t = Instant::now();
    let f = fixtures::smooth(shape);
    println!("fixture: {:.2} s", t.elapsed().as_secs_f64());
    let codec = Lafortune::new(params)?;
    let input = EncodeInput::new(&f.values, &f.views, &f.lights)?;
    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let enc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decoded = decode_all(Lafortune::open(&stream)?.as_ref())?;
    let dec = t.elapsed().as_secs_f64();
    let mb = shape.values() as f64 * 4.0 / 1e6;
    let texels = shape.slice_texels() as f64;
    let e = compare(&f.values, &decoded, None);
    println!(
        "encode {enc:.2} s ({:.1} MB/s, {:.0} texels/s), decode {dec:.2} s ({:.1} MB/s), {} bytes ({:.2}% of f32), rel rmse {:.4}",
        mb / enc,
        texels / enc,
        mb / dec,
        stream.len(),
        100.0 * stream.len() as f64 / (mb * 1e6),
        e.rmse / e.rms_reference
    );
    let per_sample = enc / (texels * (shape.views * shape.lights) as f64);
    let paper = per_sample * 65536.0 * 6561.0;
    println!(
        "paper-scale estimate (65536 texels × 6561 samples, same threads): encode {paper:.0} s, decode {:.1} s",
        dec / (texels * (shape.views * shape.lights) as f64) * 65536.0 * 6561.0
    );
    Ok(())
}
