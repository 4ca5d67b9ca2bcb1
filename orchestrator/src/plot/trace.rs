//! `trace.csv`: one row per agent per step.
//!
//! The recorder writes `step,t,id,attribute,formation,x,y,z,vx,vy,vz,cmd_x,
//! cmd_y,cmd_z,tracking_error` (more columns may follow; they are ignored).
//! The trace has no role column: the caller says which role an
//! `(id, attribute)` has (see `run_dir`). A `role` column, if a file has one
//! (`leader`, `follower` or `virtual`), wins.

use crate::plot::{PlotError, Role, Row};
use serde::{Deserialize, Deserializer};
use std::path::Path;

/// The header the recorder writes (`crate::recorder`). Attitude is ZYX
/// Euler (roll, pitch, yaw, rad) of the body→world quaternion; rotor speeds
/// in rad/s. Kinematic vehicles: all zeros.
pub const TRACE_HEADER: [&str; 22] = [
    "step",
    "t",
    "id",
    "attribute",
    "formation",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "cmd_x",
    "cmd_y",
    "cmd_z",
    "tracking_error",
    "roll",
    "pitch",
    "yaw",
    "motor_1",
    "motor_2",
    "motor_3",
    "motor_4",
];

/// Columns a trace file must have (any order, extra columns allowed): the
/// header up to `tracking_error`, so traces without attitude still plot.
pub const TRACE_COLUMNS: &[&str] = TRACE_HEADER.split_at(15).0;

#[derive(Deserialize)]
struct CsvRow {
    step: u64,
    t: f64,
    id: u32,
    attribute: u32,
    #[serde(default)]
    role: Option<String>,
    formation: String,
    x: f64,
    y: f64,
    z: f64,
    vx: f64,
    vy: f64,
    vz: f64,
    cmd_x: f64,
    cmd_y: f64,
    cmd_z: f64,
    #[serde(deserialize_with = "nan_if_empty")]
    tracking_error: f64,
}

impl CsvRow {
    fn into_row(self, role_of: &dyn Fn(u32, u32) -> Role) -> Result<Row, String> {
        let role = match self.role.as_deref() {
            Some(s) => parse_role(s)?,
            None => role_of(self.id, self.attribute),
        };
        Ok(Row {
            step: self.step,
            t: self.t,
            id: self.id,
            attribute: self.attribute,
            role,
            formation: self.formation,
            pos: [self.x, self.y, self.z],
            vel: [self.vx, self.vy, self.vz],
            cmd: [self.cmd_x, self.cmd_y, self.cmd_z],
            tracking_error: self.tracking_error,
        })
    }
}

fn parse_role(s: &str) -> Result<Role, String> {
    match s {
        "leader" => Ok(Role::Leader),
        "follower" => Ok(Role::Follower),
        "virtual" => Ok(Role::VirtualLeader),
        _ => Err(format!(
            "column 'role': unknown role '{s}' (expected leader, follower or virtual)"
        )),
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

/// Read a trace CSV; `role_of(id, attribute)` gives each row's role. Errors
/// name the file and the line.
pub fn read_trace_csv(
    path: impl AsRef<Path>,
    role_of: &dyn Fn(u32, u32) -> Role,
) -> Result<Vec<Row>, PlotError> {
    let path = path.as_ref();
    let err = |line: u64, message: String| PlotError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| into_plot_error(path, e))?;
    let headers = reader
        .headers()
        .map_err(|e| into_plot_error(path, e))?
        .clone();
    check_header(&headers).map_err(|m| err(1, m))?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| into_plot_error(path, e))?;
        let line = record.position().map_or(0, |p| p.line());
        let row: CsvRow = record
            .deserialize(Some(&headers))
            .map_err(|e| err(line, describe(&e, &headers)))?;
        rows.push(row.into_row(role_of).map_err(|m| err(line, m))?);
    }
    Ok(rows)
}

fn check_header(headers: &csv::StringRecord) -> Result<(), String> {
    let missing: Vec<&str> = TRACE_COLUMNS
        .iter()
        .copied()
        .filter(|c| !headers.iter().any(|h| h == *c))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!("header lacks column(s) {}", missing.join(", ")))
    }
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

fn into_plot_error(path: &Path, e: csv::Error) -> PlotError {
    let line = e.position().map_or(0, |p| p.line());
    let message = e.to_string();
    match e.into_kind() {
        csv::ErrorKind::Io(source) => PlotError::Io {
            path: path.to_path_buf(),
            source,
        },
        _ => PlotError::Csv {
            path: path.to_path_buf(),
            line,
            message,
        },
    }
}

/// Write rows as the recorder does, plus a `role` column at the end (tests).
#[cfg(test)]
pub fn write_trace_csv(path: impl AsRef<Path>, rows: &[Row]) -> Result<(), PlotError> {
    let path = path.as_ref();
    let io = |e: csv::Error| PlotError::Io {
        path: path.to_path_buf(),
        source: e.into(),
    };
    let mut writer = csv::Writer::from_path(path).map_err(io)?;
    let mut header = TRACE_COLUMNS.to_vec();
    header.push("role");
    writer.write_record(header).map_err(io)?;
    for r in rows {
        let record = (
            r.step,
            r.t,
            r.id,
            r.attribute,
            &r.formation,
            r.pos[0],
            r.pos[1],
            r.pos[2],
            r.vel[0],
            r.vel[1],
            r.vel[2],
            r.cmd[0],
            r.cmd[1],
            r.cmd[2],
            r.tracking_error,
            r.role,
        );
        writer.serialize(record).map_err(io)?;
    }
    writer.flush().map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}
