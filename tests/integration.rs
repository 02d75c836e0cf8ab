//! The integration tests, one binary (`autotests = false` in Cargo.toml): each file beside this
//! one is a module named after what it checks, and `common/` their shared helpers. One binary
//! links the service once, where a binary per file linked it once each.
//!
//! Run one file's tests by its module's name: `cargo test --release --test integration --
//! system_of_record::`.

mod common;

mod accident_search_rough_roads;
mod api_requests;
mod characteristic_wind_curve;
mod cli;
mod contract_schema_valid_bodies;
mod crossing_probability;
mod deploy_manifests;
mod dynamic_load_coefficient;
mod gust_peak_statistics;
mod layering;
mod monte_carlo_road_seeds;
mod openapi_document;
mod operations;
mod overturning_criteria;
mod policy_audit;
mod readme_examples;
mod request_properties;
mod road_psd_and_variance;
mod service_connections;
mod service_echoes;
mod service_end_to_end;
mod service_fairness;
mod service_faults_and_limits;
mod service_formats;
mod service_hardening;
mod service_request_index;
mod service_router;
mod service_shutdown;
mod site_costs;
mod site_operations;
mod site_postings_are_safe;
mod site_routes;
mod site_state_tokens;
mod site_time_zones;
mod site_triggers;
mod speed_limit_advisory;
mod speed_limit_properties;
mod system_of_record;
mod vehicle_payload;
mod vehicle_reflection_symmetry;
mod wind_direction_and_gust_shape;
mod xu_guo_2003_reproduction;
