//! The real tools that judge a COLLADA file, each run as a user would run it, and what each one
//! says. Nothing here is mocked; a missing tool fails the test with a message naming `make test`
//! (which installs the Debian packages and the venv).
//!
//! - `xmllint --schema` (Debian `libxml2-utils`) against the official 1.4.1 schema shipped by
//!   Debian `opencollada-tools`; the schema's import of the W3C `xml.xsd` is served from
//!   tests/data/collada/ through an XML catalog (`XML_CATALOG_FILES`), so no network is used.
//! - `DAEValidator` (`opencollada-tools`): schema, links (every `#id` resolves) and unique ids.
//! - `assimp info` (`assimp-utils`): loads the file (with its default post-processing, which
//!   joins identical vertices) and reports meshes, vertices and faces.
//! - pycollada 0.8 in the test venv, strict (`ignore=[]`), through tests/collada/read_back.py.

use crate::common;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SCHEMA: &str = "/usr/lib/opencollada/collada_schema_1_4_1.xsd";
pub const DAE_VALIDATOR_DIR: &str = "/usr/lib/opencollada";

/// What one tool concluded about one file.
#[derive(Debug)]
pub struct Verdict {
    pub tool: &'static str,
    pub ok: bool,
    /// Its stdout and stderr (for failure messages).
    pub output: String,
}

/// Fails loudly when a tool from the Debian packages is absent.
fn require(path: &str, package: &str) -> PathBuf {
    let path = PathBuf::from(path);
    assert!(
        path.exists(),
        "{} is missing (Debian package `{package}`): run `make test`, which installs \
         libxml2-utils, opencollada-tools and assimp-utils",
        path.display()
    );
    path
}

fn catalog() -> PathBuf {
    common::data("collada/catalog.xml")
}

fn run(mut command: Command) -> (Option<i32>, String) {
    // Offline: every schema lookup must go through the catalog.
    command.env("XML_CATALOG_FILES", catalog());
    let output = command.output().expect("running a validator");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    (output.status.code(), text)
}

/// Schema validation. xmllint exits 0 and prints `FILE validates` on success; 3 for an invalid
/// document, 5 when the schema itself does not compile (e.g. `xml.xsd` not found), 1 for
/// malformed XML. `--huge` lifts libxml2's 10 MB limit on one text node (a large `<p>`).
pub fn xmllint_schema(path: &Path) -> Verdict {
    xmllint_schema_with(path, true)
}

/// [`xmllint_schema`], with or without `--huge`.
pub fn xmllint_schema_with(path: &Path, huge: bool) -> Verdict {
    let xmllint = require("/usr/bin/xmllint", "libxml2-utils");
    require(SCHEMA, "opencollada-tools");
    let mut command = Command::new(xmllint);
    if huge {
        command.arg("--huge");
    }
    command
        .args(["--nonet", "--noout", "--schema", SCHEMA])
        .arg(path);
    let (code, output) = run(command);
    Verdict {
        tool: "xmllint",
        ok: code == Some(0) && output.contains("validates") && !output.contains("fails"),
        output,
    }
}

/// DAEValidator loads `collada_schema_1_4_1.xsd` from its working directory for
/// `--check-schema-auto`, so it runs from /usr/lib/opencollada. It exits 0 with
/// `Validation SUCCEEDED.`, 1 with `Validation FAILED.` (also when the file cannot be loaded).
pub fn dae_validator(path: &Path) -> Verdict {
    let validator = require(
        &format!("{DAE_VALIDATOR_DIR}/DAEValidator"),
        "opencollada-tools",
    );
    let absolute = std::fs::canonicalize(path).expect("file to validate exists");
    let mut command = Command::new(validator);
    command.current_dir(DAE_VALIDATOR_DIR).arg(&absolute).args([
        "--check-schema-auto",
        "--check-links",
        "--check-unique-ids",
    ]);
    let (code, output) = run(command);
    Verdict {
        tool: "DAEValidator",
        ok: code == Some(0) && output.contains("Validation SUCCEEDED."),
        output,
    }
}

/// One mesh as `assimp info` lists it: `    0 (water-mesh): [441 / 0 / 800 | triangle]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AssimpMesh {
    pub name: String,
    pub vertices: usize,
    pub faces: usize,
}

/// What `assimp info` reported.
#[derive(Debug, Default)]
pub struct AssimpInfo {
    pub meshes: Vec<AssimpMesh>,
    /// Scene bounding box after assimp's own conversion to Y up (it applies `<up_axis>`).
    pub minimum: [f64; 3],
    pub maximum: [f64; 3],
}

/// `assimp info FILE`: exit 0 on a successful import (non-zero and `ERROR: Failed to load
/// file: …` otherwise). The counts are after its default post-processing, which joins identical
/// vertices: a mesh of distinct (position, normal) pairs reports its own vertex count.
pub fn assimp_info(path: &Path) -> (Verdict, AssimpInfo) {
    let assimp = require("/usr/bin/assimp", "assimp-utils");
    let mut command = Command::new(assimp);
    command.arg("info").arg(path);
    let (code, output) = run(command);
    let mut info = AssimpInfo::default();
    let point = |line: &str| -> Option<[f64; 3]> {
        let inner = line.split('(').nth(1)?.split(')').next()?;
        let values: Vec<f64> = inner
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .collect();
        (values.len() == 3).then(|| [values[0], values[1], values[2]])
    };
    let mut parsed = true;
    for line in output.lines() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("Minimum point") {
            info.minimum = point(rest).unwrap_or_else(|| {
                parsed = false;
                [0.0; 3]
            });
        } else if let Some(rest) = trimmed.strip_prefix("Maximum point") {
            info.maximum = point(rest).unwrap_or_else(|| {
                parsed = false;
                [0.0; 3]
            });
        } else if let (Some(open), Some(close)) = (trimmed.find(" ("), trimmed.find("): [")) {
            // `0 (water-mesh): [441 / 0 / 800 | triangle]`
            let numbers: Vec<usize> = trimmed[close + 4..]
                .split(['/', '|', ']'])
                .filter_map(|t| t.trim().parse().ok())
                .collect();
            if trimmed[..open].trim().parse::<usize>().is_ok() && numbers.len() == 3 {
                info.meshes.push(AssimpMesh {
                    name: trimmed[open + 2..close].to_string(),
                    vertices: numbers[0],
                    faces: numbers[2],
                });
            }
        }
    }
    let verdict = Verdict {
        tool: "assimp",
        ok: code == Some(0) && parsed && !output.contains("ERROR"),
        output,
    };
    (verdict, info)
}

/// pycollada's strict load through read_back.py; the JSON it printed on success.
pub fn pycollada(path: &Path) -> (Verdict, Option<serde_json::Value>) {
    let python = common::python();
    let script = common::repo().join("tests/collada/read_back.py");
    let output = Command::new(python)
        .arg(script)
        .arg(path)
        .output()
        .expect("running the venv's python");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    if stderr.contains("No module named 'collada'") {
        panic!("pycollada is not in the test venv: run `make test` (or `make venv`)");
    }
    let report = if output.status.success() {
        serde_json::from_str::<serde_json::Value>(&stdout).ok()
    } else {
        None
    };
    let verdict = Verdict {
        tool: "pycollada",
        ok: report.is_some(),
        output: format!("{stdout}{stderr}"),
    };
    (verdict, report)
}

/// `count(//*[library_* with no child element])` by xmllint's XPath: 0 for a good file.
pub fn empty_libraries(path: &Path) -> usize {
    let xmllint = require("/usr/bin/xmllint", "libxml2-utils");
    let mut command = Command::new(xmllint);
    command
        .args([
            "--huge",
            "--nonet",
            "--xpath",
            "count(//*[starts-with(local-name(), 'library_')][not(*)])",
        ])
        .arg(path);
    let (code, output) = run(command);
    assert_eq!(code, Some(0), "xmllint --xpath failed: {output}");
    output
        .trim()
        .parse()
        .unwrap_or_else(|_| panic!("xmllint --xpath printed `{output}`"))
}
