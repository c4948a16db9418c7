//! Encode and decode throughput of `raw`: `cargo run --release -p codec-raw --example raw_throughput
//! -- [views lights rows cols] [f16|u8]` (default 81 81 64 64 f16).

use btf_codec::Codec;
use btf_codec::conformance::bench::{Args, measure};
use codec_raw::{Precision, Raw, RawParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let precision = match args.option(0) {
        Some("u8") => Precision::U8,
        _ => Precision::F16,
    };
    let m = measure(&Raw::new(RawParams { precision })?, args.shape)?;
    println!("raw {precision:?}: {m}");
    Ok(())
}
