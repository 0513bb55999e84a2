//! `flapscape explore`: a landscape explorer in the browser.
//!
//! A small HTTP server (axum, bound to 127.0.0.1 by default) serves one
//! embedded page and a JSON API over the [`Dataset`](crate::dataset::Dataset)s
//! of a finished sweep (the sweep itself, its rigid twins, its reductions):
//!
//! * `GET /api/sweep`: groups, axes with values and units, fields, status counts,
//!   the parameters a cell's simulation starts from;
//! * `GET /api/field?name=…&x=…&y=…&at=axis=value,…`: a 2-D slice;
//! * `GET /api/cell?group=…&index=i,j,…`: one cell's parameters, values, status,
//!   and its `flapscape simulate …` line;
//! * `GET /api/simulate?<simulate keys>`: one design through the CPU f64
//!   reference, its summary, the time series of its averaged cycles and
//!   τ_yaw(κ) around κ = 0.5;
//! * `GET /api/trace.csv?<simulate keys>`: that time series as the CSV
//!   `flapscape simulate --trace` writes (header with units), a download.
//!
//! A cell also carries the `flapscape simulate …` line that reproduces it
//! ([`command`]); a refined sweep's slices say which cells were simulated
//! ([`samples`]).
//!
//! [`page::static_page`] writes the same page with the data inlined and no
//! simulation. Nothing outside the embedded page and the in-memory datasets
//! is ever served: the server reads no files after start-up.

pub mod command;
pub mod data;
pub mod error;
pub mod load;
pub mod page;
pub mod samples;
pub mod server;
pub mod simulate;

pub use data::Explorer;
pub use error::{ApiError, ExploreError};
pub use server::{start, Running};
