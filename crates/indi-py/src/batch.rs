//! `indiquad._core.simulate_many`: many native-trajectory flights in parallel, in Rust, with
//! the GIL released.
//!
//! Every job is converted from Python first (under the GIL, with the same helpers and the same
//! steps as `_core.simulate`), so each flight is bitwise the flight `simulate` flies for the
//! same arguments. Then the GIL is released and `workers` OS threads take jobs from a shared
//! atomic counter until none is left; the results are put back in job order and converted to
//! Python under the GIL again.
//!
//! ## Why `std::thread::scope` and not rayon
//! A flight is coarse work (milliseconds to seconds), so scheduling overhead is irrelevant and
//! a single atomic "next job" counter already balances flights of different lengths as well as
//! work stealing would. Scoped threads borrow the job list directly (no `Arc`, no `'static`
//! bound), the `workers` argument is exactly the number of threads (rayon would need a
//! dedicated `ThreadPool` per call to honour it, or would share the global pool with whatever
//! else the process runs), and it adds no dependency to the extension module.
use std::num::NonZeroUsize;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};

use indi_sim::{Flight, Metrics, Scenario, SimError};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::sim_error;
use crate::flight::{flight_to_dict, metrics_to_dict};
use crate::native::NativeTrajectory;
use crate::sim::scenario_from_py;

/// One flight, fully converted from Python.
struct Job {
    scenario: Scenario,
    /// A copy of the native trajectory.
    trajectory: NativeTrajectory<'static>,
    duration_s: Option<f64>,
    seed: u64,
}

/// What one job gave.
enum Outcome {
    /// The whole log.
    Flight(Box<Flight>),
    /// Only the metrics (`metrics_only`: flown by `indi_sim::Scenario::simulate_metrics`, which keeps no
    /// log at all, so a flight allocates nothing per step and a sweep's memory does not grow
    /// with flight length or count).
    Metrics(Metrics),
    /// The error `simulate` returned.
    Failed(SimError),
    /// The simulator panicked (a bug): the message.
    Panicked(String),
}

impl Job {
    /// The same conversion as `_core.simulate`.
    fn from_py(py: Python<'_>, index: usize, job: &Bound<'_, PyAny>) -> PyResult<Job> {
        type Args<'py> = (
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Option<f64>,
            u64,
            f64,
            Option<Bound<'py, PyDict>>,
        );
        let (trajectory, quad, gains, plant, duration_s, seed, rate_hz, options): Args<'_> =
            job.extract().map_err(|e| {
                PyTypeError::new_err(format!(
                    "jobs[{index}]: expected a tuple (trajectory, quad, gains, plant, duration_s, \
                     seed, rate_hz, options) as for _core.simulate ({e})"
                ))
            })?;
        let Some(native) = NativeTrajectory::of(&trajectory) else {
            return Err(PyTypeError::new_err(format!(
                "jobs[{index}]: simulate_many flies native trajectories only (indiquad.\
                 trajectories.Lissajous, Polynomial, Maneuver, Hover), got {}; fly Python \
                 trajectories with simulate",
                trajectory.get_type().name()?
            )));
        };
        Ok(Job {
            scenario: scenario_from_py(py, &quad, &gains, &plant, rate_hz, options.as_ref())?,
            trajectory: native.into_owned(),
            duration_s,
            seed,
        })
    }

    fn fly(&self, metrics_only: bool) -> Outcome {
        let (traj, d, seed) = (&self.trajectory, self.duration_s, self.seed);
        match catch_unwind(AssertUnwindSafe(|| {
            if metrics_only {
                self.scenario
                    .simulate_metrics(traj, d, seed)
                    .map(Outcome::Metrics)
            } else {
                self.scenario
                    .simulate(traj, d, seed)
                    .map(|f| Outcome::Flight(Box::new(f)))
            }
        })) {
            Ok(Ok(o)) => o,
            Ok(Err(e)) => Outcome::Failed(e),
            Err(p) => Outcome::Panicked(
                p.downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into()),
            ),
        }
    }
}

/// Flies every job on `workers` threads (the calling thread alone if 1); results in job order.
fn fly_all(jobs: &[Job], workers: usize, metrics_only: bool) -> Vec<Outcome> {
    let workers = workers.clamp(1, jobs.len().max(1));
    if workers == 1 {
        return jobs.iter().map(|j| j.fly(metrics_only)).collect();
    }
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<Outcome>> = (0..jobs.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(job) = jobs.get(i) else { break };
                        done.push((i, job.fly(metrics_only)));
                    }
                    done
                })
            })
            .collect();
        for h in handles {
            // `fly` catches panics, so a worker thread cannot panic; if it did, its jobs stay
            // empty and are reported below.
            if let Ok(done) = h.join() {
                for (i, o) in done {
                    slots[i] = Some(o);
                }
            }
        }
    });
    slots
        .into_iter()
        .map(|o| o.unwrap_or_else(|| Outcome::Panicked("worker thread lost".into())))
        .collect()
}

/// Flies `jobs` (a sequence of `_core.simulate` argument tuples
/// `(trajectory, quad, gains, plant, duration_s, seed, rate_hz, options)` with native
/// `Lissajous` or `Polynomial` trajectories) on `workers` threads (None: one per available CPU) with the GIL
/// released. Returns a list in job order: the flight log dict (as `_core.simulate` returns it),
/// or only its metrics dict with `metrics_only`, or the exception that `_core.simulate` would
/// have raised for that job (returned, not raised, so one failed flight does not lose the
/// others).
#[pyfunction]
#[pyo3(signature = (jobs, workers = None, metrics_only = false))]
pub fn simulate_many<'py>(
    py: Python<'py>,
    jobs: &Bound<'py, PyAny>,
    workers: Option<usize>,
    metrics_only: bool,
) -> PyResult<Bound<'py, PyList>> {
    let workers = match workers {
        Some(0) => return Err(PyValueError::new_err("workers: must be >= 1, got 0")),
        Some(w) => w,
        None => std::thread::available_parallelism().map_or(1, NonZeroUsize::get),
    };
    let mut parsed = Vec::new();
    for (i, j) in jobs.try_iter()?.enumerate() {
        parsed.push(Job::from_py(py, i, &j?)?);
    }
    let outcomes = py.detach(|| fly_all(&parsed, workers, metrics_only));
    let out = PyList::empty(py);
    for o in outcomes {
        let item = match o {
            Outcome::Flight(f) => flight_to_dict(py, *f)?.into_any(),
            Outcome::Metrics(m) => metrics_to_dict(py, &m)?.into_any(),
            Outcome::Failed(e) => sim_error(py, e).into_value(py).into_bound(py).into_any(),
            Outcome::Panicked(msg) => PyRuntimeError::new_err(format!("simulator panicked: {msg}"))
                .into_value(py)
                .into_bound(py)
                .into_any(),
        };
        out.append(item)?;
    }
    Ok(out)
}
