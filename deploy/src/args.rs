//! Flag types shared by several commands.

use clap::ValueEnum;
use scentswarm_model::controller::AndMethod;

/// Fuzzy AND method (for flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum AndArg {
    /// Algebraic product (trilinear interpolation).
    #[default]
    Prod,
    /// Minimum.
    Min,
}

impl From<AndArg> for AndMethod {
    fn from(a: AndArg) -> Self {
        match a {
            AndArg::Prod => AndMethod::Prod,
            AndArg::Min => AndMethod::Min,
        }
    }
}
