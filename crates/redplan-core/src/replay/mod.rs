//! Independent checks of a plan in physics engines that share no code with redplan's dynamics:
//! the planar arm in rapier2d ([`planar`]), the URDF arm in rapier3d ([`spatial`]), and the
//! planar arm under a feedback controller on a perturbed model ([`closed_loop`]).

pub mod closed_loop;
mod engine;
pub mod planar;
pub mod spatial;
