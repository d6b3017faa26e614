//! The results as an Apache Parquet file: the CSV's columns ([`results::header`], SI units in
//! every name), one row group, uncompressed, plain encoding, a fixed `created_by`, so the same
//! rows always give the same bytes (a merged study and a single-process run agree byte for
//! byte).
//!
//! Column types: `design` and `samples` INT64, `status` and `reason` UTF-8 strings, every other
//! column DOUBLE. The measured columns (energies, measures, samples) are OPTIONAL: null where
//! the screening could not run the path (the CSV's empty cells).

use crate::results::{self, Row};
use crate::space::Space;
use parquet::basic::{Compression, Encoding};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties, WriterVersion};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use pkm_model::error::Error;
use std::sync::Arc;

/// The `created_by` written into every file: fixed, so the bytes do not depend on the parquet
/// crate's version string.
pub const CREATED_BY: &str = "pkm-explore";

fn pq_err(e: parquet::errors::ParquetError) -> Error {
    Error::Invalid(format!("parquet: {e}"))
}

/// The Parquet schema (message type text) of `space`'s results.
pub fn schema(space: &Space) -> String {
    let h = results::header(space);
    let np = space.ranges.len();
    let mut s = String::from("message results {\n");
    for (k, name) in h.iter().enumerate() {
        let line = match k {
            0 => format!("  required int64 {name};"),
            1 => format!("  required binary {name} (UTF8);"),
            k if k < 2 + np => format!("  required double {name};"),
            k if k < 2 + np + 6 => format!("  optional double {name};"),
            k if k == 2 + np + 6 => format!("  optional int64 {name};"),
            _ => format!("  required binary {name} (UTF8);"),
        };
        s += &line;
        s.push('\n');
    }
    s + "}\n"
}

/// One column's values: a value per row (required) or per measured row with definition
/// levels (optional).
enum Column {
    Int(Vec<i64>, Option<Vec<i16>>),
    Double(Vec<f64>, Option<Vec<i16>>),
    Text(Vec<ByteArray>),
}

/// The columns of `rows`, in [`results::header`] order.
fn columns(space: &Space, rows: &[Row]) -> Vec<Column> {
    let np = space.ranges.len();
    let defs: Vec<i16> = rows
        .iter()
        .map(|r| i16::from(r.screened.is_some()))
        .collect();
    let measured = |f: &dyn Fn(&crate::screen::Screened) -> f64| -> Column {
        let v = rows
            .iter()
            .filter_map(|r| r.screened.as_ref().map(f))
            .collect();
        Column::Double(v, Some(defs.clone()))
    };
    let mut cols = vec![
        Column::Int(rows.iter().map(|r| r.design as i64).collect(), None),
        Column::Text(rows.iter().map(|r| r.status.as_str().into()).collect()),
    ];
    for p in 0..np {
        cols.push(Column::Double(
            rows.iter().map(|r| r.values[p]).collect(),
            None,
        ));
    }
    for a in 0..4 {
        cols.push(measured(&|s| s.energy[a]));
    }
    cols.push(measured(&|s| s.min_leg_measure));
    cols.push(measured(&|s| s.min_parallel_measure));
    cols.push(Column::Int(
        rows.iter()
            .filter_map(|r| r.screened.as_ref().map(|s| s.samples as i64))
            .collect(),
        Some(defs),
    ));
    cols.push(Column::Text(
        rows.iter().map(|r| r.reason.as_str().into()).collect(),
    ));
    cols
}

/// `rows` as the bytes of a Parquet file; the space's hash is kept in the file's key-value
/// metadata (`space_hash`).
pub fn to_parquet(space: &Space, rows: &[Row]) -> Result<Vec<u8>, Error> {
    let schema = Arc::new(parse_message_type(&schema(space)).map_err(pq_err)?);
    let props = WriterProperties::builder()
        .set_writer_version(WriterVersion::PARQUET_1_0)
        .set_compression(Compression::UNCOMPRESSED)
        .set_dictionary_enabled(false)
        .set_encoding(Encoding::PLAIN)
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_created_by(CREATED_BY.into())
        .set_key_value_metadata(Some(vec![KeyValue::new(
            "space_hash".into(),
            space.hash.clone(),
        )]))
        .build();
    let mut buf = Vec::new();
    let mut w = SerializedFileWriter::new(&mut buf, schema, Arc::new(props)).map_err(pq_err)?;
    let mut rg = w.next_row_group().map_err(pq_err)?;
    let mut cols = columns(space, rows).into_iter();
    while let Some(mut cw) = rg.next_column().map_err(pq_err)? {
        let col = cols
            .next()
            .ok_or_else(|| Error::Invalid("parquet: more columns than values".into()))?;
        match (cw.untyped(), col) {
            (ColumnWriter::Int64ColumnWriter(t), Column::Int(v, d)) => {
                t.write_batch(&v, d.as_deref(), None).map_err(pq_err)?;
            }
            (ColumnWriter::DoubleColumnWriter(t), Column::Double(v, d)) => {
                t.write_batch(&v, d.as_deref(), None).map_err(pq_err)?;
            }
            (ColumnWriter::ByteArrayColumnWriter(t), Column::Text(v)) => {
                t.write_batch(&v, None, None).map_err(pq_err)?;
            }
            _ => return Err(Error::Invalid("parquet: a column of the wrong type".into())),
        }
        cw.close().map_err(pq_err)?;
    }
    rg.close().map_err(pq_err)?;
    w.close().map_err(pq_err)?;
    Ok(buf)
}
