//! CPU maths, no GPU: the kernel's f32 and f64 twin, the f64 lanes it also
//! runs in, and the reference built on it, Eberly's quartic as an independent check, the double-double ground
//! truth, the world outputs (optics), comparison statistics, the `roots`
//! baseline and the crate's one random generator.

#[cfg(feature = "eval")]
pub mod baseline;
pub mod compare;
#[cfg(feature = "eval")]
pub mod eberly;
pub mod lanes;
pub mod optics;
pub mod real;
pub mod reference;
pub mod rng;
#[cfg(feature = "eval")]
pub mod truth;
pub mod twin;
