//! The conformance kit every codec crate runs on itself (DESIGN §5):
//!
//! ```ignore
//! #[test]
//! fn conformance() {
//!     let report = btf_codec::conformance::Kit::<MyCodec>::new(Params::default())
//!         .promise(Promise::RelativeRmse(0.05))
//!         .extreme(Extreme::Range, Promise::RelativeRmse(0.1))
//!         .bad_params(&[("components = 0", "components")])
//!         .run();
//!     println!("{report}");
//! }
//! ```
//!
//! What [`Kit::run`] checks (it panics with a message naming the check on the first failure):
//!
//! 1. parameters: the defaults construct; typed → TOML → typed round-trips; an unknown key is
//!    rejected naming the key; each bad parameter given is rejected naming what was asked;
//! 2. round trip on [`fixtures::smooth`]: the decoded shape, every value finite, the error within
//!    the codec's [`Promise`]; the registry path (create by name, open by header) gives the same
//!    bytes and values;
//! 3. determinism: two encodings with the same seed are byte-identical;
//! 4. masks: undefined values are "don't care": with garbage (1e3) at undefined texels the error
//!    over the defined ones still holds the promise;
//! 5. extremes: all-black, constant, values 1e-6..1e4 and a rank-2 ABRDF matrix encode, decode
//!    to finite values and hold the codec's promise for each ([`Extreme`]; by default black is
//!    exact and the others hold the smooth fixture's promise; [`Kit::extreme`] states another);
//! 6. corrupt streams: every truncation (or 300 spread ones) and 64 flipped bytes of the
//!    container are errors; truncated or extended payloads are errors; payloads with flipped
//!    bytes (the checksum bypassed) never panic and decode to finite values or to an error.

pub mod bench;

use crate::codec::{Codec, Decoded, decode_all, decode_view_checked, view_len};
use crate::erased::{Registry, codec_from_toml, params_to_toml};
use crate::fixtures::{self, Fixture};
use crate::metrics::{ErrorStats, compare};
use crate::stream::read_container;
use btf_core::{Btf, BtfShape};
use std::fmt;
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The error a codec promises on the kit's smooth fixture, over defined values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Promise {
    /// `|decoded − input| ≤ abs + rel · |input|` for every defined value.
    Bounded {
        /// Absolute part.
        abs: f64,
        /// Relative part.
        rel: f64,
    },
    /// RMSE ≤ this fraction of the RMS of the input.
    RelativeRmse(f64),
    /// Only finite output is promised.
    Finite,
}

impl Promise {
    /// What a full-rank fit stored in f32 promises on the smooth fixture: every value within
    /// 1e-5 absolute or 1e-5 relative.
    pub const F32_FULL_RANK: Promise = Promise::Bounded {
        abs: 1e-5,
        rel: 1e-5,
    };
    /// The same fit on [`Extreme::Range`] (1e-6..1e4 in one basis): f32 rounding at 1e4
    /// exceeds 1e-5 relative at 1e-6, so a relative rmse of 1e-6 is promised instead.
    pub const F32_FULL_RANK_RANGE: Promise = Promise::RelativeRmse(1e-6);
}

/// The extreme fixtures of check 5, each with its own promise ([`Kit::extreme`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extreme {
    /// Every value 0 ([`fixtures::black`]). Default promise: exact (`Bounded { 0, 0 }`).
    Black,
    /// Every value 0.37 ([`fixtures::constant`]). Default: the smooth fixture's promise.
    Constant,
    /// The smooth fixture scaled per texel by 10^−6..10^4 ([`fixtures::extreme_range`]).
    /// Default: the smooth fixture's promise.
    Range,
    /// A rank-2 texels × ABRDF matrix ([`fixtures::rank_k`]). Default: the smooth fixture's
    /// promise.
    RankK,
}

impl Extreme {
    const ALL: [Extreme; 4] = [
        Extreme::Black,
        Extreme::Constant,
        Extreme::Range,
        Extreme::RankK,
    ];

    fn fixture(self, shape: BtfShape) -> Fixture {
        match self {
            Extreme::Black => fixtures::black(shape),
            Extreme::Constant => fixtures::constant(shape, 0.37),
            Extreme::Range => fixtures::extreme_range(shape, 7),
            Extreme::RankK => fixtures::rank_k(shape, 2, 3),
        }
    }
}

/// The measured outcome of one fixture.
#[derive(Debug, Clone)]
pub struct CaseReport {
    /// The fixture.
    pub fixture: &'static str,
    /// Encoded size in bytes.
    pub bytes: usize,
    /// Errors over defined values.
    pub error: ErrorStats,
}

/// Everything the kit measured.
#[derive(Debug, Clone)]
pub struct Report {
    /// The codec.
    pub codec: &'static str,
    /// One entry per fixture.
    pub cases: Vec<CaseReport>,
    /// Corrupted streams tried (all rejected or decoded without panic).
    pub corrupt_streams: usize,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "conformance of `{}`:", self.codec)?;
        for c in &self.cases {
            writeln!(
                f,
                "  {:<18} {:>8} B  max_abs {:.3e}  max_rel {:.3e}  rmse {:.3e} (rms {:.3e})",
                c.fixture,
                c.bytes,
                c.error.max_abs,
                c.error.max_rel,
                c.error.rmse,
                c.error.rms_reference
            )?;
        }
        write!(f, "  {} corrupt streams handled", self.corrupt_streams)
    }
}

/// The kit for codec `C` with the parameters under test.
pub struct Kit<C: Codec> {
    params: C::Params,
    promise: Promise,
    masked: Option<Promise>,
    extremes: Vec<(Extreme, Promise)>,
    shape: BtfShape,
    bad: Vec<(String, String)>,
    _codec: PhantomData<C>,
}

impl<C: Codec> Kit<C> {
    /// A kit for `params` with [`Promise::Finite`] on a 3 views × 4 lights × 6 × 5 fixture.
    pub fn new(params: C::Params) -> Self {
        Kit {
            params,
            promise: Promise::Finite,
            masked: None,
            extremes: Vec::new(),
            shape: BtfShape::new(3, 4, 6, 5).expect("kit shape"),
            bad: Vec::new(),
            _codec: PhantomData,
        }
    }

    /// The error promised on the smooth fixture.
    pub fn promise(mut self, p: Promise) -> Self {
        self.promise = p;
        self
    }

    /// The error promised on the masked fixture of check 4 (garbage at undefined texels), where
    /// it differs from the smooth fixture's: e.g. [`Promise::Finite`] for a codec that takes the
    /// values of undefined texels as data by design.
    pub fn masked_promise(mut self, p: Promise) -> Self {
        self.masked = Some(p);
        self
    }

    /// The error promised on one extreme fixture, where it differs from the default
    /// (see [`Extreme`]); measured values with a margin, and a comment saying why.
    pub fn extreme(mut self, which: Extreme, p: Promise) -> Self {
        self.extremes.retain(|(e, _)| *e != which);
        self.extremes.push((which, p));
        self
    }

    /// The promises of a full-rank fit stored in f32: [`Promise::F32_FULL_RANK`], and
    /// [`Promise::F32_FULL_RANK_RANGE`] on [`Extreme::Range`].
    pub fn f32_full_rank(self) -> Self {
        self.promise(Promise::F32_FULL_RANK)
            .extreme(Extreme::Range, Promise::F32_FULL_RANK_RANGE)
    }

    /// The promise checked on `which`.
    pub fn extreme_promise(&self, which: Extreme) -> Promise {
        match self.extremes.iter().find(|(e, _)| *e == which) {
            Some((_, p)) => *p,
            None if which == Extreme::Black => Promise::Bounded { abs: 0.0, rel: 0.0 },
            None => self.promise,
        }
    }

    /// Another fixture shape (views, lights, rows, cols).
    pub fn shape(mut self, views: usize, lights: usize, rows: usize, cols: usize) -> Self {
        self.shape = BtfShape::new(views, lights, rows, cols).expect("kit shape");
        self
    }

    /// Bad parameter sets: `(toml, text the error must contain)`, merged over the defaults.
    pub fn bad_params(mut self, bad: &[(&str, &str)]) -> Self {
        self.bad = bad
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        self
    }

    fn codec(&self) -> C {
        match C::new(self.params.clone()) {
            Ok(c) => c,
            Err(e) => panic!("[{}] parameters under test rejected: {e}", C::NAME),
        }
    }

    /// [`Kit::run`], then prints the report: the measured numbers the promises of a codec's
    /// tests are set from (with a margin).
    pub fn check(&self) -> Report {
        let report = self.run();
        println!("{report}");
        report
    }

    /// Runs every check; panics on the first failure with a message naming it.
    pub fn run(&self) -> Report {
        let name = C::NAME;
        assert!(
            !name.is_empty()
                && name.len() <= 64
                && name
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-'),
            "[{name}] codec names are [a-z0-9-], 1..=64 bytes"
        );
        self.check_params();
        let codec = self.codec();
        let mut cases = Vec::new();

        // 2. round trip + promise + registry path.
        let smooth = fixtures::smooth(self.shape);
        let (stream, case) = self.round_trip(&codec, &smooth, Some(self.promise));
        cases.push(case);
        let mut reg = Registry::new();
        reg.register::<C>();
        let dynamic = reg
            .create(name, params_to_toml::<C>(&self.params))
            .unwrap_or_else(|e| panic!("[{name}] registry create: {e}"));
        let input = smooth
            .input()
            .unwrap_or_else(|e| panic!("fixture input: {e}"));
        let stream2 = dynamic
            .encode(&input)
            .unwrap_or_else(|e| panic!("[{name}] registry encode: {e}"));
        assert_eq!(
            stream, stream2,
            "[{name}] registry path encodes differently"
        );
        let a = decode_all(
            reg.open(&stream)
                .unwrap_or_else(|e| panic!("[{name}] registry open: {e}"))
                .as_ref(),
        )
        .unwrap_or_else(|e| panic!("[{name}] registry decode: {e}"));
        assert_eq!(
            a,
            C::decode(&stream).unwrap(),
            "[{name}] registry path decodes differently"
        );

        // 3. determinism.
        let again = codec.encode(&input).unwrap();
        assert_eq!(
            stream, again,
            "[{name}] two encodings of the same input differ"
        );

        // 4. masks: garbage at undefined texels.
        let masked = fixtures::one_view_texel(self.shape, 1e3);
        let (_, case) = self.round_trip(&codec, &masked, Some(self.masked.unwrap_or(self.promise)));
        cases.push(case);

        // 5. extremes, each with its promise.
        for which in Extreme::ALL {
            let f = which.fixture(self.shape);
            let (_, case) = self.round_trip(&codec, &f, Some(self.extreme_promise(which)));
            cases.push(case);
        }

        // 6. corrupt streams.
        let corrupt_streams = self.check_corruption(&stream);
        Report {
            codec: name,
            cases,
            corrupt_streams,
        }
    }

    fn check_params(&self) {
        let name = C::NAME;
        C::new(C::Params::default())
            .unwrap_or_else(|e| panic!("[{name}] default parameters rejected: {e}"));
        let table = params_to_toml::<C>(&self.params);
        let text = toml::to_string(&table).expect("TOML text of a table");
        let back: toml::Table = text
            .parse()
            .unwrap_or_else(|e| panic!("[{name}] params TOML: {e}"));
        let c = codec_from_toml::<C>(back)
            .unwrap_or_else(|e| panic!("[{name}] params do not round-trip: {e}\n{text}"));
        assert_eq!(
            c.params(),
            &self.params,
            "[{name}] params round trip changed them"
        );
        let mut unknown = table.clone();
        unknown.insert("no_such_key".into(), toml::Value::Integer(1));
        match codec_from_toml::<C>(unknown) {
            Ok(_) => panic!("[{name}] an unknown parameter key was accepted"),
            Err(e) => assert!(
                e.to_string().contains("no_such_key"),
                "[{name}] unknown-key error does not name the key: {e}"
            ),
        }
        for (bad, expect) in &self.bad {
            let mut t = table.clone();
            let over: toml::Table = bad
                .parse()
                .unwrap_or_else(|e| panic!("[{name}] bad-params fixture `{bad}` is not TOML: {e}"));
            t.extend(over);
            match codec_from_toml::<C>(t) {
                Ok(_) => panic!("[{name}] bad parameters `{bad}` were accepted"),
                Err(e) => assert!(
                    e.to_string().contains(expect.as_str()),
                    "[{name}] error for `{bad}` does not mention `{expect}`: {e}"
                ),
            }
        }
    }

    fn round_trip(
        &self,
        codec: &C,
        f: &Fixture,
        promise: Option<Promise>,
    ) -> (Vec<u8>, CaseReport) {
        let name = C::NAME;
        let input = f.input().unwrap_or_else(|e| panic!("fixture input: {e}"));
        let stream = codec
            .encode(&input)
            .unwrap_or_else(|e| panic!("[{name}] encoding `{}` failed: {e}", f.name));
        let (header, _) = read_container(&stream).unwrap();
        assert_eq!(header.shape, f.values.shape(), "[{name}] header shape");
        let decoded: Btf = C::decode(&stream)
            .unwrap_or_else(|e| panic!("[{name}] decoding `{}` failed: {e}", f.name));
        assert_eq!(decoded.shape(), f.values.shape(), "[{name}] decoded shape");
        let error = compare(&f.values, &decoded, f.mask.as_ref());
        assert!(
            error.rmse.is_finite() && error.max_abs.is_finite(),
            "[{name}] `{}`: non-finite error",
            f.name
        );
        if let Some(p) = promise {
            check_promise(name, p, f, &decoded, &error);
        }
        (
            stream.clone(),
            CaseReport {
                fixture: f.name,
                bytes: stream.len(),
                error,
            },
        )
    }

    fn check_corruption(&self, stream: &[u8]) -> usize {
        let name = C::NAME;
        let mut tried = 0;
        let cuts: Vec<usize> = if stream.len() <= 2048 {
            (0..stream.len()).collect()
        } else {
            (0..300).map(|i| i * (stream.len() - 1) / 299).collect()
        };
        for &n in &cuts {
            let r = catch_unwind(AssertUnwindSafe(|| C::open(&stream[..n]).map(|_| ())));
            match r {
                Err(_) => panic!("[{name}] panicked opening a stream truncated to {n} bytes"),
                Ok(Ok(())) => panic!(
                    "[{name}] accepted a stream truncated to {n} of {} bytes",
                    stream.len()
                ),
                Ok(Err(_)) => tried += 1,
            }
        }
        for i in 0..64 {
            let mut s = stream.to_vec();
            let at = (i * 7919) % s.len();
            s[at] ^= 1 << (i % 8);
            let r = catch_unwind(AssertUnwindSafe(|| C::open(&s).map(|_| ())));
            match r {
                Err(_) => panic!("[{name}] panicked on a flipped byte at {at}"),
                Ok(Ok(())) => panic!("[{name}] accepted a stream with a flipped byte at {at}"),
                Ok(Err(_)) => tried += 1,
            }
        }
        let (header, payload) = read_container(stream).unwrap();
        let shape = header.shape;
        let pcuts: Vec<usize> = if payload.len() <= 2048 {
            (0..payload.len()).collect()
        } else {
            (0..200).map(|i| i * (payload.len() - 1) / 199).collect()
        };
        for &n in &pcuts {
            let r = catch_unwind(AssertUnwindSafe(|| {
                C::decode_payload(shape, &payload[..n]).map(|_| ())
            }));
            match r {
                Err(_) => {
                    panic!("[{name}] decode_payload panicked on a payload truncated to {n} bytes")
                }
                Ok(Ok(())) => panic!(
                    "[{name}] decode_payload accepted a payload truncated to {n} of {} bytes",
                    payload.len()
                ),
                Ok(Err(_)) => tried += 1,
            }
        }
        let mut longer = payload.to_vec();
        longer.extend_from_slice(&[0, 1, 2, 3]);
        assert!(
            C::decode_payload(shape, &longer).is_err(),
            "[{name}] decode_payload accepted 4 trailing bytes"
        );
        for i in 0..64 {
            let mut p = payload.to_vec();
            if p.is_empty() {
                break;
            }
            let at = (i * 104_729) % p.len();
            p[at] = p[at].wrapping_add(1 + (i as u8 % 255)) ^ 0x5A;
            let r = catch_unwind(AssertUnwindSafe(|| -> Result<(), crate::CodecError> {
                let d = C::decode_payload(shape, &p)?;
                decode_every_view(name, d.as_ref(), shape)
            }));
            assert!(
                r.is_ok(),
                "[{name}] panicked on a payload with a changed byte at {at}"
            );
            tried += 1;
        }
        tried
    }
}

fn check_promise(name: &str, promise: Promise, f: &Fixture, decoded: &Btf, e: &ErrorStats) {
    match promise {
        Promise::Finite => {}
        Promise::RelativeRmse(x) => assert!(
            e.rmse <= x * e.rms_reference + 1e-12,
            "[{name}] `{}`: rmse {:.3e} above the promised {x} × rms {:.3e}",
            f.name,
            e.rmse,
            e.rms_reference
        ),
        Promise::Bounded { abs, rel } => {
            let s = f.values.shape();
            for v in 0..s.views {
                for l in 0..s.lights {
                    for r in 0..s.rows {
                        for c in 0..s.cols {
                            if f.mask.as_ref().is_some_and(|m| !m.get(v, r, c)) {
                                continue;
                            }
                            let (a, b) = (f.values.get(v, l, r, c), decoded.get(v, l, r, c));
                            for k in 0..3 {
                                let d = f64::from((a[k] - b[k]).abs());
                                assert!(
                                    d <= abs + rel * f64::from(a[k].abs()),
                                    "[{name}] `{}`: value ({v},{l},{r},{c}) {} decoded as {} (promised |error| <= {abs} + {rel}·|x|)",
                                    f.name,
                                    a[k],
                                    b[k]
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Decodes every view through [`decode_view_checked`] (finite values or an error).
pub fn decode_every_view(
    codec: &str,
    d: &dyn Decoded,
    shape: BtfShape,
) -> Result<(), crate::CodecError> {
    let mut out = vec![0.0f32; view_len(shape)];
    for v in 0..shape.views {
        decode_view_checked(codec, d, shape, v, &mut out)?;
    }
    Ok(())
}

/// For fuzz targets: parses `data` as a payload of codec `C` for a small fixed shape and, if it
/// parses, decodes every view. Returns whether it parsed; never panics on any input unless the
/// codec has a bug.
pub fn fuzz_payload<C: Codec>(data: &[u8]) -> bool {
    let Some((&dims, rest)) = data.split_first() else {
        return false;
    };
    // First byte picks a small shape so the fuzzer explores several.
    match C::decode_payload(fuzz_shape(dims), rest) {
        Ok(d) => {
            let _ = decode_every_view(C::NAME, d.as_ref(), fuzz_shape(dims));
            true
        }
        Err(_) => false,
    }
}

/// Asserts the must-show of the PCA family on `shape`: for every k of `ranks`, `codec(k)`
/// reproduces `fixtures::rank_k(shape, k, 42)` within `tol` (largest absolute error) and
/// `codec(k − 1)` cannot (error above 1e-3), so the check is not passed trivially.
pub fn assert_rank_k_exact<C: Codec>(
    shape: BtfShape,
    ranks: &[usize],
    tol: f64,
    codec: impl Fn(usize) -> C,
) {
    for &k in ranks {
        let f = crate::fixtures::rank_k(shape, k, 42);
        let e = f.error_of(&codec(k)).expect("rank-k round trip");
        println!("[{}] rank {k}: max_abs {:.3e}", C::NAME, e.max_abs);
        assert!(
            e.max_abs < tol,
            "[{}] rank {k}: max_abs {}",
            C::NAME,
            e.max_abs
        );
        if k > 1 {
            let e = f.error_of(&codec(k - 1)).expect("rank-k round trip");
            assert!(
                e.max_abs > 1e-3,
                "[{}] rank {k} with {} components: {}",
                C::NAME,
                k - 1,
                e.max_abs
            );
        }
    }
}

/// Asserts the must-show of a codec's `sqrt` [transform](crate::transform::Transform) on
/// `shape`: on [`fixtures::squared_rank_k`] (rank k after `sqrt`, full rank before),
/// `codec(Sqrt)` with k components reproduces the values within 1e-4 (largest absolute
/// error; values in [1, 9]) and `codec(Linear)` stays 100× further off; the linear payload
/// opens with format 1 and the precision tag `precision_tag`, the sqrt one with format 2, the
/// same tag and the transform tag 1 (one byte longer); and a format-2 payload whose transform
/// tag is linear or unknown is an error naming `"{codec name} transform"`.
pub fn assert_sqrt_transform<C: Codec>(
    shape: BtfShape,
    k: usize,
    precision_tag: u8,
    codec: impl Fn(crate::transform::Transform) -> C,
) {
    use crate::transform::Transform;
    let f = crate::fixtures::squared_rank_k(shape, k, 9);
    let (lin, sqrt) = (codec(Transform::Linear), codec(Transform::Sqrt));
    let e_sqrt = f.error_of(&sqrt).expect("sqrt round trip").max_abs;
    let e_lin = f.error_of(&lin).expect("linear round trip").max_abs;
    println!(
        "[{}] max_abs sqrt {e_sqrt:.3e}, linear {e_lin:.3e}",
        C::NAME
    );
    assert!(e_sqrt < 1e-4, "[{}] sqrt: {e_sqrt}", C::NAME);
    assert!(e_lin > 100.0 * e_sqrt, "[{}] linear: {e_lin}", C::NAME);
    let input = f.input().expect("fixture input");
    let body = |c: &C| {
        let stream = c.encode(&input).expect("encode");
        crate::stream::read_container(&stream)
            .expect("container")
            .1
            .to_vec()
    };
    let (lb, sb) = (body(&lin), body(&sqrt));
    assert_eq!(sb.len(), lb.len() + 1, "[{}] payload lengths", C::NAME);
    assert_eq!(
        (lb[0], lb[1]),
        (1, precision_tag),
        "[{}] linear header",
        C::NAME
    );
    assert_eq!(
        (sb[0], sb[1], sb[2]),
        (2, precision_tag, 1),
        "[{}] sqrt header",
        C::NAME
    );
    for tag in [0u8, 3, 255] {
        let mut bad = sb.clone();
        bad[2] = tag;
        let e = C::decode_payload(shape, &bad)
            .err()
            .expect("bad tag accepted");
        let want = format!("{} transform", C::NAME);
        assert!(
            e.to_string().contains(&want),
            "[{}] tag {tag}: {e}",
            C::NAME
        );
    }
}

/// Asserts that `codec` refuses [`fixtures::f32_overflow`]
/// with an error naming the codec and a non-finite value (instead of writing an arbitrary
/// model); returns the error.
pub fn assert_f32_overflow_refused<C: Codec>(codec: &C) -> crate::CodecError {
    let f = crate::fixtures::f32_overflow();
    let e = codec
        .encode(&f.input().expect("fixture input"))
        .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(C::NAME) && msg.contains("non-finite"), "{e}");
    e
}

/// The small shape [`fuzz_payload`] reads from a payload's first byte: two bits per dimension,
/// each 1..=4 (views, lights, rows, cols from the low bits up).
pub fn fuzz_shape(dims: u8) -> BtfShape {
    let d = |shift: u8| 1 + ((dims >> shift) & 3) as usize;
    BtfShape::new(d(0), d(2), d(4), d(6)).expect("small shape")
}

/// `tries` random payloads through [`fuzz_payload`] (bytes below 64, seeded): odd tries `i`
/// bytes long, even ones `len` bytes long starting with `header` (a plausible header that lets
/// the parser reach the values). Returns how many parsed.
pub fn random_payloads<C: Codec>(seed: u64, tries: usize, len: usize, header: &[u8]) -> usize {
    let mut rng = btf_core::rng::SplitMix64::new(seed);
    let mut parsed = 0;
    for i in 0..tries {
        let n = if i % 2 == 1 { i } else { len };
        let mut data: Vec<u8> = (0..n).map(|_| (rng.next_u64() % 64) as u8).collect();
        if n > header.len() {
            data[..header.len()].copy_from_slice(header);
        }
        parsed += usize::from(fuzz_payload::<C>(&data));
    }
    parsed
}

/// [`random_payloads`], printing how many of the `tries` parsed and asserting that at least
/// `at_least` did (so that the payloads reach the decoder, not only the parser's first check).
pub fn check_random_payloads<C: Codec>(
    seed: u64,
    tries: usize,
    len: usize,
    header: &[u8],
    at_least: usize,
) -> usize {
    let parsed = random_payloads::<C>(seed, tries, len, header);
    println!("{parsed} of {tries} random payloads parsed");
    assert!(parsed >= at_least, "{parsed}");
    parsed
}
