//! The bounds of every size-like input (SPEC §8), and of the unbalance, in one place. Validators check
//! them before anything is allocated.

/// Smallest highest ring mode of a kernel or contact solve.
pub const MIN_N_MAX: usize = 8;
/// Largest highest ring mode of a kernel or contact solve.
pub const MAX_N_MAX: usize = 2000;
/// Largest mode number of a frequency or coefficient listing (which may start at 0).
pub const MAX_N_LISTING: usize = 2000;
/// Finest node spacing R dphi (m).
pub const MIN_NODE_SPACING: f64 = 1e-4;
/// Coarsest node spacing R dphi (m).
pub const MAX_NODE_SPACING: f64 = 5e-3;
/// Most nodes of a dense 3N x 3N flexibility matrix handed out whole (72 MB at 1000).
pub const MAX_DENSE_NODES: usize = 1000;
/// Smallest time step (s).
pub const MIN_DT: f64 = 1e-7;
/// Most time steps of one simulation (all revolutions).
pub const MAX_STEPS: usize = 10_000_000;
/// Most harmonics reported.
pub const MAX_HARMONICS: usize = 50;
/// Most orders of a linear model (internally a model may carry every order of a
/// sampled trace, e.g. to start time stepping on its periodic state).
pub const MAX_ORDERS: usize = 1000;
/// Most revolutions of one simulation (the analysed ones included).
pub const MAX_REVOLUTIONS: usize = 100_000;
/// Most iterations of one contact solve.
pub const MAX_ITERATIONS: usize = 10_000;
/// Most samples of one Monte-Carlo batch (a study runs many batches; ~400 B each).
pub const MAX_BATCH_SAMPLES: u64 = 1_000_000;
/// Most speeds of one Monte-Carlo batch.
pub const MAX_SPEEDS: usize = 1000;
/// Most threads of a Monte-Carlo batch's pool.
pub const MAX_THREADS: usize = 1024;
/// Most samples of a sampled run-out or stiffness trace.
pub const MAX_TRACE_SAMPLES: usize = 1_000_000;
/// Most (load, speed) points of one batch of coupled static states.
pub const MAX_STATIC_POINTS: usize = 1000;
/// Heaviest unbalance mass (kg): a balancing weight is grams; a value above this is
/// a unit mistake.
pub const MAX_UNBALANCE_MASS: f64 = 1.0;
/// Largest unbalance radius (m).
pub const MAX_UNBALANCE_RADIUS: f64 = 2.0;
