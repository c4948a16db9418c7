//! Encode and decode throughput of `abrdf-image`: `cargo run --release -p codec-abrdf-image --example abrdf_image_throughput
//! -- [views lights rows cols] [png8|png16|jpeg] [k]` (default 81 81 64 64 png8 16).

use btf_codec::Codec;
use btf_codec::conformance::bench::{Args, measure};
use codec_abrdf_image::{AbrdfImage, AbrdfImageParams, Format};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let format = match args.option(0) {
        Some("png16") => Format::Png16,
        Some("jpeg") => Format::Jpeg,
        _ => Format::Png8,
    };
    let k = args.number(1, 16)?;
    let codec = AbrdfImage::new(AbrdfImageParams {
        format,
        texels_per_image: k,
        ..Default::default()
    })?;
    println!(
        "abrdf-image {format:?} k={k}: {}",
        measure(&codec, args.shape)?
    );
    Ok(())
}
