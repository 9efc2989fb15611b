//! The assembled modal systems of the two models (MODEL.md sections 2 and 3), their inputs, and
//! the pieces they share: the commensurate state space ([`commensurate`]) and the closed-loop
//! pole ([`pole`]). The joint law is in [`crate::joint`].

pub mod commensurate;
pub mod eb_fractional;
pub mod input;
pub mod oustaloup;
pub mod pole;
pub mod rotating;
pub mod timoshenko_kv;

pub use commensurate::CommensurateStateSpace;
pub use pole::Pole;
