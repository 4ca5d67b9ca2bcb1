//! Tests of the figures on synthetic runs and of the trace reader.

mod bench;
mod render;
mod run_dir;
mod top;
mod trace;
