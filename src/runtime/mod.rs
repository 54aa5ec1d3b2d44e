//! The runtime: integrates a [`Plan`](crate::Plan) against a world.

pub mod conv;
pub mod timing;
