//! The mask as stored in a `raw` payload: bit `(v · rows + r) · cols + c`, least significant
//! bit of each byte first, padding bits of the last byte zero.

use btf_codec::{CodecError, Result};
use btf_core::{BtfShape, Mask};

/// Packs `mask` (of the views, rows and columns of the values) into bytes.
pub fn pack(mask: &Mask) -> Vec<u8> {
    let (views, rows, cols) = (mask.views(), mask.rows(), mask.cols());
    let n = views * rows * cols;
    let mut bytes = vec![0u8; n.div_ceil(8)];
    let mut i = 0;
    for v in 0..views {
        for r in 0..rows {
            for c in 0..cols {
                if mask.get(v, r, c) {
                    bytes[i / 8] |= 1 << (i % 8);
                }
                i += 1;
            }
        }
    }
    bytes
}

/// The packed mask of a payload, checked against the shape.
#[derive(Debug, Clone)]
pub struct MaskBits {
    bytes: Vec<u8>,
    texels: usize,
}

impl MaskBits {
    /// Checks `bytes` (length and zero padding) for `shape`.
    pub fn new(shape: BtfShape, bytes: &[u8]) -> Result<Self> {
        let texels = shape.slice_texels();
        let n = shape.views * texels;
        if bytes.len() != n.div_ceil(8) {
            return Err(CodecError::corrupt(
                "raw mask bytes",
                bytes.len(),
                n.div_ceil(8),
            ));
        }
        if !n.is_multiple_of(8) && bytes[bytes.len() - 1] >> (n % 8) != 0 {
            return Err(CodecError::corrupt(
                "raw mask padding bits",
                "non-zero",
                "zero",
            ));
        }
        Ok(MaskBits {
            bytes: bytes.to_vec(),
            texels,
        })
    }

    /// Whether texel `t` (`r · cols + c`) of view `v` is defined.
    pub fn get(&self, v: usize, t: usize) -> bool {
        let i = v * self.texels + t;
        self.bytes[i / 8] >> (i % 8) & 1 == 1
    }

    /// The defined texels of view `v`, in texel order.
    pub fn defined(&self, v: usize) -> Vec<u32> {
        (0..self.texels)
            .filter(|&t| self.get(v, t))
            .map(|t| t as u32)
            .collect()
    }

    /// Number of defined texels of view `v`.
    pub fn count(&self, v: usize) -> usize {
        (0..self.texels).filter(|&t| self.get(v, t)).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_and_read_back() {
        let shape = BtfShape::new(2, 1, 3, 3).unwrap();
        let mut m = Mask::for_shape(&shape, false).unwrap();
        m.set(0, 0, 1, true);
        m.set(1, 2, 2, true);
        let b = pack(&m);
        assert_eq!(b.len(), 3);
        let bits = MaskBits::new(shape, &b).unwrap();
        assert_eq!(bits.defined(0), vec![1]);
        assert_eq!(bits.defined(1), vec![8]);
        assert_eq!(bits.count(1), 1);
        let mut bad = b.clone();
        bad[2] |= 0x80;
        assert!(MaskBits::new(shape, &bad).is_err());
        assert!(MaskBits::new(shape, &b[..2]).is_err());
    }
}
