//! Work spread over the cores: the in-process simulation's sensing, control and
//! motion run on the threads of the current rayon pool (`scentswarm sim
//! --threads N` sets it; all cores by default), in fixed chunks joined in
//! scenario order, so a run is the same bit for bit on any number of threads.
//!
//! A sample forks six times, 60 to 900 µs of work each at 10 000
//! vehicles, so what a fork costs besides its work decides the speed-up:
//! [`pool`] keeps each thread on its own core and [`awake`] keeps the helpers
//! from sleeping between a sample's forks.

/// Fewest vehicles worth spreading: below this, handing pieces to threads costs
/// more than it saves, and everything runs on the calling thread.
pub const SPREAD_FROM_VEHICLES: usize = 4096;

/// Vehicles per piece handed to a thread.
///
/// Every spread pass caps its pieces at this (`with_max_len`): rayon's
/// adaptive splitter would otherwise hand out pieces of about N / (4 ·
/// threads) vehicles, and a pass ends only when its last piece does, so one
/// thread finished waiting for the other's quarter of the swarm.
pub(crate) const PIECE_VEHICLES: usize = 128;

/// Whether `n` vehicles are spread over the pool's threads.
pub(crate) fn worth_it(n: usize) -> bool {
    n >= SPREAD_FROM_VEHICLES && rayon::current_num_threads() > 1
}

/// Vehicles per piece of a pass over `n` vehicles: [`PIECE_VEHICLES`] when
/// they are spread, else all of them in one piece.
pub(crate) fn piece_len(n: usize) -> usize {
    if worth_it(n) {
        PIECE_VEHICLES
    } else {
        n.max(1)
    }
}

/// The one way a pass over the vehicles runs: `work` on every piece, the
/// results in piece order; one piece runs on this thread, more are spread
/// over the current pool's threads one piece a task. Each vehicle's work
/// depends on its own state only, so the bits are the same either way.
pub(crate) fn run_pieces<P: Send, R: Send>(
    pieces: Vec<P>,
    work: impl Fn(P) -> R + Sync + Send,
) -> Vec<R> {
    if pieces.len() <= 1 {
        return pieces.into_iter().map(work).collect();
    }
    use rayon::prelude::*;
    pieces.into_par_iter().with_max_len(1).map(work).collect()
}

/// A pool of `threads` threads (0: one per core): everything a closure it
/// [installs](rayon::ThreadPool::install) spreads goes over those threads.
///
/// When the threads are as many as the cores this process may run on (the
/// default), thread i stays on the i-th of those cores: left to itself, the
/// kernel here now and then ran both of a two-thread pool's threads on one
/// core for a whole run. With fewer threads than cores nothing is pinned, so
/// other work on the machine keeps its choice of cores.
pub fn pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    let cores = allowed_cores();
    let threads = if threads == 0 {
        cores.len().max(1)
    } else {
        threads
    };
    let pin = (cores.len() == threads).then_some(cores);
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("sim-{i}"))
        .start_handler(move |i| {
            if let Some(&core) = pin.as_ref().and_then(|c| c.get(i)) {
                pin_to(core);
            }
        })
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} threads: {e}"))
}

/// The cores this process may run on, in order (none if the kernel does not say).
fn allowed_cores() -> Vec<usize> {
    use nix::sched::{CpuSet, sched_getaffinity};
    match sched_getaffinity(nix::unistd::Pid::from_raw(0)) {
        Ok(set) => (0..CpuSet::count())
            .filter(|&c| set.is_set(c).unwrap_or(false))
            .collect(),
        Err(e) => {
            tracing::warn!("cannot read the cores this process may use ({e}): threads not pinned");
            Vec::new()
        }
    }
}

/// Keeps the calling thread on `core` (a warning, and no pinning, if the kernel refuses).
fn pin_to(core: usize) {
    use nix::sched::{CpuSet, sched_setaffinity};
    let mut set = CpuSet::new();
    let pinned = set
        .set(core)
        .and_then(|()| sched_setaffinity(nix::unistd::Pid::from_raw(0), &set));
    if let Err(e) = pinned {
        tracing::warn!("cannot keep a simulation thread on core {core} ({e}): left unpinned");
    }
}

/// Runs `f` on a new [`pool`] of `threads` threads (the tests' way of
/// comparing thread counts; `sim` and `bench sim` keep their pools).
#[cfg(test)]
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> anyhow::Result<T> {
    Ok(pool(threads)?.install(f))
}

/// How long a thread kept [`awake`] looks for work before it lets rayon put it
/// to sleep (while `f` writes records, say).
pub const AWAKE_IDLE: std::time::Duration = std::time::Duration::from_micros(200);

/// Runs `f` on this thread (a thread of the current pool) while the pool's
/// other threads stay awake: each runs the pool's work as it comes and spins
/// in between rather than sleeping, until `f` returns or it has found no
/// work for [`AWAKE_IDLE`].
///
/// Rayon puts a thread that finds no work to sleep after 33 rounds of looking
/// (a few µs), and waking it again cost about 85 µs here (a virtual core
/// sleeping behind it). A sample forks six times with serial gaps of a few
/// µs between, so without this its helpers fell asleep in most gaps and
/// joined each next fork late: one or two sleeps a sample at 10 000
/// vehicles. Between looks for work the helper pauses 16 times: looking
/// without pause slowed the thread it steals from (1.84–1.87× at 10 000
/// against 1.90–1.91×), and yielding to the kernel instead handed the core to
/// any other process that wanted it in the middle of a sample.
pub fn awake<T>(f: impl FnOnce() -> T) -> T {
    use std::sync::atomic::{AtomicBool, Ordering};
    let (Some(owner), threads) = (rayon::current_thread_index(), rayon::current_num_threads())
    else {
        return f();
    };
    if threads < 2 {
        return f();
    }
    let done = AtomicBool::new(false);
    rayon::in_place_scope(|s| {
        for _ in 1..threads {
            s.spawn(|_| {
                // Taken by `f`'s own thread while it waited in a fork: looping
                // here would hold `f` up (below it on this stack) until the
                // loop found no work for AWAKE_IDLE.
                if rayon::current_thread_index() == Some(owner) {
                    return;
                }
                let mut last_work = std::time::Instant::now();
                while !done.load(Ordering::Acquire) {
                    if rayon::yield_now() == Some(rayon::Yield::Executed) {
                        last_work = std::time::Instant::now();
                    } else if last_work.elapsed() > AWAKE_IDLE {
                        return;
                    } else {
                        (0..16).for_each(|_| std::hint::spin_loop());
                    }
                }
            });
        }
        let out = f();
        done.store(true, Ordering::Release);
        out
    })
}

#[cfg(test)]
mod tests {
    use crate::Simulation;
    use crate::record::Recorder;
    use scentswarm_model::scenario::builtin;
    use scentswarm_records::Event;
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

    fn run(s: &scentswarm_model::scenario::Scenario, threads: usize) -> (Bits, String) {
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
    fn same_on_any_threads(s: &scentswarm_model::scenario::Scenario) -> Bits {
        let one = run(s, 1);
        assert!(!one.0.0.is_empty() && one.0.0.len() > 7 * s.vehicles.len());
        for threads in [2, 3] {
            let many = run(s, threads);
            assert!(many.0 == one.0, "{threads} threads changed the run");
            assert_eq!(many.1, one.1, "{threads} threads changed the metrics");
        }
        one.0
    }

    /// The cores each thread of `pool` may run on.
    fn cores_of_threads(pool: &rayon::ThreadPool) -> Vec<Vec<usize>> {
        pool.broadcast(|_| super::allowed_cores())
    }

    #[test]
    fn a_pool_of_every_core_keeps_each_thread_on_its_own_and_a_smaller_one_pins_none() {
        let cores = super::allowed_cores();
        assert!(
            !cores.is_empty(),
            "the kernel names the cores this process may use"
        );
        let all = super::pool(0).expect("pool");
        assert_eq!(all.current_num_threads(), cores.len());
        let each: Vec<Vec<usize>> = cores.iter().map(|&c| vec![c]).collect();
        assert_eq!(cores_of_threads(&all), each, "thread i on the i-th core");
        assert_eq!(
            cores_of_threads(&super::pool(cores.len()).expect("pool")),
            each
        );
        // More threads than cores: no thread is pinned.
        let more = super::pool(cores.len() + 1).expect("pool");
        assert_eq!(
            cores_of_threads(&more),
            vec![cores.clone(); cores.len() + 1]
        );
        // This thread was never pinned by the pools.
        assert_eq!(super::allowed_cores(), cores);
    }

    #[test]
    fn awake_runs_the_work_it_is_given_and_ends_on_any_pool() {
        use rayon::prelude::*;
        let sum = |n: u32| {
            (0..n)
                .into_par_iter()
                .with_max_len(64)
                .map(u64::from)
                .sum::<u64>()
        };
        // Outside any pool it is the call itself.
        assert_eq!(super::awake(|| sum(10_000)), 49_995_000);
        for threads in [1, 2, 3] {
            let out = super::with_threads(threads, || {
                let forks = super::awake(|| (0..20).map(|k| sum(1000 * k)).sum::<u64>());
                // Longer than the helpers look for work: they stop on their own.
                let idle = super::awake(|| {
                    std::thread::sleep(10 * super::AWAKE_IDLE);
                    7
                });
                // Nested, and within a fork.
                let nested = super::awake(|| {
                    (0..4u32)
                        .into_par_iter()
                        .map(|k| super::awake(|| sum(100 * k)))
                        .sum::<u64>()
                });
                (forks, idle, nested)
            })
            .expect("pool");
            let forks = (0..20u64)
                .map(|k| (1000 * k) * (1000 * k).saturating_sub(1) / 2)
                .sum();
            assert_eq!(out, (forks, 7, 4950 + 19_900 + 44_850), "{threads} threads");
        }
    }

    #[test]
    fn a_run_spread_over_threads_is_the_one_thread_run_bit_for_bit() {
        // Crowded enough that neighbours, close pairs and contacts all occur,
        // and not a whole number of chunks.
        let mut s = builtin::random(super::SPREAD_FROM_VEHICLES as u32 + 1500).expect("scenario");
        s.duration_s = 6.0;
        same_on_any_threads(&s);
    }

    /// The in-process controllers answering one step after another: sensing,
    /// then every answer, then the hold (no one-pass sample).
    struct Stepwise(crate::inprocess::InProcess);

    impl crate::stepper::Boundary for Stepwise {
        fn begin(&mut self, k: u64, t: f64, events: &mut Vec<Event>) {
            self.0.begin(k, t, events);
        }
        fn exchange(
            &mut self,
            world: &mut crate::engine::World,
            _: u64,
            _: f64,
            a: &mut [crate::failsafe::Arrival],
            events: &mut Vec<Event>,
        ) -> crate::stepper::Exchange {
            let measurements = world.sense().to_vec();
            self.0.answer_each(&measurements, a);
            world.apply(a, &mut |e| events.push(e));
            crate::stepper::Exchange::Applied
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
        use scentswarm_model::controller::ControllerKind;
        let mut s = builtin::random(super::SPREAD_FROM_VEHICLES as u32 + 900).expect("scenario");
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
        use scentswarm_model::faults::{Effect, FaultSpec, Probability};
        use scentswarm_model::scenario::FailsafePolicy;
        let mut s = builtin::random(super::SPREAD_FROM_VEHICLES as u32 + 700).expect("scenario");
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
