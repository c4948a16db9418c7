//! Entry points of the fuzz targets in `fuzz/` (one per reader): each parses arbitrary bytes
//! and, when they parse, decodes a view. They return whether the input parsed; no input may
//! make them panic.

use crate::images::{
    ImageKind, ImageSet, decode_srgb_image, parse_ubo2003_name, parse_utia_folder, parse_utia_name,
};
use crate::plan::{MeasuredBtf, Region, ViewRead};
use crate::ubo2014::Model;
use std::path::Path;

/// Largest decoded view a fuzz entry point allocates (values).
const MAX_VIEW_VALUES: usize = 1 << 22;

/// A UBO2014 `.btf` file: parse, then decode view 0 under every light.
pub fn ubo2014(data: &[u8]) -> bool {
    let Ok(m) = Model::from_bytes(data, Path::new("fuzz.btf")) else {
        return false;
    };
    let h = &m.header;
    let lights: Vec<usize> = (0..h.lights.len()).collect();
    let region = Region::full(h.width, h.height);
    let at = ViewRead::new(0, &lights, &region);
    if at.values() <= MAX_VIEW_VALUES {
        let mut out = vec![0.0f32; at.values()];
        m.decode_view(at, &mut out);
    }
    true
}

/// A UBO2003 ZIP: open (names, completeness, first image), then read view 0.
pub fn ubo2003_zip(data: &[u8]) -> bool {
    let cursor = std::io::Cursor::new(data.to_vec());
    let Ok(mut set) = ImageSet::ubo2003_zip_from(Box::new(cursor), Path::new("fuzz.zip")) else {
        return false;
    };
    let info = set.info().clone();
    let lights: Vec<usize> = (0..info.lights.len()).collect();
    let region = Region::full(info.width, info.height);
    let at = ViewRead::new(0, &lights, &region);
    if at.values() <= MAX_VIEW_VALUES {
        let mut out = vec![0.0f32; at.values()];
        let _ = set.read_view(at, &mut out);
    }
    true
}

/// UTIA: the first line of `data` as a file and a folder name, the rest as a PNG.
pub fn utia(data: &[u8]) -> bool {
    let split = data.iter().position(|&b| b == b'\n').unwrap_or(data.len());
    let name = String::from_utf8_lossy(&data[..split]);
    let _ = parse_utia_name(&name);
    let _ = parse_utia_folder(&name);
    let _ = parse_ubo2003_name(&name);
    let rest = data.get(split + 1..).unwrap_or(&[]);
    decode_srgb_image(rest, ImageKind::Png, Path::new("fuzz"), &name).is_ok()
}
