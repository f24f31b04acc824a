//! Scenario errors: each names the file (or flag), the position where known, and the field.

use thiserror::Error;

/// Why a scenario could not be loaded or adjusted. Nothing of it was applied.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read the scenario file: {source}")]
    Read {
        /// The path as given.
        file: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A value in the file is malformed, unknown or out of range.
    #[error("{file}:{line}:{column}: {field}: {message}")]
    Invalid {
        /// The path as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Dotted key path of the offending field (`params.v_max_m_s`, `vehicles[2].id`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A command-line override or built-in parameter does not fit the scenario.
    #[error("{field}: {message}")]
    Override {
        /// The flag or field (`--agents`).
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl ScenarioError {
    /// The field the error is about.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Read { .. } => None,
            ScenarioError::Invalid { field, .. } | ScenarioError::Override { field, .. } => {
                Some(field)
            }
        }
    }

    pub(crate) fn invalid_at(
        file: &str,
        text: &str,
        span: Option<std::ops::Range<usize>>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        let (line, column) = span.map(|s| line_column(text, s.start)).unwrap_or((1, 1));
        ScenarioError::Invalid {
            file: file.to_string(),
            line,
            column,
            field: field.into(),
            message: message.into(),
        }
    }

    pub(crate) fn from_toml(file: &str, text: &str, err: &toml::de::Error) -> Self {
        let table = key_path(err);
        // For an unknown key, the field is that key inside the table toml names.
        let unknown = err
            .message()
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split('`').next());
        let field = match (table, unknown) {
            (Some(t), Some(k)) => format!("{t}.{k}"),
            (None, Some(k)) => k.to_string(),
            (Some(t), None) => t,
            (None, None) => "(top level)".to_string(),
        };
        Self::invalid_at(file, text, err.span(), field, err.message().trim())
    }
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let column = before.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
    (line, column)
}

/// The key path toml attached to an error. toml keeps it private but prints it
/// as "in `a.b`" when the error is shown without its input.
fn key_path(err: &toml::de::Error) -> Option<String> {
    let mut bare = err.clone();
    bare.set_input(None);
    let shown = bare.to_string();
    let line = shown.lines().rev().find(|l| l.starts_with("in `"))?;
    Some(
        line.trim_start_matches("in `")
            .trim_end_matches('`')
            .to_string(),
    )
}
