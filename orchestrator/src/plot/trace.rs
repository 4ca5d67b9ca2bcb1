//! `trace.csv` as the plot's [`Sample`]s: the rows (`crate::trace`), each
//! with the role the caller gives its `(id, attribute)`. A `role` column, if
//! a file has one (`leader`, `follower` or `virtual`), wins.

use crate::plot::{PlotError, Role, Sample};
use crate::trace;
use std::path::Path;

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

/// Read a trace CSV; `role_of(id, attribute)` gives each row's role. Errors
/// name the file and the line.
pub fn read_trace_csv(
    path: impl AsRef<Path>,
    role_of: &dyn Fn(u32, u32) -> Role,
) -> Result<Vec<Sample>, PlotError> {
    let mut samples = Vec::new();
    trace::read_with_roles(path, |row, role| {
        let role = match role {
            Some(s) => parse_role(s)?,
            None => role_of(row.id, row.attribute),
        };
        samples.push(Sample { row, role });
        Ok(())
    })?;
    Ok(samples)
}

/// Write samples as the recorder does, plus a `role` column at the end (tests).
#[cfg(test)]
pub(super) fn write_trace_csv(path: impl AsRef<Path>, samples: &[Sample]) -> Result<(), PlotError> {
    let path = path.as_ref();
    let io = |e: csv::Error| {
        PlotError::Trace(trace::TraceError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        })
    };
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .from_path(path)
        .map_err(io)?;
    let mut header = trace::columns().to_vec();
    header.push("role".to_string());
    writer.write_record(header).map_err(io)?;
    for s in samples {
        writer.serialize((&s.row, s.role)).map_err(io)?;
    }
    writer.flush().map_err(|e| io(e.into()))
}
