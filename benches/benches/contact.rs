//! Criterion benchmarks: flexibility kernel build and contact solves at the default
//! grid (window +/-0.4 rad, R dphi <= 2 mm, n_max = 100) for the paper's tire at 4 kN.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tirering_core::Tire;
use tirering_core::contact::{
    ContactOptions, ContactState, Control, Prepared, Road, RollingRadius, Speed, solve_contact,
};
use tirering_core::flexibility::{Grid, Kernel};

fn benches(c: &mut Criterion) {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let grid = Grid::window(opts.window, opts.node_spacing, tire.r).unwrap();
    let omega = 120.0 / 3.6 / 0.3265;

    c.bench_function("kernel_build_n0_100_129nodes", |b| {
        b.iter(|| Kernel::build(black_box(&tire), omega, &grid, 0, 100).unwrap())
    });

    let nominal = solve_contact(
        &tire,
        Control::Load(4000.0),
        RollingRadius::Solve,
        Speed::Omega(omega),
        &opts,
    )
    .unwrap();
    let prepared = Prepared::new(&tire, omega, 0, &opts).unwrap();
    let problem = prepared.problem(tire.r);
    let road = Road::new(nominal.loaded_radius, nominal.effective_radius, None);
    c.bench_function("contact_newton_cold_4kN", |b| {
        b.iter(|| {
            let mut state = ContactState::undeformed(grid.len);
            problem
                .solve(
                    black_box(&road),
                    &mut state,
                    opts.method,
                    opts.tol,
                    opts.max_iterations,
                )
                .unwrap()
        })
    });
    let mut warm = ContactState::undeformed(grid.len);
    problem
        .solve(&road, &mut warm, opts.method, opts.tol, opts.max_iterations)
        .unwrap();
    let nudged = Road {
        distance: road.distance + 1e-5,
        ..road
    };
    c.bench_function("contact_newton_warm_4kN", |b| {
        b.iter(|| {
            let mut state = warm.clone();
            problem
                .solve(
                    black_box(&nudged),
                    &mut state,
                    opts.method,
                    opts.tol,
                    opts.max_iterations,
                )
                .unwrap()
        })
    });
    c.bench_function("solve_contact_load_control_4kN_120kmh", |b| {
        b.iter(|| {
            solve_contact(
                black_box(&tire),
                Control::Load(4000.0),
                RollingRadius::Solve,
                Speed::Linear(120.0 / 3.6),
                &opts,
            )
            .unwrap()
        })
    });
    // a heavy load, where the undeformed ring's overlap covers the whole window
    c.bench_function("solve_contact_load_control_6500N_120kmh", |b| {
        b.iter(|| {
            solve_contact(
                black_box(&tire),
                Control::Load(6500.0),
                RollingRadius::Solve,
                Speed::Linear(120.0 / 3.6),
                &opts,
            )
            .unwrap()
        })
    });
    c.bench_function("solve_contact_load_control_4kN", |b| {
        b.iter(|| {
            solve_contact(
                black_box(&tire),
                Control::Load(4000.0),
                RollingRadius::Solve,
                Speed::Omega(omega),
                &opts,
            )
            .unwrap()
        })
    });
}

criterion_group! {
    name = contact;
    config = Criterion::default().sample_size(30);
    targets = benches
}
criterion_main!(contact);
