//! Generated layouts for judging navigation on worlds nobody wrote: [`generate`] draws them from a
//! seed, [`way`] checks that each can be driven, and `terrapn-eval layouts` runs every method on
//! each.

pub mod generate;
pub mod journal;
pub mod runs;
pub mod way;

pub use generate::{generate, GeneratorSettings, Layout};
