//! `pca-global` encode time and error on masked against unmasked input of the same size.
//!
//! `cargo run --release -p codec-pca-global --example pca_global_masked -- [VIEWS LIGHTS ROWS COLS] [KS [LO HI [EM]]] [--masked-only|--unmasked-only] [--f32] [--f16-input] [--profile]`
//! (default 81 81 64 64, KS = `1,8,32`, holes LO = 0.1 of the texels at the zenith view to
//! HI = 0.3 at 75°, EM = the default `em_iterations`; `--f16-input` stores the input as f16).
//!
//! The input (examples/common): btf-codec's smooth BTF plus 12 decaying random texture factors
//! and noise σ = 0.002, f32; the masked input is the same values with holes (garbage 0.5
//! written there). Encodes with the codec's defaults (f16 unless `--f32`) at each k, decodes,
//! and prints encode seconds (wall, and CPU seconds of all threads: on a shared machine, CPU / 2
//! bounds what two idle cores would take) and the error over defined values (RMSE / RMS of the
//! input);
//! `--profile` runs the fit once more alone and prints where its time went
//! ([`codec_pca_global::fit::FitProfile`]).

mod common;

use btf_codec::conformance::bench::Args;
use btf_codec::{Codec, EncodeInput, compare};
use codec_pca_global::fit::fit_profiled;
use codec_pca_global::{PcaGlobal, PcaGlobalParams};
use codec_pca_view::Precision;
use std::time::Instant;

/// CPU seconds (user + system, all threads) of this process so far, from /proc/self/stat
/// (Linux, clock ticks of 10 ms); None elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesized command name: state is field 3, utime 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::from_env()?;
    let shape = args.shape;
    let ks: Vec<usize> = args
        .option(0)
        .unwrap_or("1,8,32")
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let (lo, hi) = (args.number(1, 0.1f64)?, args.number(2, 0.3f64)?);
    let em = args.number(3, PcaGlobalParams::default().em_iterations)?;
    let precision = if args.flag("f32") {
        Precision::F32
    } else {
        Precision::F16
    };
    let mut cases = Vec::new();
    if !args.flag("masked-only") {
        cases.push(("unmasked", None));
    }
    if !args.flag("unmasked-only") {
        cases.push(("masked", Some((lo, hi))));
    }
    println!(
        "pca-global on {shape:?} ({:.0} MB f32), {precision:?}, em_iterations {em}, {} threads",
        shape.values() as f64 * 4e-6,
        rayon::current_num_threads()
    );
    for (name, holes) in cases {
        let t = Instant::now();
        let mut input = common::build(shape, holes, 7);
        if args.flag("f16-input") {
            // Stored as f16, as rd stores its BTFs and Flat-BTFs: half the bytes per pass.
            input.values = input.values.to_f16();
        }
        let build_s = t.elapsed().as_secs_f64();
        let undefined = input.mask.as_ref().map_or(0.0, |m| {
            1.0 - m.count_defined() as f64 / (shape.views * shape.slice_texels()) as f64
        });
        println!(
            "{name}: input built in {build_s:.1} s, {:.1} % of texel-views undefined",
            100.0 * undefined
        );
        let mut enc = EncodeInput::new(&input.values, &input.views, &input.lights)?;
        if let Some(m) = &input.mask {
            enc = enc.with_mask(m)?;
        }
        let t = Instant::now();
        enc.validate()?;
        println!(
            "  EncodeInput::validate (btf-codec, part of every encode): {:.2} s",
            t.elapsed().as_secs_f64()
        );
        for &k in &ks {
            let codec = PcaGlobal::new(PcaGlobalParams {
                components: k,
                em_iterations: em,
                precision,
                ..Default::default()
            })?;
            let (t, cpu) = (Instant::now(), cpu_seconds());
            let stream = codec.encode(&enc)?;
            let encode_s = t.elapsed().as_secs_f64();
            let cpu_s = cpu_seconds().zip(cpu).map_or(f64::NAN, |(b, a)| b - a);
            let decoded = PcaGlobal::decode(&stream)?;
            let e = compare(&input.values, &decoded, input.mask.as_ref());
            println!(
                "  {name:<8} k {k:>2}: encode {encode_s:>7.2} s (CPU {cpu_s:.2} s), {} bytes, rmse {:.4e} = {:.5} × rms",
                stream.len(),
                e.rmse,
                e.rmse / e.rms_reference
            );
            if args.flag("profile") {
                let p = codec.params();
                let (_, prof) = fit_profiled(&enc, p.fit_settings(k, enc.seed))?;
                println!("           fit alone: {prof:?}");
            }
        }
    }
    Ok(())
}
