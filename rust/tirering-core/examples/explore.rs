use tirering_core::contact::ContactOptions;
use tirering_core::nonuniformity::*;
use tirering_core::rolling::*;
use tirering_core::Tire;
fn main() {
    let t = Tire::paper_205_55r16();
    for kmh in [10.0, 120.0] {
    let t0 = std::time::Instant::now();
    let s = Setup::new(&t, 4000.0, kmh / 3.6, &ContactOptions::default()).unwrap();
    println!("setup {:?}: omega {} Rl {} Re {} q0 {:?} F {:?}", t0.elapsed(), s.omega, s.loaded_radius, s.effective_radius, s.q0, s.contact_force);
    println!("jac {}", s.jacobian);
    let kt = s.tangent_vertical_stiffness().unwrap();
    println!("tangent stiffness {kt}");
    let mut nu = NonUniformity::uniform();
    nu.runout = Fourier::harmonic(1, 0.2e-3, 0.0);
    let o = RollingOptions::default();
    let t0 = std::time::Instant::now();
    let r = simulate(&s, &nu, &o).unwrap();
    let el = t0.elapsed();
    println!("sim {:?}: revs {} steady {} per_rev {} dt {} fmax {} it/step {} refreshes {} per-step {:?}", el, r.revolutions, r.first_analysed, r.steps_per_rev, r.dt, r.highest_mode_hz, r.iterations_per_step, r.refreshes, el / (r.revolutions * r.steps_per_rev) as u32);
    println!("fz mean {} H1 {:?} ratio to kt*Y {}", r.fz_harmonics.0, r.fz_harmonics.1[0], r.fz_harmonics.1[0].amplitude / (kt * 0.2e-3));
    println!("fx H1 {:?}", r.fx_harmonics.1[0]);
    let mut nu = NonUniformity::uniform();
    nu.unbalance = Some(Unbalance { mass: 0.015, angle: 0.0, radius: None });
    let r = simulate(&s, &nu, &o).unwrap();
    println!("unbalance: fz H1 {:?} fx H1 {:?} revs {}", r.fz_harmonics.1[0], r.fx_harmonics.1[0], r.revolutions);
    nu.counterbalance = true;
    let r = simulate(&s, &nu, &o).unwrap();
    println!("counterbalanced: fz H1 {:?} fx H1 {:?}", r.fz_harmonics.1[0], r.fx_harmonics.1[0]);
    }
}
