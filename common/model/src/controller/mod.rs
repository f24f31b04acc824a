//! The three controllers of the paper, each computing wheel speeds from one
//! vehicle's own measurements.
//!
//! - [`exact`]: the potential-field law of §3 (eqs. 3.4–3.5) with wheel-speed scaling.
//! - [`fuzzy`]: the 75-rule zero-order Sugeno approximation of §4.
//! - [`kalman`]: the exact law fed by an extended Kalman filter's goal bearing (§7).
//! - [`fuzzy_fixed`]: the fuzzy controller as the exported 8-bit C computes it,
//!   bit for bit (the twin of a vehicle whose controller runs on a chip).
//!
//! [`ControlLaw`] holds what is shared by every vehicle of a run (parameters, the
//! fuzzy rule table); [`VehicleController`] holds what each vehicle owns (the EKF
//! state), so a hundred thousand vehicles share one rule table.

pub mod exact;
pub mod fuzzy;
pub mod fuzzy_c;
pub mod fuzzy_export;
pub mod fuzzy_fixed;
pub mod kalman;

use crate::kinematics::{Pose, WheelSpeeds};
use crate::params::VehicleParams;
use crate::sensing::Measurement;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

pub use exact::ExactController;
pub use fuzzy::{AndMethod, FuzzyController};
pub use fuzzy_fixed::FuzzyFixed;
pub use kalman::{KalmanConfig, KalmanFilter};

/// Which controller a vehicle runs (`--controller` on the command line, where
/// `external` is no choice: it is a scenario's word for a vehicle left to the
/// user's own agent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The exact potential-field controller (paper §3).
    Exact,
    /// The 75-rule Sugeno fuzzy controller (paper §4).
    Fuzzy,
    /// The exact controller on an EKF estimate of the goal bearing (paper §7).
    Kalman,
    /// The fuzzy controller in fixed point, as the exported C computes it on an
    /// 8-bit microcontroller (inputs quantised to bytes, wheel speeds in whole
    /// mm/s); the controller of a vehicle on a simulated chip (`agent --avr`).
    #[serde(rename = "fuzzy-fixed")]
    FuzzyFixed,
    /// A controller of someone else's: no built-in agent runs it and it cannot
    /// run in process; an agent of the user's own drives the vehicle (the spawn
    /// record still carries the parameters). PROTOCOL.md.
    #[cfg_attr(feature = "clap", value(skip))]
    External,
}

impl ControllerKind {
    /// The paper's three, in its order of presentation.
    pub const PAPER: [ControllerKind; 3] = [
        ControllerKind::Exact,
        ControllerKind::Fuzzy,
        ControllerKind::Kalman,
    ];

    /// Every built-in one: the paper's three and the fixed-point fuzzy.
    pub const BUILT_IN: [ControllerKind; 4] = [
        ControllerKind::Exact,
        ControllerKind::Fuzzy,
        ControllerKind::Kalman,
        ControllerKind::FuzzyFixed,
    ];

    /// The lowercase name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Exact => "exact",
            ControllerKind::Fuzzy => "fuzzy",
            ControllerKind::Kalman => "kalman",
            ControllerKind::FuzzyFixed => "fuzzy-fixed",
            ControllerKind::External => "external",
        }
    }

    /// Whether it is one of the built-in controllers.
    pub fn is_built_in(self) -> bool {
        self != ControllerKind::External
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "exact" => Ok(ControllerKind::Exact),
            "fuzzy" => Ok(ControllerKind::Fuzzy),
            "kalman" => Ok(ControllerKind::Kalman),
            "fuzzy-fixed" => Ok(ControllerKind::FuzzyFixed),
            "external" => Ok(ControllerKind::External),
            other => Err(format!(
                "unknown controller '{other}' (expected exact, fuzzy, kalman, fuzzy-fixed or external)"
            )),
        }
    }
}

/// What every vehicle of a run shares: parameters and the fuzzy rule tables.
#[derive(Debug, Clone)]
pub struct ControlLaw {
    exact: ExactController,
    fuzzy: FuzzyController,
    /// The fixed-point table; an error when the parameters' wheel speeds do not
    /// fit it (a scenario with such parameters cannot name `fuzzy-fixed`).
    fuzzy_fixed: Result<FuzzyFixed, fuzzy_c::CExportError>,
    kalman: KalmanConfig,
    sample_period_s: f64,
}

/// One vehicle's own controller state.
#[derive(Debug, Clone, PartialEq)]
pub enum VehicleController {
    /// Stateless exact controller.
    Exact,
    /// Stateless fuzzy controller.
    Fuzzy,
    /// Stateless fixed-point fuzzy controller.
    FuzzyFixed,
    /// Kalman controller with its filter state (boxed: most vehicles have none).
    Kalman(Box<KalmanFilter>),
}

impl VehicleController {
    /// Which controller this is.
    pub fn kind(&self) -> ControllerKind {
        match self {
            VehicleController::Exact => ControllerKind::Exact,
            VehicleController::Fuzzy => ControllerKind::Fuzzy,
            VehicleController::FuzzyFixed => ControllerKind::FuzzyFixed,
            VehicleController::Kalman(_) => ControllerKind::Kalman,
        }
    }
}

impl ControlLaw {
    /// The law for a run with these parameters, fuzzy AND method, EKF tuning and sample period.
    pub fn new(
        params: VehicleParams,
        and: AndMethod,
        kalman: KalmanConfig,
        sample_period_s: f64,
    ) -> Self {
        let exact = ExactController::new(params);
        let fuzzy = FuzzyController::new(&exact, and);
        let fuzzy_fixed = FuzzyFixed::new(&fuzzy);
        Self {
            exact,
            fuzzy,
            fuzzy_fixed,
            kalman,
            sample_period_s,
        }
    }

    /// The exact controller.
    pub fn exact(&self) -> &ExactController {
        &self.exact
    }

    /// The fuzzy controller.
    pub fn fuzzy(&self) -> &FuzzyController {
        &self.fuzzy
    }

    /// The fixed-point fuzzy controller, or why these parameters have none.
    pub fn fuzzy_fixed(&self) -> Result<&FuzzyFixed, &fuzzy_c::CExportError> {
        self.fuzzy_fixed.as_ref()
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &VehicleParams {
        self.exact.params()
    }

    /// A fresh controller of `kind` for a vehicle starting at `initial_pose_rel_goal`
    /// (its pose in a frame with the goal at the origin; only the EKF uses it);
    /// none for [`ControllerKind::External`], which no built-in code runs.
    pub fn spawn(
        &self,
        kind: ControllerKind,
        initial_pose_rel_goal: Pose,
    ) -> Option<VehicleController> {
        Some(match kind {
            ControllerKind::Exact => VehicleController::Exact,
            ControllerKind::Fuzzy => VehicleController::Fuzzy,
            ControllerKind::FuzzyFixed => VehicleController::FuzzyFixed,
            ControllerKind::Kalman => VehicleController::Kalman(Box::new(KalmanFilter::new(
                &self.kalman,
                initial_pose_rel_goal,
            ))),
            ControllerKind::External => return None,
        })
    }

    /// This sample's wheel speeds for one vehicle.
    pub fn command(&self, state: &mut VehicleController, m: &Measurement) -> WheelSpeeds {
        match state {
            VehicleController::Exact => self.exact.command(m.goal_bearing, m.contact),
            VehicleController::Fuzzy => self.fuzzy.command(m),
            // Scenario validation refuses fuzzy-fixed when the table cannot be
            // built, so the stop is never reached in a checked run.
            VehicleController::FuzzyFixed => match &self.fuzzy_fixed {
                Ok(f) => f.command(m),
                Err(_) => WheelSpeeds::default(),
            },
            VehicleController::Kalman(filter) => {
                filter.step(&self.exact, &self.kalman, self.sample_period_s, m)
            }
        }
    }
}

/// A simulated microcontroller's link and timing, as its agent counts them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChipReport {
    /// The part, such as `atmega328p`.
    pub mcu: String,
    /// Its clock, Hz.
    pub clock_hz: u64,
    /// Its serial link's baud rate.
    pub baud: u32,
    /// The firmware it runs (path of the ELF file).
    pub firmware: String,
    /// Replies that passed every check (start byte, CRC, sequence, status).
    pub answers: u64,
    /// Replies that failed one: corrupted or refused frames.
    pub frame_errors: u64,
    /// Requests the chip did not answer in time (200 000 cycles).
    pub timeouts: u64,
    /// Requests sent again after a frame error or a timeout.
    pub retries: u64,
    /// The controller call's cycles in the last good answer (the firmware's
    /// marks around `ss_fuzzy`, as `scentswarm bench avr` counts them).
    pub cycles_last: u64,
    /// Fewest cycles of a call so far.
    pub cycles_min: u64,
    /// Most cycles of a call so far.
    pub cycles_max: u64,
    /// The last round trip on the serial link: first request byte in to the
    /// last reply byte out, µs of the chip's time.
    pub uart_us_last: f64,
    /// The longest round trip so far, µs.
    pub uart_us_max: f64,
    /// What was wrong with the last bad reply, if any.
    pub last_error: Option<String>,
}

/// A vehicle's controller as an agent runs it: this sample's measurement in,
/// wheel speeds (m/s) out, keeping whatever state it needs from one sample to
/// the next. The three built-in controllers are [`BuiltIn`]; a user's own is
/// any type implementing this (see `scentswarm_agent::run`).
pub trait Controller: Send {
    /// The wheel speeds for this sample (the world limits each wheel to ±v_max).
    fn command(&mut self, m: &Measurement) -> WheelSpeeds;

    /// The wheel speeds for this sample, or none when the controller has no
    /// answer it can vouch for (a chip whose reply failed its checks): the agent
    /// then sends nothing and the world's failsafe acts. [`Controller::command`]
    /// unless overridden.
    fn try_command(&mut self, m: &Measurement) -> Option<WheelSpeeds> {
        Some(self.command(m))
    }

    /// The EKF it runs, if any (shown in the agent's state).
    fn filter(&self) -> Option<&KalmanFilter> {
        None
    }

    /// The chip it runs on, if any (shown in the agent's state).
    fn chip(&self) -> Option<ChipReport> {
        None
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn command(&mut self, m: &Measurement) -> WheelSpeeds {
        (**self).command(m)
    }
    fn try_command(&mut self, m: &Measurement) -> Option<WheelSpeeds> {
        (**self).try_command(m)
    }
    fn filter(&self) -> Option<&KalmanFilter> {
        (**self).filter()
    }
    fn chip(&self) -> Option<ChipReport> {
        (**self).chip()
    }
}

/// One of the built-in controllers with its vehicle's own state.
#[derive(Debug, Clone)]
pub struct BuiltIn {
    law: ControlLaw,
    state: VehicleController,
}

impl BuiltIn {
    /// The controller `state` (from [`ControlLaw::spawn`]) under `law`.
    pub fn new(law: ControlLaw, state: VehicleController) -> Self {
        Self { law, state }
    }

    /// Which one it is.
    pub fn kind(&self) -> ControllerKind {
        self.state.kind()
    }
}

impl Controller for BuiltIn {
    fn command(&mut self, m: &Measurement) -> WheelSpeeds {
        self.law.command(&mut self.state, m)
    }

    fn filter(&self) -> Option<&KalmanFilter> {
        match &self.state {
            VehicleController::Kalman(f) => Some(f),
            _ => None,
        }
    }
}
