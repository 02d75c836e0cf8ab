//! Request and response bodies, their defaults and validation, and the operations that run
//! them: one place shared by the command line and the HTTP service, so the two can never
//! disagree.
//!
//! A request flows: parse ([`error::parse`]) → validate into a plan ([`ops::plan_simulate`],
//! [`ops::plan_accident_speed`], [`ops::plan_sweep`]) → canonical key ([`budget::Plan`]) → run
//! ([`ops::run_simulate`], …) → response. The decision-support operations (Monte Carlo, the
//! characteristic wind curve, the speed-limit advisory) follow the same shape in [`decision`].
//! Each is an [`operation::Operation`], defined once in its own file, which the command line
//! and the service run alike. The bridges of [`sites`] (postings over time, replays, yearly
//! hours) are read from their files like the fleet ([`files`]).

pub mod budget;
pub mod catalog;
pub mod decision;
pub mod error;
pub mod files;
pub mod fleet;
pub mod limits;
pub mod operation;
pub mod ops;
pub mod render;
pub mod request;
pub mod resolve;
pub mod response;
pub mod rules;
pub mod sites;

pub use error::{ApiError, FieldError};
pub use limits::{Context, Limits};
