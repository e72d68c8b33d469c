//! The ground costs the planner reads each cycle: the learned cost map of the camera's frames
//! (TerraPN), none (plain DWA: obstacles only), or a view plugged in from outside the runtime (the
//! evaluation's oracle, which knows the true surfaces). Ground truth reaches the planner only through
//! [`GroundProvider`], which the runtime never implements itself.

use crate::navigation::dwa::Method;
use crate::navigation::ground::GroundCost;

/// A view of the ground from outside the runtime.
pub trait GroundProvider {
    /// This cycle's view, in the robot frame, with the robot where the provider knows it is.
    fn view(&self) -> Box<dyn GroundCost + '_>;
}

/// Which ground the planner reads.
pub enum GroundSource<'a> {
    /// The cost map the cost network infers from each camera frame.
    Learned,
    /// No surface costs: every method still sees obstacles.
    Blind,
    Provided(&'a dyn GroundProvider),
}

impl GroundSource<'_> {
    /// Whether the planner waits for camera frames (the watchdog watches the camera then).
    pub fn needs_camera(&self) -> bool {
        matches!(self, Self::Learned)
    }

    /// The planner this ground asks for: TerraPN's (τ-scaled window, surface cost) on any ground
    /// with costs, plain DWA on none.
    pub fn method(&self) -> Method {
        match self {
            Self::Blind => Method::Dwa,
            Self::Learned | Self::Provided(_) => Method::Terrapn,
        }
    }

    /// Whether the ground's cost matters to the plan (TerraPN, the oracle) or only obstacles do.
    pub fn surface_aware(&self) -> bool {
        !matches!(self, Self::Blind)
    }
}

impl GroundSource<'static> {
    /// The ground a robot's own planner reads: learned for TerraPN, none for plain DWA (ground from
    /// outside is the evaluation's, never a robot's).
    pub fn for_method(method: Method) -> Self {
        match method {
            Method::Terrapn => Self::Learned,
            Method::Dwa => Self::Blind,
        }
    }
}
