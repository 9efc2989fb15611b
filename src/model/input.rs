//! The old home of the input signal, kept for the callers outside the model layer: the signal
//! is [`crate::input::Input`] (a layer of its own, below the scenario that fills it).

pub use crate::input::Input;
