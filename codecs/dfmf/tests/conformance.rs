//! The shared conformance kit on the main settings of `dfmf`, and the payload as a `.btf` file.

use btf_codec::conformance::{Extreme, Kit, Promise, check_random_payloads};
use btf_codec::{Codec, EncodeInput, compare, fixtures};
use btf_core::BtfShape;
use codec_dfmf::{Dfmf, DfmfParams, btf_file_of_stream};

const BAD: &[(&str, &str)] = &[
    ("components = 0", "components"),
    ("color_model = 3", "color_model"),
    ("color_model = \"rgb\"", "expected u32"),
];

#[test]
fn conformance_default_log_luma_chroma() {
    Kit::<Dfmf>::new(DfmfParams::default())
        // measured rmse 2.9e-2 × rms on the smooth fixture: 12 rows = full rank, the error is
        // model 11's clamp at 1 (the fixture's highlights reach 1.2) plus f16 rounding.
        .promise(Promise::RelativeRmse(0.04))
        // A rank-2 RGB matrix is not rank 2 after the log / ratio colour model, and some of
        // its values lie above 1 (clamped): measured 3.6e-2 × rms with 16 components.
        .extreme(Extreme::RankK, Promise::RelativeRmse(0.05))
        // model 11 decodes clamped to [0, 1]: values up to 1e4 saturate, by design.
        .extreme(Extreme::Range, Promise::Finite)
        // Black decodes to about 2e-5 in R and B: the model adds ε = 1e-5 to U and V
        // (U = c1·Y + ε), which YUV → RGB turns into 1.14 ε and 2.03 ε.
        .extreme(
            Extreme::Black,
            Promise::Bounded {
                abs: 5e-5,
                rel: 0.0,
            },
        )
        .bad_params(BAD)
        .check();
}

#[test]
fn conformance_rgb_full_rank_is_f16_accurate() {
    // Kit shape 3 views × 4 lights: 12 rows, so 12 components span every channel exactly;
    // what is left is f16 rounding of the factors.
    let p = DfmfParams {
        components: 12,
        color_model: 0,
    };
    Kit::<Dfmf>::new(p)
        .promise(Promise::Bounded {
            abs: 2e-3,
            rel: 4e-3,
        })
        // 1e-6..1e4 in one matrix: f16 factors hold ~3 decimal digits of the largest values.
        .extreme(Extreme::Range, Promise::RelativeRmse(2e-3))
        .bad_params(BAD)
        .check();
}

#[test]
fn more_components_lower_the_error_and_raise_the_size() {
    let f = fixtures::smooth(BtfShape::new(3, 4, 6, 5).unwrap());
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let mut last = (f64::INFINITY, 0usize);
    for k in [1, 2, 4, 8] {
        let c = Dfmf::new(DfmfParams {
            components: k,
            color_model: 0,
        })
        .unwrap();
        let s = c.encode(&input).unwrap();
        let e = compare(&f.values, &Dfmf::decode(&s).unwrap(), None).rmse;
        println!("k {k}: {} bytes, rmse {e:.3e}", s.len());
        assert!(
            e <= last.0 * 1.0001 + 1e-6,
            "k {k}: rmse {e} above {}",
            last.0
        );
        assert!(
            s.len() > last.1,
            "k {k}: size {} not above {}",
            s.len(),
            last.1
        );
        last = (e, s.len());
    }
    assert!(last.0 < 0.01 * compare(&f.values, &f.values, None).rms_reference.max(1e-9) + 2e-3);
}

#[test]
fn payload_is_a_btf_file_the_reader_opens() {
    let f = fixtures::smooth(BtfShape::new(2, 3, 4, 5).unwrap());
    let input = EncodeInput::new(&f.values, &f.views, &f.lights).unwrap();
    let c = Dfmf::new(DfmfParams::default()).unwrap();
    let stream = c.encode(&input).unwrap();
    let file = btf_file_of_stream(&stream).unwrap();
    assert_eq!(&file[..9], b"!DFMF08FC");
    let dir = std::env::temp_dir().join(format!("codec-dfmf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("payload.btf");
    std::fs::write(&path, file).unwrap();
    let loaded = btf_measured::load_path(&path, &Default::default()).unwrap();
    assert_eq!(
        loaded.btf,
        Dfmf::decode(&stream).unwrap(),
        "reader and codec decode alike"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fuzzed_payloads_never_panic() {
    // Random bytes after a plausible signature: every one must be an error or a finite decode.
    check_random_payloads::<Dfmf>(
        5,
        300,
        400,
        &[0, b'!', b'D', b'F', b'M', b'F', b'0', b'8', b'F', b'C'],
        0,
    );
}
