//! The command line's parts: the arguments, and a module for each command that does more
//! than a line or two.

pub mod args;
pub mod interrupt;
pub mod progress;
pub mod reference;
pub mod report;
pub mod solve;
pub mod view;
