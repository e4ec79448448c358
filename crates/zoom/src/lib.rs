//! Zoom videos: the frames of a continuous zoom into one point, resampled from an
//! exponential map of the plane around it.
//!
//! A video of frames at radii `r_start … r_end` needs every ring around the centre once, at
//! the density of the frame that shows it at its corner. The exponential map ([`geometry`])
//! holds exactly that: strips of rings, an octave of radius each, rendered once on shared
//! references ([`strips`]); every frame is resampled from the strips that cover its rings and,
//! for the last frames' centres, one flat image of the final view ([`assemble`]). Frame times
//! and radii come from [`plan`]. The command (`jungck zoom`) keeps the strips as EXR files, so
//! that an interrupted video resumes and other tools can assemble them too.

pub mod assemble;
pub mod geometry;
pub mod plan;
pub mod strips;

pub use assemble::{Assembler, Frame, Source, video_colouring};
pub use geometry::{FrameTable, Geometry};
pub use plan::{Keyframe, PlanError, Timeline, parse_keyframes};
pub use strips::StripRenderer;
