//! Everything tripsph reads and writes: scenes (RON, with spanned diagnostics), snapshots,
//! VTU/PVD collections for ParaView, CSV diagnostics, PNG pictures and atomic checkpoints.
//!
//! It depends on `tripsph-projection` (for the state it serialises) and below. It must never hold
//! physics: it turns files into solver inputs and solver state into files, atomically.
//!
//! Status: built in issue 4; nothing is here yet.

#![forbid(unsafe_code)]
