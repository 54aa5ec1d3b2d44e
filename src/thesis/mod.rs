//! The thesis's experiments that are not architectures, kept out of the runtime
//! and the worlds they use: the timed-movement experiments of Figs. 3.1–3.8
//! ([`timing_experiments`], which drive one timing system and draw it) and the
//! scripted hitter of the plane world ([`scripted_hitter`], a controller without
//! neural dynamics that exercises the world, the vision and the stroke rule).

pub mod scripted_hitter;
pub mod timing_experiments;
