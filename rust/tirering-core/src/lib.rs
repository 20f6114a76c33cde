//! tirering core: a flexible–rigid ring model of a rolling tire for the spindle
//! force variations caused by non-uniformity. No Python in here.
//!
//! Rooms: [`params`] (the tire), [`modal`] (ring modes and waves), [`flexibility`]
//! (the steady-state kernel), [`contact`] (flat-road contact: tread law, solvers,
//! drivers), [`setup`] (the coupled static state; [`static_sweep`] several loads at
//! once), [`rolling`] (the time loop), [`lateral`] (the out-of-plane model, SPEC §13),
//! [`linear`] (the fast steady-state solver), [`montecarlo`], [`error`].

pub mod contact;
pub mod error;
pub mod flexibility;
pub mod interrupt;
pub mod lateral;
pub mod limits;
pub mod linalg;
pub mod linear;
pub mod machine;
pub mod modal;
pub mod montecarlo;
pub mod params;

pub use error::{Error, Result};
pub use params::Tire;
pub mod nonuniformity;
pub mod rigid_ring;
pub mod rolling;
pub mod setup;
pub mod static_sweep;
pub mod uniformity;
