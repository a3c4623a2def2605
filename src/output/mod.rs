//! Parquet writers and readers (arrow, parquet crates): a table of named columns with
//! key-value metadata, written atomically (temporary name, then rename).

use arrow::array::{Array, ArrayRef, BooleanArray, Float64Array, Int64Array, StringArray};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::{ArrowWriter, ProjectionMask};
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::path::Path;
use std::sync::Arc;

/// FNV-1a, 64 bits: stable across builds and platforms (cache keys, content hashes).
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Fnv64 {
    pub fn new() -> Self {
        Fnv64(0xcbf29ce484222325)
    }
    pub fn write(&mut self, data: &[u8]) {
        for b in data {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

impl Default for Fnv64 {
    fn default() -> Self {
        Self::new()
    }
}

/// `t` as an RFC 3339 UTC timestamp to the second (`2026-12-17T09:04:17Z`), for the records a
/// person reads (manifest, lock); days to a civil date by the proleptic Gregorian calendar.
pub(crate) fn rfc3339_utc(t: std::time::SystemTime) -> String {
    let secs = t
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (H. Hinnant's algorithm): eras of 400 years from 0000-03-01.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// A number as a person writes it: rounded to 12 significant digits and printed in its
/// shortest form (6, not 6.000000000000001; 0.3, not 0.30000000000000004; 1e160, not 161
/// digits); "null" where it is not finite.
pub fn human(x: f64) -> String {
    if !x.is_finite() {
        return "null".into();
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let a = rounded.abs();
    if a != 0.0 && !(1e-9..1e15).contains(&a) {
        format!("{rounded:e}")
    } else {
        format!("{rounded}")
    }
}

/// FNV-1a 64 of a byte string.
pub(crate) fn fnv64(data: &[u8]) -> u64 {
    let mut h = Fnv64::new();
    h.write(data);
    h.finish()
}

/// A temporary name beside `path` that no other writer uses (process id and a counter).
pub(crate) fn temp_path(path: &Path) -> std::path::PathBuf {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// The other side of `temp_path`: for a file name `.NAME.PID.N.tmp`, (NAME, PID).
pub(crate) fn temp_owner(file_name: &str) -> Option<(&str, u32)> {
    let rest = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = rest.rsplitn(3, '.');
    let (_n, pid, name) = (parts.next()?, parts.next()?, parts.next()?);
    Some((name, pid.parse().ok()?))
}

/// Whether a process of this host still runs (Linux: /proc/PID exists).
pub(crate) fn process_alive(pid: u32) -> bool {
    pid != 0 && std::path::Path::new(&format!("/proc/{pid}")).exists()
}

/// Write `data` to `path` atomically: a temporary file of our own, synced, renamed into place,
/// the directory synced; on any failure the temporary file is removed and `path` untouched.
pub fn write_atomic(path: &Path, data: &[u8]) -> Result<(), OutputError> {
    use std::io::Write;
    let tmp = temp_path(path);
    let io = |p: &Path, e: std::io::Error| OutputError::Io {
        path: p.display().to_string(),
        source: e,
    };
    let result = (|| {
        // A folder that cannot be written is named as the folder (with the file meant for
        // it), not by the hidden temporary that was to become the file.
        let mut f = std::fs::File::create(&tmp).map_err(|e| OutputError::Io {
            path: match (path.parent(), path.file_name()) {
                (Some(d), Some(n)) if !d.as_os_str().is_empty() => {
                    format!("{} (writing {})", d.display(), n.to_string_lossy())
                }
                _ => path.display().to_string(),
            },
            source: e,
        })?;
        f.write_all(data).map_err(|e| io(&tmp, e))?;
        f.sync_all().map_err(|e| io(&tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| io(path, e))?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `write_atomic` of every (path, data) pair, on up to 16 threads at once: each file's time is
/// mostly the disk's (its sync and rename), which threads overlap. The first failure in the
/// list's order is returned; the others are still written.
pub fn write_atomic_all(files: &[(std::path::PathBuf, &[u8])]) -> Result<(), OutputError> {
    let per_thread = files.len().div_ceil(16).max(1);
    std::thread::scope(|sc| {
        let writers: Vec<_> = files
            .chunks(per_thread)
            .map(|batch| {
                sc.spawn(move || {
                    batch
                        .iter()
                        .map(|(path, data)| write_atomic(path, data))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        writers
            .into_iter()
            .flat_map(|w| w.join().expect("a file's writer panicked"))
            .collect::<Result<Vec<()>, _>>()
            .map(|_| ())
    })
}

/// The metadata key under which a part records its content hash (left out of the hash).
pub(crate) const CONTENT_HASH_KEY: &str = "part_content_fnv64";

/// One column of a table.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Str(Vec<String>),
    Bool(Vec<bool>),
}

impl Column {
    /// The columns one after another (all of one kind: an f64 column if there are none).
    pub fn concat(parts: &[&Column], name: &str) -> Column {
        let mut out = match parts.first() {
            Some(Column::I64(_)) => Column::I64(Vec::new()),
            Some(Column::Str(_)) => Column::Str(Vec::new()),
            Some(Column::Bool(_)) => Column::Bool(Vec::new()),
            _ => Column::F64(Vec::new()),
        };
        for p in parts {
            match (&mut out, p) {
                (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
                (Column::I64(a), Column::I64(b)) => a.extend_from_slice(b),
                (Column::Str(a), Column::Str(b)) => a.extend(b.iter().cloned()),
                (Column::Bool(a), Column::Bool(b)) => a.extend_from_slice(b),
                _ => panic!("column {name}: parts of different kinds"),
            }
        }
        out
    }
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::Str(v) => v.len(),
            Column::Bool(v) => v.len(),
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
            Column::Bool(v) => Some(v.iter().map(|x| f64::from(u8::from(*x))).collect()),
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
    pub(crate) fn meta(&mut self, k: &str, v: impl Into<String>) {
        self.metadata.push((k.to_string(), v.into()));
    }
    /// Row `i` as JSON: each column's name and value (a non-finite number as null).
    pub fn row_json(&self, i: usize) -> serde_json::Map<String, serde_json::Value> {
        self.columns
            .iter()
            .map(|(name, c)| {
                let v = match c {
                    Column::F64(v) if v[i].is_finite() => serde_json::json!(v[i]),
                    Column::F64(_) => serde_json::Value::Null,
                    Column::I64(v) => serde_json::json!(v[i]),
                    Column::Str(v) => serde_json::json!(v[i]),
                    Column::Bool(v) => serde_json::json!(v[i]),
                };
                (name.clone(), v)
            })
            .collect()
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

    /// The table as one Arrow record batch, its metadata on the schema (what the Python
    /// package hands to pyarrow through the Arrow C data interface).
    pub fn to_record_batch(&self) -> Result<RecordBatch, OutputError> {
        let b = self.record_batch()?;
        let schema = Schema::clone(b.schema().as_ref()).with_metadata(
            self.metadata
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        );
        b.with_schema(Arc::new(schema))
            .map_err(|e| OutputError::Parquet {
                path: String::new(),
                msg: e.to_string(),
            })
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
                    // A value a run does not have (NaN inside: no staging, say) is null in
                    // the file, never NaN.
                    fields.push(Field::new(name, DataType::Float64, true));
                    let a: Float64Array = v
                        .iter()
                        .map(|x| if x.is_nan() { None } else { Some(*x) })
                        .collect();
                    arrays.push(Arc::new(a));
                }
                Column::I64(v) => {
                    fields.push(Field::new(name, DataType::Int64, false));
                    arrays.push(Arc::new(Int64Array::from(v.clone())));
                }
                Column::Str(v) => {
                    fields.push(Field::new(name, DataType::Utf8, false));
                    arrays.push(Arc::new(StringArray::from(v.clone())));
                }
                Column::Bool(v) => {
                    fields.push(Field::new(name, DataType::Boolean, false));
                    arrays.push(Arc::new(BooleanArray::from(v.clone())));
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

    /// Write to `path` (zstd), via a temporary file of this process's own (never shared with
    /// another writer), synced, then renamed into place; the temporary file is removed when
    /// anything fails.
    pub fn write_parquet(&self, path: &Path) -> Result<(), OutputError> {
        write_atomic(path, &self.parquet_bytes(path)?)
    }

    /// The Parquet file's bytes (zstd; `path` names it in errors).
    pub(crate) fn parquet_bytes(&self, path: &Path) -> Result<Vec<u8>, OutputError> {
        let p = path.display().to_string();
        let pq = |e: &dyn std::fmt::Display| OutputError::Parquet {
            path: p.clone(),
            msg: e.to_string(),
        };
        let batch = self.record_batch().map_err(|e| pq(&e))?;
        let kv = self
            .metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        let mut props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(
                ZstdLevel::try_new(3).map_err(|e| pq(&e))?,
            ))
            .set_key_value_metadata(Some(kv));
        // Floating-point columns plain (zstd still compresses them): their values are almost
        // all distinct, so a dictionary only hashes every value to be dropped at its size
        // limit (it was a tenth of a campaign's CPU time, in the 1 s histories).
        for (name, c) in &self.columns {
            if matches!(c, Column::F64(_)) {
                props = props.set_column_dictionary_enabled(name.as_str().into(), false);
            }
        }
        let props = props.build();
        let mut buf = Vec::new();
        let mut w =
            ArrowWriter::try_new(&mut buf, batch.schema(), Some(props)).map_err(|e| pq(&e))?;
        w.write(&batch).map_err(|e| pq(&e))?;
        w.close().map_err(|e| pq(&e))?;
        Ok(buf)
    }

    /// A hash of the table's contents (metadata, column names, types and every value, bit
    /// for bit), independent of the file it came from: a part's record holds it, and a part read back
    /// with another hash is damaged.
    pub(crate) fn content_hash(&self) -> u64 {
        let mut h = Fnv64::new();
        // The metadata too (all but the hash's own entry), so that no byte of a part can
        // change unseen.
        let mut meta: Vec<&(String, String)> = self
            .metadata
            .iter()
            .filter(|(k, _)| !k.starts_with("ARROW:"))
            .collect();
        meta.sort();
        for (k, v) in meta {
            if k != CONTENT_HASH_KEY {
                h.write(k.as_bytes());
                h.write(&[0]);
                h.write(v.as_bytes());
                h.write(&[0]);
            }
        }
        for (name, col) in &self.columns {
            h.write(name.as_bytes());
            match col {
                Column::F64(v) => {
                    h.write(b"f64");
                    for x in v {
                        h.write(&x.to_bits().to_le_bytes());
                    }
                }
                Column::I64(v) => {
                    h.write(b"i64");
                    for x in v {
                        h.write(&x.to_le_bytes());
                    }
                }
                Column::Bool(v) => {
                    h.write(b"bool");
                    for x in v {
                        h.write(&[u8::from(*x)]);
                    }
                }
                Column::Str(v) => {
                    h.write(b"str");
                    for x in v {
                        h.write(&(x.len() as u64).to_le_bytes());
                        h.write(x.as_bytes());
                    }
                }
            }
        }
        h.finish()
    }

    /// Read a table written by `write_parquet` (or any flat table of f64/i64/utf8 columns).
    pub fn read_parquet(path: &Path) -> Result<Table, OutputError> {
        Self::read_parquet_columns(path, None)
    }

    /// Read the columns named in `only` (those the file has, in the file's order; every column
    /// where None) of a table written by `write_parquet`, with all its metadata: the other
    /// columns are not decoded.
    pub fn read_parquet_columns(path: &Path, only: Option<&[&str]>) -> Result<Table, OutputError> {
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
        // A flat table: the file's root columns are the schema's fields.
        let kept: Vec<usize> = (0..schema.fields().len())
            .filter(|&i| only.is_none_or(|o| o.contains(&schema.field(i).name().as_str())))
            .collect();
        let mask = ProjectionMask::roots(builder.parquet_schema(), kept.iter().copied());
        let reader = builder.with_projection(mask).build().map_err(|e| pq(&e))?;
        let mut columns: Vec<(String, Column)> = kept
            .iter()
            .map(|&i| schema.field(i))
            .map(|f| {
                let c = match f.data_type() {
                    DataType::Int64 => Column::I64(vec![]),
                    DataType::Utf8 => Column::Str(vec![]),
                    DataType::Boolean => Column::Bool(vec![]),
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
                        v.extend(a.iter().map(|x| x.unwrap_or(f64::NAN)));
                    }
                    Column::I64(v) => {
                        let a = a
                            .as_any()
                            .downcast_ref::<Int64Array>()
                            .ok_or_else(|| pq(&"column is not i64"))?;
                        v.extend(a.values().iter());
                    }
                    Column::Bool(v) => {
                        let a = a
                            .as_any()
                            .downcast_ref::<BooleanArray>()
                            .ok_or_else(|| pq(&"column is not boolean"))?;
                        v.extend((0..a.len()).map(|j| a.value(j)));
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

#[cfg(test)]
mod tests {
    #[test]
    fn numbers_print_as_a_person_writes_them() {
        use super::human;
        assert_eq!(human(6.000000000000001), "6");
        assert_eq!(human(0.1 + 0.2), "0.3");
        assert_eq!(human(148.164), "148.164");
        assert_eq!(human(-2.5e-7), "-0.00000025");
        assert_eq!(human(1569340.69), "1569340.69");
        assert_eq!(human(f64::NAN), "null");
        assert_eq!(human(f64::INFINITY), "null");
        assert_eq!(human(1e160), "1e160");
        assert_eq!(human(1e15), "1e15");
        assert_eq!(human(5e-324), "5e-324");
    }

    #[test]
    fn timestamps_are_rfc_3339_utc() {
        let at =
            |s: u64| super::rfc3339_utc(std::time::UNIX_EPOCH + std::time::Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_798_761_599), "2026-12-31T23:59:59Z");
        assert_eq!(at(4_107_542_400), "2100-03-01T00:00:00Z");
    }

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
        t.push("b", Column::Bool(vec![true, false, false, true]));
        t.meta("spec", "name = \"x\"");
        let dir = std::env::temp_dir().join(format!("ascentmc-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.parquet");
        t.write_parquet(&path).unwrap();
        let back = Table::read_parquet(&path).unwrap();
        assert_eq!(back.columns, t.columns);
        assert_eq!(back.meta_value("spec"), Some("name = \"x\""));
        assert!(!path.with_extension("parquet.tmp").exists());
        // Only the columns asked for, in the file's order, the metadata whole; none asked, none
        // read; a name the file lacks is passed over.
        let some = Table::read_parquet_columns(&path, Some(&["b", "x", "absent"])).unwrap();
        let names: Vec<&str> = some.columns.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["x", "b"]);
        assert_eq!(some.get("b"), t.get("b"));
        assert_eq!(some.meta_value("spec"), Some("name = \"x\""));
        let none = Table::read_parquet_columns(&path, Some(&[])).unwrap();
        assert!(none.columns.is_empty());
        assert_eq!(none.meta_value("spec"), Some("name = \"x\""));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn files_written_together_name_the_first_that_fails_and_write_the_rest() {
        let dir = std::env::temp_dir().join(format!("ascentmc-all-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("no-such-folder");
        // More files than threads, the failures among them.
        let mut files: Vec<(std::path::PathBuf, Vec<u8>)> = (0..40)
            .map(|i| {
                (
                    dir.join(format!("f{i}.txt")),
                    format!("file {i}").into_bytes(),
                )
            })
            .collect();
        files[17].0 = missing.join("a.txt");
        files[30].0 = missing.join("b.txt");
        let list: Vec<(std::path::PathBuf, &[u8])> = files
            .iter()
            .map(|(p, d)| (p.clone(), d.as_slice()))
            .collect();
        let e = write_atomic_all(&list).unwrap_err().to_string();
        assert!(e.contains("no-such-folder") && e.contains("a.txt"), "{e}");
        for (i, (p, d)) in files.iter().enumerate() {
            if i != 17 && i != 30 {
                assert_eq!(&std::fs::read(p).unwrap(), d, "{}", p.display());
            }
        }
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
            .collect();
        assert!(left.is_empty(), "temporaries left: {left:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
