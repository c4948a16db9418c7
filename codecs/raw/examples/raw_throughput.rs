//! Encode and decode throughput of `raw`: `cargo run --release -p codec-raw --example raw_throughput
//! -- [views lights rows cols] [f16|u8]` (default 81 81 64 64 f16).

use btf_codec::{Codec, EncodeInput, decode_all, fixtures};
use btf_core::BtfShape;
use codec_raw::{Precision, Raw, RawParams};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dim = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
    let shape = BtfShape::new(dim(0, 81), dim(1, 81), dim(2, 64), dim(3, 64))?;
    let precision = match args.get(4).map(String::as_str) {
        Some("u8") => Precision::U8,
        _ => Precision::F16,
    };
    let t = Instant::now();
    let f = fixtures::smooth(shape);
    println!(
        "fixture {shape:?} built in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let input = EncodeInput::new(&f.values, &f.views, &f.lights)?;
    let codec = Raw::new(RawParams { precision })?;
    let mb = (shape.values() * 4) as f64 / 1e6;
    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let enc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decoded = Raw::open(&stream)?;
    let open = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let back = decode_all(decoded.as_ref())?;
    let dec = t.elapsed().as_secs_f64();
    drop(back);
    println!(
        "raw {precision:?}: {} bytes; encode {enc:.2} s ({:.0} MB/s of f32 input); open {open:.2} s; decode all views {dec:.2} s ({:.0} MB/s)",
        stream.len(),
        mb / enc,
        mb / dec
    );
    Ok(())
}
