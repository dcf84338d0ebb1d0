//! grouprad: progressive radiosity with grouping of small patches, after A. J. F. Kok,
//! *Grouping of patches in progressive radiosity* (1993).
//!
//! The library is layered; data flows down and nothing imports upward:
//!
//! 1. [`scene`]: geometry and materials from OBJ/MTL or the built-in builders, validated and
//!    meshed into patches and vertices.
//! 2. [`trace`]: the BVH over the patches, closest hits and shadow rays.
//! 3. [`solver`]: progressive shooting, undirected and directed, one iteration per call.
//! 4. [`run`]: a run as the front ends set it up: groups from their source, the bounding-box
//!    baseline's proxy and the way back.
//! 5. [`analysis`]: what is made of a solution: pictures, metrics, CSV and JSON records,
//!    references and the report.
//! 6. `viewer` (feature `viewer`, on by default): the window with the live solve.
//!
//! [`rng`] is the seeded random number generator every estimator draws from; [`files`] writes
//! files atomically.

pub mod analysis;
pub mod colour;
pub mod files;
pub mod rng;
pub mod run;
pub mod scene;
pub mod solver;
pub mod trace;
#[cfg(feature = "viewer")]
pub mod viewer;
