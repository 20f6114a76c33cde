//! Profiling aid: simulate the paper's tire at 120 km/h with run-out and unbalance.
use tirering_core::Tire;
use tirering_core::contact::ContactOptions;
use tirering_core::nonuniformity::{Fourier, NonUniformity, Unbalance};
use tirering_core::rolling::{RollingOptions, Setup, simulate};
fn main() {
    let t = Tire::paper_205_55r16();
    let s = Setup::new(&t, 4000.0, 120.0 / 3.6, &ContactOptions::default()).unwrap();
    let nu = NonUniformity {
        runout: Fourier::harmonic(1, 0.2e-3, 0.0),
        unbalance: Some(Unbalance {
            mass: 0.015,
            angle: 0.0,
            radius: None,
        }),
        ..NonUniformity::uniform()
    };
    let t0 = std::time::Instant::now();
    let o = RollingOptions {
        steady_tol: 1e-4,
        max_revolutions: 70,
        ..RollingOptions::default()
    };
    let r = match simulate(&s, &nu, &o) {
        Ok(r) => r,
        Err(e) => {
            println!("{e}");
            let o = RollingOptions {
                steady_tol: 1e-6,
                max_revolutions: 70,
                ..RollingOptions::default()
            };
            simulate(&s, &nu, &o).unwrap()
        }
    };
    let steps = r.revolutions * r.steps_per_rev;
    println!(
        "{:?} per step, {} it/step, {} refreshes, {} revs",
        t0.elapsed() / steps as u32,
        r.iterations_per_step,
        r.refreshes,
        r.revolutions
    );
    println!(
        "fz H1 {:.6} fx H1 {:.6}",
        r.fz_harmonics.1[0].amplitude, r.fx_harmonics.1[0].amplitude
    );
    let n = r.steps_per_rev;
    for rev in 0..r.revolutions {
        let (_, h) =
            tirering_core::uniformity::harmonics(&r.history_fz[rev * n..(rev + 1) * n], n, 2);
        print!("{:.5} ", h[0].amplitude);
    }
    println!();
}
