use wetfoam::harness::{princen, theory};
fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    for &t in &princen::THETAS_DEG {
        let th = t.to_radians();
        let pm = princen::phim_from_film(t);
        println!("theta {t}: phim {:?} err {:e}", pm, pm.map_or(f64::NAN, |p| p.phi - theory::phim(th)));
        if let Some(pm) = pm {
            let p = princen::phi0_from_pressure(t, pm.phi);
            let e = princen::phi0_from_energy(t, pm.phi);
            println!("   phi0(Pi) {:?} err {:e}; phi0(E) {:?} err {:e}", p, p.map_or(f64::NAN, |p| p.phi - theory::phi0(th)), e, e.map_or(f64::NAN, |p| p.phi - theory::phi0(th)));
        }
    }
}
