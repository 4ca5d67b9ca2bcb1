//! What an agent makes of its own LiDAR, the same for both methods.
//!
//! * `chokepoint`: LiDAR returns that nothing known explains;
//! * `ghosts`: the bodies of neighbours just lost, which may still be there.

pub(crate) mod chokepoint;
pub(crate) mod ghosts;
