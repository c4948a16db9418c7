//! Synthesis of BTFs, Flat-BTFs and VDIMs.
