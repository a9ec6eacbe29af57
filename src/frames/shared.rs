//! Files that the ranks of a distributed run (`crate::distributed`) write together: a frame
//! and the checkpoint, each rank writing its own piece at its place in one file, so that no
//! rank holds the whole fluid to write it.
//!
//! The protocol ([`write_shared`]), every step a collective that every rank reaches whatever
//! went wrong before (so a failure stops all of them at the same point, never in a deadlock):
//! 1. the ranks sum their pieces' lengths (and a count each: the checkpoint's particles), so
//!    every rank knows where its piece starts;
//! 2. rank 0 creates the temporary file `.NAME.shared.tmp` beside the target and writes the
//!    head (the frame's `PAR1`, the checkpoint's table of parts);
//! 3. every rank writes its piece at its offset and syncs it;
//! 4. rank 0 gathers a small tail piece from each (the frame's row-group metadata), writes the
//!    tail, checks the file holds every piece (a directory that the ranks do not share would
//!    leave holes), syncs and renames it onto the target.
//!
//! A frame ([`FrameWriter::write_frame_shared`]): rank `r` encodes its id range
//! (`distributed::by_id`, whole row groups) as a Parquet file in memory; its pieces are the
//! bytes between the magic and the footer, and the footer. Rank 0 moves each footer's offsets
//! by where that piece landed, renumbers the row groups and writes one footer for all: the
//! file is the one a single process writes for the same rows, byte for byte (the frames carry
//! no page index, whose offsets sit in pages of their own: `writer::encoding`).
//!
//! What it needs: the output directory on a file system that every rank sees (an MPI job's
//! working directory normally is). What it does not do: MPI-IO (collective file views);
//! the pieces are plain positioned writes.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use parquet::errors::ParquetError;
use parquet::file::metadata::{
    FileMetaData, ParquetMetaData, ParquetMetaDataOptions, ParquetMetaDataReader,
    ParquetMetaDataWriter,
};

use super::writer::FrameWriter;
use super::{frame_path, FramesError};
use crate::distributed::by_id::IdRange;
use crate::distributed::Communicator;

/// Parquet's magic, at both ends of a file.
const MAGIC: &[u8; 4] = b"PAR1";

/// What a rank contributes to a shared file.
pub(crate) struct Piece<'a> {
    /// Bytes of the piece.
    pub len: u64,
    /// A number rank 0's head may need of every rank (the checkpoint's particle counts).
    pub count: u64,
    /// Writes the piece (exactly `len` bytes).
    pub write: &'a mut dyn FnMut(&mut dyn Write) -> std::io::Result<()>,
    /// Sent to rank 0 for the tail (`None` on every rank: no tail to gather).
    pub tail: Option<Vec<u8>>,
    /// Why this rank has no piece to write (it still takes its turns).
    pub problem: Option<FramesError>,
}

/// Every rank's `(len, count)` of its piece, in rank order.
pub(crate) type Table = [(u64, u64)];

/// Rank 0's tail from every rank's tail bytes, the offsets where the pieces start and the
/// [`Table`].
pub(crate) type Tail<'a> = dyn Fn(&[Vec<u8>], &[u64], &Table) -> Result<Vec<u8>, String> + 'a;

/// Rank 0's part: the head from the [`Table`], and the [`Tail`].
pub(crate) struct Ends<'a> {
    pub head: &'a dyn Fn(&Table) -> Vec<u8>,
    pub tail: &'a Tail<'a>,
}

/// Whether every rank is `ok`.
fn all_ok(comm: &dyn Communicator, ok: bool) -> bool {
    let mut failed = [f64::from(u8::from(!ok))];
    comm.max(&mut failed);
    failed[0] == 0.0
}

/// Writes `target` from every rank's `piece` (the module's protocol). `Ok` on a rank whose
/// own part went well; the caller's check that all did (`Domain::all_ok`) stops them all if
/// one did not.
pub(crate) fn write_shared(
    comm: &dyn Communicator,
    target: &Path,
    piece: Piece,
    ends: &Ends,
) -> Result<(), FramesError> {
    let temporary = shared_temporary(target);
    let write_error = |source| FramesError::Write {
        path: target.to_path_buf(),
        source,
    };
    let ranks = comm.size();
    let me = comm.rank();
    let mut sizes = vec![0.0; 2 * ranks + 1];
    sizes[me] = piece.len as f64;
    sizes[ranks + me] = piece.count as f64;
    sizes[2 * ranks] = f64::from(u8::from(piece.problem.is_some()));
    comm.sum(&mut sizes);
    if sizes[2 * ranks] > 0.0 {
        return Err(piece.problem.unwrap_or(FramesError::Peer));
    }
    let table: Vec<(u64, u64)> = (0..ranks)
        .map(|r| (sizes[r] as u64, sizes[ranks + r] as u64))
        .collect();
    let head = (ends.head)(&table);
    let mut starts = Vec::with_capacity(ranks);
    let mut at = head.len() as u64;
    for &(len, _) in &table {
        starts.push(at);
        at += len;
    }
    let end = at;
    // 2. The head.
    let created = if me == 0 {
        (|| {
            let mut file = File::create(&temporary)?;
            file.write_all(&head)
        })()
    } else {
        Ok(())
    };
    let failed = |result: std::io::Result<()>| {
        if me == 0 {
            let _ = std::fs::remove_file(&temporary);
        }
        result.map_err(write_error).and(Err(FramesError::Peer))
    };
    if !all_ok(comm, created.is_ok()) {
        return failed(created);
    }
    // 3. The pieces.
    let written = (|| {
        if piece.len == 0 {
            return Ok(());
        }
        let mut file = OpenOptions::new().write(true).open(&temporary)?;
        file.seek(SeekFrom::Start(starts[me]))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        (piece.write)(&mut out)?;
        out.into_inner().map_err(|e| e.into_error())?.sync_data()
    })();
    if !all_ok(comm, written.is_ok()) {
        return failed(written);
    }
    // 4. The tail, on rank 0.
    let tails = match &piece.tail {
        Some(tail) => comm.gather_bytes(tail),
        None => (me == 0).then(Vec::new),
    };
    let Some(tails) = tails else {
        return Ok(());
    };
    let result = (|| {
        let tail = (ends.tail)(&tails, &starts, &table).map_err(std::io::Error::other)?;
        let mut file = OpenOptions::new().write(true).open(&temporary)?;
        let found = file.metadata()?.len();
        if found < end {
            return Err(std::io::Error::other(format!(
                "rank 0 sees {found} of the {end} bytes the ranks wrote: the output directory \
                 must be on a file system that every rank shares"
            )));
        }
        file.seek(SeekFrom::Start(end))?;
        file.write_all(&tail)?;
        file.set_len(end + tail.len() as u64)?;
        file.sync_all()?;
        std::fs::rename(&temporary, target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result.map_err(write_error)
}

/// `.NAME.shared.tmp` beside `target`: one name that every rank derives (the start of a run
/// removes those a killed run left, as it does its other temporaries).
pub(crate) fn shared_temporary(target: &Path) -> PathBuf {
    let name = target.file_name().unwrap_or_default().to_string_lossy();
    target.with_file_name(format!(".{name}.shared.tmp"))
}

/// A rank's id range of a frame, encoded as a whole Parquet file.
pub(crate) struct EncodedPart {
    bytes: Vec<u8>,
    /// Where the footer starts.
    footer_start: usize,
}

impl EncodedPart {
    pub(crate) fn new(bytes: Vec<u8>) -> Result<Self, ParquetError> {
        let n = bytes.len();
        if n < 12 || &bytes[..4] != MAGIC || &bytes[n - 4..] != MAGIC {
            return Err(ParquetError::General("not a Parquet file".into()));
        }
        let footer_len = u32::from_le_bytes(bytes[n - 8..n - 4].try_into().unwrap_or_default());
        let footer_start = (n - 8)
            .checked_sub(footer_len as usize)
            .filter(|&s| s >= 4)
            .ok_or_else(|| ParquetError::General("footer longer than the file".into()))?;
        Ok(EncodedPart {
            bytes,
            footer_start,
        })
    }

    /// The row groups' bytes.
    pub(crate) fn body(&self) -> &[u8] {
        &self.bytes[4..self.footer_start]
    }

    /// The footer's metadata (without its length and magic).
    pub(crate) fn footer(&self) -> &[u8] {
        &self.bytes[self.footer_start..self.bytes.len() - 8]
    }
}

/// One footer for the parts' row groups, in part order, part `p`'s bodies starting at
/// `starts[p]` of the file: its length and the magic included.
pub(crate) fn merged_footer(footers: &[Vec<u8>], starts: &[u64]) -> Result<Vec<u8>, ParquetError> {
    let mut row_groups = Vec::new();
    let mut file: Option<FileMetaData> = None;
    let mut rows = 0i64;
    for (footer, &start) in footers.iter().zip(starts) {
        // The pages' encoding statistics whole (read as a mask they would not be written back).
        let options = ParquetMetaDataOptions::new().with_encoding_stats_as_mask(false);
        let metadata = ParquetMetaDataReader::decode_metadata_with_options(footer, Some(&options))?;
        // The part's offsets count from its own magic, 4 bytes before its body.
        let shift = start as i64 - MAGIC.len() as i64;
        let moved = |offset: Option<i64>| offset.map(|o| o + shift);
        for group in metadata.row_groups() {
            let columns = group
                .columns()
                .iter()
                .map(|c| {
                    c.clone()
                        .into_builder()
                        .set_data_page_offset(c.data_page_offset() + shift)
                        .set_dictionary_page_offset(moved(c.dictionary_page_offset()))
                        .set_index_page_offset(moved(c.index_page_offset()))
                        .set_bloom_filter_offset(moved(c.bloom_filter_offset()))
                        .set_offset_index_offset(moved(c.offset_index_offset()))
                        .set_column_index_offset(moved(c.column_index_offset()))
                        .build()
                })
                .collect::<Result<Vec<_>, _>>()?;
            let mut builder = group
                .clone()
                .into_builder()
                .set_column_metadata(columns)
                .set_ordinal(row_groups.len() as i32);
            if let Some(offset) = moved(group.file_offset()) {
                builder = builder.set_file_offset(offset);
            }
            row_groups.push(builder.build()?);
        }
        rows += metadata.file_metadata().num_rows();
        file.get_or_insert_with(|| metadata.file_metadata().clone());
    }
    let first = file.ok_or_else(|| ParquetError::General("no part".into()))?;
    let file = FileMetaData::new(
        first.version(),
        rows,
        first.created_by().map(str::to_string),
        first.key_value_metadata().cloned(),
        first.schema_descr_ptr(),
        first.column_orders().cloned(),
    );
    let mut out = Vec::new();
    ParquetMetaDataWriter::new(&mut out, &ParquetMetaData::new(file, row_groups)).finish()?;
    Ok(out)
}

impl FrameWriter {
    /// Writes `OUT/frame_NNNNNN.parquet` with the other ranks of `comm`, this rank's rows
    /// being `range` (the module's protocol). Returns the file's path.
    pub fn write_frame_shared(
        &mut self,
        comm: &dyn Communicator,
        frame: u32,
        time: f64,
        range: &IdRange,
    ) -> Result<PathBuf, FramesError> {
        let path = frame_path(self.dir(), frame);
        let encoded = self
            .encode(Vec::new(), frame, time, &range.particles)
            .and_then(EncodedPart::new);
        // A rank whose encoding failed still takes its turns, with an empty piece; a rank
        // without rows has none (its empty file's footer is not merged).
        let (body, footer, problem) = match encoded {
            Ok(ref part) if !range.particles.is_empty() => {
                (part.body(), part.footer().to_vec(), None)
            }
            Ok(ref part) => (&[][..], part.footer().to_vec(), None),
            Err(source) => (
                &[][..],
                Vec::new(),
                Some(FramesError::Encode {
                    path: path.clone(),
                    source,
                }),
            ),
        };
        let mut write = |out: &mut dyn Write| out.write_all(body);
        let head = |_: &Table| MAGIC.to_vec();
        let tail = |tails: &[Vec<u8>], starts: &[u64], table: &Table| {
            // The ranks with rows; for an empty frame, rank 0's footer (one process's).
            let rows: u64 = table.iter().map(|&(_, count)| count).sum();
            let (footers, starts): (Vec<Vec<u8>>, Vec<u64>) = (0..tails.len())
                .filter(|&r| table[r].1 > 0 || (rows == 0 && r == 0))
                .map(|r| (tails[r].clone(), starts[r]))
                .unzip();
            merged_footer(&footers, &starts).map_err(|e| e.to_string())
        };
        let piece = Piece {
            len: body.len() as u64,
            count: range.particles.len() as u64,
            write: &mut write,
            tail: Some(footer),
            problem,
        };
        write_shared(
            comm,
            &path,
            piece,
            &Ends {
                head: &head,
                tail: &tail,
            },
        )?;
        if comm.rank() == 0 {
            let len = std::fs::metadata(&path)
                .map_err(|source| FramesError::Write {
                    path: path.clone(),
                    source,
                })?
                .len();
            self.add_bytes_written(len);
        }
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::ROW_GROUP_ROWS;
    use crate::particles::Particles;
    use crate::scene::Scene;

    /// `n` particles with ids `0, 2, 4, …` (gaps, as after removals), in a shuffled order.
    fn particles(n: usize) -> Particles {
        crate::particles::sample((0..n).map(|k| 2 * ((k * 7919) % n) as u32))
    }

    fn rows(p: &Particles, ids: std::ops::Range<u32>) -> Particles {
        let keep: Vec<bool> = p.id.iter().map(|id| ids.contains(&id.0)).collect();
        let mut part = p.clone();
        part.retain(&keep);
        part
    }

    /// Two ranks' parts, split on a row-group boundary, assembled as `write_shared` assembles
    /// them: the bytes of one process's file.
    #[test]
    fn parts_on_row_group_boundaries_make_one_process_file() {
        let dir = tempfile::tempdir().unwrap();
        let scene_file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/scenes/dam_break.toml");
        let scene = Scene::load(&scene_file).unwrap();
        let mut writer = FrameWriter::new(dir.path(), &scene).unwrap();
        let n = ROW_GROUP_ROWS + ROW_GROUP_ROWS / 3;
        let all = particles(n);
        let whole = writer.encode(Vec::new(), 3, 0.125, &all).unwrap();
        // Rank 0: the first row group's rows (ids below 2 ROW_GROUP_ROWS); rank 1 the rest.
        let cut = 2 * ROW_GROUP_ROWS as u32;
        let parts: Vec<EncodedPart> = [0..cut, cut..u32::MAX]
            .into_iter()
            .map(|ids| {
                EncodedPart::new(
                    writer
                        .encode(Vec::new(), 3, 0.125, &rows(&all, ids))
                        .unwrap(),
                )
                .unwrap()
            })
            .collect();
        let mut file = MAGIC.to_vec();
        let mut starts = Vec::new();
        for part in &parts {
            starts.push(file.len() as u64);
            file.extend_from_slice(part.body());
        }
        let footers: Vec<Vec<u8>> = parts.iter().map(|p| p.footer().to_vec()).collect();
        file.extend(merged_footer(&footers, &starts).unwrap());
        assert_eq!(file.len(), whole.len());
        assert!(
            file == whole,
            "the assembled file differs from one process's"
        );
    }
}
