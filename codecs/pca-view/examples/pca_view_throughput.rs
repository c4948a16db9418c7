//! Encode / decode throughput of `pca-view` on the smooth fixture.
//!
//! `cargo run --release -p codec-pca-view --example pca_view_throughput -- [views lights rows cols] [k]`
//! (default 81 81 64 64, k = 8).

use btf_codec::Codec;
use btf_codec::conformance::bench::{Args, measure};
use codec_pca_view::{PcaView, PcaViewParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let k = args.number(0, 8)?;
    let params = PcaViewParams {
        components: k,
        ..Default::default()
    };
    println!(
        "pca-view k={k} f16: {}",
        measure(&PcaView::new(params)?, args.shape)?
    );
    Ok(())
}
