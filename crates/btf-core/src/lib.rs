//! Core types of flatbtf.
pub mod sampling;
pub use sampling::Direction;
