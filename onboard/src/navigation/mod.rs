//! Navigation: the dynamic window approach. Data collection uses it to get around obstacles; the
//! TerraPN planner (surface costs, cost-scaled acceleration limits) builds on the same pieces.

pub mod dwa;
