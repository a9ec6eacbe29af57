//! Particle frames on disk: one Parquet file per frame, readable by pandas, and the checkpoint
//! that lets `simulate --resume` continue a killed run.
//!
//! Why it exists: users analyse a run in pandas (`pandas.read_parquet(OUT)` reads the whole
//! directory as one table), `reconstruct` reads one frame back, and a run of hours must survive
//! being killed. Layout of an output directory `OUT` (`docs/frames.md`):
//! - `OUT/frame_000000.parquet`, `frame_000001.parquet`, ...: one file per frame, each written
//!   under a dot-prefixed temporary name and renamed into place, so that a killed run leaves
//!   only whole frames (pyarrow skips names starting with `.` or `_`).
//! - `OUT/_checkpoint.bin`: the exact f64 state after the last frame written.
//!
//! Columns: `frame` u32, `time` f64 (s), `id` u32, `x y z` f32 (m), `vx vy vz` f32 (m/s),
//! `density` f32 (kg/m³), `pressure` f32 (Pa); rows sorted by `id`. Key-value metadata: the
//! scene's JSON, its hash, the units, the toolkit and format versions.
//!
//! What it does not do: it does not decide when frames are written (the driver does), and the
//! f32 columns are for analysis and rendering: exact resumption uses the checkpoint's f64 state.

mod checkpoint;
mod reader;
pub(crate) mod shared;
mod writer;

use std::path::{Path, PathBuf};

use crate::cli::{Classify, ExitKind};
use crate::scene::{Scene, SceneError};

pub use checkpoint::{Checkpoint, CheckpointRef, SolverStateRef, StateArray, CHECKPOINT_FILE};
pub use reader::{list_frames, read_frame, read_frame_bytes};
pub use writer::FrameWriter;
pub(crate) use writer::ROW_GROUP_ROWS;

/// Version of the frame layout (columns, types, metadata keys); bumped on any change a reader
/// would notice.
pub const FORMAT_VERSION: u32 = 1;

/// Key-value metadata keys of every frame file.
pub mod metadata_keys {
    /// The resolved scene as JSON (`Scene::to_json`).
    pub const SCENE: &str = "floodsph.scene";
    /// blake3 of that JSON, hex.
    pub const SCENE_HASH: &str = "floodsph.scene_hash";
    /// JSON object: column name -> unit.
    pub const UNITS: &str = "floodsph.units";
    /// The floodsph version that wrote the file.
    pub const TOOLKIT_VERSION: &str = "floodsph.version";
    /// [`super::FORMAT_VERSION`].
    pub const FORMAT_VERSION: &str = "floodsph.format_version";
    /// blake3 of the model mesh the run collided with (`TriMesh::hash`), hex; absent without
    /// a model.
    pub const MODEL_MESH_HASH: &str = "floodsph.model_mesh_hash";
}

/// `OUT/frame_000042.parquet`.
pub fn frame_path(dir: &Path, frame: u32) -> PathBuf {
    dir.join(frame_file_name(frame))
}

/// `frame_000042.parquet`: six digits so that names sort in frame order.
pub fn frame_file_name(frame: u32) -> String {
    format!("frame_{frame:06}.parquet")
}

/// The frame number of a frame file name, if it is one.
pub fn parse_frame_file_name(name: &str) -> Option<u32> {
    let digits = name.strip_prefix("frame_")?.strip_suffix(".parquet")?;
    if digits.len() < 6 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// One frame read back: rows sorted by id. Columns the scene's `output.columns` dropped are
/// `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameData {
    pub frame: u32,
    /// s.
    pub time: f64,
    pub id: Vec<u32>,
    /// m.
    pub position: Vec<[f32; 3]>,
    /// m/s.
    pub velocity: Option<Vec<[f32; 3]>>,
    /// kg/m³.
    pub density: Option<Vec<f32>>,
    /// Pa.
    pub pressure: Option<Vec<f32>>,
    pub metadata: FrameMetadata,
}

impl FrameData {
    pub fn len(&self) -> usize {
        self.id.len()
    }
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
}

/// The floodsph key-value metadata of a frame file (absent in a Parquet file written by other
/// tools with the same columns, which is accepted).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameMetadata {
    pub format_version: Option<u32>,
    pub toolkit_version: Option<String>,
    pub scene_json: Option<String>,
    pub scene_hash: Option<String>,
    pub units: Option<String>,
    pub model_mesh_hash: Option<String>,
}

impl FrameMetadata {
    /// The scene the frame was simulated from (support radius, particle mass, model, ...).
    pub fn scene(&self) -> Result<Option<Scene>, SceneError> {
        self.scene_json.as_deref().map(Scene::from_json).transpose()
    }
}

/// What went wrong writing or reading frames or the checkpoint; names the file.
#[derive(Debug, thiserror::Error)]
pub enum FramesError {
    /// The output could not be written (disk full, permissions, ...).
    #[error("writing {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The Parquet encoder failed.
    #[error("encoding {}", path.display())]
    Encode {
        path: PathBuf,
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// An input could not be read.
    #[error("reading {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The input is not a Parquet file (or is a truncated one).
    #[error("{name}: not a Parquet frame file")]
    NotParquet {
        name: String,
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// A Parquet file without the frame layout (missing column, wrong type, null values,
    /// another format version, ...).
    #[error("{name}: {message}")]
    Invalid { name: String, message: String },
    /// The asked-for frame is not there; `available` says which are.
    #[error("{name}: frame {frame} does not exist: {available}")]
    NoSuchFrame {
        name: String,
        frame: u32,
        available: String,
    },
    /// `--resume` without a checkpoint, or with one that is corrupt or for another scene.
    #[error("{}: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    /// Another rank of a distributed run failed its part of a shared file (it reports why).
    #[error("another rank of the run failed to write its part")]
    Peer,
}

impl Classify for FramesError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            FramesError::Write { .. } | FramesError::Encode { .. } | FramesError::Peer => {
                ExitKind::Runtime
            }
            FramesError::Read { source, .. } => source.exit_kind(),
            FramesError::NotParquet { .. }
            | FramesError::Invalid { .. }
            | FramesError::NoSuchFrame { .. }
            | FramesError::Checkpoint { .. } => ExitKind::BadInput,
        }
    }
}

/// `0..=17`, or `0..=5, 8, 10..=12` when there are gaps.
pub(crate) fn describe_frames(frames: &[u32]) -> String {
    if frames.is_empty() {
        return "there are no frames".to_string();
    }
    let mut runs: Vec<String> = Vec::new();
    let mut start = frames[0];
    let mut end = frames[0];
    let mut push = |start: u32, end: u32| {
        runs.push(if start == end {
            start.to_string()
        } else {
            format!("{start}..={end}")
        })
    };
    for &f in &frames[1..] {
        if f == end + 1 {
            end = f;
        } else {
            push(start, end);
            start = f;
            end = f;
        }
    }
    push(start, end);
    format!("frames are {}", runs.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_sort_and_parse() {
        assert_eq!(frame_file_name(42), "frame_000042.parquet");
        assert_eq!(parse_frame_file_name("frame_000042.parquet"), Some(42));
        assert_eq!(parse_frame_file_name(".frame_000042.parquet.7.tmp"), None);
        assert_eq!(parse_frame_file_name("frame_42.parquet"), None);
        assert_eq!(parse_frame_file_name("frame_00004a.parquet"), None);
        let mut names: Vec<String> = [10, 2, 999_999, 0].map(frame_file_name).to_vec();
        names.sort();
        assert_eq!(names[0], "frame_000000.parquet");
        assert_eq!(names[3], "frame_999999.parquet");
    }

    #[test]
    fn frame_ranges_are_summarised() {
        assert_eq!(describe_frames(&[0, 1, 2, 3]), "frames are 0..=3");
        assert_eq!(
            describe_frames(&[0, 1, 2, 5, 7, 8]),
            "frames are 0..=2, 5, 7..=8"
        );
        assert_eq!(describe_frames(&[]), "there are no frames");
    }
}
