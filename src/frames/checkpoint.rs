//! The checkpoint of a run: the exact state after the last frame written, for `--resume`.
//!
//! Why it exists: a run of hours must survive being killed, and a resumed run must write the
//! same frames, byte for byte, as one that was never interrupted. That needs the state exactly
//! as the solver holds it: f64 positions and velocities (the frames hold f32), in the solver's
//! current particle order (the neighbour search's sort depends on it), plus whatever else the
//! solver carries between steps (last dt, ...) as an opaque blob it encodes itself.
//!
//! File `OUT/_checkpoint.bin` (the underscore hides it from pyarrow), written atomically after
//! each frame. Little-endian layout, version 2 (the driver's blob: accelerations, then the gauges'
//! and loads' histories):
//!
//! ```text
//! magic "FSPHCKPT" | version u32 | scene hash [32] | frame u32 | time f64 | step u64
//! | removed u64 | n u64 | ids n×u32 | positions n×3×f64 | velocities n×3×f64
//! | density n×f64 | pressure n×f64 | blob length u64 | blob | blake3 of all before [32]
//! ```
//!
//! It does not decide when to checkpoint (the driver does, after each frame).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::FramesError;
use crate::atomic_file::AtomicFile;
use crate::geometry::Vec3;
use crate::particles::{ParticleId, Particles};
use crate::scene::{Scene, SceneHash};

/// The checkpoint's name in an output directory.
pub const CHECKPOINT_FILE: &str = "_checkpoint.bin";

const MAGIC: &[u8; 8] = b"FSPHCKPT";
const VERSION: u32 = 2;
const CHECKSUM_LEN: usize = 32;
/// Particles per write when saving.
const SLICE: usize = 8192;

/// The state of a run after frame `frame` was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The scene it belongs to ([`Scene::hash`]).
    pub scene_hash: SceneHash,
    /// The last frame written; a resumed run writes `frame + 1` next.
    pub frame: u32,
    /// Simulated time of that state, s.
    pub time: f64,
    /// Solver steps taken so far.
    pub step: u64,
    /// Particles removed so far for leaving the domain.
    pub removed: u64,
    /// Every particle, in the solver's current order, f64.
    pub particles: Particles,
    /// Solver state the solver encodes and decodes itself (e.g. the last time step).
    pub solver_state: Vec<u8>,
}

/// A checkpoint to be saved, borrowing the solver's state (no copy of the particles).
#[derive(Copy, Clone, Debug)]
pub struct CheckpointRef<'a> {
    pub scene_hash: SceneHash,
    pub frame: u32,
    pub time: f64,
    pub step: u64,
    pub removed: u64,
    pub particles: &'a Particles,
    pub solver_state: SolverStateRef<'a>,
}

/// The solver's blob to be saved: bytes already encoded, or arrays written straight into the
/// file, each as its value count (`u64`) and its values (`f64`), so that saving holds no copy of
/// them (the accelerations were 24 bytes a particle at the run's peak).
#[derive(Copy, Clone, Debug)]
pub enum SolverStateRef<'a> {
    Bytes(&'a [u8]),
    Arrays(&'a [StateArray<'a>]),
}

/// One array of [`SolverStateRef::Arrays`].
#[derive(Copy, Clone, Debug)]
pub enum StateArray<'a> {
    /// Written as `3 × len` values, x y z of each.
    Vectors(&'a [Vec3]),
    Scalars(&'a [f64]),
}

/// Writes the bytes it is given, in order (the save's buffered writer).
type WriteBytes<'w> = dyn FnMut(&mut dyn Iterator<Item = u8>) -> std::io::Result<()> + 'w;

impl StateArray<'_> {
    fn values(&self) -> usize {
        match self {
            StateArray::Vectors(v) => 3 * v.len(),
            StateArray::Scalars(s) => s.len(),
        }
    }

    /// Writes the values, `f64` little-endian (x y z of each vector).
    fn write(&self, write: &mut WriteBytes) -> std::io::Result<()> {
        match self {
            StateArray::Vectors(v) => write(
                &mut v
                    .iter()
                    .flat_map(|v| [v.x, v.y, v.z])
                    .flat_map(f64::to_le_bytes),
            ),
            StateArray::Scalars(s) => write(&mut s.iter().flat_map(|s| s.to_le_bytes())),
        }
    }
}

impl SolverStateRef<'_> {
    /// Bytes of the blob.
    fn len(&self) -> usize {
        match self {
            SolverStateRef::Bytes(bytes) => bytes.len(),
            SolverStateRef::Arrays(arrays) => arrays.iter().map(|a| 8 + 8 * a.values()).sum(),
        }
    }
}

impl Checkpoint {
    /// `OUT/_checkpoint.bin`.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(CHECKPOINT_FILE)
    }

    /// Borrows this checkpoint for [`CheckpointRef::save`].
    pub fn as_ref(&self) -> CheckpointRef<'_> {
        CheckpointRef {
            scene_hash: self.scene_hash,
            frame: self.frame,
            time: self.time,
            step: self.step,
            removed: self.removed,
            particles: &self.particles,
            solver_state: SolverStateRef::Bytes(&self.solver_state),
        }
    }

    /// Writes `OUT/_checkpoint.bin` atomically (see [`CheckpointRef::save`]).
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), FramesError> {
        self.as_ref().save(dir)
    }

    /// Reads `OUT/_checkpoint.bin` and checks it belongs to `scene`.
    pub fn load(dir: impl AsRef<Path>, scene: &Scene) -> Result<Checkpoint, FramesError> {
        let dir = dir.as_ref();
        let path = Checkpoint::path(dir);
        let fail = |message: String| FramesError::Checkpoint {
            path: path.clone(),
            message,
        };
        let remedy = format!(
            "delete {} or run without --resume to start over",
            dir.display()
        );
        let bytes =
            match std::fs::read(&path) {
                Ok(bytes) => bytes,
                Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Err(fail(
                    "no checkpoint to resume from (the run never finished a frame): run without \
                     --resume"
                        .into(),
                )),
                Err(source) => return Err(FramesError::Read { path, source }),
            };
        let checkpoint =
            Checkpoint::decode(&bytes).map_err(|problem| fail(format!("{problem}: {remedy}")))?;
        let expected = scene.hash();
        if checkpoint.scene_hash != expected {
            return Err(fail(format!(
                "written for another scene (hash {}…, this scene's is {}…): {remedy}",
                &checkpoint.scene_hash.to_hex()[..12],
                &expected.to_hex()[..12]
            )));
        }
        Ok(checkpoint)
    }

    fn decode(bytes: &[u8]) -> Result<Checkpoint, String> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err("not a floodsph checkpoint".into());
        }
        if bytes.len() < MAGIC.len() + 4 + CHECKSUM_LEN {
            return Err("truncated".into());
        }
        let (body, checksum) = bytes.split_at(bytes.len() - CHECKSUM_LEN);
        if blake3::hash(body).as_bytes() != checksum {
            return Err("corrupt (checksum mismatch: truncated or damaged)".into());
        }
        let mut r = Cursor {
            bytes: body,
            at: MAGIC.len(),
        };
        let version = u32::from_le_bytes(r.take()?);
        if version != VERSION {
            return Err(format!(
                "checkpoint version {version}, this floodsph reads version {VERSION}"
            ));
        }
        let scene_hash = SceneHash(r.take()?);
        let frame = u32::from_le_bytes(r.take()?);
        let time = f64::from_le_bytes(r.take()?);
        let step = u64::from_le_bytes(r.take()?);
        let removed = u64::from_le_bytes(r.take()?);
        let n = u64::from_le_bytes(r.take()?);
        // 68 bytes per particle: refuse a count the file cannot hold before allocating.
        if n.checked_mul(68)
            .is_none_or(|need| need > body.len() as u64)
        {
            return Err(format!("claims {n} particles, more than the file holds"));
        }
        let n = n as usize;
        let id = (0..n)
            .map(|_| r.take().map(|b| ParticleId(u32::from_le_bytes(b))))
            .collect::<Result<Vec<_>, _>>()?;
        let mut vectors = || -> Result<Vec<Vec3>, String> {
            (0..n)
                .map(|_| {
                    Ok(Vec3::new(
                        f64::from_le_bytes(r.take()?),
                        f64::from_le_bytes(r.take()?),
                        f64::from_le_bytes(r.take()?),
                    ))
                })
                .collect()
        };
        let position = vectors()?;
        let velocity = vectors()?;
        let mut scalars = || -> Result<Vec<f64>, String> {
            (0..n).map(|_| Ok(f64::from_le_bytes(r.take()?))).collect()
        };
        let density = scalars()?;
        let pressure = scalars()?;
        let blob_len = u64::from_le_bytes(r.take()?) as usize;
        if r.bytes.len() - r.at != blob_len {
            return Err("the solver state's length does not match the file".into());
        }
        let solver_state = r.bytes[r.at..].to_vec();
        Ok(Checkpoint {
            scene_hash,
            frame,
            time,
            step,
            removed,
            particles: Particles {
                id,
                position,
                velocity,
                density,
                pressure,
            },
            solver_state,
        })
    }
}

impl CheckpointRef<'_> {
    /// Writes `OUT/_checkpoint.bin` atomically: a kill during the write leaves the previous
    /// checkpoint in place.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), FramesError> {
        let path = Checkpoint::path(dir.as_ref());
        let write_error = |source| FramesError::Write {
            path: path.clone(),
            source,
        };
        let mut file = AtomicFile::create(&path).map_err(write_error)?;
        let mut hashing = Hashing {
            inner: &mut file,
            hasher: blake3::Hasher::new(),
        };
        self.encode(&mut hashing).map_err(write_error)?;
        let checksum = hashing.hasher.finalize();
        file.write_all(checksum.as_bytes()).map_err(write_error)?;
        file.commit().map_err(write_error)
    }

    fn encode(&self, out: &mut impl Write) -> std::io::Result<()> {
        let p = self.particles;
        out.write_all(MAGIC)?;
        out.write_all(&VERSION.to_le_bytes())?;
        out.write_all(&self.scene_hash.0)?;
        out.write_all(&self.frame.to_le_bytes())?;
        out.write_all(&self.time.to_le_bytes())?;
        out.write_all(&self.step.to_le_bytes())?;
        out.write_all(&self.removed.to_le_bytes())?;
        out.write_all(&(p.len() as u64).to_le_bytes())?;
        // Slices of the arrays through one small buffer: the writes stay large, and the save
        // holds neither the file nor a whole array's bytes (24 a particle, at the run's peak).
        let mut buffer = Vec::with_capacity(SLICE * 24);
        let mut write = |bytes: &mut dyn Iterator<Item = u8>| -> std::io::Result<()> {
            loop {
                buffer.clear();
                buffer.extend(bytes.take(SLICE * 24));
                if buffer.is_empty() {
                    return Ok(());
                }
                out.write_all(&buffer)?;
            }
        };
        write(&mut p.id.iter().flat_map(|id| id.0.to_le_bytes()))?;
        for array in [
            StateArray::Vectors(&p.position),
            StateArray::Vectors(&p.velocity),
            StateArray::Scalars(&p.density),
            StateArray::Scalars(&p.pressure),
        ] {
            array.write(&mut write)?;
        }
        write(&mut (self.solver_state.len() as u64).to_le_bytes().into_iter())?;
        match self.solver_state {
            SolverStateRef::Bytes(bytes) => write(&mut bytes.iter().copied()),
            SolverStateRef::Arrays(arrays) => {
                for array in arrays {
                    write(&mut (array.values() as u64).to_le_bytes().into_iter())?;
                    array.write(&mut write)?;
                }
                Ok(())
            }
        }
    }
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let end = self.at + N;
        let slice = self.bytes.get(self.at..end).ok_or("truncated")?;
        self.at = end;
        Ok(slice.try_into().expect("slice of length N"))
    }
}

/// Writes through to `inner` while hashing what passes.
struct Hashing<'a, W: Write> {
    inner: &'a mut W,
    hasher: blake3::Hasher,
}

impl<W: Write> Write for Hashing<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let written = self.inner.write(buf)?;
        self.hasher.update(&buf[..written]);
        Ok(written)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}
