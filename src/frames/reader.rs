//! Reading frames back: one frame of a directory, a file, or bytes from standard input.
//!
//! Why it exists: `reconstruct` (and tests) need a frame as plain arrays, with errors that say
//! which file is wrong and how: not Parquet, a missing column, a wrong type, a frame that is
//! not there (and which frames are). A file written by other tools (pandas after filtering, for
//! example) is accepted when it has the columns with their types; the floodsph metadata is then
//! absent, and a file holding several frames is read by selecting the rows of one.

use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, UInt32Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::reader::ChunkReader;

use super::writer::data_type;
use super::{
    describe_frames, frame_path, metadata_keys, parse_frame_file_name, FrameData, FrameMetadata,
    FramesError, FORMAT_VERSION,
};
use crate::scene::Column;

/// The frame numbers present in an output directory, sorted.
pub fn list_frames(dir: impl AsRef<Path>) -> Result<Vec<u32>, FramesError> {
    let dir = dir.as_ref();
    let read_error = |source| FramesError::Read {
        path: dir.to_path_buf(),
        source,
    };
    let mut frames = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(read_error)? {
        let entry = entry.map_err(read_error)?;
        if let Some(frame) = parse_frame_file_name(&entry.file_name().to_string_lossy()) {
            frames.push(frame);
        }
    }
    frames.sort_unstable();
    Ok(frames)
}

/// Reads one frame. `path` is an output directory (then `frame` is required and names the file
/// `frame_NNNNNN.parquet`), a Parquet file (then `frame`, if given, selects its rows; if not,
/// the file must hold a single frame), or `-` for a Parquet file on standard input.
pub fn read_frame(path: impl AsRef<Path>, frame: Option<u32>) -> Result<FrameData, FramesError> {
    let path = path.as_ref();
    if crate::atomic_file::is_stdio(path) {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut std::io::stdin().lock(), &mut bytes).map_err(|source| {
            FramesError::Read {
                path: path.to_path_buf(),
                source,
            }
        })?;
        return read_frame_bytes(bytes, "<stdin>", frame);
    }
    if path.is_dir() {
        let frames = list_frames(path)?;
        let name = path.display().to_string();
        let Some(frame) = frame else {
            return Err(FramesError::Invalid {
                name,
                message: format!(
                    "is a directory of frames ({}): say which frame to read",
                    describe_frames(&frames)
                ),
            });
        };
        if frames.binary_search(&frame).is_err() {
            return Err(FramesError::NoSuchFrame {
                name,
                frame,
                available: describe_frames(&frames),
            });
        }
        return read_file(&frame_path(path, frame), Some(frame));
    }
    read_file(path, frame)
}

/// Reads one frame from the bytes of a Parquet file (standard input); `name` is used in errors.
pub fn read_frame_bytes(
    bytes: Vec<u8>,
    name: &str,
    frame: Option<u32>,
) -> Result<FrameData, FramesError> {
    decode(bytes::Bytes::from(bytes), name, frame)
}

fn read_file(path: &Path, frame: Option<u32>) -> Result<FrameData, FramesError> {
    let file = std::fs::File::open(path).map_err(|source| FramesError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    decode(file, &path.display().to_string(), frame)
}

fn decode<R: ChunkReader + 'static>(
    input: R,
    name: &str,
    frame: Option<u32>,
) -> Result<FrameData, FramesError> {
    let invalid = |message: String| FramesError::Invalid {
        name: name.to_string(),
        message,
    };
    let builder = ParquetRecordBatchReaderBuilder::try_new(input).map_err(|source| {
        FramesError::NotParquet {
            name: name.to_string(),
            source,
        }
    })?;
    let metadata = read_metadata(builder.metadata().file_metadata().key_value_metadata());
    if let Some(version) = metadata.format_version {
        if version != FORMAT_VERSION {
            return Err(invalid(format!(
                "frame format version {version}; this floodsph ({}) reads version \
                 {FORMAT_VERSION}: rerun `simulate` to rewrite the frames",
                env!("CARGO_PKG_VERSION")
            )));
        }
    }
    let schema = builder.schema().clone();
    let mut present = Vec::new();
    for column in Column::ALL {
        match schema.field_with_name(column.name()) {
            Ok(field) => {
                let expected = data_type(column);
                if field.data_type() != &expected {
                    return Err(invalid(format!(
                        "column `{}` is {}, expected {}",
                        column.name(),
                        field.data_type(),
                        expected
                    )));
                }
                present.push(column);
            }
            Err(_) if Column::REQUIRED.contains(&column) => {
                return Err(invalid(format!("missing column `{}`", column.name())));
            }
            Err(_) => {}
        }
    }
    let velocity = [Column::Vx, Column::Vy, Column::Vz].map(|c| present.contains(&c));
    if velocity.iter().any(|&v| v) && !velocity.iter().all(|&v| v) {
        return Err(invalid(
            "has some but not all of the columns vx, vy, vz".into(),
        ));
    }
    let reader = builder.build().map_err(|source| FramesError::NotParquet {
        name: name.to_string(),
        source,
    })?;
    let mut columns = Columns::new(&present);
    for batch in reader {
        let batch = batch.map_err(|error| invalid(format!("cannot decode: {error}")))?;
        columns.append(&batch, &invalid)?;
    }
    if columns.frame.is_empty() {
        return empty_frame(name, frame, &columns.present, metadata, &invalid);
    }
    let frames = {
        let mut distinct = columns.frame.clone();
        distinct.sort_unstable();
        distinct.dedup();
        distinct
    };
    let wanted = match (frame, frames.as_slice()) {
        (Some(wanted), _) if frames.binary_search(&wanted).is_ok() => wanted,
        (Some(wanted), _) => {
            return Err(FramesError::NoSuchFrame {
                name: name.to_string(),
                frame: wanted,
                available: describe_frames(&frames),
            })
        }
        (None, [only]) => *only,
        (None, _) => {
            return Err(invalid(format!(
                "holds several frames ({}): say which frame to read",
                describe_frames(&frames)
            )))
        }
    };
    columns.into_frame(wanted, metadata, &invalid)
}

/// A file without rows: what `simulate` writes once every particle has left the domain. Its
/// frame number is the one asked for or the file name's, its time the scene's `frame / fps`;
/// without floodsph metadata (or a frame number) there is nothing to say what it is.
fn empty_frame(
    name: &str,
    frame: Option<u32>,
    present: &[Column],
    metadata: FrameMetadata,
    invalid: &dyn Fn(String) -> FramesError,
) -> Result<FrameData, FramesError> {
    let has = |c: Column| present.contains(&c);
    let scene = metadata.scene().ok().flatten();
    let number = frame.or_else(|| {
        Path::new(name)
            .file_name()
            .and_then(|n| parse_frame_file_name(&n.to_string_lossy()))
    });
    match (scene, number) {
        (Some(scene), Some(number)) => Ok(FrameData {
            frame: number,
            time: scene.frame_time(number),
            id: Vec::new(),
            position: Vec::new(),
            velocity: has(Column::Vx).then(Vec::new),
            density: has(Column::Density).then(Vec::new),
            pressure: has(Column::Pressure).then(Vec::new),
            metadata,
        }),
        _ => Err(invalid(
            "holds no rows, and without floodsph scene metadata and a frame_NNNNNN.parquet \
             name nothing says which frame it is"
                .into(),
        )),
    }
}

fn read_metadata(pairs: Option<&Vec<parquet::file::metadata::KeyValue>>) -> FrameMetadata {
    let get = |key: &str| {
        pairs?
            .iter()
            .find(|kv| kv.key == key)
            .and_then(|kv| kv.value.clone())
    };
    FrameMetadata {
        format_version: get(metadata_keys::FORMAT_VERSION).and_then(|v| v.parse().ok()),
        toolkit_version: get(metadata_keys::TOOLKIT_VERSION),
        scene_json: get(metadata_keys::SCENE),
        scene_hash: get(metadata_keys::SCENE_HASH),
        units: get(metadata_keys::UNITS),
        model_mesh_hash: get(metadata_keys::MODEL_MESH_HASH),
    }
}

/// The columns of a file, accumulated over its record batches.
struct Columns {
    present: Vec<Column>,
    frame: Vec<u32>,
    time: Vec<f64>,
    id: Vec<u32>,
    /// x y z vx vy vz density pressure, in that order (empty when absent).
    floats: [Vec<f32>; 8],
}

impl Columns {
    fn new(present: &[Column]) -> Self {
        Columns {
            present: present.to_vec(),
            frame: Vec::new(),
            time: Vec::new(),
            id: Vec::new(),
            floats: Default::default(),
        }
    }

    fn append(
        &mut self,
        batch: &RecordBatch,
        invalid: &dyn Fn(String) -> FramesError,
    ) -> Result<(), FramesError> {
        for &column in &self.present {
            let array = batch
                .column_by_name(column.name())
                .expect("the schema was checked");
            if array.null_count() > 0 {
                return Err(invalid(format!(
                    "column `{}` has {} null values",
                    column.name(),
                    array.null_count()
                )));
            }
            match column {
                Column::Frame => self
                    .frame
                    .extend_from_slice(array.as_primitive::<UInt32Type>().values()),
                Column::Id => self
                    .id
                    .extend_from_slice(array.as_primitive::<UInt32Type>().values()),
                Column::Time => self
                    .time
                    .extend_from_slice(array.as_primitive::<Float64Type>().values()),
                other => {
                    let slot = float_slot(other);
                    self.floats[slot]
                        .extend_from_slice(array.as_primitive::<Float32Type>().values())
                }
            }
        }
        Ok(())
    }

    fn into_frame(
        self,
        wanted: u32,
        metadata: FrameMetadata,
        invalid: &dyn Fn(String) -> FramesError,
    ) -> Result<FrameData, FramesError> {
        let mut rows: Vec<usize> = (0..self.frame.len())
            .filter(|&r| self.frame[r] == wanted)
            .collect();
        let time = self.time[rows[0]];
        if rows.iter().any(|&r| self.time[r] != time) {
            return Err(invalid(format!(
                "frame {wanted} has rows of different times"
            )));
        }
        rows.sort_by_key(|&r| self.id[r]);
        if let Some(pair) = rows.windows(2).find(|p| self.id[p[0]] == self.id[p[1]]) {
            return Err(invalid(format!(
                "frame {wanted} holds particle id {} twice",
                self.id[pair[0]]
            )));
        }
        let take =
            |slot: usize| -> Vec<f32> { rows.iter().map(|&r| self.floats[slot][r]).collect() };
        let has = |c: Column| self.present.contains(&c);
        let triple = |a: usize| -> Vec<[f32; 3]> {
            rows.iter()
                .map(|&r| {
                    [
                        self.floats[a][r],
                        self.floats[a + 1][r],
                        self.floats[a + 2][r],
                    ]
                })
                .collect()
        };
        Ok(FrameData {
            frame: wanted,
            time,
            id: rows.iter().map(|&r| self.id[r]).collect(),
            position: triple(0),
            velocity: has(Column::Vx).then(|| triple(3)),
            density: has(Column::Density).then(|| take(6)),
            pressure: has(Column::Pressure).then(|| take(7)),
            metadata,
        })
    }
}

fn float_slot(column: Column) -> usize {
    match column {
        Column::X => 0,
        Column::Y => 1,
        Column::Z => 2,
        Column::Vx => 3,
        Column::Vy => 4,
        Column::Vz => 5,
        Column::Density => 6,
        Column::Pressure => 7,
        _ => unreachable!("not a float column"),
    }
}
