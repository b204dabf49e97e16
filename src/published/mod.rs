//! Published models reproduced: the UW-SBEL 18/24-DOF cars (LFDM) and the CommonRoad
//! vehicle models against their authors' numbers.

pub mod commonroad;
pub mod lfdm;
