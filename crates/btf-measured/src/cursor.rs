//! A little-endian reader over `Read + Seek` that knows its file name, offset and length, so
//! every read is bounds-checked before it allocates and every error names the file and offset.

use crate::error::{MeasuredError, Result};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Bounds-checked little-endian reader (see the module docs).
pub(crate) struct Cursor<R> {
    inner: R,
    path: PathBuf,
    pos: u64,
    len: u64,
}

impl<R: Read + Seek> Cursor<R> {
    /// A reader at the start of `inner`, whose length is found by seeking to its end.
    pub(crate) fn new(mut inner: R, path: &Path) -> Result<Self> {
        let io = |e| MeasuredError::io(path, "seek", e);
        let len = inner.seek(SeekFrom::End(0)).map_err(io)?;
        inner.seek(SeekFrom::Start(0)).map_err(io)?;
        Ok(Cursor {
            inner,
            path: path.to_path_buf(),
            pos: 0,
            len,
        })
    }

    pub(crate) fn pos(&self) -> u64 {
        self.pos
    }
    pub(crate) fn remaining(&self) -> u64 {
        self.len - self.pos
    }

    /// Checks that `n` bytes follow, else [`MeasuredError::Truncated`] naming `what`.
    pub(crate) fn need(&self, n: u64, what: &str) -> Result<()> {
        if n > self.remaining() {
            return Err(MeasuredError::Truncated {
                path: self.path.clone(),
                offset: self.pos,
                what: what.to_string(),
                needed: n,
                available: self.remaining(),
            });
        }
        Ok(())
    }

    /// A [`MeasuredError::Corrupt`] at byte `offset`.
    pub(crate) fn corrupt(
        &self,
        offset: u64,
        what: impl Into<String>,
        found: impl ToString,
        expected: impl ToString,
    ) -> MeasuredError {
        MeasuredError::Corrupt {
            path: self.path.clone(),
            offset,
            what: what.into(),
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }

    /// The next `n` bytes (checked before allocating).
    pub(crate) fn bytes(&mut self, n: u64, what: &str) -> Result<Vec<u8>> {
        self.need(n, what)?;
        let mut buf = vec![0u8; n as usize];
        self.inner
            .read_exact(&mut buf)
            .map_err(|e| MeasuredError::io(&self.path, format!("read {what}"), e))?;
        self.pos += n;
        Ok(buf)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N]> {
        self.need(N as u64, what)?;
        let mut a = [0u8; N];
        self.inner
            .read_exact(&mut a)
            .map_err(|e| MeasuredError::io(&self.path, format!("read {what}"), e))?;
        self.pos += N as u64;
        Ok(a)
    }

    pub(crate) fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.array::<1>(what)?[0])
    }
    pub(crate) fn u32(&mut self, what: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    pub(crate) fn i32(&mut self, what: &str) -> Result<i32> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }
    pub(crate) fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    /// Skips `n` bytes (checked).
    pub(crate) fn skip(&mut self, n: u64, what: &str) -> Result<()> {
        self.need(n, what)?;
        self.seek_to(self.pos + n)
    }

    /// Moves to byte `offset` (at most the length).
    pub(crate) fn seek_to(&mut self, offset: u64) -> Result<()> {
        let offset = offset.min(self.len);
        self.inner
            .seek(SeekFrom::Start(offset))
            .map_err(|e| MeasuredError::io(&self.path, "seek", e))?;
        self.pos = offset;
        Ok(())
    }
}
