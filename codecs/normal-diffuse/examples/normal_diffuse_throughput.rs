//! Encode and decode throughput of the `normal-diffuse` codec on a synthetic input.
//!
//! ```text
//! cargo run --release -p codec-normal-diffuse --example normal_diffuse_throughput -- [VIEWS LIGHTS ROWS COLS] [--phong]
//! ```
//!
//! Defaults: 81 × 81 × 64 × 64 (`btf_codec::fixtures::smooth`), diffuse only. Decoding goes
//! view by view (one buffer per thread), as the runner streams it.

use btf_codec::Codec;
use btf_codec::conformance::bench::{Args, measure};
use codec_normal_diffuse::{NormalDiffuse, NormalDiffuseParams, Specular};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let (specular, name) = if args.flag("phong") {
        (Specular::Phong, "phong")
    } else {
        (Specular::None, "diffuse")
    };
    let codec = NormalDiffuse::new(NormalDiffuseParams {
        specular,
        ..NormalDiffuseParams::default()
    })?;
    println!("normal-diffuse ({name}): {}", measure(&codec, args.shape)?);
    Ok(())
}
