//! What an agent reports on `swarm/{run}/agent/{id}/state`: the protocol's
//! [`AgentState`](scentswarm_protocol::AgentState), with the EKF part
//! taken from a Kalman controller.

use scentswarm_model::controller::Controller;
use scentswarm_protocol::EkfState;

/// The EKF part of a controller's state.
pub fn ekf_of(c: &dyn Controller) -> Option<EkfState> {
    c.filter().map(|f| EkfState {
        estimate: [f.estimate[0], f.estimate[1], f.estimate[2]],
        covariance: std::array::from_fn(|r| std::array::from_fn(|k| f.covariance[(r, k)])),
    })
}
