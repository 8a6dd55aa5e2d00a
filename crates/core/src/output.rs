//! Tables as CSV or Parquet: trajectories (`time` + one column per recorded variable) and the
//! result table of a study. Parquet through the `parquet` crate's column API (no arrow): the
//! same physical and logical types pyarrow writes (DOUBLE, INT64, BOOLEAN, UTF-8 BYTE_ARRAY),
//! snappy-compressed, with key-value metadata.

use super::system::Trajectory;
use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::format::KeyValue;
use parquet::record::Field;
use parquet::schema::types::Type;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// Key-value metadata of a Parquet file.
pub type Metadata = Vec<(String, String)>;

/// One column of a table; `None` is a null.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// float64
    F64(Vec<Option<f64>>),
    /// int64
    I64(Vec<Option<i64>>),
    /// bool
    Bool(Vec<Option<bool>>),
    /// string
    Str(Vec<Option<String>>),
}

impl Column {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }
    /// Whether it has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named column; `required`: no nulls (pyarrow's `nullable=False`).
#[derive(Clone, Debug, PartialEq)]
pub struct Named {
    /// Column name.
    pub name: String,
    /// Whether the column is REQUIRED.
    pub required: bool,
    /// The values.
    pub column: Column,
}

fn err(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// Writes `cols` to `path` as one row group, through a temporary file renamed into place.
pub fn write_parquet(path: &Path, cols: &[Named], metadata: &[(String, String)]) -> Result<(), String> {
    let fields = cols
        .iter()
        .map(|c| {
            let (ty, logical) = match c.column {
                Column::F64(_) => (PhysicalType::DOUBLE, None),
                Column::I64(_) => (PhysicalType::INT64, None),
                Column::Bool(_) => (PhysicalType::BOOLEAN, None),
                Column::Str(_) => (PhysicalType::BYTE_ARRAY, Some(LogicalType::String)),
            };
            let rep = if c.required { Repetition::REQUIRED } else { Repetition::OPTIONAL };
            Type::primitive_type_builder(&c.name, ty)
                .with_repetition(rep)
                .with_logical_type(logical)
                .build()
                .map(Arc::new)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(err(path))?;
    let schema = Arc::new(Type::group_type_builder("schema").with_fields(fields).build().map_err(err(path))?);
    let kv: Vec<KeyValue> = metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata((!kv.is_empty()).then_some(kv))
        .build();
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("table");
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let file = std::fs::File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    let mut w = SerializedFileWriter::new(file, schema, Arc::new(props)).map_err(err(path))?;
    let mut rg = w.next_row_group().map_err(err(path))?;
    let mut i = 0;
    while let Some(mut cw) = rg.next_column().map_err(err(path))? {
        let c = &cols[i];
        i += 1;
        fn split<T: Clone>(v: &[Option<T>], required: bool) -> (Vec<T>, Option<Vec<i16>>) {
            let values: Vec<T> = v.iter().flatten().cloned().collect();
            let defs = (!required).then(|| v.iter().map(|x| x.is_some() as i16).collect());
            (values, defs)
        }
        let r = match &c.column {
            Column::F64(v) => {
                let (x, d) = split(v, c.required);
                cw.typed::<DoubleType>().write_batch(&x, d.as_deref(), None)
            }
            Column::I64(v) => {
                let (x, d) = split(v, c.required);
                cw.typed::<Int64Type>().write_batch(&x, d.as_deref(), None)
            }
            Column::Bool(v) => {
                let (x, d) = split(v, c.required);
                cw.typed::<BoolType>().write_batch(&x, d.as_deref(), None)
            }
            Column::Str(v) => {
                let (x, d) = split(v, c.required);
                let x: Vec<ByteArray> = x.into_iter().map(|s| ByteArray::from(s.into_bytes())).collect();
                cw.typed::<ByteArrayType>().write_batch(&x, d.as_deref(), None)
            }
        };
        r.map_err(err(path))?;
        cw.close().map_err(err(path))?;
    }
    rg.close().map_err(err(path))?;
    w.close().map_err(err(path))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// A Parquet file's columns (flat schemas of the four types above) and key-value metadata.
pub fn read_parquet(path: &Path) -> Result<(Vec<Named>, Metadata), String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let reader = SerializedFileReader::new(file).map_err(err(path))?;
    let meta = reader.metadata().file_metadata();
    let kv = meta
        .key_value_metadata()
        .map(|kv| kv.iter().map(|k| (k.key.clone(), k.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let mut cols: Vec<Named> = meta
        .schema_descr()
        .columns()
        .iter()
        .map(|c| {
            let column = match c.physical_type() {
                PhysicalType::DOUBLE => Column::F64(Vec::new()),
                PhysicalType::INT64 | PhysicalType::INT32 => Column::I64(Vec::new()),
                PhysicalType::BOOLEAN => Column::Bool(Vec::new()),
                _ => Column::Str(Vec::new()),
            };
            Named {
                name: c.name().to_string(),
                required: c.self_type().get_basic_info().repetition() == Repetition::REQUIRED,
                column,
            }
        })
        .collect();
    for row in reader.get_row_iter(None).map_err(err(path))? {
        let row = row.map_err(err(path))?;
        for (j, (_, field)) in row.get_column_iter().enumerate() {
            let name = cols[j].name.clone();
            let bad = || format!("{}: column {name}: unexpected value {field:?}", path.display());
            match (&mut cols[j].column, field) {
                (Column::F64(v), Field::Double(x)) => v.push(Some(*x)),
                (Column::F64(v), Field::Null) => v.push(None),
                (Column::I64(v), Field::Long(x)) => v.push(Some(*x)),
                (Column::I64(v), Field::Int(x)) => v.push(Some(*x as i64)),
                (Column::I64(v), Field::Null) => v.push(None),
                (Column::Bool(v), Field::Bool(x)) => v.push(Some(*x)),
                (Column::Bool(v), Field::Null) => v.push(None),
                (Column::Str(v), Field::Str(x)) => v.push(Some(x.clone())),
                (Column::Str(v), Field::Null) => v.push(None),
                _ => return Err(bad()),
            }
        }
    }
    Ok((cols, kv))
}

/// A double as text that parses back to the same bits (shortest round trip).
pub fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-5..1e16).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Writes a trajectory to `.csv` (header, shortest round-trip numbers) or `.parquet`.
pub fn write_trajectory(path: &Path, tr: &Trajectory) -> Result<(), String> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("parquet") => {
            let cols: Vec<Named> = tr
                .names
                .iter()
                .enumerate()
                .map(|(j, n)| Named {
                    name: n.clone(),
                    required: false,
                    column: Column::F64(tr.column(j).into_iter().map(Some).collect()),
                })
                .collect();
            write_parquet(path, &cols, &[])
        }
        Some("csv") => {
            let f = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let mut w = std::io::BufWriter::new(f);
            let io = |e: std::io::Error| format!("{}: {e}", path.display());
            writeln!(w, "{}", tr.names.join(",")).map_err(io)?;
            for row in tr.data.chunks_exact(tr.names.len()) {
                let line: Vec<String> = row.iter().map(|x| fmt_f64(*x)).collect();
                writeln!(w, "{}", line.join(",")).map_err(io)?;
            }
            w.flush().map_err(io)
        }
        _ => Err(format!("--out {}: give a .csv or a .parquet file", path.display())),
    }
}
