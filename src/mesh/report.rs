//! The mesh report: what is wrong with a model, counted, with the first faces of each kind.
//!
//! Why it exists: a real city model has flipped faces, holes, non-manifold edges, duplicated
//! faces and overlapping solids, and each of them can give the grid a wrong inside/outside sign.
//! `preprocess` prints this report, `--strict` refuses a mesh with any defect, and the grid file
//! can store it ([`MeshReport::to_json`], versioned) so that later stages can say what the grid
//! was built from.
//!
//! [`analyse`] runs everything: [`Topology::of`] (edges, shells, orientation repair),
//! [`Closure::of`] (the bounding-box closure of an open model), the duplicate scan, and the
//! overlap test between closed shells: two closed shells whose boxes overlap are tested face
//! against face ([`triangle_contact`] on the faces whose boxes overlap, swept along x); faces
//! crossing make them *intersecting*; faces only in contact (coplanar faces, a shared edge or
//! vertex, or faces meeting along their edges) make them intersecting if points just behind
//! the contacting faces of one (at their centroids and towards their corners) are inside the
//! other (winding number ≥ ½: the volumes overlap), else *touching*; with no contact at all, one
//! is *contained* in the other when the winding number of the other at one of its vertices is
//! at least ½.
//!
//! Defects (what `--strict` refuses): faces the repair flipped, open boundary edges (not closed
//! by T-junctions nor by the bounding-box closure), non-manifold edges, duplicated faces (the
//! same three vertices as an earlier face, in any order or winding), degenerate faces dropped
//! on load, non-orientable shells, overlapping pairs of closed shells. Information only:
//! shells, closed shells, edges closed by the closure, T-junction links, edges shared between
//! objects, and faces whose side the geometry cannot fix ([`super::topology::Shell::determined`];
//! always caused by non-manifold edges or duplicated faces, which are counted).

use super::closure::Closure;
use super::intersect::{triangle_contact, Contact};
use super::load::{FaceSource, LoadedMesh, SourceUnit};
use super::topology::{EdgeKind, Topology};
use super::winding::solid_angle;
use super::TriMesh;
use crate::geometry::{Aabb, FaceId, Vec3};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Examples kept per kind of defect.
pub const EXAMPLES: usize = 5;
/// Faces in contact per shell whose inner side is sampled to tell intersecting from touching.
const VOLUME_SAMPLES: usize = 32;
/// Version of [`MeshReport::to_json`]'s format.
pub const REPORT_VERSION: u32 = 1;

/// A face named for the user: its index (triangulated order, as `preprocess` reports) and where
/// the file stated it.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaceRef {
    pub face: u32,
    /// `Line`: 1-based line (0 unknown); `Triangle`: the file's own triangle number.
    pub source: u32,
}

/// A count and its first few examples.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Defect {
    pub count: usize,
    pub examples: Vec<FaceRef>,
}

impl Defect {
    fn add(&mut self, face: FaceRef) {
        self.count += 1;
        if self.examples.len() < EXAMPLES {
            self.examples.push(face);
        }
    }
}

/// How two closed shells overlap.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Overlap {
    /// Faces of one cross faces of the other.
    Intersecting,
    /// Faces meet without crossing (coplanar contact, a shared edge or vertex).
    Touching,
    /// One lies inside the other (`inner` inside `outer`).
    Contained,
}

/// A pair of overlapping closed shells, with a face of each.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShellPair {
    pub kind: Overlap,
    /// For `Contained`: the inner shell's face first.
    pub faces: [FaceRef; 2],
}

/// Everything [`analyse`] found (see the module doc for what counts as a defect).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshReport {
    pub version: u32,
    pub faces: usize,
    pub objects: usize,
    pub shells: usize,
    pub closed_shells: usize,
    /// What [`FaceRef::source`] counts.
    pub source_unit: SourceUnitName,
    /// Faces whose winding the repair reversed.
    pub flipped: Defect,
    /// Open boundary edges (examples: the edge's face).
    pub open_edges: Defect,
    pub non_manifold_edges: Defect,
    pub duplicated_faces: Defect,
    /// Zero-area faces dropped on load (examples: face index `u32::MAX`, the file position).
    pub degenerate_faces: Defect,
    pub non_orientable_shells: Defect,
    pub overlapping_shells: Vec<ShellPair>,
    /// Boundary edges closed by the bounding-box closure (not defects).
    pub closure_edges: usize,
    /// Pairs of faces linked through T-junctions (not defects).
    pub t_junction_links: usize,
    /// Edges with faces of more than one object (not defects: solids touching).
    pub shared_edges: usize,
    /// Faces whose side the geometry cannot fix (not counted again as defects; duplicated
    /// faces are counted as such, not here).
    pub undetermined: Defect,
}

/// [`SourceUnit`] as stored in a report.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceUnitName {
    Line,
    #[default]
    Triangle,
}

/// A report file that cannot be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("mesh report: {0} (expected the JSON of MeshReport::to_json)")]
    Json(#[from] serde_json::Error),
    #[error("mesh report version {found}, this build reads version {REPORT_VERSION}")]
    Version { found: u32 },
}

/// The topology, closure and report of a loaded mesh.
#[derive(Clone, Debug)]
pub struct MeshAnalysis {
    pub topology: Topology,
    pub closure: Closure,
    pub report: MeshReport,
    /// Per face: near it the sign of the angle-weighted pseudonormal (Bærentzen & Aanæs 2005,
    /// exact for a closed, consistently wound, non-intersecting surface) may differ from the
    /// winding number's inside of the union: every face of a shell that overlaps or touches
    /// another closed shell (its buried part is nearest to points inside the other), of a
    /// shell that is non-orientable, undetermined or a duplicated face, and the faces along
    /// non-manifold edges. The faces along holes ([`MeshAnalysis::holes`]) and the rim
    /// ([`MeshAnalysis::rim`]) are added by the grid where they matter (`distance_grid::sign`).
    /// The grid answers the sign near them with the winding number.
    pub unreliable: Vec<bool>,
    /// The open boundary edges that the closure does not close (holes), with their face.
    pub holes: Vec<HoleEdge>,
    /// Per face: along the rim that the bounding-box closure closes.
    pub rim: Vec<bool>,
}

/// An open boundary edge (a hole's rim, or a wall's bottom standing on the ground).
#[derive(Clone, Debug, PartialEq)]
pub struct HoleEdge {
    pub face: FaceId,
    pub shell: u32,
    pub ends: [Vec3; 2],
}

impl MeshAnalysis {
    /// The winding-number tree of the model as analysed: `mesh` (the one analysed) with the
    /// repaired windings, plus the bounding-box closure.
    pub fn winding_tree(&self, mesh: &TriMesh) -> super::winding::WindingTree {
        super::winding::WindingTree::of_model(mesh, &self.topology.flipped, Some(&self.closure))
    }
}

/// Analyses a loaded mesh (see the module doc). Deterministic; O(F log F) plus the face pairs
/// of overlapping closed shells.
pub fn analyse(loaded: &LoadedMesh) -> MeshAnalysis {
    let mesh = &loaded.mesh;
    let topology = Topology::of(mesh, &loaded.face_object);
    let closure = Closure::of(mesh, &topology);
    let face = |f: FaceId| FaceRef {
        face: f.0,
        source: loaded.face_source.get(f.0 as usize).copied().unwrap_or(0),
    };
    let mut report = MeshReport {
        version: REPORT_VERSION,
        faces: mesh.face_count(),
        objects: loaded.objects.len(),
        shells: topology.shells.len(),
        closed_shells: topology.shells.iter().filter(|s| s.closed).count(),
        source_unit: match loaded.source_unit {
            SourceUnit::Line => SourceUnitName::Line,
            SourceUnit::Triangle => SourceUnitName::Triangle,
        },
        closure_edges: closure.closed_edges.len(),
        t_junction_links: topology.t_junction_links,
        shared_edges: topology.shared_edges,
        ..MeshReport::default()
    };
    for (f, &flipped) in topology.flipped.iter().enumerate() {
        if flipped {
            report.flipped.add(face(FaceId(f as u32)));
        }
    }
    let mut closed_by_closure = vec![false; topology.edges.len()];
    for &e in &closure.closed_edges {
        closed_by_closure[e] = true;
    }
    for (e, edge) in topology.edges.iter().enumerate() {
        match edge.kind {
            EdgeKind::Boundary if edge.is_open() && !closed_by_closure[e] => {
                report.open_edges.add(face(edge.faces[0].0));
            }
            EdgeKind::NonManifold => report.non_manifold_edges.add(face(edge.faces[0].0)),
            _ => {}
        }
    }
    for shell in &topology.shells {
        if shell.non_orientable {
            report.non_orientable_shells.add(face(shell.faces[0]));
        }
        if !shell.determined && !shell.duplicate {
            for &f in &shell.faces {
                report.undetermined.add(face(f));
            }
        }
    }
    for (f, &copy) in super::topology::duplicates(mesh).iter().enumerate() {
        if copy {
            report.duplicated_faces.add(face(FaceId(f as u32)));
        }
    }
    report.degenerate_faces.count = loaded.degenerate_skipped;
    report.degenerate_faces.examples = loaded
        .degenerate_sources
        .iter()
        .map(|&source| FaceRef {
            face: u32::MAX,
            source,
        })
        .collect();
    let overlaps = overlapping_shells(mesh, &topology);
    let mut unreliable = vec![false; mesh.face_count()];
    let mark_shell = |s: u32, unreliable: &mut Vec<bool>| {
        for &f in &topology.shells[s as usize].faces {
            unreliable[f.0 as usize] = true;
        }
    };
    for &(_, a, b) in &overlaps {
        for f in [a, b] {
            mark_shell(topology.face_shell[f.0 as usize], &mut unreliable);
        }
    }
    for (s, shell) in topology.shells.iter().enumerate() {
        if shell.non_orientable || !shell.determined || shell.duplicate {
            mark_shell(s as u32, &mut unreliable);
        }
    }
    let mut holes = Vec::new();
    let mut rim = vec![false; mesh.face_count()];
    for (e, edge) in topology.edges.iter().enumerate() {
        if edge.kind == EdgeKind::Boundary && edge.is_open() && !closed_by_closure[e] {
            let face = edge.faces[0].0;
            holes.push(HoleEdge {
                face,
                shell: topology.face_shell[face.0 as usize],
                ends: [edge.lo, edge.hi].map(|v| mesh.vertices[v as usize]),
            });
        } else if closed_by_closure[e] {
            for &(f, _) in &edge.faces {
                rim[f.0 as usize] = true;
            }
        } else if edge.kind == EdgeKind::NonManifold {
            for &(f, _) in &edge.faces {
                unreliable[f.0 as usize] = true;
            }
        }
    }
    report.overlapping_shells = overlaps
        .into_iter()
        .map(|(kind, a, b)| ShellPair {
            kind,
            faces: [face(a), face(b)],
        })
        .collect();
    MeshAnalysis {
        topology,
        closure,
        report,
        unreliable,
        holes,
        rim,
    }
}

/// Pairs of closed shells that overlap: (kind, a face of each; the inner one first when
/// contained), in order of the shells.
fn overlapping_shells(mesh: &TriMesh, topology: &Topology) -> Vec<(Overlap, FaceId, FaceId)> {
    let closed: Vec<usize> = (0..topology.shells.len())
        .filter(|&s| topology.shells[s].closed && topology.shells[s].determined)
        .collect();
    let oriented = |f: FaceId| {
        let [a, b, c] = mesh.triangle(f);
        if topology.flipped[f.0 as usize] {
            [a, c, b]
        } else {
            [a, b, c]
        }
    };
    let face_box = |f: FaceId| {
        Aabb::around(&mesh.triangle(f)).unwrap_or(Aabb {
            min: Vec3::zeros(),
            max: Vec3::zeros(),
        })
    };
    let boxes: Vec<Aabb> = closed
        .iter()
        .map(|&s| {
            let faces = &topology.shells[s].faces;
            faces.iter().skip(1).fold(face_box(faces[0]), |b, &f| {
                let fb = face_box(f);
                Aabb {
                    min: b.min.inf(&fb.min),
                    max: b.max.sup(&fb.max),
                }
            })
        })
        .collect();
    let overlaps =
        |a: &Aabb, b: &Aabb| (0..3).all(|k| a.min[k] <= b.max[k] && b.min[k] <= a.max[k]);
    let mut pairs = Vec::new();
    for i in 0..closed.len() {
        for j in i + 1..closed.len() {
            if !overlaps(&boxes[i], &boxes[j]) {
                continue;
            }
            let (sa, sb) = (&topology.shells[closed[i]], &topology.shells[closed[j]]);
            let common = Aabb {
                min: boxes[i].min.sup(&boxes[j].min),
                max: boxes[i].max.inf(&boxes[j].max),
            };
            // Faces of each inside the common box, swept along x.
            let mut items: Vec<(f64, f64, bool, FaceId, Aabb)> = Vec::new();
            for (side, shell) in [(false, sa), (true, sb)] {
                for &f in &shell.faces {
                    let b = face_box(f);
                    if overlaps(&b, &common) {
                        items.push((b.min.x, b.max.x, side, f, b));
                    }
                }
            }
            items.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.3.cmp(&y.3)));
            let mut contact = Contact::None;
            let mut witness = (sa.faces[0], sb.faces[0]);
            // Faces of each shell in contact with the other (a few, for the volume test).
            let mut touching: [Vec<FaceId>; 2] = [Vec::new(), Vec::new()];
            'sweep: for (k, x) in items.iter().enumerate() {
                for y in &items[k + 1..] {
                    if y.0 > x.1 {
                        break;
                    }
                    if x.2 == y.2 || !overlaps(&x.4, &y.4) {
                        continue;
                    }
                    let (fa, fb) = if x.2 { (y.3, x.3) } else { (x.3, y.3) };
                    let c = triangle_contact(&mesh.triangle(fa), &mesh.triangle(fb));
                    if c == Contact::None {
                        continue;
                    }
                    for (side, f) in [(0, fa), (1, fb)] {
                        let list = &mut touching[side];
                        if list.len() < VOLUME_SAMPLES && !list.contains(&f) {
                            list.push(f);
                        }
                    }
                    if c > contact {
                        contact = c;
                        witness = (fa, fb);
                        if c == Contact::Crossing {
                            break 'sweep;
                        }
                    }
                }
            }
            let winding = |shell: &super::topology::Shell, p: &Vec3| {
                shell
                    .faces
                    .iter()
                    .map(|&f| solid_angle(p, &oriented(f)))
                    .sum::<f64>()
                    / (4.0 * std::f64::consts::PI)
            };
            // Points just inside a shell, behind its face `f` (at the centroid and towards each
            // corner): inside the other shell too means the volumes overlap.
            let behind = |f: FaceId| {
                let [a, b, c] = oriented(f);
                let n = (b - a).cross(&(c - a));
                let size = (b - a).norm().max((c - a).norm());
                let step = n.normalize() * (1e-6 * size);
                let centre = (a + b + c) / 3.0;
                [
                    centre,
                    (2.0 * centre + a) / 3.0,
                    (2.0 * centre + b) / 3.0,
                    (2.0 * centre + c) / 3.0,
                ]
                .map(|p| p - step)
            };
            let volumes_overlap = || {
                touching[1]
                    .iter()
                    .any(|&f| behind(f).iter().any(|p| winding(sa, p) >= 0.5))
                    || touching[0]
                        .iter()
                        .any(|&f| behind(f).iter().any(|p| winding(sb, p) >= 0.5))
            };
            match contact {
                Contact::Crossing => pairs.push((Overlap::Intersecting, witness.0, witness.1)),
                // Faces meeting along their edges can still pass through each other.
                Contact::Touching if volumes_overlap() => {
                    pairs.push((Overlap::Intersecting, witness.0, witness.1))
                }
                Contact::Touching => pairs.push((Overlap::Touching, witness.0, witness.1)),
                Contact::None => {
                    // No contact: a vertex of one is inside the other or the shells are apart.
                    let vertex =
                        |f: FaceId| mesh.vertices[mesh.triangles[f.0 as usize][0] as usize];
                    if winding(sa, &vertex(sb.faces[0])) >= 0.5 {
                        pairs.push((Overlap::Contained, sb.faces[0], sa.faces[0]));
                    } else if winding(sb, &vertex(sa.faces[0])) >= 0.5 {
                        pairs.push((Overlap::Contained, sa.faces[0], sb.faces[0]));
                    }
                }
            }
        }
    }
    pairs
}

impl MeshReport {
    /// Number of defects (see the module doc), 0 for a mesh `--strict` accepts.
    pub fn defect_count(&self) -> usize {
        self.flipped.count
            + self.open_edges.count
            + self.non_manifold_edges.count
            + self.duplicated_faces.count
            + self.degenerate_faces.count
            + self.non_orientable_shells.count
            + self.overlapping_shells.len()
    }

    /// Each kind of defect present, with its count and examples named
    /// (`3 flipped faces: face 12 (line 40), ...`), in a fixed order.
    pub fn defects(&self) -> Vec<String> {
        let unit = match self.source_unit {
            SourceUnitName::Line => SourceUnit::Line,
            SourceUnitName::Triangle => SourceUnit::Triangle,
        };
        let name = |f: &FaceRef| {
            let source = FaceSource {
                unit,
                value: f.source,
            };
            if f.face == u32::MAX {
                format!("{source}")
            } else {
                format!("face {} ({source})", f.face)
            }
        };
        let mut out = Vec::new();
        let mut kind = |what: &str, d: &Defect| {
            if d.count > 0 {
                let examples: Vec<String> = d.examples.iter().map(name).collect();
                let more = if d.count > d.examples.len() {
                    ", ..."
                } else {
                    ""
                };
                out.push(format!("{} {what}: {}{more}", d.count, examples.join(", ")));
            }
        };
        kind("flipped faces", &self.flipped);
        kind("open boundary edges", &self.open_edges);
        kind("non-manifold edges", &self.non_manifold_edges);
        kind("duplicated faces", &self.duplicated_faces);
        kind("degenerate faces dropped", &self.degenerate_faces);
        kind("non-orientable shells", &self.non_orientable_shells);
        if !self.overlapping_shells.is_empty() {
            let examples: Vec<String> = self
                .overlapping_shells
                .iter()
                .take(EXAMPLES)
                .map(|p| {
                    let kind = match p.kind {
                        Overlap::Intersecting => "intersecting",
                        Overlap::Touching => "touching",
                        Overlap::Contained => "contained",
                    };
                    format!("{kind} {} and {}", name(&p.faces[0]), name(&p.faces[1]))
                })
                .collect();
            let more = if self.overlapping_shells.len() > EXAMPLES {
                ", ..."
            } else {
                ""
            };
            out.push(format!(
                "{} overlapping closed shell pairs: {}{more}",
                self.overlapping_shells.len(),
                examples.join(", ")
            ));
        }
        out
    }

    /// The report as JSON (versioned: [`REPORT_VERSION`]).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads [`MeshReport::to_json`]'s output back; refuses another version.
    pub fn from_json(text: &str) -> Result<MeshReport, ReportError> {
        let report: MeshReport = serde_json::from_str(text)?;
        if report.version != REPORT_VERSION {
            return Err(ReportError::Version {
                found: report.version,
            });
        }
        Ok(report)
    }
}

impl fmt::Display for MeshReport {
    /// One line: the counts, then each defect kind present with its count (no examples).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} faces, {} objects, {} shells ({} closed)",
            self.faces, self.objects, self.shells, self.closed_shells
        )?;
        if self.closure_edges > 0 {
            write!(
                f,
                ", {} edges closed by the bounding box",
                self.closure_edges
            )?;
        }
        if self.t_junction_links > 0 {
            write!(f, ", {} T-junction links", self.t_junction_links)?;
        }
        let kinds = [
            (self.flipped.count, "flipped faces"),
            (self.open_edges.count, "open boundary edges"),
            (self.non_manifold_edges.count, "non-manifold edges"),
            (self.duplicated_faces.count, "duplicated faces"),
            (self.degenerate_faces.count, "degenerate faces"),
            (self.non_orientable_shells.count, "non-orientable shells"),
            (self.overlapping_shells.len(), "overlapping shell pairs"),
            (self.undetermined.count, "faces of undetermined side"),
        ];
        let present: Vec<String> = kinds
            .iter()
            .filter(|(n, _)| *n > 0)
            .map(|(n, what)| format!("{n} {what}"))
            .collect();
        if present.is_empty() {
            write!(f, "; no defects")
        } else {
            write!(f, "; {}", present.join(", "))
        }
    }
}
