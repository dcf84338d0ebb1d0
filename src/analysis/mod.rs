//! What is made of a solution: pictures from a CPU ray caster ([`render`]) and the records a
//! solve leaves behind, per iteration as CSV and whole as JSON ([`records`]).

pub mod records;
pub mod render;
