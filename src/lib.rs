//! # gustlimit
//!
//! Accident vehicle speeds of high-sided road vehicles that meet a sudden, sharp-edged
//! crosswind gust, after Y.L. Xu and W.H. Guo, "Dynamic behaviour of high-sided road vehicles
//! subject to a sudden crosswind gust", *Wind and Structures* 6(5), 325–346 (2003).
//!
//! A lorry drives at constant speed `Uv` and, when its centre of gravity passes x = 0, is hit by
//! a gust `Um` perpendicular to the road. Its body, axle bodies and tyres are a 15-DOF
//! multi-body system (springs, dampers, a contact-force-dependent tyre sideslip damping) driven
//! by the wind loads and the road roughness, integrated by Wilson-θ. Within the driver's
//! reaction time (0.5 s) an accident is overturning (a tyre unloads), sideslip or rotation; the
//! **accident vehicle speed** is the lowest speed on a grid at which one occurs.
//!
//! Beyond the paper, for the operator who must post a limit: any wind direction and gusts that
//! rise over a time, the accident probability per crossing on a rough road (gust entry points
//! branched from one wind-free trajectory, with a Wilson interval), Monte Carlo over road
//! realisations, the characteristic wind curve, and a speed-limit advisory with margins and
//! signage rounding ([`model::crossing`], [`model::risk`], [`model::advisory`]).
//!
//! * [`model`]: the physics, synchronous and free of any I/O.
//! * [`api`]: the request and response bodies shared by the command line and the service,
//!   their defaults and validation, the fleet, and the SVG/CSV renderings of answers.
//! * [`store`]: the system of record (a site's readings, its postings in force and their log),
//!   in SQLite; it knows the model's types, nothing of requests or HTTP.
//! * [`service`]: the HTTP shell (axum), the operator's page at `/`.
//! * [`plot`]: SVG charts shared by the service and the reproduction document ([`reproduce`]).

pub mod api;
pub mod cli;
pub mod model;
pub mod plot;
pub mod reproduce;
pub mod service;
pub mod store;
