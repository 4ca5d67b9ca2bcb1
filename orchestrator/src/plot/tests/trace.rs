//! `read_trace_csv` on the recorder's format.

use crate::plot::trace::write_trace_csv;
use crate::plot::{PlotError, Role, Sample, demo::synthetic_run, read_trace_csv};
use crate::trace::TraceError;

/// The recorder's header up to `tracking_error`: files without the
/// rigid-body columns still read.
const HEADER: &str =
    "step,t,id,attribute,formation,x,y,z,vx,vy,vz,cmd_x,cmd_y,cmd_z,tracking_error";

fn los(_id: u32, attribute: u32) -> Role {
    if attribute == 1 {
        Role::Leader
    } else {
        Role::Follower
    }
}

fn write(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn csv_error_line(result: Result<Vec<Sample>, PlotError>) -> (u64, String) {
    match result {
        Err(e @ PlotError::Trace(TraceError::Csv { line, .. })) => (line, e.to_string()),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn round_trip_with_a_role_column_is_exact() {
    let rows = synthetic_run(3, 25, true).rows;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.csv");
    write_trace_csv(&path, &rows).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let header = crate::trace::columns().join(",");
    assert!(text.starts_with(&format!("{header},role\n")));
    assert!(text.contains(",virtual\n") && text.contains(",leader\n"));
    let never = |_: u32, _: u32| -> Role { panic!("the role column must win") };
    assert_eq!(read_trace_csv(&path, &never).unwrap(), rows);
}

#[test]
fn reads_the_recorders_format_and_derives_roles() {
    let text = format!(
        "{HEADER}\n0,0.0,0,1,spread,1,2,3,0.5,0,0,0,0,0,\n\
         0, 0.0 ,1,2,line,0,0,0,0,0,0,0,0,0,0.25\n"
    );
    let (_dir, path) = write(&text);
    let rows = read_trace_csv(&path, &los).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0].role, Role::Leader);
    assert!(
        rows[0].tracking_error.is_nan(),
        "empty tracking_error is NaN"
    );
    assert_eq!(rows[1].role, Role::Follower);
    assert_eq!(rows[1].formation, "line");
    assert_eq!(rows[1].tracking_error, 0.25);
}

#[test]
fn extra_columns_at_the_end_are_ignored() {
    let text = format!(
        "{HEADER},roll,pitch,yaw,motor_0\n0,0.0,0,1,spread,1,2,3,0.5,0,0,0,0,0,0,0.1,0.2,0.3,400\n"
    );
    let (_dir, path) = write(&text);
    let rows = read_trace_csv(&path, &los).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].pos(), [1.0, 2.0, 3.0]);
    assert_eq!(rows[0].roll, 0.1);
}

#[test]
fn bad_value_names_line_and_column() {
    let good = "0,0.0,0,1,spread,1,2,3,0,0,0,0,0,0,0";
    let text = format!("{HEADER}\n{good}\n0,0.0,1,2,spread,1,two,3,0,0,0,0,0,0,0\n");
    let (_dir, path) = write(&text);
    let (line, msg) = csv_error_line(read_trace_csv(&path, &los));
    assert_eq!(line, 3);
    assert!(msg.contains("line 3") && msg.contains("'y'"), "{msg}");
}

#[test]
fn short_record_names_its_line() {
    let text = format!("{HEADER}\n0,0.0,0,1,spread,1,2,3,0,0,0,0,0,0,0\n1,0.1,0,1\n");
    let (_dir, path) = write(&text);
    assert_eq!(csv_error_line(read_trace_csv(&path, &los)).0, 3);
}

#[test]
fn missing_column_is_reported_on_line_1() {
    let (_dir, path) = write("step,t,id\n0,0,0\n");
    let (line, msg) = csv_error_line(read_trace_csv(&path, &los));
    assert_eq!(line, 1);
    assert!(msg.contains("tracking_error"), "{msg}");
}

#[test]
fn missing_file_is_an_io_error() {
    let result = read_trace_csv("/nonexistent/trace.csv", &los);
    assert!(matches!(
        result,
        Err(PlotError::Trace(TraceError::Io { .. }))
    ));
}
