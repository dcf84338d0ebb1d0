//! What is made of a solution: pictures from a CPU ray caster ([`render`]), measures of its
//! quality, alone or against a converged [`reference`] ([`metrics`]), and the records a solve leaves behind, per iteration as CSV and whole
//! as JSON ([`records`]).

pub mod metrics;
pub mod records;
pub mod reference;
pub mod render;
