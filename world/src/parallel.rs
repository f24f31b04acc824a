//! Work spread over the cores: the in-process simulation's sensing, control and
//! motion run on the threads of the current rayon pool (`scentswarm sim
//! --threads N` sets it; all cores by default), in fixed chunks joined in
//! scenario order, so a run is the same bit for bit on any number of threads.

/// Fewest vehicles worth spreading: below this, handing chunks to threads costs
/// more than it saves, and everything runs on the calling thread.
pub const FROM: usize = 4096;

/// Vehicles per chunk handed to a thread.
pub const CHUNK: usize = 128;

/// Whether `n` vehicles are spread over the pool's threads.
pub fn worth_it(n: usize) -> bool {
    n >= FROM && rayon::current_num_threads() > 1
}

/// Runs `f` on a pool of `threads` threads (0: one per core), so everything
/// it spreads goes over those threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> anyhow::Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("sim-{i}"))
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))?;
    Ok(pool.install(f))
}

#[cfg(test)]
mod tests {
    use crate::Simulation;
    use crate::events::Event;
    use crate::record::Recorder;
    use scentswarm_common::scenario::builtin;
    use std::io;

    /// Every pose, held command, measurement and event of a run, as bits.
    #[derive(Default, PartialEq, Eq, Debug)]
    struct Bits(Vec<u64>, Vec<String>);

    impl Recorder for Bits {
        fn sample(&mut self, w: &crate::engine::World) -> io::Result<()> {
            for (p, (u, m)) in w.poses().iter().zip(w.held().iter().zip(w.measurements())) {
                self.0
                    .extend([p.x_c.to_bits(), p.y_c.to_bits(), p.theta.to_bits()]);
                self.0.extend([u.left.to_bits(), u.right.to_bits()]);
                self.0.push(m.goal_bearing.to_bits());
                if let Some(c) = m.contact {
                    self.0.extend([c.range_m.to_bits(), c.bearing.to_bits()]);
                }
            }
            Ok(())
        }
        fn event(&mut self, e: &Event) -> io::Result<()> {
            self.1.push(format!("{e:?}"));
            Ok(())
        }
    }

    fn run(s: &scentswarm_common::scenario::Scenario, threads: usize) -> (Bits, String) {
        super::with_threads(threads, || {
            assert_eq!(
                super::worth_it(s.vehicles.len()),
                threads > 1,
                "spread or not"
            );
            let mut bits = Bits::default();
            let m = Simulation::new(s)
                .run(&mut bits, &mut |_, _| {})
                .expect("run");
            (bits, format!("{:?}", m.summary))
        })
        .expect("pool")
    }

    /// The same run on 1, 2 and 3 threads, compared bit for bit.
    fn same_on_any_threads(s: &scentswarm_common::scenario::Scenario) -> Bits {
        let one = run(s, 1);
        assert!(!one.0.0.is_empty() && one.0.0.len() > 7 * s.vehicles.len());
        for threads in [2, 3] {
            let many = run(s, threads);
            assert!(many.0 == one.0, "{threads} threads changed the run");
            assert_eq!(many.1, one.1, "{threads} threads changed the metrics");
        }
        one.0
    }

    #[test]
    fn a_run_spread_over_threads_is_the_one_thread_run_bit_for_bit() {
        // Crowded enough that neighbours, close pairs and contacts all occur,
        // and not a whole number of chunks.
        let mut s = builtin::random(super::FROM as u32 + 1500).expect("scenario");
        s.duration_s = 6.0;
        same_on_any_threads(&s);
    }

    /// The in-process controllers answering one step after another: sensing,
    /// then every answer, then the hold (no one-pass sample).
    struct Stepwise(crate::inprocess::InProcess);

    impl crate::stepper::Boundary for Stepwise {
        const ANSWERS_AT_ONCE: bool = true;
        fn begin(&mut self, k: u64, t: f64, events: &mut Vec<Event>) {
            self.0.begin(k, t, events);
        }
        fn deliver(
            &mut self,
            i: usize,
            k: u64,
            t: f64,
            m: &scentswarm_common::Measurement,
            a: &mut crate::failsafe::Arrival,
        ) {
            self.0.deliver(i, k, t, m, a);
        }
        fn collect(
            &mut self,
            k: u64,
            t: f64,
            a: &mut [crate::failsafe::Arrival],
            events: &mut Vec<Event>,
        ) {
            self.0.collect(k, t, a, events);
        }
    }

    #[test]
    fn a_sample_in_one_pass_is_the_three_steps_one_after_the_other() {
        use scentswarm_common::controller::ControllerKind;
        let mut s = builtin::random(super::FROM as u32 + 900).expect("scenario");
        s.duration_s = 6.0;
        // Vehicles nobody answers for, so the failsafe stops some in the pass.
        for v in s.vehicles.iter_mut().step_by(97) {
            v.controller = ControllerKind::External;
        }
        let one_pass = run(&s, 2).0;
        assert!(one_pass.1.iter().any(|e| e.starts_with("StaleStop")));
        for threads in [1, 2] {
            let stepwise = super::with_threads(threads, || {
                let mut bits = Bits::default();
                let mut stepper = crate::stepper::Stepper::new(&s);
                let mut b = Stepwise(crate::inprocess::InProcess::new(&s));
                stepper.start(&mut bits, false).expect("start");
                while !stepper.is_done() {
                    stepper.next_tick();
                    stepper.step(&mut b, &mut bits).expect("step");
                }
                stepper.end(&mut bits, false).expect("end");
                bits
            })
            .expect("pool");
            assert!(
                stepwise == one_pass,
                "{threads} threads, step by step, differ"
            );
        }
    }

    #[test]
    fn a_lossy_run_spread_over_threads_stops_and_resumes_the_same_vehicles() {
        use scentswarm_common::faults::{Effect, FaultSpec, Probability};
        use scentswarm_common::scenario::FailsafePolicy;
        let mut s = builtin::random(super::FROM as u32 + 700).expect("scenario");
        s.duration_s = 8.0;
        s.cmd_timeout_samples = 2;
        s.faults = vec![
            FaultSpec::new(Effect::Loss {
                probability: Probability::new(0.4).expect("a probability"),
            }),
            FaultSpec::new(Effect::Delay {
                samples: 1,
                jitter_samples: 1,
            }),
        ];
        for failsafe in [
            FailsafePolicy::HoldThenStop,
            FailsafePolicy::Clearance {
                max_hold_samples: 3,
            },
        ] {
            s.failsafe = failsafe;
            let bits = same_on_any_threads(&s);
            // The failsafe's events occurred, so their order was compared too.
            for kind in ["StaleStop", "Resumed"] {
                let count = bits.1.iter().filter(|e| e.starts_with(kind)).count();
                assert!(count > 100, "{failsafe:?}: only {count} {kind} events");
            }
        }
    }
}
