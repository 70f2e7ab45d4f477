//! One module per command: its arguments (clap) and `run`, which reads the inputs, calls the
//! libraries and prints. No domain logic lives here.
pub mod align;
pub mod bench;
pub mod cache;
pub mod coach;
pub mod convert;
pub mod demo;
pub mod eval;
pub mod export;
pub mod player;
pub mod pose;
pub mod recognize;
pub mod render;
pub mod score;
pub mod sync;
pub mod synth;
pub mod track;
