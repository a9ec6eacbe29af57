//! `OUT/_gauges.parquet` and `OUT/_loads.parquet`: the histories of [`super`], written whole
//! (temporary file, then rename) at the end of a run.
//!
//! `_gauges.parquet`: one row per sample, column `time` (f64, s) then one f64 column per gauge
//! (`NAME` for pressure in Pa and level in m, `NAME_vx`, `NAME_vy`, `NAME_vz` for velocity in
//! m/s). `_loads.parquet`: one row per frame and object, columns `frame` (u32), `time` (f64, s),
//! `object` (string), `fx`, `fy`, `fz` (f64, N: the force of the water on the object). Both
//! carry key-value metadata: `floodsph.units` (column → unit, JSON), `floodsph.scene_hash`,
//! and for the gauges `floodsph.gauges` (the gauges' definitions, JSON). pandas reads each in one
//! call: `pd.read_parquet("OUT/_gauges.parquet")`; in Rust, [`read_f64_columns`] reads either
//! file's f64 columns back.

use super::{GaugeRecorder, LoadRecorder};
use crate::atomic_file::AtomicFile;
use crate::frames::FramesError;
use crate::scene::Scene;
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `OUT/_gauges.parquet`.
pub fn gauges_path(dir: &Path) -> PathBuf {
    dir.join("_gauges.parquet")
}

/// `OUT/_loads.parquet`.
pub fn loads_path(dir: &Path) -> PathBuf {
    dir.join("_loads.parquet")
}

/// Writes the gauges' history (nothing without gauges).
pub fn write_gauges(
    dir: &Path,
    scene: &Scene,
    recorder: &GaugeRecorder,
) -> Result<(), FramesError> {
    if recorder.is_empty() {
        return Ok(());
    }
    let mut names = vec![("time".to_string(), "s")];
    for gauge in &scene.gauges {
        names.extend(gauge.columns());
    }
    let width = recorder.width();
    let rows = recorder.rows();
    let columns: Vec<ArrayRef> = (0..width)
        .map(|c| {
            Arc::new(Float64Array::from_iter_values(
                rows.chunks_exact(width).map(|row| row[c]),
            )) as ArrayRef
        })
        .collect();
    let fields = names
        .iter()
        .map(|(n, _)| Field::new(n, DataType::Float64, false))
        .collect();
    let definitions =
        serde_json::to_string(&scene.gauges).expect("gauges always serialise to JSON");
    let metadata = vec![
        units(&names),
        KeyValue::new("floodsph.scene_hash".into(), scene.hash().to_hex()),
        KeyValue::new("floodsph.gauges".into(), definitions),
    ];
    write(&gauges_path(dir), fields, columns, metadata)
}

/// Writes the loads' history (one row per frame and object).
pub fn write_loads(dir: &Path, scene: &Scene, recorder: &LoadRecorder) -> Result<(), FramesError> {
    let width = recorder.width();
    let objects = &recorder.objects;
    let rows: Vec<&[f64]> = recorder.rows().chunks_exact(width).collect();
    let each = |f: &dyn Fn(&[f64], usize) -> f64| -> Vec<f64> {
        rows.iter()
            .flat_map(|row| (0..objects.len()).map(move |k| f(row, k)))
            .collect()
    };
    let frame: Vec<u32> = each(&|row, _| row[0]).iter().map(|&f| f as u32).collect();
    let names: Vec<&str> = rows
        .iter()
        .flat_map(|_| objects.iter().map(String::as_str))
        .collect();
    let columns: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from(frame)),
        Arc::new(Float64Array::from(each(&|row, _| row[1]))),
        Arc::new(StringArray::from(names)),
        Arc::new(Float64Array::from(each(&|row, k| row[2 + 3 * k]))),
        Arc::new(Float64Array::from(each(&|row, k| row[3 + 3 * k]))),
        Arc::new(Float64Array::from(each(&|row, k| row[4 + 3 * k]))),
    ];
    let names = [
        ("frame", "1", DataType::UInt32),
        ("time", "s", DataType::Float64),
        ("object", "", DataType::Utf8),
        ("fx", "N", DataType::Float64),
        ("fy", "N", DataType::Float64),
        ("fz", "N", DataType::Float64),
    ];
    let fields = names
        .iter()
        .map(|(n, _, t)| Field::new(*n, t.clone(), false))
        .collect();
    let unit_list: Vec<(String, &str)> = names
        .iter()
        .filter(|(_, u, _)| !u.is_empty())
        .map(|(n, u, _)| (n.to_string(), *u))
        .collect();
    let metadata = vec![
        units(&unit_list),
        KeyValue::new("floodsph.scene_hash".into(), scene.hash().to_hex()),
    ];
    write(&loads_path(dir), fields, columns, metadata)
}

fn units(names: &[(String, &str)]) -> KeyValue {
    let map: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .map(|(n, u)| (n.clone(), (*u).into()))
        .collect();
    KeyValue::new(
        "floodsph.units".into(),
        serde_json::Value::Object(map).to_string(),
    )
}

fn write(
    path: &Path,
    fields: Vec<Field>,
    columns: Vec<ArrayRef>,
    metadata: Vec<KeyValue>,
) -> Result<(), FramesError> {
    let write_error = |source| FramesError::Write {
        path: path.to_path_buf(),
        source,
    };
    let encode_error = |source| FramesError::Encode {
        path: path.to_path_buf(),
        source,
    };
    let schema_metadata: std::collections::HashMap<String, String> = metadata
        .iter()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema = Arc::new(Schema::new_with_metadata(fields, schema_metadata));
    let batch =
        RecordBatch::try_new(schema.clone(), columns).expect("columns built for this schema");
    let properties = WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("valid level"),
        ))
        .set_key_value_metadata(Some(metadata))
        .build();
    let file = AtomicFile::create(path).map_err(write_error)?;
    let mut writer = ArrowWriter::try_new(file, schema, Some(properties)).map_err(encode_error)?;
    writer.write(&batch).map_err(encode_error)?;
    let file = writer.into_inner().map_err(encode_error)?;
    file.commit().map_err(write_error)
}

/// The f64 columns of a history file (`_gauges.parquet`: `time` and every gauge's; `_loads.parquet`:
/// `time`, `fx`, `fy`, `fz`), by name, all row groups in order. The other columns (`frame`,
/// `object`) are left out.
pub fn read_f64_columns(path: &Path) -> Result<HashMap<String, Vec<f64>>, FramesError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| FramesError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let not_parquet = |source| FramesError::NotParquet {
        name: name.clone(),
        source,
    };
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(not_parquet)?
        .build()
        .map_err(not_parquet)?;
    let mut columns: HashMap<String, Vec<f64>> = HashMap::new();
    for batch in reader {
        let batch = batch.map_err(|e| FramesError::Invalid {
            name: name.clone(),
            message: e.to_string(),
        })?;
        for (field, array) in batch.schema().fields().iter().zip(batch.columns()) {
            if let Some(values) = array.as_any().downcast_ref::<Float64Array>() {
                columns
                    .entry(field.name().clone())
                    .or_default()
                    .extend_from_slice(values.values());
            }
        }
    }
    Ok(columns)
}
