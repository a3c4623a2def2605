//! Parquet writers and readers (arrow, parquet crates): a table of named columns with
//! key-value metadata, written atomically (temporary name, then rename).

use arrow::array::{Array, ArrayRef, Float64Array, Int64Array, StringArray};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::path::Path;
use std::sync::Arc;

/// One column of a table.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Str(Vec<String>),
}

impl Column {
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The values as f64 (integers converted), if numeric.
    pub fn as_f64(&self) -> Option<Vec<f64>> {
        match self {
            Column::F64(v) => Some(v.clone()),
            Column::I64(v) => Some(v.iter().map(|x| *x as f64).collect()),
            Column::Str(_) => None,
        }
    }
}

/// A table: named columns of equal length and key-value metadata.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<(String, Column)>,
    pub metadata: Vec<(String, String)>,
}

/// Errors of the output layer.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: parquet: {msg}")]
    Parquet { path: String, msg: String },
    #[error("table: column '{name}' has {len} rows, expected {expected}")]
    Ragged {
        name: String,
        len: usize,
        expected: usize,
    },
}

impl Table {
    pub fn push(&mut self, name: &str, col: Column) {
        self.columns.push((name.to_string(), col));
    }
    pub fn push_f64(&mut self, name: &str, v: Vec<f64>) {
        self.push(name, Column::F64(v));
    }
    pub fn meta(&mut self, k: &str, v: impl Into<String>) {
        self.metadata.push((k.to_string(), v.into()));
    }
    pub fn get(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|(n, _)| n == name).map(|(_, c)| c)
    }
    pub fn f64(&self, name: &str) -> Option<Vec<f64>> {
        self.get(name).and_then(|c| c.as_f64())
    }
    pub fn meta_value(&self, k: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.as_str())
    }
    pub fn rows(&self) -> usize {
        self.columns.first().map(|(_, c)| c.len()).unwrap_or(0)
    }

    fn record_batch(&self) -> Result<RecordBatch, OutputError> {
        let n = self.rows();
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for (name, col) in &self.columns {
            if col.len() != n {
                return Err(OutputError::Ragged {
                    name: name.clone(),
                    len: col.len(),
                    expected: n,
                });
            }
            match col {
                Column::F64(v) => {
                    fields.push(Field::new(name, DataType::Float64, false));
                    arrays.push(Arc::new(Float64Array::from(v.clone())));
                }
                Column::I64(v) => {
                    fields.push(Field::new(name, DataType::Int64, false));
                    arrays.push(Arc::new(Int64Array::from(v.clone())));
                }
                Column::Str(v) => {
                    fields.push(Field::new(name, DataType::Utf8, false));
                    arrays.push(Arc::new(StringArray::from(v.clone())));
                }
            }
        }
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|e| {
            OutputError::Parquet {
                path: String::new(),
                msg: e.to_string(),
            }
        })
    }

    /// Write to `path` (zstd), via a temporary file renamed into place when complete.
    pub fn write_parquet(&self, path: &Path) -> Result<(), OutputError> {
        let p = path.display().to_string();
        let pq = |e: &dyn std::fmt::Display| OutputError::Parquet {
            path: p.clone(),
            msg: e.to_string(),
        };
        let batch = self.record_batch().map_err(|e| pq(&e))?;
        let tmp = path.with_extension("parquet.tmp");
        let file = std::fs::File::create(&tmp).map_err(|e| OutputError::Io {
            path: tmp.display().to_string(),
            source: e,
        })?;
        let kv = self
            .metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(
                ZstdLevel::try_new(3).map_err(|e| pq(&e))?,
            ))
            .set_key_value_metadata(Some(kv))
            .build();
        let mut w = ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(|e| pq(&e))?;
        w.write(&batch).map_err(|e| pq(&e))?;
        w.close().map_err(|e| pq(&e))?;
        std::fs::rename(&tmp, path).map_err(|e| OutputError::Io {
            path: p.clone(),
            source: e,
        })?;
        Ok(())
    }

    /// Read a table written by `write_parquet` (or any flat table of f64/i64/utf8 columns).
    pub fn read_parquet(path: &Path) -> Result<Table, OutputError> {
        let p = path.display().to_string();
        let pq = |e: &dyn std::fmt::Display| OutputError::Parquet {
            path: p.clone(),
            msg: e.to_string(),
        };
        let file = std::fs::File::open(path).map_err(|e| OutputError::Io {
            path: p.clone(),
            source: e,
        })?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| pq(&e))?;
        let metadata = builder
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .map(|kv| {
                kv.iter()
                    .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                    .collect()
            })
            .unwrap_or_default();
        let schema = builder.schema().clone();
        let reader = builder.build().map_err(|e| pq(&e))?;
        let mut columns: Vec<(String, Column)> = schema
            .fields()
            .iter()
            .map(|f| {
                let c = match f.data_type() {
                    DataType::Int64 => Column::I64(vec![]),
                    DataType::Utf8 => Column::Str(vec![]),
                    _ => Column::F64(vec![]),
                };
                (f.name().clone(), c)
            })
            .collect();
        for batch in reader {
            let batch = batch.map_err(|e| pq(&e))?;
            for (i, (_, col)) in columns.iter_mut().enumerate() {
                let a = batch.column(i);
                match col {
                    Column::F64(v) => {
                        let a = a
                            .as_any()
                            .downcast_ref::<Float64Array>()
                            .ok_or_else(|| pq(&"column is not f64"))?;
                        v.extend(a.values().iter());
                    }
                    Column::I64(v) => {
                        let a = a
                            .as_any()
                            .downcast_ref::<Int64Array>()
                            .ok_or_else(|| pq(&"column is not i64"))?;
                        v.extend(a.values().iter());
                    }
                    Column::Str(v) => {
                        let a = a
                            .as_any()
                            .downcast_ref::<StringArray>()
                            .ok_or_else(|| pq(&"column is not utf8"))?;
                        v.extend((0..a.len()).map(|j| a.value(j).to_string()));
                    }
                }
            }
        }
        Ok(Table { columns, metadata })
    }
}

/// The time history of one closed-loop run as a table (`ascentmc simulate --history`).
pub fn history_table(
    h: &[crate::sim::HistoryRow],
    p: &crate::sim::RunParams,
    s: &crate::sim::SimSettings,
) -> Table {
    use crate::model::constants::RE;
    let col = |f: &dyn Fn(&crate::sim::HistoryRow) -> f64| h.iter().map(f).collect::<Vec<f64>>();
    let mut t = Table::default();
    t.push_f64("t_s", col(&|r| r.t));
    t.push(
        "stage",
        Column::I64(h.iter().map(|r| r.stage as i64).collect()),
    );
    t.push_f64("r_m", col(&|r| r.x[0]));
    t.push_f64("h_km", col(&|r| (r.x[0] - RE) / 1e3));
    t.push_f64("phi_rad", col(&|r| r.x[1]));
    t.push_f64("v_mps", col(&|r| r.x[2]));
    t.push_f64("gamma_deg", col(&|r| r.x[3].to_degrees()));
    t.push_f64("m_kg", col(&|r| r.x[4]));
    t.push_f64("theta_deg", col(&|r| r.x[5].to_degrees()));
    t.push_f64("q_degps", col(&|r| r.x[6].to_degrees()));
    t.push_f64("alpha_deg", col(&|r| r.alpha.to_degrees()));
    t.push_f64("beta_deg", col(&|r| r.beta.to_degrees()));
    t.push_f64("beta_cmd_deg", col(&|r| r.beta_cmd.to_degrees()));
    t.push_f64("theta_cmd_deg", col(&|r| r.theta_cmd.to_degrees()));
    t.push_f64("qbar_pa", col(&|r| r.qbar));
    t.push_f64("a_re", col(&|r| r.a / RE));
    t.push_f64("e", col(&|r| r.e));
    t.meta("run_params", serde_json::to_string(p).unwrap_or_default());
    t.meta("sim_settings", serde_json::to_string(s).unwrap_or_default());
    t.meta("integrator", crate::sim::step::describe(s));
    t.meta(
        "gimbal_limit_deg",
        crate::sim::gimbal_limit_text(s.gimbal_limit),
    );
    t.meta("ascentmc_version", env!("CARGO_PKG_VERSION"));
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_round_trips_bit_exactly() {
        let mut t = Table::default();
        t.push_f64("x", vec![0.1, 1.0 / 3.0, f64::MIN_POSITIVE, -2.5e300]);
        t.push("n", Column::I64(vec![1, -2, 3, 4]));
        t.push(
            "s",
            Column::Str(vec!["ok".into(), "crashed".into(), "".into(), "é".into()]),
        );
        t.meta("spec", "name = \"x\"");
        let dir = std::env::temp_dir().join(format!("ascentmc-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.parquet");
        t.write_parquet(&path).unwrap();
        let back = Table::read_parquet(&path).unwrap();
        assert_eq!(back.columns, t.columns);
        assert_eq!(back.meta_value("spec"), Some("name = \"x\""));
        assert!(!path.with_extension("parquet.tmp").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
