//! A prepared contact problem: the grid, the flexibility kernel for one spin speed and
//! the tread, owned together, and the [`ContactProblem`] view every solve works on.

use super::ContactOptions;
use super::newton::ContactProblem;
use super::tread::Tread;
use crate::error::Result;
use crate::flexibility::{Grid, Kernel};
use crate::machine::Machine;
use crate::params::Tire;

/// A prepared problem: grid, kernel and tread for one tire, speed and machine.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Grid of nodes.
    pub grid: Grid,
    /// Flexibility kernel (built for the signed spin: omega < 0 in reverse).
    pub kernel: Kernel,
    /// Tread per node.
    pub tread: Tread,
    /// The machine (drum radius, direction).
    pub machine: Machine,
}

impl Prepared {
    /// Build grid, kernel (modes `n_min..=n_max`) and uniform tread for the spin speed
    /// `omega >= 0` (rad/s) turning in the direction of `opts.machine`.
    pub fn new(tire: &Tire, omega: f64, n_min: usize, opts: &ContactOptions) -> Result<Prepared> {
        let (grid, tread) = Self::layout(tire, opts)?;
        Self::with_layout(tire, omega, n_min, opts, grid, tread)
    }

    /// Validate the tire and options and lay out the grid and the uniform tread (all of
    /// [`Prepared::new`] but the kernel).
    pub(crate) fn layout(tire: &Tire, opts: &ContactOptions) -> Result<(Grid, Tread)> {
        tire.validate()?;
        opts.validate()?;
        opts.machine.validate(tire, opts.window)?;
        let grid = Grid::window(opts.window, opts.node_spacing, tire.r)?;
        let tread = Tread::uniform(tire, &grid, opts.tread_moment);
        Ok((grid, tread))
    }

    /// [`Prepared::new`] on a laid-out grid and tread: the kernel for `omega >= 0`.
    pub(crate) fn with_layout(
        tire: &Tire,
        omega: f64,
        n_min: usize,
        opts: &ContactOptions,
        grid: Grid,
        tread: Tread,
    ) -> Result<Prepared> {
        let kernel = Kernel::build(
            tire,
            opts.machine.direction.sign() * omega,
            &grid,
            n_min,
            opts.n_max,
        )?;
        Ok(Prepared {
            grid,
            kernel,
            tread,
            machine: opts.machine,
        })
    }

    /// Rebuild the kernel for a new spin speed `omega >= 0` (same grid, machine).
    pub fn set_speed(&mut self, tire: &Tire, omega: f64, n_min: usize, n_max: usize) -> Result<()> {
        self.kernel = Kernel::build(
            tire,
            self.machine.direction.sign() * omega,
            &self.grid,
            n_min,
            n_max,
        )?;
        Ok(())
    }

    /// The problem view.
    pub fn problem(&self, radius: f64) -> ContactProblem<'_> {
        ContactProblem {
            kernel: &self.kernel,
            grid: &self.grid,
            tread: &self.tread,
            radius,
            machine: self.machine,
        }
    }
}
