//! `Stepper::truncate_last_step`: the one contract of the trait, checked
//! for every stepper (Dormand–Prince, Rodas5P, the auto switch, the
//! method-dispatching `Integrator` of each method, and `WithEvents`).

mod common;

use common::ExpSin;
use snake_core::integrate::{
    AutoSwitch, DormandPrince, Integrator, Method, Rosenbrock, SolverError, SolverOptions, Stepper,
    WithEvents,
};

fn check<St: Stepper + Clone>(name: &str, mut s: St) {
    for _ in 0..4 {
        s.step(&mut ExpSin, None).unwrap();
    }
    let (a, b) = (s.t_previous(), s.t());
    assert!(b > a, "{name}");
    // At the end: nothing changes, the next step is the untouched one's.
    let mut untouched = s.clone();
    let stats = s.stats();
    let y = s.y().to_vec();
    s.truncate_last_step(b).unwrap();
    assert_eq!((s.t_previous(), s.t(), s.y()), (a, b, &y[..]), "{name}");
    assert_eq!(s.stats(), stats, "{name}");
    let mut next = s.clone();
    next.step(&mut ExpSin, None).unwrap();
    untouched.step(&mut ExpSin, None).unwrap();
    assert_eq!(
        next.y(),
        untouched.y(),
        "{name}: a no-op cut changed the next step"
    );
    assert_eq!(next.t(), untouched.t(), "{name}");
    // Outside: an error, nothing changed.
    for bad in [a, a - 1.0, b + 1.0, f64::NAN] {
        assert!(
            matches!(
                s.truncate_last_step(bad),
                Err(SolverError::OutsideLastStep { .. })
            ),
            "{name}: {bad}"
        );
        assert_eq!((s.t_previous(), s.t(), s.y()), (a, b, &y[..]), "{name}");
    }
    // Inside: the state becomes the continuous extension there, bit for
    // bit; the extension is unchanged on the shortened span.
    let cut = a + 0.6 * (b - a);
    let inside = a + 0.3 * (b - a);
    let (mut at_cut, mut at_inside) = ([0.0], [0.0]);
    s.interpolate(cut, &mut at_cut).unwrap();
    s.interpolate(inside, &mut at_inside).unwrap();
    s.truncate_last_step(cut).unwrap();
    assert_eq!((s.t_previous(), s.t()), (a, cut), "{name}");
    assert_eq!(s.y(), &at_cut, "{name}");
    let mut again = [0.0];
    s.interpolate(inside, &mut again).unwrap();
    assert_eq!(again, at_inside, "{name}");
    assert!(s.interpolate(b, &mut again).is_err(), "{name}");
    assert_eq!(s.stats().accepted_steps, stats.accepted_steps, "{name}");
    // Stepping on from the cut stays on the solution.
    while s.t() < 2.0 {
        s.step(&mut ExpSin, Some(2.0)).unwrap();
    }
    assert!((s.y()[0] - ExpSin::exact(2.0)).abs() < 1e-2, "{name}");
}

#[test]
fn every_stepper_truncates_by_the_one_contract() {
    let o = SolverOptions::default();
    let y0 = [1.0];
    check("dopri5", DormandPrince::new(&ExpSin, 0.0, &y0, o).unwrap());
    check("rodas5p", Rosenbrock::new(&ExpSin, 0.0, &y0, o).unwrap());
    check("auto", AutoSwitch::new(&ExpSin, 0.0, &y0, o).unwrap());
    for method in [Method::Dopri5, Method::Rodas5p, Method::Auto] {
        let integrator = Integrator::new(method, &ExpSin, 0.0, &y0, o).unwrap();
        check(method.name(), integrator.clone());
        check(
            &format!("events({})", method.name()),
            WithEvents::new(integrator, &ExpSin),
        );
    }
}
