//! The report's page model: a case fills a [`Section`] with text, tables and figures; `main`
//! renders the sections into `report.md`, writes the CSV behind every figure, and the figure
//! specifications into `figures.json` for `tools/report_plots.py` (matplotlib), which draws the
//! PNGs. Numbers are computed here, in Rust, by the case; the plotter only draws columns.
//!
//! Every figure's caption states the machine, the command that regenerates it and the case's
//! wall time (filled in by `main` once the case has run).

use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What the cases share: where to write, and how big to run.
pub struct Context {
    /// `--quick`: CI size (seconds per case), not the published figures.
    pub quick: bool,
    /// The directory of the CSV and PNG files (`<out>/report/`).
    pub asset_dir: PathBuf,
    /// The repository root (reference data, bundled scenes).
    pub repo: PathBuf,
}

impl Context {
    /// `tests/data/<name>` of the repository.
    pub fn data(&self, name: &str) -> PathBuf {
        self.repo.join("tests/data").join(name)
    }

    /// Picks the quick or the full value.
    pub fn pick<T>(&self, quick: T, full: T) -> T {
        if self.quick {
            quick
        } else {
            full
        }
    }

    /// Writes `<asset_dir>/<name>` as CSV: `#` comment lines, a header, one row per `rows`
    /// entry (shortest round-trip decimals). Returns the file name for a [`Series`].
    pub fn csv(
        &self,
        name: &str,
        comment: &str,
        columns: &[&str],
        rows: &[Vec<f64>],
    ) -> Result<String, String> {
        let mut text = String::new();
        for line in comment.lines() {
            let _ = writeln!(text, "# {line}");
        }
        text.push_str(&columns.join(","));
        text.push('\n');
        for row in rows {
            if row.len() != columns.len() {
                return Err(format!(
                    "{name}: a row of {} values for {} columns",
                    row.len(),
                    columns.len()
                ));
            }
            let cells: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
        write_file(&self.asset_dir.join(name), text.as_bytes())?;
        Ok(name.to_string())
    }

    /// A scratch directory for a case's runs, removed when dropped.
    pub fn scratch(&self) -> Result<tempfile::TempDir, String> {
        tempfile::Builder::new()
            .prefix("floodsph-report-")
            .tempdir()
            .map_err(|e| format!("temporary directory: {e}"))
    }
}

/// Writes `bytes` to `path` through a temporary file renamed into place.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write as _;
    floodsph::atomic_file::write_atomically(path, |w| w.write_all(bytes))
        .map_err(|e: std::io::Error| format!("{}: {e}", path.display()))
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    Line,
    Points,
    LinePoints,
    Dashed,
}

/// One curve of a figure: columns `x` and `y` of a CSV written by [`Context::csv`]. `filter`
/// keeps only rows whose column `filter.0` equals `filter.1` (one CSV, several curves).
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    pub csv: String,
    pub x: String,
    pub y: String,
    pub label: String,
    pub style: Style,
    pub filter: Option<(String, f64)>,
    /// A matplotlib colour (`"C0"`, ...) to pair series drawn alike (a curve and its points);
    /// `None`: the next colour of the cycle.
    pub color: Option<String>,
}

impl Series {
    pub fn new(csv: &str, x: &str, y: &str, label: &str, style: Style) -> Series {
        Series {
            csv: csv.into(),
            x: x.into(),
            y: y.into(),
            label: label.into(),
            style,
            filter: None,
            color: None,
        }
    }

    /// Draws the series in colour `n` of matplotlib's cycle (`C{n}`).
    pub fn color(mut self, n: usize) -> Series {
        self.color = Some(format!("C{}", n % 10));
        self
    }

    /// Only the rows where column `column` equals `value`.
    pub fn filter(mut self, column: &str, value: f64) -> Series {
        self.filter = Some((column.into(), value));
        self
    }
}

/// A PNG plot of series, with its caption.
#[derive(Clone, Debug, Serialize)]
pub struct Figure {
    /// File name of the PNG in the asset directory (`dam_break_front.png`).
    pub png: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// Limits of the y axis (`None`: matplotlib's, from the data).
    pub y_range: Option<[f64; 2]>,
    pub series: Vec<Series>,
    /// What the figure shows, in a sentence or two (markdown).
    pub caption: String,
    /// Machine, command, wall time: set by `main`.
    pub provenance: String,
}

impl Figure {
    pub fn new(png: &str, title: &str, x_label: &str, y_label: &str) -> Figure {
        Figure {
            png: png.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            y_range: None,
            series: Vec::new(),
            caption: String::new(),
            provenance: String::new(),
        }
    }

    pub fn log_log(mut self) -> Figure {
        self.log_x = true;
        self.log_y = true;
        self
    }

    /// Clips the y axis to `[low, high]` (the data outside stays in the CSV).
    pub fn y_range(mut self, low: f64, high: f64) -> Figure {
        self.y_range = Some([low, high]);
        self
    }

    pub fn series(mut self, series: Series) -> Figure {
        self.series.push(series);
        self
    }

    pub fn caption(mut self, caption: &str) -> Figure {
        self.caption = caption.into();
        self
    }
}

enum Block {
    Text(String),
    Table(Vec<String>, Vec<Vec<String>>),
    Figure(usize),
}

/// One case's part of the page.
pub struct Section {
    pub title: String,
    blocks: Vec<Block>,
    pub figures: Vec<Figure>,
    /// `(what, value)` pairs for the summary table at the top of the report.
    pub headlines: Vec<(String, String)>,
}

impl Section {
    pub fn new(title: &str) -> Section {
        Section {
            title: title.into(),
            blocks: Vec::new(),
            figures: Vec::new(),
            headlines: Vec::new(),
        }
    }

    /// A paragraph of markdown.
    pub fn text(&mut self, markdown: impl Into<String>) {
        self.blocks.push(Block::Text(markdown.into()));
    }

    /// A markdown table; cells are already formatted (units in the header).
    pub fn table(&mut self, header: &[&str], rows: Vec<Vec<String>>) {
        self.blocks.push(Block::Table(
            header.iter().map(|h| h.to_string()).collect(),
            rows,
        ));
    }

    pub fn figure(&mut self, figure: Figure) {
        self.blocks.push(Block::Figure(self.figures.len()));
        self.figures.push(figure);
    }

    /// A figure for the summary at the top of the report (and the README).
    pub fn headline(&mut self, what: impl Into<String>, value: impl Into<String>) {
        self.headlines.push((what.into(), value.into()));
    }

    /// Sets every figure's provenance line.
    pub fn set_provenance(&mut self, provenance: &str) {
        for f in &mut self.figures {
            f.provenance = provenance.to_string();
        }
    }

    /// The section as markdown; images and CSV are linked under `asset_prefix`.
    pub fn markdown(&self, asset_prefix: &str) -> String {
        let mut md = format!("## {}\n\n", self.title);
        for block in &self.blocks {
            match block {
                Block::Text(t) => {
                    md.push_str(t.trim_end());
                    md.push_str("\n\n");
                }
                Block::Table(header, rows) => {
                    let _ = writeln!(md, "| {} |", header.join(" | "));
                    let _ = writeln!(md, "|{}", "---|".repeat(header.len()));
                    for row in rows {
                        let _ = writeln!(md, "| {} |", row.join(" | "));
                    }
                    md.push('\n');
                }
                Block::Figure(i) => {
                    let f = &self.figures[*i];
                    let mut csvs: Vec<&str> = f.series.iter().map(|s| s.csv.as_str()).collect();
                    csvs.dedup();
                    let data: Vec<String> = csvs
                        .iter()
                        .map(|c| format!("[{c}]({asset_prefix}/{c})"))
                        .collect();
                    let _ = writeln!(md, "![{}]({asset_prefix}/{})\n", f.title, f.png);
                    let _ = writeln!(
                        md,
                        "*{}* {} Data: {}. {}\n",
                        f.title,
                        f.caption.trim(),
                        data.join(", "),
                        f.provenance
                    );
                }
            }
        }
        md
    }
}

/// The rows `[key, x, y]` of curves given as `(key, points)`: one CSV for a figure's curves,
/// told apart by a [`Series::filter`] on the key column.
pub fn keyed_rows<'a>(curves: impl IntoIterator<Item = (f64, &'a [(f64, f64)])>) -> Vec<Vec<f64>> {
    curves
        .into_iter()
        .flat_map(|(key, points)| points.iter().map(move |&(x, y)| vec![key, x, y]))
        .collect()
}

/// Formats `x` with `digits` significant digits (tables).
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The exponent `p` of the least-squares fit `y ≈ C x^p` (the slope of log y against log x) over
/// the points with positive finite `x` and `y`; `None` with fewer than two such points or a
/// single `x`.
pub fn power_law_exponent(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = logs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}
