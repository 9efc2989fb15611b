//! The one place where `scenario` takes items from a layer above it (issue 11: "scenario
//! imports nothing above the types it fills"). Each line names the path the item is moving to;
//! when the move lands, only this file changes.
//!
//! | item | today | target |
//! | --- | --- | --- |
//! | `commensurate_order(alpha, max_denominator)` | `crate::model::eb_fractional` | `crate::fractional::commensurate_order` |
//! | `MAX_STATE_SPACE_DENOMINATOR` | `crate::integrate::eb_fractional` | `crate::fractional::MAX_STATE_SPACE_DENOMINATOR` |
//! | `Derivative` (re-exported as `scenario::Derivative`) | `crate::model::eb_fractional` | `crate::joint::Derivative` |
//! | `Input` (the resolved input signal) | `crate::model::input` | where the model engineer puts the input signal (a module below `scenario`, e.g. `crate::input`) |

pub(crate) use crate::integrate::eb_fractional::MAX_STATE_SPACE_DENOMINATOR;
pub(crate) use crate::model::eb_fractional::commensurate_order;
// `pub` (the module itself is private) because `scenario` re-exports them.
pub use crate::model::eb_fractional::Derivative;
pub use crate::model::input::Input;
