//! Criterion benchmarks of the rolling model at 120 km/h, 4 kN: the coupled static
//! setup, and a run with 0.2 mm run-out and a 15 g unbalance (reported per step by
//! dividing by the steps of the run, which the bench prints once).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::linear::LinearModel;
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{RollingOptions, Setup, simulate};

fn benches(c: &mut Criterion) {
    let tire = Tire::paper_205_55r16();
    let opts = ContactOptions::default();
    let speed = 120.0 / 3.6;
    c.bench_function("rolling_setup_120kmh", |b| {
        b.iter(|| Setup::new(black_box(&tire), 4000.0, speed, &opts).unwrap())
    });
    let setup = Setup::new(&tire, 4000.0, speed, &opts).unwrap();
    c.bench_function("linear_model_120kmh", |b| {
        b.iter(|| LinearModel::new(black_box(&setup), 10).unwrap())
    });
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 0.2e-3, 0.0),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 0.0,
            radius: None,
            lateral_offset: 0.0,
        }),
        ..NonUniformity::uniform()
    };
    let ro = RollingOptions::default();
    let probe = simulate(&setup, &nu, &ro).unwrap();
    eprintln!(
        "rolling run: {} revolutions x {} steps = {} steps",
        probe.revolutions,
        probe.steps_per_rev,
        probe.revolutions * probe.steps_per_rev
    );
    let mut group = c.benchmark_group("rolling");
    group.sample_size(10);
    group.bench_function("simulate_to_steady_120kmh", |b| {
        b.iter(|| simulate(black_box(&setup), &nu, &ro).unwrap())
    });
    // the fast solver's steady-state answer for a design it has not seen: coupled
    // setup, linear model and one response
    group.bench_function("steady_harmonics_unseen_design_120kmh", |b| {
        b.iter(|| {
            let s = Setup::new(black_box(&tire), 4000.0, speed, &opts).unwrap();
            LinearModel::new(&s, 10).unwrap().response(&nu).unwrap()
        })
    });
    group.finish();
}

criterion_group!(rolling, benches);
criterion_main!(rolling);
