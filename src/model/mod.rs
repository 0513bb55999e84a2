//! The wing model of MODEL.md §1–§5, one module per section, generic over
//! [`Lane`](crate::lane::Lane) so the f64 reference, the f32 twin of the
//! WGSL kernel and the SIMD lanes share every formula; [`sim_params`] is
//! the one per-simulation record they all read.

pub mod aero;
pub mod drive;
pub mod dynamics;
pub mod geometry;
pub mod hinge;
pub mod sim_params;
