//! Scene errors: always with the file and, where known, the line and column.

use crate::locate::Position;
use std::path::PathBuf;

/// Where in which file something went wrong.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Location {
    /// The scene file, if the scene came from one.
    pub file: Option<PathBuf>,
    /// Line and column, if known.
    pub position: Option<Position>,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.file {
            Some(file) => write!(f, "{}", file.display())?,
            None => write!(f, "<scene>")?,
        }
        if let Some(p) = self.position {
            write!(f, ":{p}")?;
        }
        Ok(())
    }
}

/// A scene that cannot be read, parsed, or simulated as written.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene file {}: {source}", path.display())]
    Read {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid RON, or not the scene format (unknown or missing field, wrong type).
    #[error("{location}: {message}")]
    Syntax {
        /// Where.
        location: Location,
        /// RON's description.
        message: String,
    },
    /// Well-formed, but a value is not acceptable.
    #[error("{location}: `{field}` {message}")]
    Invalid {
        /// Where.
        location: Location,
        /// The field's path, like `fluid[1].max`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

impl SceneError {
    /// The location the error points at (none for a read error).
    pub fn location(&self) -> Option<&Location> {
        match self {
            SceneError::Read { .. } => None,
            SceneError::Syntax { location, .. } | SceneError::Invalid { location, .. } => {
                Some(location)
            }
        }
    }
}
