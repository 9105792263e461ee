#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod compensation;
pub mod describe;
pub mod experiment;
pub mod export;
pub mod identified;
pub mod identify;
pub mod input;
pub mod message;
pub mod metrics;
pub mod model;
pub mod ranges;
pub mod record;
pub mod replay;
pub mod run;
pub mod scenario;
pub mod study;
pub mod sweep;
pub mod units;
pub mod view;

pub use input::{Format, InputError, load, load_with_sources, parse, parse_as, schema};
pub use metrics::{Metrics, MetricsConfig};
pub use record::{Record, RecordError, RecordFormat, RecordRequest};
pub use run::{
    Failure, Finish, Prepared, ScenarioResult, StructureResult, prepare, run_all,
    run_all_with_progress, run_prepared,
};
pub use scenario::{Run, Scenario, ScenarioError, StructureSpec, slug};
pub use units::{UnitSystem, Units};
pub use view::{ZoomOn, ZoomWindow};
