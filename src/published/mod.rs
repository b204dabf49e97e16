//! Published models reproduced: the UW-SBEL 18/24-DOF cars (LFDM) against their authors'
//! numbers.

pub mod lfdm;
