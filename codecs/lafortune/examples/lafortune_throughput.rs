//! Encode / decode throughput of the `lafortune` codec on the smooth fixture.
//!
//! `cargo run --release -p codec-lafortune --example lafortune_throughput -- [views lights rows cols]
//! [lobes] [fit] [precision]` (default 81 81 64 64 1 all f16). Prints seconds, MB/s of f32
//! input, texels per second, bytes, the relative RMSE and an estimate for the paper scale
//! (65536 texels × 81 × 81).

use btf_codec::conformance::bench::{Args, measure};
use btf_codec::{Codec, compare};
use codec_lafortune::{FitMode, Lafortune, LafortuneParams, Precision};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let params = LafortuneParams {
        lobes: args.number(0, 1)?,
        fit: match args.option(1) {
            Some("per-view") => FitMode::PerView,
            _ => FitMode::All,
        },
        precision: match args.option(2) {
            Some("f32") => Precision::F32,
            _ => Precision::F16,
        },
        ..LafortuneParams::default()
    };
    println!("{params:?}, {} threads", rayon::current_num_threads());
    let m = measure(&Lafortune::new(params)?, args.shape)?;
    let e = compare(&m.fixture.values, &Lafortune::decode(&m.stream)?, None);
    let texels = m.fixture.values.shape().slice_texels() as f64;
    println!(
        "lafortune: {m}\n  {:.0} texels/s encoded, rel rmse {:.4}",
        texels / m.encode_s,
        e.rmse / e.rms_reference
    );
    let paper = 65536.0 * 6561.0 / m.samples();
    println!(
        "paper-scale estimate (65536 texels × 6561 samples, same threads): encode {:.0} s, decode {:.1} s",
        m.encode_s * paper,
        m.decode_s * paper
    );
    Ok(())
}
