//! Errors of the explorer: bad requests (HTTP 400/404 with a JSON body naming
//! the field) and failures to load or serve.

use std::path::PathBuf;

use serde_json::{json, Value};

/// "one of a, b, c" for an error's allowed values; an empty list says
/// there is nothing to choose rather than ending in "one of ".
pub fn one_of<I, T>(names: I) -> String
where
    I: IntoIterator<Item = T>,
    T: std::fmt::Display,
{
    let names: Vec<String> = names.into_iter().map(|n| n.to_string()).collect();
    if names.is_empty() {
        "one of an empty list: there is nothing to choose here".into()
    } else {
        format!("one of {}", names.join(", "))
    }
}

/// A request the API refuses. Serialised as
/// `{"error": message, "field": …, "value": …, "allowed": …}`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ApiError {
    /// HTTP status code (400 bad parameter, 404 unknown path, 503 busy).
    pub status: u16,
    /// The offending query key (`freq`, `name`, `x`, `at`, …), when there is one.
    pub field: Option<String>,
    /// The offending value, as given.
    pub value: Option<String>,
    /// The allowed values or range, in words.
    pub allowed: Option<String>,
    pub message: String,
}

impl ApiError {
    /// HTTP 400 for query key `field`.
    pub fn bad(field: &str, value: impl Into<String>, allowed: impl Into<String>) -> ApiError {
        let (value, allowed) = (value.into(), allowed.into());
        ApiError {
            status: 400,
            message: format!("invalid {field} = {value}: must be {allowed}"),
            field: Some(field.to_string()),
            value: Some(value),
            allowed: Some(allowed),
        }
    }

    /// HTTP 400 for query key `field` with a free-form message.
    pub fn bad_msg(field: &str, message: impl Into<String>) -> ApiError {
        ApiError {
            status: 400,
            field: Some(field.to_string()),
            value: None,
            allowed: None,
            message: message.into(),
        }
    }

    pub fn not_found(path: &str) -> ApiError {
        ApiError {
            status: 404,
            field: None,
            value: None,
            allowed: None,
            message: format!(
                "no such path: {path} (the page is /, the API /api/sweep, /api/field, /api/cell, /api/simulate, /api/trace.csv)"
            ),
        }
    }

    pub fn busy(message: impl Into<String>) -> ApiError {
        ApiError {
            status: 503,
            field: None,
            value: None,
            allowed: None,
            message: message.into(),
        }
    }

    pub fn to_json(&self) -> Value {
        let mut v = json!({ "error": self.message });
        for (k, x) in [
            ("field", &self.field),
            ("value", &self.value),
            ("allowed", &self.allowed),
        ] {
            if let Some(x) = x {
                v[k] = Value::from(x.as_str());
            }
        }
        v
    }
}

impl From<crate::params::ParamError> for ApiError {
    fn from(e: crate::params::ParamError) -> ApiError {
        ApiError {
            status: 400,
            message: e.to_string(),
            field: Some(e.field.to_string()),
            value: Some(e.value),
            allowed: Some(e.allowed.to_string()),
        }
    }
}

impl From<crate::sweep::spec::SpecError> for ApiError {
    fn from(e: crate::sweep::spec::SpecError) -> ApiError {
        use crate::sweep::spec::SpecError as S;
        let message = e.to_string();
        let (field, value, allowed) = match e {
            S::UnknownKey { key, known } => (Some(key), None, Some(known)),
            S::Key { key, .. } => (Some(key), None, None),
            S::OutOfRange {
                key,
                value,
                allowed,
                ..
            } => (Some(key), Some(value), Some(allowed)),
            _ => (None, None, None),
        };
        ApiError {
            status: 400,
            field,
            value,
            allowed,
            message,
        }
    }
}

/// Failures to load a sweep directory or to start the server.
#[derive(Debug, thiserror::Error)]
pub enum ExploreError {
    #[error("{dir}: {message}")]
    Load { dir: PathBuf, message: String },
    #[error("no datasets to explore")]
    Empty,
    #[error("two groups are named `{0}`")]
    DuplicateGroup(String),
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: String,
        source: std::io::Error,
    },
    #[error("server runtime: {0}")]
    Runtime(#[source] std::io::Error),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
}
