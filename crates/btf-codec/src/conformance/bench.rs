//! Encode and decode throughput of a codec on the smooth fixture: what every codec crate's
//! `*_throughput` example measures (BENCHMARKS.md, "Codecs").
//!
//! ```ignore
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let args = Args::from_env()?;
//!     let k = args.number(0, 8)?; // the first argument after the shape
//!     let codec = MyCodec::new(MyParams { components: k, ..Default::default() })?;
//!     println!("my-codec k={k}: {}", measure(&codec, args.shape)?);
//!     Ok(())
//! }
//! ```

use crate::codec::{Codec, view_len};
use crate::fixtures::{self, Fixture};
use crate::{CodecError, Result};
use btf_core::BtfShape;
use rayon::prelude::*;
use std::error::Error;
use std::fmt;
use std::str::FromStr;
use std::time::Instant;

/// The command line of a throughput example: `[VIEWS LIGHTS ROWS COLS] [OPTION…]`, with
/// `--FLAG`s anywhere.
#[derive(Debug, Clone)]
pub struct Args {
    /// The fixture shape: the first four positional arguments, or 81 × 81 × 64 × 64 when the
    /// first positional argument is not an integer (or there is none).
    pub shape: BtfShape,
    options: Vec<String>,
    flags: Vec<String>,
}

impl Args {
    /// The arguments of this process.
    pub fn from_env() -> std::result::Result<Args, Box<dyn Error>> {
        Args::parse(std::env::args().skip(1))
    }

    /// Parses `args` (without the program name).
    pub fn parse(
        args: impl IntoIterator<Item = String>,
    ) -> std::result::Result<Args, Box<dyn Error>> {
        let (flags, positional): (Vec<String>, Vec<String>) =
            args.into_iter().partition(|a| a.starts_with("--"));
        let dims: Vec<usize> = positional
            .iter()
            .map_while(|a| a.parse().ok())
            .take(4)
            .collect();
        let shape = match dims.as_slice() {
            [] => BtfShape::new(81, 81, 64, 64)?,
            &[v, l, r, c] => BtfShape::new(v, l, r, c)?,
            _ => return Err("expected VIEWS LIGHTS ROWS COLS (four integers) or nothing".into()),
        };
        Ok(Args {
            shape,
            options: positional[dims.len()..].to_vec(),
            flags,
        })
    }

    /// The `i`-th argument after the shape.
    pub fn option(&self, i: usize) -> Option<&str> {
        self.options.get(i).map(String::as_str)
    }

    /// The `i`-th argument after the shape as a number, `default` when there is none.
    pub fn number<T>(&self, i: usize, default: T) -> std::result::Result<T, Box<dyn Error>>
    where
        T: FromStr,
        T::Err: Error + 'static,
    {
        match self.option(i) {
            Some(s) => Ok(s.parse()?),
            None => Ok(default),
        }
    }

    /// Whether `--name` was given.
    pub fn flag(&self, name: &str) -> bool {
        self.flags
            .iter()
            .any(|f| f.strip_prefix("--") == Some(name))
    }
}

/// The f32 values of a BTF of `shape` built straight into their storage, views in parallel:
/// `fill(v, view)` writes the `lights · texels · 3` values of view `v` (light-major, then
/// texel, then channel), starting from zeros. The paper-scale examples' synthetic inputs.
pub fn build_views(shape: BtfShape, fill: impl Fn(usize, &mut [f32]) + Sync) -> Vec<f32> {
    let mut data = vec![0.0f32; shape.values()];
    data.par_chunks_mut(3 * shape.lights * shape.slice_texels())
        .enumerate()
        .for_each(|(v, view)| fill(v, view));
    data
}

/// What [`measure`] measured.
#[derive(Debug, Clone)]
pub struct Throughput {
    /// The input ([`fixtures::smooth`] of the shape asked for).
    pub fixture: Fixture,
    /// The encoded stream.
    pub stream: Vec<u8>,
    /// Seconds to build the fixture.
    pub fixture_s: f64,
    /// Seconds to encode.
    pub encode_s: f64,
    /// Seconds to open the stream ([`Codec::open`]).
    pub open_s: f64,
    /// Seconds to decode every view (views in parallel, one buffer per thread).
    pub decode_s: f64,
    /// Sum of all decoded values (keeps the decode from being optimized away).
    pub checksum: f64,
}

impl Throughput {
    /// Megabytes of the f32 input.
    pub fn input_mb(&self) -> f64 {
        (self.fixture.values.shape().values() * 4) as f64 / 1e6
    }

    /// Values (view, light) per texel times texels: the samples encoded.
    pub fn samples(&self) -> f64 {
        let s = self.fixture.values.shape();
        (s.slice_texels() * s.views * s.lights) as f64
    }
}

impl fmt::Display for Throughput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mb = self.input_mb();
        let bytes = self.stream.len();
        write!(
            f,
            "{bytes} bytes (ratio {:.1}:1 to f32); encode {:.2} s ({:.1} MB/s of f32 input); \
             open {:.2} s; decode all views {:.2} s ({:.1} MB/s), checksum {:.3e} \
             (fixture {:?} built in {:.2} s)",
            mb * 1e6 / bytes as f64,
            self.encode_s,
            mb / self.encode_s,
            self.open_s,
            self.decode_s,
            mb / self.decode_s,
            self.checksum,
            self.fixture.values.shape(),
            self.fixture_s,
        )
    }
}

/// Builds the smooth fixture of `shape`, encodes it with `codec`, opens the stream and decodes
/// every view through [`crate::Decoded::decode_view`] as the runner streams it, timing each step.
pub fn measure<C: Codec>(codec: &C, shape: BtfShape) -> Result<Throughput> {
    let t = Instant::now();
    let fixture = fixtures::smooth(shape);
    let fixture_s = t.elapsed().as_secs_f64();
    let input = fixture.input()?;
    let t = Instant::now();
    let stream = codec.encode(&input)?;
    let encode_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let decoded = C::open(&stream)?;
    let open_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let len = view_len(shape);
    let checksum = (0..shape.views)
        .into_par_iter()
        .map_init(
            || vec![0.0f32; len],
            |buf, v| -> Result<f64> {
                decoded.decode_view(v, buf)?;
                Ok(buf.iter().map(|&x| f64::from(x)).sum())
            },
        )
        .sum::<std::result::Result<f64, CodecError>>()?;
    let decode_s = t.elapsed().as_secs_f64();
    Ok(Throughput {
        fixture,
        stream,
        fixture_s,
        encode_s,
        open_s,
        decode_s,
        checksum,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> std::result::Result<Args, Box<dyn Error>> {
        Args::parse(s.split_whitespace().map(String::from))
    }

    #[test]
    fn args_take_an_optional_shape_then_options_and_flags_anywhere() {
        let a = args("").unwrap();
        assert_eq!(a.shape, BtfShape::new(81, 81, 64, 64).unwrap());
        assert_eq!(a.option(0), None);
        let a = args("--phong 3 4 5 6 png16 7").unwrap();
        assert_eq!(a.shape, BtfShape::new(3, 4, 5, 6).unwrap());
        assert_eq!(a.option(0), Some("png16"));
        assert_eq!(a.number(1, 16u32).unwrap(), 7);
        assert_eq!(a.number(2, 16u32).unwrap(), 16);
        assert!(a.flag("phong") && !a.flag("blinn"));
        let a = args("f16").unwrap();
        assert_eq!(a.option(0), Some("f16"));
        assert!(a.number::<usize>(0, 1).is_err());
        assert!(args("3 4 5").is_err());
    }
}
