//! The fuzz entry points on every truncation and many changed bytes of valid inputs: errors,
//! never panics.

mod common;

use btf_core::rng::SplitMix64;
use btf_measured::fuzz;
use common::HandDfmf;

#[test]
fn every_truncation_and_changed_byte_of_a_btf_file_is_handled() {
    let full = HandDfmf::small().bytes();
    assert!(fuzz::ubo2014(&full));
    let mut parsed = 0;
    for n in 0..full.len() {
        parsed += usize::from(fuzz::ubo2014(&full[..n]));
    }
    assert_eq!(parsed, 0, "a truncated file parsed");
    let mut rng = SplitMix64::new(3);
    let mut ok = 0;
    for _ in 0..2000 {
        let mut b = full.clone();
        let at = (rng.next_u64() % b.len() as u64) as usize;
        b[at] = (rng.next_u64() & 0xff) as u8;
        ok += usize::from(fuzz::ubo2014(&b));
    }
    println!("{ok} of 2000 changed files parsed");
    assert!(ok > 100, "changed factor values should still parse: {ok}");
}

#[test]
fn garbage_zips_and_pngs_are_handled() {
    let mut rng = SplitMix64::new(9);
    for len in [0usize, 1, 4, 22, 100, 1000] {
        let mut b: Vec<u8> = (0..len).map(|_| (rng.next_u64() & 0xff) as u8).collect();
        if len >= 4 {
            b[..4].copy_from_slice(b"PK\x05\x06");
        }
        assert!(!fuzz::ubo2003_zip(&b));
        assert!(!fuzz::utia(&b));
    }
    assert!(!fuzz::utia(
        b"tl001_pl002_tv003_pv004.png\n\x89PNG\r\n\x1a\n"
    ));
}
