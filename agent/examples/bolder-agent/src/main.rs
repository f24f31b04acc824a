//! A user's own controller, as its own agent binary: the paper's exact law,
//! but bolder when nobody is near (twice the goal gain with no neighbour in
//! range) and as careful as the paper when someone is. Start it like the
//! built-in agent: `bolder-agent --run demo --id 3`.

use scentswarm_agent::{Controller, Measurement, SpawnRecord, VehicleParams, WheelSpeeds};

/// The controller: its parameters, from the spawn record.
struct Bolder {
    p: VehicleParams,
}

impl Controller for Bolder {
    fn command(&mut self, m: &Measurement) -> WheelSpeeds {
        let p = &self.p;
        let k = if m.contact.is_some() {
            p.k_m_s
        } else {
            2.0 * p.k_m_s
        };
        let (mut vx, mut vy) = (k * m.goal_bearing.cos(), k * m.goal_bearing.sin());
        if let Some(n) = m.contact {
            let push = p.k_m_s * p.c2_m3 / n.range_m.powi(3);
            vx -= push * n.bearing.cos();
            vy -= push * n.bearing.sin();
        }
        // P's velocity to wheel speeds (paper eq. 3.4), scaled into ±v_max.
        let lever = p.wheel_base_m / (2.0 * p.a_m);
        let (u1, u2) = (vx - lever * vy, vx + lever * vy);
        let s = (p.v_max_m_s / u1.abs().max(u2.abs())).min(1.0);
        WheelSpeeds::new(u1 * s, u2 * s)
    }
}

fn main() -> std::process::ExitCode {
    let implementation = concat!("rust bolder-agent ", env!("CARGO_PKG_VERSION"));
    scentswarm_agent::main(implementation, |spawn: &SpawnRecord| {
        Ok(Bolder { p: spawn.params })
    })
}
