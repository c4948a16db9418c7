//! Mosaic geometry: texels are grouped into blocks of k × k (edge blocks are smaller); the
//! ABRDF image of a texel (rows = views, columns = lights) is the tile at (row tr, column tc)
//! of its block's image, so pixel `(x, y) = (tc · lights + l, tr · views + v)`. Images are
//! numbered block-row-major.

use btf_core::BtfShape;

/// One block of texels and its image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    /// First texel row.
    pub row0: usize,
    /// First texel column.
    pub col0: usize,
    /// Texel rows in the block.
    pub rows: usize,
    /// Texel columns in the block.
    pub cols: usize,
    /// Image width in pixels (`cols · lights`).
    pub width: usize,
    /// Image height in pixels (`rows · views`).
    pub height: usize,
}

/// The blocks of `shape` for mosaic side `k`, block-row-major.
pub fn blocks(shape: BtfShape, k: usize) -> Vec<Block> {
    let mut out = Vec::new();
    for row0 in (0..shape.rows).step_by(k) {
        for col0 in (0..shape.cols).step_by(k) {
            let rows = k.min(shape.rows - row0);
            let cols = k.min(shape.cols - col0);
            out.push(Block {
                row0,
                col0,
                rows,
                cols,
                width: cols * shape.lights,
                height: rows * shape.views,
            });
        }
    }
    out
}

/// Number of images of `shape` for mosaic side `k`.
pub fn image_count(shape: BtfShape, k: usize) -> usize {
    shape.rows.div_ceil(k) * shape.cols.div_ceil(k)
}

/// Where a texel's ABRDF lies: its image and the index of its (view 0, light 0) red sample.
#[derive(Debug, Clone, Copy)]
pub struct TexelLocation {
    /// Image index.
    pub image: u32,
    /// Sample index of pixel (tc · lights, tr · views).
    pub base: usize,
    /// Samples per image row (`3 · width`).
    pub stride: usize,
}

/// The location of every texel (`r · cols + c` order).
pub fn locations(shape: BtfShape, k: usize) -> Vec<TexelLocation> {
    let bcols = shape.cols.div_ceil(k);
    let b = blocks(shape, k);
    let mut out = Vec::with_capacity(shape.slice_texels());
    for r in 0..shape.rows {
        for c in 0..shape.cols {
            let image = (r / k) * bcols + c / k;
            let blk = b[image];
            let (tr, tc) = (r - blk.row0, c - blk.col0);
            let stride = 3 * blk.width;
            out.push(TexelLocation {
                image: image as u32,
                base: tr * shape.views * stride + 3 * tc * shape.lights,
                stride,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_every_texel_once() {
        let shape = BtfShape::new(2, 3, 5, 7).unwrap();
        for k in [1, 2, 3, 7, 16] {
            let b = blocks(shape, k);
            assert_eq!(b.len(), image_count(shape, k));
            let covered: usize = b.iter().map(|b| b.rows * b.cols).sum();
            assert_eq!(covered, 35);
            let locs = locations(shape, k);
            // Distinct (image, base) pairs: no two texels share a tile.
            let mut keys: Vec<(u32, usize)> = locs.iter().map(|l| (l.image, l.base)).collect();
            keys.sort();
            keys.dedup();
            assert_eq!(keys.len(), 35, "k = {k}");
            for l in &locs {
                let blk = b[l.image as usize];
                // The tile's last sample lies inside the image.
                let last = l.base + (shape.views - 1) * l.stride + 3 * shape.lights - 1;
                assert!(last < 3 * blk.width * blk.height);
            }
        }
    }
}
