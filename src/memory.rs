//! Memory limits: the `--max-memory` option that `preprocess` and `simulate` share, its byte
//! sizes (`4GiB`, `512MiB`, `1000000`) and its default, the machine's memory.
//!
//! Why it exists: a grid or a scene too large for the machine must be refused before it is
//! allocated, with the size it would need and the limit, not abort in the allocator with a
//! backtrace (exit 134). Each stage estimates its own bytes (`distance_grid::build` for a grid,
//! `simulation::memory` for a scene's particles); this module holds what the estimates are
//! compared against, so that both binaries read, default and print the limit the same way.

use std::path::Path;

/// The limit used where the machine's memory cannot be read (not Linux, no `/proc`).
pub const FALLBACK_MAX_MEMORY: u64 = 4 << 30;

/// The default of `--max-memory`: the machine's physical memory ([`machine_memory`]), or
/// [`FALLBACK_MAX_MEMORY`] where it cannot be read.
///
/// Physical memory rather than the memory available now: the limit must not change from one
/// run to the next with what else the machine is doing (a run refused once and accepted the
/// next time is worse than a clear limit), and a run that fits in physical memory can still be
/// run by freeing the rest.
pub fn default_max_memory() -> u64 {
    machine_memory().unwrap_or(FALLBACK_MAX_MEMORY)
}

/// The memory this process may use: `MemTotal` of `/proc/meminfo`, lowered to the control
/// group's limit (cgroup v2 `memory.max`, v1 `memory.limit_in_bytes`) when one is set, as in a
/// container. `None` where `/proc/meminfo` cannot be read.
pub fn machine_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let total = meminfo_total(&meminfo)?;
    let cgroup = [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ]
    .iter()
    .filter_map(|p| cgroup_limit(Path::new(p)))
    .min();
    Some(cgroup.map_or(total, |limit| limit.min(total)))
}

/// The process's peak resident memory so far, bytes: `VmHWM` of `/proc/self/status` (what
/// `/usr/bin/time` reports as the maximum resident set). `None` where it cannot be read.
pub fn peak_resident_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    kib_field(&status, "VmHWM:")
}

/// `MemTotal:   24683768 kB` → bytes.
fn meminfo_total(meminfo: &str) -> Option<u64> {
    kib_field(meminfo, "MemTotal:")
}

/// The `NAME:   1234 kB` line of a `/proc` file, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// A cgroup limit file: a byte count, or `max` (v2) or a huge number (v1) for no limit.
fn cgroup_limit(path: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    text.trim().parse().ok().filter(|&bytes| bytes > 0)
}

/// Parses a byte count: a number with an optional unit `B`, `K`/`KiB`, `M`/`MiB`, `G`/`GiB`,
/// `T`/`TiB` (powers of 1024) or `KB`, `MB`, `GB`, `TB` (powers of 1000), case-insensitive.
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let factor: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kib" => 1024.0,
        "m" | "mib" => 1024f64.powi(2),
        "g" | "gib" => 1024f64.powi(3),
        "t" | "tib" => 1024f64.powi(4),
        "kb" => 1e3,
        "mb" => 1e6,
        "gb" => 1e9,
        "tb" => 1e12,
        _ => f64::NAN,
    };
    let value: f64 = number.parse().unwrap_or(f64::NAN) * factor;
    if (1.0..1.8e19).contains(&value) {
        Ok(value as u64)
    } else {
        Err(format!(
            "`{text}` is not a byte size (expected a positive number with an optional unit, like 4GiB, 512MiB or 1000000)"
        ))
    }
}

/// `--max-memory TEXT` as the binaries validate it: the parsed size, or the machine's default
/// when the option is absent; the error names the option.
pub fn max_memory_option(text: Option<&str>) -> Result<u64, String> {
    match text {
        Some(text) => parse_bytes(text).map_err(|e| format!("--max-memory: {e}")),
        None => Ok(default_max_memory()),
    }
}

/// A byte count for messages: `512 B`, `42.0 MiB`, `1.2 TiB`.
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_sizes() {
        assert_eq!(parse_bytes("4GiB"), Ok(4 << 30));
        assert_eq!(parse_bytes("4 g"), Ok(4 << 30));
        assert_eq!(parse_bytes("1.5MiB"), Ok(3 << 19));
        assert_eq!(parse_bytes("2GB"), Ok(2_000_000_000));
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert!(parse_bytes("-1G").is_err());
        assert!(parse_bytes("lots").is_err());
        assert!(parse_bytes("0").is_err());
    }

    #[test]
    fn meminfo_and_option() {
        let meminfo = "MemTotal:       24683768 kB\nMemFree:  1 kB\n";
        assert_eq!(meminfo_total(meminfo), Some(24683768 * 1024));
        assert_eq!(meminfo_total("MemFree: 1 kB\n"), None);
        assert_eq!(max_memory_option(Some("1KiB")), Ok(1024));
        assert!(max_memory_option(Some("x"))
            .unwrap_err()
            .starts_with("--max-memory: `x`"));
        assert!(max_memory_option(None).unwrap() > 0);
    }

    #[test]
    fn formatted_sizes() {
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(64 << 20), "64.0 MiB");
    }
}
