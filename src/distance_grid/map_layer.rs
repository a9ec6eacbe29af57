//! The volume map layer of the grid file (docs/formats.md, "File layout"): the last part of the
//! payload, behind a checksum of its own in the header.
//!
//! Why a module of its own: the layer is most of a volume-map grid (250 of the city's 296 MiB),
//! so it is read as a stream ([`Streamed`]: a piece of a MiB at a time, through its checksum,
//! straight into the map's arrays) rather than from a copy of the whole file, which doubled the
//! memory of loading it (a city run peaked at 615 MiB, 300 of them the grid file's bytes).
//! In-memory bytes ([`super::file`]'s `from_bytes`) go through the same parser.

use super::BRICK_CELLS;
use crate::collision::FluidSide;
use crate::volume_map::{CellMap, ResidualOrder, VolumeMap, MAX_PLANES};
use std::io::{self, Read, Write};

/// Bytes of the layer.
pub(super) fn len(map: &VolumeMap) -> u64 {
    16 + 24
        + 4 * map.slot_map().len() as u64
        + 4 * (MAX_PLANES as u64 + 2) * map.cells().len() as u64
        + 4 * map.values().len() as u64
}

/// Writes the layer of `map` (nothing without a map).
pub(super) fn write(map: Option<&VolumeMap>, w: &mut impl Write) -> io::Result<()> {
    let Some(map) = map else {
        return Ok(());
    };
    let mut buffer = Vec::with_capacity(1 << 16);
    w.write_all(&map.support_radius().to_le_bytes())?;
    let side: u64 = match map.fluid_side() {
        None => 0,
        Some(FluidSide::Outside) => 1,
        Some(FluidSide::Inside) => 2,
    };
    w.write_all(&side.to_le_bytes())?;
    for n in [map.slot_map().len(), map.cells().len(), map.values().len()] {
        w.write_all(&(n as u64).to_le_bytes())?;
    }
    let cells = map.cells().iter().flat_map(|c| {
        let order = match c.order {
            ResidualOrder::None => 0u32,
            ResidualOrder::Linear => 1,
            ResidualOrder::Quadratic => 2,
        };
        let flags = c.full as u32 | order << 8;
        [c.planes[0], c.planes[1], c.planes[2], flags, c.residual]
    });
    let words = map.slot_map().iter().copied().chain(cells);
    super::file::write_chunked(w, &mut buffer, words.map(u32::to_le_bytes))?;
    super::file::write_chunked(w, &mut buffer, map.values().iter().map(|v| v.to_le_bytes()))
}

/// The layer's bytes in order, from memory or from the file.
pub(super) trait LayerBytes {
    /// Passes the next `n` bytes to `f`, in pieces of whole multiples of `unit` bytes.
    fn feed(&mut self, n: usize, unit: usize, f: &mut dyn FnMut(&[u8])) -> io::Result<()>;
}

/// The layer streamed from a file positioned at its start, through its checksum.
pub(super) struct Streamed<'a> {
    file: &'a mut std::fs::File,
    pub hasher: blake3::Hasher,
    buffer: Vec<u8>,
    /// Bytes fed so far.
    pub consumed: u64,
}

impl<'a> Streamed<'a> {
    pub fn new(file: &'a mut std::fs::File) -> Self {
        Streamed {
            file,
            hasher: blake3::Hasher::new(),
            buffer: Vec::new(),
            consumed: 0,
        }
    }
}

impl LayerBytes for Streamed<'_> {
    fn feed(&mut self, n: usize, unit: usize, f: &mut dyn FnMut(&[u8])) -> io::Result<()> {
        let piece = ((1 << 20) / unit).max(1) * unit;
        let mut left = n;
        while left > 0 {
            let k = left.min(piece);
            self.buffer.resize(k, 0);
            self.file.read_exact(&mut self.buffer)?;
            self.hasher.update(&self.buffer);
            f(&self.buffer);
            left -= k;
            self.consumed += k as u64;
        }
        Ok(())
    }
}

/// The `N` bytes of `b` (whose length is `N`: the pieces of a `feed` of unit `N` split exactly).
fn le<const N: usize>(b: &[u8]) -> [u8; N] {
    let mut bytes = [0; N];
    bytes.copy_from_slice(b);
    bytes
}

fn u64_from(source: &mut dyn LayerBytes) -> io::Result<u64> {
    let mut value = 0;
    source.feed(8, 8, &mut |b| value = u64::from_le_bytes(le(b)))?;
    Ok(value)
}

/// The next `n` 4-byte values, each converted by `from`.
fn values_from<T>(
    source: &mut dyn LayerBytes,
    n: usize,
    from: fn([u8; 4]) -> T,
) -> io::Result<Vec<T>> {
    let mut values = Vec::with_capacity(n);
    source.feed(4 * n, 4, &mut |b| {
        values.extend(b.chunks_exact(4).map(|c| from(le(c))))
    })?;
    Ok(values)
}

/// The map in a layer of `layer_len` bytes for a grid of `bricks` bricks and `faces` faces;
/// `Ok(None)` if its sizes or flags are inconsistent (it may then stop before the layer's end).
pub(super) fn read(
    source: &mut dyn LayerBytes,
    layer_len: u64,
    bricks: usize,
    faces: usize,
) -> io::Result<Option<VolumeMap>> {
    if layer_len < 40 {
        return Ok(None);
    }
    let h = f64::from_bits(u64_from(source)?);
    let side = match u64_from(source)? {
        0 => None,
        1 => Some(FluidSide::Outside),
        2 => Some(FluidSide::Inside),
        _ => return Ok(None),
    };
    let (slots, cells, values) = (u64_from(source)?, u64_from(source)?, u64_from(source)?);
    let words = MAX_PLANES + 2;
    let expected = (|| {
        40u64
            .checked_add(slots.checked_mul(4)?)?
            .checked_add(cells.checked_mul(4 * words as u64)?)?
            .checked_add(values.checked_mul(4)?)
    })();
    // The sizes add up to the layer's, which the caller checked against the file's: the
    // allocations below are bounded by the file.
    if expected != Some(layer_len) || slots != (bricks * BRICK_CELLS) as u64 {
        return Ok(None);
    }
    let (slots, cells, values) = (slots as usize, cells as usize, values as usize);
    let slot_map = values_from(source, slots, u32::from_le_bytes)?;
    let mut parsed = Vec::with_capacity(cells);
    let mut valid = true;
    source.feed(4 * words * cells, 4 * words, &mut |b| {
        for c in b.chunks_exact(4 * words) {
            let word = |k: usize| u32::from_le_bytes(le(&c[4 * k..4 * k + 4]));
            let flags = word(3);
            // Bit 0 the whole ball, bits 8-9 the residual's order (0, 1 or 2); nothing else.
            valid &= flags & !0x301 == 0 && flags >> 8 <= 2;
            parsed.push(CellMap {
                planes: [word(0), word(1), word(2)],
                full: flags & 1 == 1,
                order: match flags >> 8 {
                    1 => ResidualOrder::Linear,
                    2 => ResidualOrder::Quadratic,
                    // 0 (3 is refused above)
                    _ => ResidualOrder::None,
                },
                residual: word(4),
            });
        }
    })?;
    if !valid {
        return Ok(None);
    }
    let residuals = values_from(source, values, f32::from_le_bytes)?;
    Ok(VolumeMap::from_parts(
        h, side, slot_map, parsed, residuals, faces,
    ))
}
