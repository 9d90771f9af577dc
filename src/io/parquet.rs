//! Tables of results as Parquet files: one row per
//! recorded strain of a sweep (or any other flat serde struct), one column per field, and the
//! run's full parameter set in the file-level key-value metadata, so a table found on disk says
//! how it was made.
//!
//! Rows are turned into columns through their `Serialize` impl by a small serializer that keeps
//! the field order and the exact bits of every float (NaN and infinities included; a JSON round
//! trip would lose both). Fields must be scalars: floats become `Float64`, signed integers
//! `Int64`, unsigned integers `UInt64`, `bool` `Boolean`, strings, chars and unit enum variants
//! `String`; an `Option` is a nullable column of its inner type.
//!
//! Metadata keys: [`PARAMS_KEY`] holds the parameters as canonical JSON (see
//! [`crate::io::cache::canonical_json`]), [`MODEL_VERSION_KEY`] the
//! [`crate::io::cache::MODEL_VERSION`]; both are in the file's key-value metadata and in its
//! Arrow schema's, which is what pyarrow and pandas keep (pandas: `DataFrame.attrs`, from
//! [`PANDAS_ATTRS_KEY`]). The bytes of a file are a function of its rows and
//! parameters only (tested: two writes compare equal), which the task cache relies on.

use crate::error::Error;
use crate::io::cache::{canonical_json, MODEL_VERSION};
use polars::prelude::*;
use serde::ser::{self, Impossible, Serialize};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// Metadata key of the run's parameters (canonical JSON).
pub const PARAMS_KEY: &str = "wrinkling.params";
/// Metadata key of the model version the rows were computed with.
pub const MODEL_VERSION_KEY: &str = "wrinkling.model_version";
/// Arrow schema metadata key pandas reads into `DataFrame.attrs` (a JSON object).
pub const PANDAS_ATTRS_KEY: &str = "PANDAS_ATTRS";
/// The file-level key of the Arrow schema (base64 of its IPC message) in a Parquet file.
const ARROW_SCHEMA_KEY: &str = "ARROW:schema";

/// A table read back: the frame, every file-level key-value pair, and the Arrow schema's
/// metadata.
#[derive(Debug)]
pub struct Table {
    pub frame: DataFrame,
    pub metadata: BTreeMap<String, String>,
    /// The metadata of the Arrow schema stored in the file (what pyarrow shows as
    /// `schema.metadata`, pandas as `DataFrame.attrs` from [`PANDAS_ATTRS_KEY`]).
    pub schema_metadata: BTreeMap<String, String>,
}

impl Table {
    /// The parameters stored under [`PARAMS_KEY`].
    pub fn params(&self) -> Result<serde_json::Value, Error> {
        let s = self
            .metadata
            .get(PARAMS_KEY)
            .ok_or_else(|| Error::payload("parquet table", format!("no {PARAMS_KEY} metadata")))?;
        serde_json::from_str(s).map_err(|e| Error::payload(PARAMS_KEY, e))
    }

    /// The model version stored under [`MODEL_VERSION_KEY`].
    pub fn model_version(&self) -> Option<&str> {
        self.metadata.get(MODEL_VERSION_KEY).map(String::as_str)
    }
}

/// The columns of `rows`, in field order. An empty slice gives a frame without columns (the
/// schema comes from the values).
pub fn frame<T: Serialize>(rows: &[T]) -> Result<DataFrame, Error> {
    let mut names: Vec<&'static str> = Vec::new();
    let mut cols: Vec<Vec<Cell>> = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let fields = row
            .serialize(RowSerializer)
            .map_err(|e| Error::Table(format!("row {r}: {}", e.0)))?;
        if r == 0 {
            names = fields.iter().map(|(n, _)| *n).collect();
            cols = names
                .iter()
                .map(|_| Vec::with_capacity(rows.len()))
                .collect();
        }
        if fields.len() != names.len() || fields.iter().zip(&names).any(|((a, _), b)| a != b) {
            return Err(Error::Table(format!(
                "row {r} has different fields from row 0"
            )));
        }
        for (c, (_, cell)) in cols.iter_mut().zip(fields) {
            c.push(cell);
        }
    }
    let columns = names
        .iter()
        .zip(cols)
        .map(|(name, cells)| column(name, cells))
        .collect::<Result<Vec<_>, _>>()?;
    DataFrame::new(rows.len(), columns).map_err(|e| Error::Table(e.to_string()))
}

/// Parquet bytes of `rows` with `params` (canonical JSON) and the model version as metadata.
pub fn to_bytes<T: Serialize>(rows: &[T], params: &serde_json::Value) -> Result<Vec<u8>, Error> {
    let mut df = frame(rows)?;
    frame_to_bytes(&mut df, params)
}

/// Parquet bytes of a frame with `params` and the model version as metadata, both in the file's
/// key-value metadata and in its Arrow schema's (with a [`PANDAS_ATTRS_KEY`] for pandas): a
/// reader that keeps only one of the two still sees them.
pub fn frame_to_bytes(df: &mut DataFrame, params: &serde_json::Value) -> Result<Vec<u8>, Error> {
    let pairs = vec![
        (PARAMS_KEY.to_string(), canonical_json(params)),
        (MODEL_VERSION_KEY.to_string(), MODEL_VERSION.to_string()),
    ];
    let attrs = serde_json::json!({ PARAMS_KEY: params, MODEL_VERSION_KEY: MODEL_VERSION });
    let mut schema_pairs = pairs.clone();
    schema_pairs.push((PANDAS_ATTRS_KEY.to_string(), canonical_json(&attrs)));
    let mut kv = vec![(
        ARROW_SCHEMA_KEY.to_string(),
        arrow_schema_with(df, &schema_pairs)?,
    )];
    kv.extend(pairs);
    let kv = KeyValueMetadata::from_static(kv);
    let mut buf = Vec::new();
    ParquetWriter::new(&mut buf)
        .with_compression(ParquetCompression::Zstd(None))
        .with_key_value_metadata(Some(kv))
        .finish(df)
        .map_err(|e| Error::Table(format!("parquet encoding: {e}")))?;
    Ok(buf)
}

/// The `ARROW:schema` value polars writes for `df` (base64 of the length-prefixed IPC schema
/// message), with `metadata` as the schema's metadata; polars itself writes none there.
fn arrow_schema_with(df: &DataFrame, metadata: &[(String, String)]) -> Result<String, Error> {
    use base64::Engine;
    use polars_arrow::io::ipc::write::{default_ipc_fields, schema_to_bytes};
    let schema = polars::io::schema_to_arrow_checked(df.schema(), CompatLevel::newest(), "parquet")
        .map_err(|e| Error::Table(format!("arrow schema: {e}")))?;
    let md: polars_arrow::datatypes::Metadata = metadata
        .iter()
        .map(|(k, v)| (k.as_str().into(), v.as_str().into()))
        .collect();
    let ipc = schema_to_bytes(
        &schema,
        &default_ipc_fields(schema.iter_values()),
        Some(&md),
    );
    // The legacy IPC framing Parquet's readers expect: continuation marker, then the length.
    let mut framed = Vec::with_capacity(ipc.len() + 8);
    framed.extend_from_slice(&[0xff; 4]);
    framed.extend_from_slice(&(ipc.len() as u32).to_le_bytes());
    framed.extend_from_slice(&ipc);
    Ok(base64::engine::general_purpose::STANDARD.encode(framed))
}

/// The metadata of the Arrow schema in a file's `ARROW:schema` entry (empty without one).
fn arrow_schema_metadata(encoded: Option<&String>) -> Result<BTreeMap<String, String>, Error> {
    use base64::Engine;
    let Some(encoded) = encoded else {
        return Ok(BTreeMap::new());
    };
    let bad = |why: String| Error::payload(ARROW_SCHEMA_KEY, why);
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(encoded)
        .map_err(|e| bad(e.to_string()))?;
    let message = match bytes.get(..4) {
        Some([0xff, 0xff, 0xff, 0xff]) => bytes.get(8..),
        _ => bytes.get(4..),
    }
    .ok_or_else(|| bad("truncated".into()))?;
    let (_, _, md) =
        polars_arrow::io::ipc::read::deserialize_schema(message).map_err(|e| bad(e.to_string()))?;
    Ok(md
        .into_iter()
        .flatten()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect())
}

/// Writes `rows` to `path` as Parquet, atomically (see [`crate::io::atomic`]).
pub fn write_rows<T: Serialize>(
    path: &Path,
    rows: &[T],
    params: &serde_json::Value,
) -> Result<(), Error> {
    let bytes = to_bytes(rows, params).map_err(|e| Error::write(path, e))?;
    crate::io::write_atomic(path, &bytes)
}

/// Reads a table from Parquet bytes.
pub fn from_bytes(bytes: &[u8]) -> Result<Table, Error> {
    let mut reader = ParquetReader::new(Cursor::new(bytes));
    let md = reader
        .get_metadata()
        .map_err(|e| Error::payload("parquet metadata", e))?;
    let metadata: BTreeMap<String, String> = md
        .key_value_metadata
        .iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema_metadata = arrow_schema_metadata(metadata.get(ARROW_SCHEMA_KEY))?;
    let frame = reader
        .finish()
        .map_err(|e| Error::payload("parquet data", e))?;
    Ok(Table {
        frame,
        metadata,
        schema_metadata,
    })
}

/// Reads a table written by [`write_rows`].
pub fn read(path: &Path) -> Result<Table, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::read(path, e))?;
    from_bytes(&bytes).map_err(|e| Error::read(path, e))
}

/// One scalar field value.
#[derive(Clone, Debug)]
enum Cell {
    Null,
    F64(f64),
    I64(i64),
    U64(u64),
    Bool(bool),
    Str(String),
}

/// Builds a typed column; all non-null cells must be of one kind.
fn column(name: &str, cells: Vec<Cell>) -> Result<Column, Error> {
    let kind = cells
        .iter()
        .find(|c| !matches!(c, Cell::Null))
        .map(std::mem::discriminant);
    if let Some(k) = kind {
        if cells
            .iter()
            .any(|c| !matches!(c, Cell::Null) && std::mem::discriminant(c) != k)
        {
            return Err(Error::Table(format!("column {name} mixes value types")));
        }
    }
    let name = PlSmallStr::from(name);
    let first = cells.iter().find(|c| !matches!(c, Cell::Null)).cloned();
    macro_rules! typed {
        ($variant:ident) => {{
            let v: Vec<_> = cells
                .into_iter()
                .map(|c| match c {
                    Cell::$variant(x) => Some(x),
                    _ => None,
                })
                .collect();
            Column::new(name, v)
        }};
    }
    Ok(match first {
        None => Column::full_null(name, cells.len(), &DataType::Null),
        Some(Cell::F64(_)) => typed!(F64),
        Some(Cell::I64(_)) => typed!(I64),
        Some(Cell::U64(_)) => typed!(U64),
        Some(Cell::Bool(_)) => typed!(Bool),
        Some(Cell::Str(_)) => typed!(Str),
        Some(Cell::Null) => unreachable!(),
    })
}

/// Serializer error: a message naming what was not a flat row.
#[derive(Debug)]
struct SerError(String);

impl std::fmt::Display for SerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for SerError {}
impl ser::Error for SerError {
    fn custom<M: std::fmt::Display>(msg: M) -> Self {
        SerError(msg.to_string())
    }
}

fn not_scalar<T>(what: &str) -> Result<T, SerError> {
    Err(SerError(format!(
        "a table field must be a scalar, not {what}"
    )))
}

/// Accepts a struct and collects its fields in order.
struct RowSerializer;

struct FieldCollector(Vec<(&'static str, Cell)>);

impl ser::SerializeStruct for FieldCollector {
    type Ok = Vec<(&'static str, Cell)>;
    type Error = SerError;
    fn serialize_field<V: Serialize + ?Sized>(
        &mut self,
        key: &'static str,
        value: &V,
    ) -> Result<(), SerError> {
        let cell = value
            .serialize(CellSerializer)
            .map_err(|e| SerError(format!("field {key}: {}", e.0)))?;
        self.0.push((key, cell));
        Ok(())
    }
    fn end(self) -> Result<Self::Ok, SerError> {
        Ok(self.0)
    }
}

macro_rules! reject {
    ($($name:ident($($arg:ty),*) -> $what:literal;)*) => {
        $(fn $name(self, $(_: $arg),*) -> Result<Self::Ok, SerError> { not_scalar($what) })*
    };
}

type Fields = Vec<(&'static str, Cell)>;

impl ser::Serializer for RowSerializer {
    type Ok = Fields;
    type Error = SerError;
    type SerializeSeq = Impossible<Fields, SerError>;
    type SerializeTuple = Impossible<Fields, SerError>;
    type SerializeTupleStruct = Impossible<Fields, SerError>;
    type SerializeTupleVariant = Impossible<Fields, SerError>;
    type SerializeMap = Impossible<Fields, SerError>;
    type SerializeStruct = FieldCollector;
    type SerializeStructVariant = Impossible<Fields, SerError>;

    fn serialize_struct(self, _: &'static str, len: usize) -> Result<FieldCollector, SerError> {
        Ok(FieldCollector(Vec::with_capacity(len)))
    }
    fn serialize_newtype_struct<V: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &V,
    ) -> Result<Fields, SerError> {
        v.serialize(self)
    }
    fn serialize_some<V: Serialize + ?Sized>(self, _: &V) -> Result<Fields, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_newtype_variant<V: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &V,
    ) -> Result<Fields, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, SerError> {
        Err(SerError("a table row must be a struct, not a map".into()))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, SerError> {
        Err(SerError("a table row must be a struct".into()))
    }
    reject! {
        serialize_bool(bool) -> "a table row must be a struct";
        serialize_i8(i8) -> "a table row must be a struct";
        serialize_i16(i16) -> "a table row must be a struct";
        serialize_i32(i32) -> "a table row must be a struct";
        serialize_i64(i64) -> "a table row must be a struct";
        serialize_u8(u8) -> "a table row must be a struct";
        serialize_u16(u16) -> "a table row must be a struct";
        serialize_u32(u32) -> "a table row must be a struct";
        serialize_u64(u64) -> "a table row must be a struct";
        serialize_f32(f32) -> "a table row must be a struct";
        serialize_f64(f64) -> "a table row must be a struct";
        serialize_char(char) -> "a table row must be a struct";
        serialize_str(&str) -> "a table row must be a struct";
        serialize_bytes(&[u8]) -> "a table row must be a struct";
        serialize_none() -> "a table row must be a struct";
        serialize_unit() -> "a table row must be a struct";
        serialize_unit_struct(&'static str) -> "a table row must be a struct";
        serialize_unit_variant(&'static str, u32, &'static str) -> "a table row must be a struct";
    }
}

/// Turns one scalar field value into a [`Cell`].
struct CellSerializer;

impl ser::Serializer for CellSerializer {
    type Ok = Cell;
    type Error = SerError;
    type SerializeSeq = Impossible<Cell, SerError>;
    type SerializeTuple = Impossible<Cell, SerError>;
    type SerializeTupleStruct = Impossible<Cell, SerError>;
    type SerializeTupleVariant = Impossible<Cell, SerError>;
    type SerializeMap = Impossible<Cell, SerError>;
    type SerializeStruct = Impossible<Cell, SerError>;
    type SerializeStructVariant = Impossible<Cell, SerError>;

    fn serialize_bool(self, v: bool) -> Result<Cell, SerError> {
        Ok(Cell::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<Cell, SerError> {
        Ok(Cell::I64(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<Cell, SerError> {
        Ok(Cell::I64(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<Cell, SerError> {
        Ok(Cell::I64(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<Cell, SerError> {
        Ok(Cell::I64(v))
    }
    fn serialize_u8(self, v: u8) -> Result<Cell, SerError> {
        Ok(Cell::U64(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<Cell, SerError> {
        Ok(Cell::U64(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<Cell, SerError> {
        Ok(Cell::U64(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<Cell, SerError> {
        Ok(Cell::U64(v))
    }
    fn serialize_f32(self, v: f32) -> Result<Cell, SerError> {
        Ok(Cell::F64(v.into()))
    }
    fn serialize_f64(self, v: f64) -> Result<Cell, SerError> {
        Ok(Cell::F64(v))
    }
    fn serialize_char(self, v: char) -> Result<Cell, SerError> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Cell, SerError> {
        Ok(Cell::Str(v.to_string()))
    }
    fn serialize_none(self) -> Result<Cell, SerError> {
        Ok(Cell::Null)
    }
    fn serialize_some<V: Serialize + ?Sized>(self, v: &V) -> Result<Cell, SerError> {
        v.serialize(self)
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Cell, SerError> {
        Ok(Cell::Str(variant.to_string()))
    }
    fn serialize_newtype_struct<V: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &V,
    ) -> Result<Cell, SerError> {
        v.serialize(self)
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Cell, SerError> {
        not_scalar("bytes")
    }
    fn serialize_unit(self) -> Result<Cell, SerError> {
        not_scalar("a unit")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Cell, SerError> {
        not_scalar("a unit struct")
    }
    fn serialize_newtype_variant<V: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &V,
    ) -> Result<Cell, SerError> {
        not_scalar("an enum variant with data")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, SerError> {
        not_scalar("a sequence")
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, SerError> {
        not_scalar("a tuple")
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, SerError> {
        not_scalar("a tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, SerError> {
        not_scalar("an enum variant with data")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, SerError> {
        not_scalar("a map")
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStruct, SerError> {
        not_scalar("a struct")
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, SerError> {
        not_scalar("an enum variant with data")
    }
}

/// The rows of a frame written by [`frame`], back as `T` (fields by column name; every float
/// bit-exact, as written).
pub fn rows<T: serde::de::DeserializeOwned>(df: &DataFrame) -> Result<Vec<T>, Error> {
    let cols = df.columns();
    (0..df.height())
        .map(|r| {
            let mut fields = Vec::with_capacity(cols.len());
            for c in cols {
                let v = c
                    .get(r)
                    .map_err(|e| Error::payload("parquet table", format!("row {r}: {e}")))?;
                let cell = match v {
                    AnyValue::Null => Cell::Null,
                    AnyValue::Float64(x) => Cell::F64(x),
                    AnyValue::Int64(x) => Cell::I64(x),
                    AnyValue::UInt64(x) => Cell::U64(x),
                    AnyValue::Boolean(x) => Cell::Bool(x),
                    AnyValue::String(s) => Cell::Str(s.to_string()),
                    AnyValue::StringOwned(s) => Cell::Str(s.to_string()),
                    other => {
                        return Err(Error::payload(
                            "parquet table",
                            format!("column {}: unsupported type {}", c.name(), other.dtype()),
                        ))
                    }
                };
                fields.push((c.name().to_string(), cell));
            }
            T::deserialize(serde::de::value::MapDeserializer::<
                _,
                serde::de::value::Error,
            >::new(fields.into_iter()))
            .map_err(|e| Error::payload("parquet table", format!("row {r}: {e}")))
        })
        .collect()
}

impl<'de> serde::de::IntoDeserializer<'de, serde::de::value::Error> for Cell {
    type Deserializer = Cell;
    fn into_deserializer(self) -> Cell {
        self
    }
}

impl<'de> serde::de::Deserializer<'de> for Cell {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        match self {
            Cell::Null => v.visit_none(),
            Cell::F64(x) => v.visit_f64(x),
            Cell::I64(x) => v.visit_i64(x),
            Cell::U64(x) => v.visit_u64(x),
            Cell::Bool(x) => v.visit_bool(x),
            Cell::Str(s) => v.visit_string(s),
        }
    }

    fn deserialize_option<V: serde::de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        match self {
            Cell::Null => v.visit_none(),
            other => v.visit_some(other),
        }
    }

    fn deserialize_enum<V: serde::de::Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, Self::Error> {
        match self {
            Cell::Str(s) => v.visit_enum(serde::de::IntoDeserializer::into_deserializer(s)),
            _ => Err(serde::de::Error::custom("enum column must hold strings")),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        unit unit_struct newtype_struct seq tuple tuple_struct map struct identifier ignored_any
    }
}
