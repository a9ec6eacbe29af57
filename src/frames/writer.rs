//! Writing one Parquet file per frame, atomically (temporary name, then rename).
//!
//! Why it exists: see the module above. Encoding choices: float columns use BYTE_STREAM_SPLIT
//! (the bytes of the floats grouped by significance, which zstd compresses far better than raw
//! IEEE words) without a dictionary; `id`, sorted, uses delta encoding; `frame` and `time` are
//! constant in a file and the default dictionary + RLE reduces them to a few bytes. Measured on
//! 1.19 M particles of a synthetic state (`measure_frame_size_and_speed` in tests/frames.rs;
//! numbers in docs/frames.md): 14.8 bytes per particle against 35.5 with the default encodings,
//! of 36 raw.
//!
//! It does not keep the files open between frames: each frame is a whole, independent file.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float32Array, Float64Array, RecordBatch, UInt32Array};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, Encoding, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::schema::types::ColumnPath;

use super::{
    frame_path, metadata_keys, parse_frame_file_name, FramesError, CHECKPOINT_FILE, FORMAT_VERSION,
};
use crate::atomic_file::AtomicFile;
use crate::particles::Particles;
use crate::scene::{Column, Scene};

/// zstd level 3 (zstd's own default): 10% smaller frames than level 1 for twice the encoding
/// time (1.1 s against 0.6 s for 1.19 M particles), small next to the solver steps between two
/// frames.
const ZSTD_LEVEL: i32 = 3;

/// Rows handed to the Parquet writer at a time: a multiple of its write batch (1 024 values),
/// so that its pages, and the file's bytes, are those of one whole batch.
const SLICE_ROWS: usize = 64 * 1024;
/// Rows of a row group (a multiple of [`SLICE_ROWS`]): the writer holds one row group's encoded
/// pages, not a frame's (19 bytes a particle, at the run's peak). Measured at 703 125
/// particles: row groups of 65 536 rows made the file 2.6 % larger, of 262 144 0.3 %.
pub(crate) const ROW_GROUP_ROWS: usize = 4 * SLICE_ROWS;

/// Writes the frames of one run into an output directory.
pub struct FrameWriter {
    dir: PathBuf,
    columns: Vec<Column>,
    fields: Vec<Field>,
    metadata: Vec<KeyValue>,
    schema: SchemaRef,
    properties: WriterProperties,
    /// Reused: the row order (particles sorted by id).
    order: Vec<u32>,
    bytes_written: u64,
}

impl FrameWriter {
    /// Starts a fresh run in `dir` (created if missing). The frames and checkpoint of an earlier
    /// run in `dir` are removed, so that the directory never mixes two runs; other files are
    /// left alone.
    pub fn new(dir: impl AsRef<Path>, scene: &Scene) -> Result<Self, FramesError> {
        Self::start(dir.as_ref(), scene, 0)
    }

    /// Continues a run from `first_frame`: frames before it are kept, later ones (written after
    /// the checkpoint by the killed run) are removed. The caller has checked the checkpoint.
    pub fn resume(
        dir: impl AsRef<Path>,
        scene: &Scene,
        first_frame: u32,
    ) -> Result<Self, FramesError> {
        Self::start(dir.as_ref(), scene, first_frame)
    }

    /// A writer of its part of the frames for a rank other than 0 of a distributed run: it
    /// leaves the directory, which rank 0's writer prepared, alone.
    pub fn beside(dir: impl AsRef<Path>, scene: &Scene) -> Self {
        Self::with_layout(dir.as_ref(), scene)
    }

    fn start(dir: &Path, scene: &Scene, first_frame: u32) -> Result<Self, FramesError> {
        let write_error = |source| FramesError::Write {
            path: dir.to_path_buf(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(write_error)?;
        for entry in std::fs::read_dir(dir).map_err(write_error)? {
            let entry = entry.map_err(write_error)?;
            let name = entry.file_name();
            let name = name.to_string_lossy();
            let stale = match parse_frame_file_name(&name) {
                Some(frame) => frame >= first_frame,
                // Temporaries of a killed run, and the checkpoint of a fresh one.
                None => {
                    (name.starts_with(".frame_") && name.ends_with(".tmp"))
                        || (name.starts_with(".") && name.ends_with(".shared.tmp"))
                        || (first_frame == 0 && name == CHECKPOINT_FILE)
                }
            };
            if stale {
                let path = entry.path();
                std::fs::remove_file(&path)
                    .map_err(|source| FramesError::Write { path, source })?;
            }
        }
        Ok(Self::with_layout(dir, scene))
    }

    fn with_layout(dir: &Path, scene: &Scene) -> Self {
        let columns = scene.output.columns.clone();
        let fields: Vec<Field> = columns
            .iter()
            .map(|&c| Field::new(c.name(), data_type(c), false))
            .collect();
        let units: serde_json::Map<String, serde_json::Value> = columns
            .iter()
            .map(|c| (c.name().to_string(), c.unit().into()))
            .collect();
        let metadata = vec![
            KeyValue::new(
                metadata_keys::FORMAT_VERSION.into(),
                FORMAT_VERSION.to_string(),
            ),
            KeyValue::new(
                metadata_keys::TOOLKIT_VERSION.into(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            KeyValue::new(metadata_keys::SCENE.into(), scene.to_json()),
            KeyValue::new(metadata_keys::SCENE_HASH.into(), scene.hash().to_hex()),
            KeyValue::new(
                metadata_keys::UNITS.into(),
                serde_json::Value::Object(units).to_string(),
            ),
        ];
        let (schema, properties) = encoding(&columns, &fields, &metadata);
        FrameWriter {
            dir: dir.to_path_buf(),
            columns,
            fields,
            metadata,
            schema,
            properties,
            order: Vec::new(),
            bytes_written: 0,
        }
    }

    /// Records the hash of the model mesh the run collides with ([`crate::mesh::TriMesh::hash`],
    /// hex) in every later frame's metadata, so that `reconstruct` can refuse a grid built from
    /// another mesh.
    pub fn set_model_mesh_hash(&mut self, hex: String) {
        self.metadata
            .push(KeyValue::new(metadata_keys::MODEL_MESH_HASH.into(), hex));
        (self.schema, self.properties) = encoding(&self.columns, &self.fields, &self.metadata);
    }

    /// The output directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Bytes of Parquet written so far by this writer.
    pub fn bytes_written(&self) -> u64 {
        self.bytes_written
    }

    /// Writes `OUT/frame_NNNNNN.parquet` for the state `particles` at `time` (s): whole or not
    /// at all. Positions and velocities are stored as f32 (0.1 mm at 1 km from the origin), rows
    /// sorted by id. Returns the file's path.
    pub fn write_frame(
        &mut self,
        frame: u32,
        time: f64,
        particles: &Particles,
    ) -> Result<PathBuf, FramesError> {
        let path = frame_path(&self.dir, frame);
        let write_error = |source| FramesError::Write {
            path: path.clone(),
            source,
        };
        let encode_error = |source| FramesError::Encode {
            path: path.clone(),
            source,
        };
        let file = AtomicFile::create(&path).map_err(write_error)?;
        let file = self
            .encode(file, frame, time, particles)
            .map_err(encode_error)?;
        file.commit().map_err(write_error)?;
        let len = std::fs::metadata(&path).map_err(write_error)?.len();
        self.add_bytes_written(len);
        Ok(path)
    }

    /// Encodes the frame's rows (sorted by id) into `sink` as a whole Parquet file.
    pub(crate) fn encode<W: std::io::Write + Send>(
        &mut self,
        sink: W,
        frame: u32,
        time: f64,
        particles: &Particles,
    ) -> Result<W, parquet::errors::ParquetError> {
        self.sort_rows(particles);
        let mut writer =
            ArrowWriter::try_new(sink, self.schema.clone(), Some(self.properties.clone()))?;
        // Slice by slice: the Arrow columns of a whole frame were 48 bytes a particle on top of
        // the run's peak.
        // At least one batch: an empty frame is written as an empty batch, as it always was.
        let mut start = 0;
        loop {
            let end = (start + SLICE_ROWS).min(particles.len());
            let batch = self.batch(frame, time, particles, start..end);
            writer.write(&batch)?;
            start = end;
            if start == particles.len() {
                break;
            }
        }
        writer.into_inner()
    }

    pub(crate) fn add_bytes_written(&mut self, bytes: u64) {
        self.bytes_written += bytes;
    }

    /// The row order: particles sorted by id.
    fn sort_rows(&mut self, particles: &Particles) {
        self.order.clear();
        self.order.extend(0..particles.len() as u32);
        // Ids are unique: the sort is total, so the row order does not depend on how the
        // solver happened to permute the particles.
        let ids = &particles.id;
        self.order.sort_unstable_by_key(|&i| ids[i as usize]);
    }

    /// Rows `rows` of the frame, in the order of [`Self::sort_rows`].
    fn batch(
        &self,
        frame: u32,
        time: f64,
        particles: &Particles,
        rows: std::ops::Range<usize>,
    ) -> RecordBatch {
        let n = rows.len();
        let ids = &particles.id;
        let order = &self.order[rows];
        let f32_of = |value: &dyn Fn(usize) -> f64| -> ArrayRef {
            Arc::new(Float32Array::from_iter_values(
                order.iter().map(|&i| value(i as usize) as f32),
            ))
        };
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|column| match column {
                Column::Frame => {
                    Arc::new(UInt32Array::from_iter_values(std::iter::repeat_n(frame, n)))
                        as ArrayRef
                }
                Column::Time => {
                    Arc::new(Float64Array::from_iter_values(std::iter::repeat_n(time, n)))
                }
                Column::Id => Arc::new(UInt32Array::from_iter_values(
                    order.iter().map(|&i| ids[i as usize].0),
                )),
                Column::X => f32_of(&|i| particles.position[i].x),
                Column::Y => f32_of(&|i| particles.position[i].y),
                Column::Z => f32_of(&|i| particles.position[i].z),
                Column::Vx => f32_of(&|i| particles.velocity[i].x),
                Column::Vy => f32_of(&|i| particles.velocity[i].y),
                Column::Vz => f32_of(&|i| particles.velocity[i].z),
                Column::Density => f32_of(&|i| particles.density[i]),
                Column::Pressure => f32_of(&|i| particles.pressure[i]),
            })
            .collect();
        RecordBatch::try_new(self.schema.clone(), arrays)
            .expect("the arrays match the schema built from the same columns")
    }
}

/// The Arrow type of a column.
pub(crate) fn data_type(column: Column) -> DataType {
    match column {
        Column::Frame | Column::Id => DataType::UInt32,
        Column::Time => DataType::Float64,
        _ => DataType::Float32,
    }
}

/// The Arrow schema and Parquet properties of frame files with `columns` and `metadata`.
fn encoding(
    columns: &[Column],
    fields: &[Field],
    metadata: &[KeyValue],
) -> (SchemaRef, WriterProperties) {
    // Both in the file's key-value metadata (what Parquet readers see) and in the Arrow
    // schema's (what pyarrow shows as `read_schema(f).metadata`, from the `ARROW:schema`
    // entry); arrow keeps the latter sorted, so the bytes stay deterministic.
    let schema_metadata: std::collections::HashMap<String, String> = metadata
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema = Arc::new(Schema::new_with_metadata(fields.to_vec(), schema_metadata));
    // Statistics per column chunk, no page index: its offsets would tie a row group's bytes
    // to where the file's other row groups end, and the ranks of a distributed run write
    // theirs apart (`shared.rs`).
    let mut properties = WriterProperties::builder()
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_offset_index_disabled(true)
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(ZSTD_LEVEL).expect("a valid zstd level"),
        ))
        .set_key_value_metadata(Some(metadata.to_vec()));
    for &column in columns {
        let path = ColumnPath::from(column.name());
        properties = match data_type(column) {
            DataType::Float32 => properties
                .set_column_dictionary_enabled(path.clone(), false)
                .set_column_encoding(path, Encoding::BYTE_STREAM_SPLIT),
            _ if column == Column::Id => properties
                .set_column_dictionary_enabled(path.clone(), false)
                .set_column_encoding(path, Encoding::DELTA_BINARY_PACKED),
            _ => properties,
        };
    }
    (schema, properties.build())
}
