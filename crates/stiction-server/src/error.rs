//! The one error type of every request: each answers as JSON
//! `{"error": {"key": ..., "message": ..., "kind": ...}}` with its HTTP status.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// Why a request was refused or failed. The message is the command line's where the command line
/// has one (the workbench's parser and `Failure`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// The input is not a scenario (syntax, unknown key, wrong type): 400.
    #[error("{message}")]
    Unparsable {
        /// The key it concerns, if one is named.
        key: Option<String>,
        /// The parser's message.
        message: String,
    },
    /// A value is invalid, outside its range, or makes a design impossible: 422.
    #[error("{message}")]
    Invalid {
        /// The key it concerns, if one is named.
        key: Option<String>,
        /// The message.
        message: String,
    },
    /// The input was fine but a run failed (it diverged, a metric overflowed): 422, the same
    /// input fails the same way.
    #[error("{message}")]
    RunFailed {
        /// The message.
        message: String,
    },
    /// The request body is larger than the limit: 413.
    #[error("the request body is larger than {limit} bytes (the server's limit)")]
    TooLarge {
        /// The limit in bytes.
        limit: usize,
    },
    /// The body's content type is neither TOML nor JSON: 415.
    #[error(
        "content type \"{got}\" is not accepted here: send application/toml (or text/toml) for a \
         TOML scenario, application/json for JSON"
    )]
    UnsupportedMediaType {
        /// The content type as sent.
        got: String,
    },
    /// Every run slot and every waiting place is taken, or a place did not free up in time: 503.
    #[error(
        "the server is busy: {running} runs in progress and {waiting} waiting (its limits); try \
         again shortly"
    )]
    Busy {
        /// Runs allowed at once.
        running: usize,
        /// Requests allowed to wait.
        waiting: usize,
    },
    /// The request's runs did not finish within the time limit: 503.
    #[error(
        "the request did not finish within the server's time limit of {seconds} s: shorten \
         `duration`, raise `drive.sample_time` or run fewer structures (or use `stiction \
         simulate`, which has no such limit)"
    )]
    TimeLimit {
        /// The limit in seconds.
        seconds: f64,
    },
    /// The body did not arrive within the time limit: 408.
    #[error("the request body did not arrive within {seconds} s (the server's time limit)")]
    SlowBody {
        /// The limit in seconds.
        seconds: f64,
    },
    /// No such route: 404.
    #[error("no such resource: {path} (GET /api/openapi.json lists the API)")]
    NotFound {
        /// The path asked for.
        path: String,
    },
    /// The route exists but not for this method: 405.
    #[error("method {method} is not allowed here (GET /api/openapi.json lists the API)")]
    MethodNotAllowed {
        /// The method used.
        method: String,
    },
    /// A bug: a worker panicked. Never expected; answered rather than dropping the connection.
    #[error("internal error: {message}")]
    Internal {
        /// What is known.
        message: String,
    },
}

impl ApiError {
    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::Unparsable { .. } => StatusCode::BAD_REQUEST,
            ApiError::Invalid { .. } | ApiError::RunFailed { .. } => {
                StatusCode::UNPROCESSABLE_ENTITY
            }
            ApiError::TooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType { .. } => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Busy { .. } | ApiError::TimeLimit { .. } => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::SlowBody { .. } => StatusCode::REQUEST_TIMEOUT,
            ApiError::NotFound { .. } => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed { .. } => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Internal { .. } => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    /// The `kind` of the JSON answer.
    pub fn kind(&self) -> &'static str {
        match self {
            ApiError::Unparsable { .. } | ApiError::Invalid { .. } => "bad_input",
            ApiError::RunFailed { .. } => "run_failed",
            ApiError::TooLarge { .. } => "too_large",
            ApiError::UnsupportedMediaType { .. } => "unsupported_media_type",
            ApiError::Busy { .. } => "busy",
            ApiError::TimeLimit { .. } => "time_limit",
            ApiError::SlowBody { .. } => "timeout",
            ApiError::NotFound { .. } => "not_found",
            ApiError::MethodNotAllowed { .. } => "method_not_allowed",
            ApiError::Internal { .. } => "internal",
        }
    }

    /// The key the error names, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            ApiError::Unparsable { key, .. } | ApiError::Invalid { key, .. } => key.as_deref(),
            _ => None,
        }
    }

    /// A 422 naming `key`.
    pub(crate) fn invalid(key: &str, message: impl Into<String>) -> Self {
        ApiError::Invalid {
            key: Some(key.to_string()),
            message: message.into(),
        }
    }

    /// A 400 naming `key`.
    pub(crate) fn unparsable(key: Option<&str>, message: impl Into<String>) -> Self {
        ApiError::Unparsable {
            key: key.map(str::to_string),
            message: message.into(),
        }
    }

    /// The JSON body.
    pub fn body(&self) -> Vec<u8> {
        #[derive(Serialize)]
        struct Body<'a> {
            error: Inner<'a>,
        }
        #[derive(Serialize)]
        struct Inner<'a> {
            key: Option<&'a str>,
            message: String,
            kind: &'a str,
        }
        serde_json::to_vec(&Body {
            error: Inner {
                key: self.key(),
                message: self.to_string(),
                kind: self.kind(),
            },
        })
        .unwrap_or_else(|_| {
            br#"{"error":{"key":null,"message":"error","kind":"internal"}}"#.to_vec()
        })
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status(), self.body()).into_response();
        r.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        );
        if matches!(self, ApiError::Busy { .. }) {
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
        }
        r
    }
}
