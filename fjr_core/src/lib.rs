//! core
pub mod params;
