//! `trace.csv`: one row per agent per step, written by the recorder
//! (`crate::recorder`) and read by the plotter (`crate::plot`) and the
//! end-to-end tests. [`TraceRow`] is the file's one definition: its fields
//! are the columns, in order, and [`columns`] is the header derived from it.
//!
//! Attitude is ZYX Euler (roll, pitch, yaw, rad) of the body→world
//! quaternion; rotor speeds in rad/s; kinematic vehicles write zeros there.
//! Columns from `roll` on came with rigid-body dynamics: a file without them
//! still reads (they read as 0). Extra columns are ignored, except that a
//! `role` column is handed to the caller of [`read_with_roles`].

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::{Deserialize, Deserializer, Serialize};

/// One agent at one step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceRow {
    pub step: u64,
    /// Sim time, s.
    pub t: f64,
    pub id: u32,
    pub attribute: u32,
    pub formation: String,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub vx: f64,
    pub vy: f64,
    pub vz: f64,
    pub cmd_x: f64,
    pub cmd_y: f64,
    pub cmd_z: f64,
    /// An empty field reads as NaN.
    #[serde(deserialize_with = "nan_if_empty")]
    pub tracking_error: f64,
    #[serde(default)]
    pub roll: f64,
    #[serde(default)]
    pub pitch: f64,
    #[serde(default)]
    pub yaw: f64,
    #[serde(default)]
    pub motor_1: f64,
    #[serde(default)]
    pub motor_2: f64,
    #[serde(default)]
    pub motor_3: f64,
    #[serde(default)]
    pub motor_4: f64,
}

impl TraceRow {
    pub fn pos(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    pub fn vel(&self) -> [f64; 3] {
        [self.vx, self.vy, self.vz]
    }

    pub fn cmd(&self) -> [f64; 3] {
        [self.cmd_x, self.cmd_y, self.cmd_z]
    }
}

/// The first column a file may lack (the rigid-body additions start here).
const FIRST_OPTIONAL: &str = "roll";

/// The header, as serde names [`TraceRow`]'s fields.
pub fn columns() -> &'static [String] {
    static COLUMNS: OnceLock<Vec<String>> = OnceLock::new();
    COLUMNS.get_or_init(|| {
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer
            .serialize(TraceRow::default())
            .expect("a default row serializes");
        let bytes = writer.into_inner().expect("an in-memory writer");
        let mut reader = csv::Reader::from_reader(bytes.as_slice());
        let header = reader.headers().expect("the header just written");
        header.iter().map(str::to_string).collect()
    })
}

/// The columns every trace file has.
pub fn required_columns() -> &'static [String] {
    let all = columns();
    let n = all
        .iter()
        .position(|c| c == FIRST_OPTIONAL)
        .unwrap_or(all.len());
    &all[..n]
}

/// A trace file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: line {line}: {message}", path.display())]
    Csv {
        path: PathBuf,
        line: u64,
        message: String,
    },
}

/// Every row of the trace at `path`. Errors name the file and the line.
pub fn read(path: impl AsRef<Path>) -> Result<Vec<TraceRow>, TraceError> {
    let mut rows = Vec::new();
    read_with_roles(path, |row, _| {
        rows.push(row);
        Ok(())
    })?;
    Ok(rows)
}

/// Reads the trace at `path`, handing `each` every row with its `role`
/// field if the file has that column; an `Err` from `each` becomes an error
/// on that row's line.
pub fn read_with_roles(
    path: impl AsRef<Path>,
    mut each: impl FnMut(TraceRow, Option<&str>) -> Result<(), String>,
) -> Result<(), TraceError> {
    let path = path.as_ref();
    let err = |line: u64, message: String| TraceError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| from_csv(path, e))?;
    let headers = reader.headers().map_err(|e| from_csv(path, e))?.clone();
    check_header(&headers).map_err(|m| err(1, m))?;
    let role = headers.iter().position(|h| h == "role");
    for record in reader.records() {
        let record = record.map_err(|e| from_csv(path, e))?;
        let line = record.position().map_or(0, |p| p.line());
        let row: TraceRow = record
            .deserialize(Some(&headers))
            .map_err(|e| err(line, describe(&e, &headers)))?;
        each(row, role.and_then(|i| record.get(i))).map_err(|m| err(line, m))?;
    }
    Ok(())
}

fn check_header(headers: &csv::StringRecord) -> Result<(), String> {
    let missing: Vec<&str> = required_columns()
        .iter()
        .map(String::as_str)
        .filter(|c| !headers.iter().any(|h| h == *c))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!("header lacks column(s) {}", missing.join(", ")))
    }
}

/// An empty tracking error reads as NaN.
fn nan_if_empty<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let s = <&str>::deserialize(d)?;
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    s.parse().map_err(serde::de::Error::custom)
}

/// "column 'y': invalid float literal" rather than "field 6: …".
fn describe(e: &csv::Error, headers: &csv::StringRecord) -> String {
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => match err.field() {
            Some(i) => format!(
                "column '{}': {}",
                headers.get(i as usize).unwrap_or("?"),
                err.kind()
            ),
            None => err.kind().to_string(),
        },
        _ => e.to_string(),
    }
}

fn from_csv(path: &Path, e: csv::Error) -> TraceError {
    let line = e.position().map_or(0, |p| p.line());
    let message = e.to_string();
    match e.into_kind() {
        csv::ErrorKind::Io(source) => TraceError::Io {
            path: path.to_path_buf(),
            source,
        },
        _ => TraceError::Csv {
            path: path.to_path_buf(),
            line,
            message,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The README's `trace.csv` row lists the columns in backticks,
    /// comma-separated: `step,t,id,...`.
    fn readme_columns() -> Vec<String> {
        let readme = include_str!("../../README.md");
        let line = readme
            .lines()
            .find(|l| l.starts_with("| `trace.csv` |"))
            .expect("README.md has a `trace.csv` row in its run-directory table");
        let listed = line
            .split('`')
            .map(str::trim)
            .find(|s| s.starts_with("step,"))
            .expect("the `trace.csv` row lists the columns as `step,t,...`");
        listed.split(',').map(str::to_string).collect()
    }

    #[test]
    fn the_readme_lists_exactly_the_trace_columns() {
        assert_eq!(readme_columns(), columns());
    }

    #[test]
    fn the_header_is_the_recorders_and_the_first_columns_are_required() {
        assert_eq!(
            columns().join(","),
            "step,t,id,attribute,formation,x,y,z,vx,vy,vz,cmd_x,cmd_y,cmd_z,tracking_error,\
             roll,pitch,yaw,motor_1,motor_2,motor_3,motor_4"
        );
        assert_eq!(required_columns().last().unwrap(), "tracking_error");
    }

    #[test]
    fn a_row_writes_and_reads_back_exactly() {
        let row = TraceRow {
            step: 7,
            t: 0.35,
            id: 2,
            attribute: 3,
            formation: "line".into(),
            x: -1.25,
            tracking_error: 0.1,
            motor_4: 612.5,
            ..TraceRow::default()
        };
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.serialize(&row).unwrap();
        let text = String::from_utf8(writer.into_inner().unwrap()).unwrap();
        assert_eq!(
            text.lines().nth(1).unwrap(),
            "7,0.35,2,3,line,-1.25,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.1,0.0,0.0,0.0,0.0,0.0,0.0,612.5"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        std::fs::write(&path, &text).unwrap();
        assert_eq!(read(&path).unwrap(), vec![row]);
    }
}
