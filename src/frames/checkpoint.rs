//! The checkpoint of a run: the exact state after the last frame written, for `--resume`.
//!
//! Why it exists: a run of hours must survive being killed, and a resumed run must write the
//! same frames, byte for byte, as one that was never interrupted. That needs the state exactly
//! as the solver holds it: f64 positions and velocities (the frames hold f32), in the solver's
//! current particle order (the neighbour search's sort depends on it), plus whatever else the
//! solver carries between steps (last dt, ...) as an opaque blob it encodes itself.
//!
//! File `OUT/_checkpoint.bin` (the underscore hides it from pyarrow), written atomically after
//! each frame. Little-endian layout, version 3: a head, then one part per writer (one for a
//! single process; one per rank for a distributed run, each rank writing its own part at its
//! place: `shared.rs`), each with its own checksum. The driver's blob: accelerations, then the
//! gauges' and loads' histories (rank 0's part holds those; the others' are empty).
//!
//! ```text
//! head: magic "FSPHCKPT" | version u32 | scene hash [32] | frame u32 | time f64 | step u64
//!       | removed u64 | parts u32 | per part: particles u64, bytes u64 | blake3 of the head [32]
//! part: ids n×u32 | positions n×3×f64 | velocities n×3×f64 | density n×f64 | pressure n×f64
//!       | blob length u64 | blob | blake3 of the part before it [32]
//! ```
//!
//! A resumed run reads every part (whatever its rank count: a rank keeps the particles of its
//! slab).
//!
//! It does not decide when to checkpoint (the driver does, after each frame).

use std::io::Write;
use std::path::{Path, PathBuf};

use super::shared::{write_shared, Ends, Piece};
use super::FramesError;
use crate::atomic_file::AtomicFile;
use crate::distributed::Communicator;
use crate::geometry::Vec3;
use crate::particles::{ParticleId, Particles};
use crate::scene::{Scene, SceneHash};

/// The checkpoint's name in an output directory.
pub const CHECKPOINT_FILE: &str = "_checkpoint.bin";

const MAGIC: &[u8; 8] = b"FSPHCKPT";
const VERSION: u32 = 3;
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
    /// Every particle, f64: one process's in its memory order, a distributed run's by part
    /// (each part a rank's range of ids, sorted).
    pub particles: Particles,
    /// Solver state the solver encodes and decodes itself (e.g. the last time step), one blob
    /// a part.
    pub solver_states: Vec<Vec<u8>>,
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

impl StateArray<'_> {
    fn values(&self) -> usize {
        match self {
            StateArray::Vectors(v) => 3 * v.len(),
            StateArray::Scalars(s) => s.len(),
        }
    }

    /// Writes the values, `f64` little-endian (x y z of each vector), a slice of them at a
    /// time through `buffer`: the writes stay large, and the save holds neither the file nor
    /// a whole array's bytes (24 a particle, at the run's peak). Measured at 1 M particles,
    /// a byte iterator instead took 0.22 s for a rank's 60 MB part.
    fn write(&self, out: &mut dyn Write, buffer: &mut Vec<u8>) -> std::io::Result<()> {
        match self {
            StateArray::Vectors(v) => write_slices(out, buffer, v, |b, v| {
                for c in [v.x, v.y, v.z] {
                    b.extend_from_slice(&c.to_le_bytes());
                }
            }),
            StateArray::Scalars(s) => {
                write_slices(out, buffer, s, |b, s| b.extend_from_slice(&s.to_le_bytes()))
            }
        }
    }
}

/// Writes `values`, each as `put` encodes it, [`SLICE`] at a time through `buffer`.
fn write_slices<T>(
    out: &mut dyn Write,
    buffer: &mut Vec<u8>,
    values: &[T],
    put: impl Fn(&mut Vec<u8>, &T),
) -> std::io::Result<()> {
    for slice in values.chunks(SLICE) {
        buffer.clear();
        for value in slice {
            put(buffer, value);
        }
        out.write_all(buffer)?;
    }
    Ok(())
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

    /// Writes `OUT/_checkpoint.bin` atomically, as one part (the blobs concatenated; tests
    /// and tools, the run writes through [`CheckpointRef`]).
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), FramesError> {
        let blob = self.solver_states.concat();
        CheckpointRef {
            scene_hash: self.scene_hash,
            frame: self.frame,
            time: self.time,
            step: self.step,
            removed: self.removed,
            particles: &self.particles,
            solver_state: SolverStateRef::Bytes(&blob),
        }
        .save(dir)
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
        let mut r = Cursor {
            bytes,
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
        let parts = u32::from_le_bytes(r.take()?) as usize;
        if parts.checked_mul(16).is_none_or(|need| need > bytes.len()) {
            return Err("corrupt (truncated)".into());
        }
        let table = (0..parts)
            .map(|_| Ok((u64::from_le_bytes(r.take()?), u64::from_le_bytes(r.take()?))))
            .collect::<Result<Vec<(u64, u64)>, String>>()?;
        let head_end = r.at;
        let checksum: [u8; CHECKSUM_LEN] = r.take()?;
        if blake3::hash(&bytes[..head_end]).as_bytes() != &checksum {
            return Err("corrupt (checksum mismatch: truncated or damaged)".into());
        }
        let mut particles = Particles::default();
        let mut solver_states = Vec::with_capacity(parts);
        for &(n, len) in &table {
            let part = usize::try_from(len)
                .ok()
                .and_then(|len| bytes.get(r.at..r.at.checked_add(len)?))
                .ok_or("corrupt (truncated)")?;
            r.at += part.len();
            solver_states.push(decode_part(part, n, &mut particles)?);
        }
        if r.at != bytes.len() {
            return Err("longer than its parts (damaged)".into());
        }
        Ok(Checkpoint {
            scene_hash,
            frame,
            time,
            step,
            removed,
            particles,
            solver_states,
        })
    }
}

/// Appends a part's `n` particles to `particles`; returns its blob.
fn decode_part(part: &[u8], n: u64, particles: &mut Particles) -> Result<Vec<u8>, String> {
    if part.len() < CHECKSUM_LEN {
        return Err("corrupt (truncated)".into());
    }
    let (body, checksum) = part.split_at(part.len() - CHECKSUM_LEN);
    if blake3::hash(body).as_bytes() != checksum {
        return Err("corrupt (checksum mismatch: truncated or damaged)".into());
    }
    // 68 bytes per particle: refuse a count the part cannot hold before allocating.
    if n.checked_mul(68)
        .is_none_or(|need| need > body.len() as u64)
    {
        return Err(format!("claims {n} particles, more than the file holds"));
    }
    let n = n as usize;
    let mut r = Cursor { bytes: body, at: 0 };
    let p = particles;
    for _ in 0..n {
        p.id.push(ParticleId(u32::from_le_bytes(r.take()?)));
    }
    let mut vectors = |into: &mut Vec<Vec3>| -> Result<(), String> {
        for _ in 0..n {
            into.push(Vec3::new(
                f64::from_le_bytes(r.take()?),
                f64::from_le_bytes(r.take()?),
                f64::from_le_bytes(r.take()?),
            ));
        }
        Ok(())
    };
    vectors(&mut p.position)?;
    vectors(&mut p.velocity)?;
    for into in [&mut p.density, &mut p.pressure] {
        for _ in 0..n {
            into.push(f64::from_le_bytes(r.take()?));
        }
    }
    let blob_len = u64::from_le_bytes(r.take()?) as usize;
    if r.bytes.len() - r.at != blob_len {
        return Err("the solver state's length does not match the file".into());
    }
    Ok(r.bytes[r.at..].to_vec())
}

impl CheckpointRef<'_> {
    /// Bytes of this state's part.
    fn part_len(&self) -> u64 {
        68 * self.particles.len() as u64 + 8 + self.solver_state.len() as u64 + CHECKSUM_LEN as u64
    }

    /// The head for parts of `(particles, bytes)`, its checksum included.
    fn head(&self, table: &[(u64, u64)]) -> Vec<u8> {
        let mut head = Vec::with_capacity(80 + 16 * table.len());
        head.extend_from_slice(MAGIC);
        head.extend_from_slice(&VERSION.to_le_bytes());
        head.extend_from_slice(&self.scene_hash.0);
        head.extend_from_slice(&self.frame.to_le_bytes());
        head.extend_from_slice(&self.time.to_le_bytes());
        head.extend_from_slice(&self.step.to_le_bytes());
        head.extend_from_slice(&self.removed.to_le_bytes());
        head.extend_from_slice(&(table.len() as u32).to_le_bytes());
        for &(n, len) in table {
            head.extend_from_slice(&n.to_le_bytes());
            head.extend_from_slice(&len.to_le_bytes());
        }
        let checksum = blake3::hash(&head);
        head.extend_from_slice(checksum.as_bytes());
        head
    }

    /// Writes `OUT/_checkpoint.bin` atomically, one part: a kill during the write leaves the
    /// previous checkpoint in place.
    pub fn save(&self, dir: impl AsRef<Path>) -> Result<(), FramesError> {
        let path = Checkpoint::path(dir.as_ref());
        let write_error = |source| FramesError::Write {
            path: path.clone(),
            source,
        };
        let mut file = AtomicFile::create(&path).map_err(write_error)?;
        let head = self.head(&[(self.particles.len() as u64, self.part_len())]);
        file.write_all(&head).map_err(write_error)?;
        self.write_part(&mut file).map_err(write_error)?;
        file.commit().map_err(write_error)
    }

    /// Writes `OUT/_checkpoint.bin` with the other ranks of `comm`, this rank's part being
    /// this state (its range of ids: `distributed::by_id`); rank 0's blob carries the
    /// histories.
    pub fn save_shared(
        &self,
        dir: impl AsRef<Path>,
        comm: &dyn Communicator,
    ) -> Result<(), FramesError> {
        let path = Checkpoint::path(dir.as_ref());
        let mut write = |out: &mut dyn Write| self.write_part(out);
        let piece = Piece {
            len: self.part_len(),
            count: self.particles.len() as u64,
            write: &mut write,
            tail: None,
            problem: None,
        };
        let head = |table: &[(u64, u64)]| {
            let parts: Vec<(u64, u64)> = table.iter().map(|&(len, n)| (n, len)).collect();
            self.head(&parts)
        };
        let tail = |_: &[Vec<u8>], _: &[u64], _: &[(u64, u64)]| Ok(Vec::new());
        write_shared(
            comm,
            &path,
            piece,
            &Ends {
                head: &head,
                tail: &tail,
            },
        )
    }

    /// The part, its checksum last.
    fn write_part(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let mut hashing = Hashing {
            inner: out,
            hasher: blake3::Hasher::new(),
        };
        self.encode_part(&mut hashing)?;
        let checksum = hashing.hasher.finalize();
        hashing.inner.write_all(checksum.as_bytes())
    }

    fn encode_part(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let p = self.particles;
        let mut buffer = Vec::with_capacity(SLICE * 24);
        write_slices(out, &mut buffer, &p.id, |b, id| {
            b.extend_from_slice(&id.0.to_le_bytes())
        })?;
        for array in [
            StateArray::Vectors(&p.position),
            StateArray::Vectors(&p.velocity),
            StateArray::Scalars(&p.density),
            StateArray::Scalars(&p.pressure),
        ] {
            array.write(out, &mut buffer)?;
        }
        out.write_all(&(self.solver_state.len() as u64).to_le_bytes())?;
        match self.solver_state {
            SolverStateRef::Bytes(bytes) => out.write_all(bytes),
            SolverStateRef::Arrays(arrays) => {
                for array in arrays {
                    out.write_all(&(array.values() as u64).to_le_bytes())?;
                    array.write(out, &mut buffer)?;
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
        let slice = self.bytes.get(self.at..end).ok_or("corrupt (truncated)")?;
        self.at = end;
        Ok(slice.try_into().expect("slice of length N"))
    }
}

/// Writes through to `inner` while hashing what passes.
struct Hashing<'a, W: Write + ?Sized> {
    inner: &'a mut W,
    hasher: blake3::Hasher,
}

impl<W: Write + ?Sized> Write for Hashing<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let written = self.inner.write(buf)?;
        self.hasher.update(&buf[..written]);
        Ok(written)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::particles::sample as particles;

    /// Two parts as two ranks write them (`save_shared`: the head from both parts' sizes,
    /// then each part at its place) read back as the particles of both in part order, a
    /// blob each.
    #[test]
    fn parts_read_back_in_order() {
        let (a, b) = (particles(0..5), particles(5..12));
        let (blob_a, blob_b) = (vec![7u8; 24], vec![]);
        let state = |particles, blob| CheckpointRef {
            scene_hash: SceneHash([3; 32]),
            frame: 4,
            time: 0.4,
            step: 99,
            removed: 2,
            particles,
            solver_state: SolverStateRef::Bytes(blob),
        };
        let (part_a, part_b) = (state(&a, &blob_a), state(&b, &blob_b));
        let table = [
            (a.len() as u64, part_a.part_len()),
            (b.len() as u64, part_b.part_len()),
        ];
        let mut bytes = part_a.head(&table);
        part_a.write_part(&mut bytes).unwrap();
        part_b.write_part(&mut bytes).unwrap();
        let back = Checkpoint::decode(&bytes).unwrap();
        let mut both = a.clone();
        for i in 0..b.len() {
            both.id.push(b.id[i]);
            both.position.push(b.position[i]);
            both.velocity.push(b.velocity[i]);
            both.density.push(b.density[i]);
            both.pressure.push(b.pressure[i]);
        }
        assert_eq!(back.particles, both);
        assert_eq!(back.solver_states, vec![blob_a, blob_b]);
        assert_eq!((back.frame, back.step, back.removed), (4, 99, 2));
        // A part's damage is caught by its own checksum.
        let last = bytes.len() - 40;
        bytes[last] ^= 4;
        assert!(Checkpoint::decode(&bytes).unwrap_err().contains("corrupt"));
    }
}
