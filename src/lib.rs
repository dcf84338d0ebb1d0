//! grouprad: progressive radiosity with grouping of small patches, after A. J. F. Kok,
//! *Grouping of patches in progressive radiosity* (1993).
//!
//! The library is layered; data flows down and nothing imports upward:
//!
//! 1. [`scene`]: geometry and materials from OBJ/MTL, glTF (.gltf, .glb), MGF or the built-in
//!    builders, validated and meshed into patches and vertices.
//! 2. [`trace`]: the BVH over the patches, closest hits and shadow rays; [`sampling`]: points,
//!    directions, delta areas and exact form factors on patches.
//! 3. [`refine`]: the mesh refined to the light (contact cuts, adaptive splitting), a mesh
//!    stage before any solve, and its refinements kept on disk ([`refine::kept`]);
//!    [`prepare`]: a scene loaded and refined as every front end does it, each stage timed.
//! 4. [`solver`]: progressive shooting, undirected and directed, one iteration per call, and
//!    the grouping of patches ([`solver::grouping`]).
//! 5. [`setup`]: a solve as the front ends set it up: groups from their source, the
//!    bounding-box baseline's proxy and the way back.
//! 6. [`analysis`]: what is made of a solution: pictures, metrics, CSV and JSON records,
//!    references and the report.
//! 7. `viewer` (feature `viewer`, on by default): the window with the live solve.
//!
//! [`rng`] is the seeded random number generator every estimator draws from; [`files`] writes
//! files atomically; [`colour`] is the sRGB curve.

pub mod analysis;
pub mod colour;
pub mod files;
pub mod gather;
pub mod prepare;
pub mod refine;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod setup;
pub mod solver;
pub mod trace;
#[cfg(feature = "viewer")]
pub mod viewer;
