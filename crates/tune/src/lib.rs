//! pmsm-tune (in progress).
pub mod de;
pub mod doc;
pub mod error;
pub mod located;
