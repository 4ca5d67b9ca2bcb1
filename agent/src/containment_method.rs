//! placeholder
#[cfg(test)]
mod probe {
    use crate::containment::*;
    #[test]
    fn probe() {
        let f = Formation::thesis();
        for wm in [0.1, 0.3, 0.35] {
            let c = Clearance { radius_m: 0.15, separation_margin_m: 0.1, wall_margin_m: wm };
            let s = Scaling::new(&f, c, 0.05);
            println!("wm {wm}: min_lateral {} needed {}", s.limits().min_lateral(), s.limits().needed_width_m());
        }
        for p in f.rest_positions(&ScaleVector::ONE) { println!("{p:?}"); }
    }
}
