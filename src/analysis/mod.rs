//! What is made of a solution: pictures from a CPU ray caster ([`render`]); measures of its
//! quality, alone or against a converged [`reference`](mod@reference) ([`metrics`]); the records a solve
//! leaves behind, per iteration as CSV and whole as JSON ([`records`]); and the report of
//! speed against error over a matrix of solves ([`report`]), with its [`plot`]s; the discrete
//! system's solution by gathering ([`discrete`]), the default reference.

pub mod discrete;
pub mod metrics;
pub mod plot;
pub mod records;
pub mod reference;
pub mod render;
pub mod report;
mod shipped;
