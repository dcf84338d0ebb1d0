//! The integration tests, one binary: each module tests one part through the library's public
//! interface or the command line (`cli`, `bad_input`), and `common` holds what they share.
//! The viewer's window tests are a binary of their own (`tests/viewer.rs`), run with the
//! `viewer` feature.

mod bad_input;
mod bvh;
mod cli;
mod common;
mod docs;
mod gltf_input;
mod grouping;
mod hard_cases;
mod mgf_input;
mod obj_input;
mod properties;
mod reference;
mod scenes;
mod solver;
