//! Encode / decode throughput of `pca-global` on the smooth fixture.
//!
//! `cargo run --release -p codec-pca-global --example pca_global_throughput -- [views lights rows cols] [k]`
//! (default 81 81 64 64, k = 16).

use btf_codec::Codec;
use btf_codec::conformance::bench::{Args, measure};
use codec_pca_global::{PcaGlobal, PcaGlobalParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let params = PcaGlobalParams {
        components: args.number(0, 16)?,
        ..Default::default()
    };
    let m = measure(&PcaGlobal::new(params.clone())?, args.shape)?;
    println!("pca-global k={} f16: {m}", params.components);
    Ok(())
}
