//! No heap allocation in an integrator step or a right-hand-side call, in
//! either formulation (issue 6), counted by a global allocator.
//!
//! The counter is per thread, so tests running in parallel in this binary
//! do not disturb each other's counts.

mod common;

use snake_core::integrate::OdeSystem;
use snake_core::{Formulation, Simulation, SnakeModel};
use snake_scenario::Scenario;

#[global_allocator]
static GLOBAL: common::alloc::Counting = common::alloc::Counting;

use common::alloc::allocations_in;
use snake_scenario::{BatchFromScenario, FromScenario};

#[test]
fn the_counter_sees_an_allocation() {
    // The check below must be able to fail: a Vec of capacity 1 is counted.
    let (count, v) = allocations_in(|| std::hint::black_box(Vec::<f64>::with_capacity(1)));
    assert_eq!(count, 1);
    drop(v);
    let (count, _) = allocations_in(|| std::hint::black_box(1.0f64).sin());
    assert_eq!(count, 0);
}

fn scenario(links: usize, form: &str) -> Scenario {
    Scenario::paper()
        .with_override_str(&format!("robot.links={links}"), "test")
        .unwrap()
        .with_override_str(&format!("solver.dynamics={form}"), "test")
        .unwrap()
}

/// The allocations in 10 right-hand-side calls of `model` (of `links`
/// links) at a fixed bent, turning state, and the derivative of the last.
fn rhs_allocations(model: &mut SnakeModel, links: usize) -> (u64, Vec<f64>) {
    let n = links;
    let mut state = vec![0.0; 2 * n + 4];
    for i in 0..n {
        state[i] = 0.4 * (i as f64).sin();
        state[n + 2 + i] = 0.3 * (i as f64).cos();
    }
    let mut dydt = vec![0.0; 2 * n + 4];
    let (count, _) = allocations_in(|| {
        for k in 0..10 {
            model.rhs(0.1 * k as f64, &state, &mut dydt);
        }
    });
    (count, dydt)
}

#[test]
fn a_right_hand_side_call_does_not_allocate() {
    // "banded-tiny-j": links of inertia ratio 1e4, where the banded form
    // solves its augmented system.
    for form in ["reduced", "banded", "banded-tiny-j"] {
        for links in [2usize, 5, 33, 200] {
            let mut model = match form {
                "banded-tiny-j" => scenario(links, "banded")
                    .with_override_str("robot.inertia=1.96e-6", "test")
                    .unwrap()
                    .to_valid("test")
                    .unwrap()
                    .build_model(),
                _ => scenario(links, form)
                    .to_valid("test")
                    .unwrap()
                    .build_model(),
            };
            let expected = if form.starts_with("banded") {
                Formulation::Banded
            } else {
                Formulation::Reduced
            };
            assert_eq!(model.formulation(), expected);
            let (count, dydt) = rhs_allocations(&mut model, links);
            assert_eq!(
                count, 0,
                "{form}, n = {links}: {count} allocations in 10 RHS calls"
            );
            assert!(dydt.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn an_integrator_step_does_not_allocate() {
    for form in ["reduced", "banded"] {
        for links in [5usize, 50] {
            let mut sim =
                Simulation::from_scenario(&scenario(links, form).to_valid("test").unwrap())
                    .unwrap();
            // The first step too (initial derivative and step selection).
            let (count, _) = allocations_in(|| {
                for _ in 0..200 {
                    sim.step().unwrap();
                }
            });
            assert_eq!(
                count, 0,
                "{form}, n = {links}: {count} allocations in 200 steps"
            );
            let (count, _) = allocations_in(|| {
                sim.advance_to(sim.time() + 1.0).unwrap();
                sim.observe().px
            });
            assert_eq!(
                count, 0,
                "{form}, n = {links}: advance_to/observe allocated"
            );
        }
    }
}

/// Every option of the book model (friction models, eel-like gait,
/// feedback linearisation, torque limits, a moved start) in both forms:
/// no allocation in a right-hand side call or an integrator step.
#[test]
fn the_book_model_options_do_not_allocate() {
    let options: &[&[&str]] = &[
        &["friction.model=coulomb"],
        &[
            "friction.model=viscous_coulomb",
            "friction.link_torque=false",
        ],
        &["gait.kind=eel_like", "gait.applied_to=joints"],
        &[
            "controller.kind=feedback_linearizing",
            "controller.kp=20",
            "controller.kd=5",
        ],
        &[
            "controller.kind=feedback_linearizing",
            "friction.model=coulomb",
            "gait.kind=eel_like",
            "controller.max_torque=0.5",
        ],
        &[
            "controller.max_torque=0.2",
            "initial.px=1",
            "initial.heading_deg=45",
        ],
        &["controller.kind=external", "controller.max_torque=0.2"],
    ];
    for set in options {
        for form in ["reduced", "banded"] {
            for links in [2usize, 5, 40] {
                let s = scenario(links, form)
                    .with_overrides_str(set, "test")
                    .unwrap();
                let mut model = s.to_valid("test").unwrap().build_model();
                let (count, dydt) = rhs_allocations(&mut model, links);
                assert_eq!(count, 0, "{set:?}, {form}, n = {links}: RHS allocated");
                assert!(dydt.iter().all(|v| v.is_finite()));
                let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
                let (count, _) = allocations_in(|| {
                    for _ in 0..100 {
                        sim.step().unwrap();
                    }
                    sim.observe().power + sim.observe().absolute_power
                });
                assert_eq!(count, 0, "{set:?}, {form}, n = {links}: a step allocated");
            }
        }
    }
}

/// The stiff method with the model's analytic Jacobian (up to
/// `ANALYTIC_JACOBIAN_MAX_LINKS` links; finite differences above, and for
/// feedback linearisation): no allocation in a step, nor in a Jacobian
/// evaluated directly.
#[test]
fn a_stiff_step_with_the_analytic_jacobian_does_not_allocate() {
    let options: &[&[&str]] = &[
        &[],
        &["friction.model=coulomb", "controller.max_torque=0.5"],
        &[
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[0.0, 0.0], [3.0, 1.0]]",
            "controller.kind=pd_reference_rate",
        ],
        &[
            "controller.kind=feedback_linearizing",
            "controller.kp=20",
            "controller.kd=5",
        ],
    ];
    for set in options {
        for form in ["reduced", "banded"] {
            for links in [5usize, 20, 50] {
                let s = scenario(links, form)
                    .with_overrides_str(set, "test")
                    .unwrap()
                    .with_override_str("solver.method=stiff", "test")
                    .unwrap();
                let mut model = s.to_valid("test").unwrap().build_model();
                let n = links;
                let dim = 2 * n + 4;
                let mut state = vec![0.0; dim];
                for i in 0..n {
                    state[i] = 0.4 * (i as f64).sin();
                    state[n + 2 + i] = 0.3 * (i as f64).cos();
                }
                let mut dydt = vec![0.0; dim];
                model.rhs(0.3, &state, &mut dydt);
                let (mut jac, mut dfdt) = (vec![0.0; dim * (n + 2)], vec![0.0; dim]);
                let (count, analytic) = allocations_in(|| {
                    model.jacobian(0.3, &state, &dydt, n + 2, &mut jac, &mut dfdt)
                });
                assert_eq!(
                    count, 0,
                    "{set:?}, {form}, n = {links}: a Jacobian allocated"
                );
                let covered = links <= snake_core::jacobian::ANALYTIC_JACOBIAN_MAX_LINKS
                    && !model.controller().is_model_based();
                assert_eq!(analytic, covered, "{set:?}, {form}, n = {links}");
                let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
                let (count, _) = allocations_in(|| {
                    for _ in 0..30 {
                        sim.step().unwrap();
                    }
                    sim.observe().power
                });
                assert_eq!(
                    count, 0,
                    "{set:?}, {form}, n = {links}: a stiff step allocated"
                );
                assert!(sim.stats().jacobian_evaluations > 0);
            }
        }
    }
}

/// The stiff method and `"auto"` in both forms, at sizes with the
/// Rosenbrock step's compile-time specialised linear algebra (5 links,
/// m = 7) and without it (12 links, m = 14): no allocation in a step,
/// a rejected retry or the dense output.
#[test]
fn a_stiff_step_does_not_allocate() {
    for method in ["stiff", "auto"] {
        for form in ["reduced", "banded"] {
            for links in [5usize, 12] {
                let scenario = scenario(links, form)
                    .with_override_str(&format!("solver.method={method}"), "test")
                    .unwrap();
                let mut sim =
                    Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
                let (count, _) = allocations_in(|| {
                    for _ in 0..100 {
                        sim.step().unwrap();
                    }
                    sim.advance_to(sim.time() + 0.5).unwrap();
                    sim.observe().px
                });
                assert_eq!(
                    count, 0,
                    "{method}, {form}, n = {links}: {count} allocations"
                );
            }
        }
    }
}

/// A run with metrics allocates only when it starts (the accumulator),
/// never per step: a run over 30 s allocates as often as one over 3 s,
/// with path following and `stop_at_end` (the per-period history of the
/// early-end rule) and without.
/// The paper scenario with `sets` and the duration `duration` (s), and
/// its metrics window over the last gait period.
fn paper_with(
    sets: &[&str],
    duration: f64,
) -> (snake_scenario::ValidScenario, snake_core::MetricsWindow) {
    let mut all = sets.to_vec();
    let d = format!("simulation.duration={duration}");
    all.push(&d);
    let s = Scenario::paper()
        .with_overrides_str(&all, "test")
        .unwrap()
        .to_valid("test")
        .unwrap();
    let window = snake_scenario::run::metrics_window(&s, 0.0, Some(1)).unwrap();
    (s, window)
}

#[test]
fn a_run_with_metrics_allocates_only_at_its_start() {
    struct Discard;
    impl snake_core::SampleSink for Discard {
        type Error = std::convert::Infallible;
        fn sample(&mut self, _: &snake_core::Observation) -> Result<(), Self::Error> {
            Ok(())
        }
        fn discards_samples(&self) -> bool {
            true
        }
    }
    for sets in [
        &[][..],
        &[
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[0,0],[1,0],[1,1],[30,1]]",
            "guidance.stop_at_end=true",
        ][..],
    ] {
        let count = |duration: f64| {
            let (s, window) = paper_with(sets, duration);
            let times = s.output_times();
            let mut sim = Simulation::from_scenario(&s).unwrap();
            let (count, report) =
                allocations_in(|| sim.run(&times, Some(window), &mut Discard).unwrap());
            assert!(report.metrics.is_some());
            count
        };
        assert_eq!(count(3.0), count(30.0), "{sets:?}");
    }
}

/// The world (pegs from a lattice, a wall, a slope, friction patches)
/// allocates nothing in a right-hand side, in either formulation and with
/// every controller, nor in an integrator step with its events.
#[test]
fn the_world_does_not_allocate() {
    let world = r#"
[friction]
model = "viscous_coulomb"
[obstacles.lattice]
spacing = 0.3
radius = 0.05
x = [-3.0, 3.0]
y = [-3.15, 3.15]
stagger = true
[[obstacle]]
center = [0.2, 0.16]
radius = 0.1
[[wall]]
point = [0.0, -0.5]
normal = [0.0, 1.0]
[contact]
friction = 0.3
[terrain]
slope_deg = 5.0
downhill_deg = 30.0
[[terrain.patch]]
shape = "circle"
center = [0.3, 0.0]
radius = 0.2
model = "viscous"
[[terrain.patch]]
shape = "half_plane"
point = [0.0, 0.0]
normal = [1.0, 1.0]
mu_n = 0.9
"#;
    let base = Scenario::from_toml_str(world, "world").unwrap();
    for form in ["reduced", "banded"] {
        for controller in ["pd", "feedback_linearizing"] {
            let s = base
                .with_override_str(&format!("solver.dynamics={form}"), "test")
                .unwrap()
                .with_override_str(&format!("controller.kind={controller}"), "test")
                .unwrap();
            let valid = s.to_valid("test").unwrap();
            let mut model = valid.build_model();
            let n = s.robot.links as usize;
            let mut state = s.initial_state(&model);
            for i in 0..n {
                state[i] = 0.4 * (i as f64).sin();
                state[n + 2 + i] = 0.3 * (i as f64).cos();
            }
            let mut dydt = vec![0.0; 2 * n + 4];
            let mut g = vec![0.0; model.event_count()];
            let (count, _) = allocations_in(|| {
                for k in 0..10 {
                    model.rhs(0.1 * k as f64, &state, &mut dydt);
                    model.event_values(0.1 * k as f64, &state, &mut g);
                }
            });
            assert_eq!(count, 0, "{form}, {controller}: {count} allocations");
            assert!(dydt.iter().all(|v| v.is_finite()));
            assert!(
                model.world().unwrap().touching(),
                "the test state touches nothing"
            );
            let mut sim = Simulation::from_scenario(&valid).unwrap();
            sim.advance_to(0.5).unwrap();
            let (count, _) = allocations_in(|| {
                for _ in 0..20 {
                    sim.step().unwrap();
                }
            });
            assert_eq!(
                count, 0,
                "{form}, {controller}: {count} allocations in 20 steps"
            );
        }
    }
}

/// The actuator, joint-limit, ramp and ILOS options (issue 31; the
/// auxiliary states of the lag and ILOS lengthen the state) in both forms
/// and with the stiff method (the analytic Jacobian, except with feedback
/// linearisation: finite differences): no allocation in a right-hand
/// side, a step or a run with its whole-run metrics.
#[test]
fn the_actuator_and_joint_options_do_not_allocate() {
    let options: &[&[&str]] = &[
        &[
            "actuator.stall_torque=0.3",
            "actuator.no_load_speed=3",
            "actuator.max_power=0.2",
        ],
        &["actuator.time_constant=0.005", "controller.max_torque=0.4"],
        &["joints.max_angle_deg=20"],
        &["gait.ramp_time=2"],
        &[
            "gait.applied_to=joints",
            "guidance.kind=integral_path",
            "guidance.waypoints=[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]",
            "actuator.time_constant=0.005",
        ],
        &[
            "controller.kind=feedback_linearizing",
            "controller.kp=20",
            "controller.kd=5",
            "joints.max_angle_deg=15",
            "actuator.stall_torque=0.5",
        ],
        &["controller.kind=external", "actuator.time_constant=0.01"],
    ];
    for set in options {
        for (form, method) in [
            ("reduced", "dopri5"),
            ("banded", "dopri5"),
            ("reduced", "stiff"),
            ("banded", "stiff"),
        ] {
            let s = scenario(5, form)
                .with_overrides_str(set, "test")
                .unwrap()
                .with_override_str(&format!("solver.method={method}"), "test")
                .unwrap();
            let valid = s.to_valid("test").unwrap();
            let mut model = valid.build_model();
            let mut state = valid.initial_state(&model);
            for (i, v) in state.iter_mut().enumerate() {
                *v += 0.1 * (i as f64).sin();
            }
            let mut dydt = vec![0.0; state.len()];
            let (count, _) = allocations_in(|| {
                for k in 0..10 {
                    model.rhs(0.1 * k as f64, &state, &mut dydt);
                }
            });
            assert_eq!(count, 0, "{set:?}, {form}: RHS allocated");
            assert!(dydt.iter().all(|v| v.is_finite()), "{set:?}");
            let mut sim = Simulation::from_scenario(&valid).unwrap();
            let (count, _) = allocations_in(|| {
                for _ in 0..100 {
                    sim.step().unwrap();
                }
                sim.observe().power
            });
            assert_eq!(count, 0, "{set:?}, {form}, {method}: a step allocated");
            if method == "stiff" {
                assert!(sim.stats().jacobian_evaluations > 0, "{set:?}");
            }
        }
    }
}

/// The batched stepper allocates per case (its lanes' models and
/// accumulators, and each result), never per step: a batch of 3-s runs
/// allocates as often as one of 30-s runs. The batch mixes lanes on their
/// own scalar right-hand side (the reduced form, Coulomb friction) with
/// lanes on the lane right-hand side (libm's and the polynomial sin and
/// cos, both PD laws, a torque limit).
#[test]
fn a_batch_step_does_not_allocate() {
    use snake_core::batch::{BatchCase, LaneTrig};
    use snake_study::lanes::run_batch_with_width;
    let count = |duration: f64| {
        let case = |sets: &[&str], trig: LaneTrig| {
            let (s, window) = paper_with(sets, duration);
            BatchCase::from_scenario(&s, Some(window))
                .unwrap()
                .with_trig(trig)
        };
        let mut cases: Vec<BatchCase> = ["reduced", "banded"]
            .iter()
            .flat_map(|form| {
                ["viscous", "viscous_coulomb"].map(|friction| {
                    case(
                        &[
                            &format!("solver.dynamics=\"{form}\""),
                            &format!("friction.model=\"{friction}\""),
                        ],
                        LaneTrig::Libm,
                    )
                })
            })
            .collect();
        cases.push(case(&["solver.dynamics=\"banded\""], LaneTrig::Polynomial));
        cases.push(case(
            &[
                "controller.kind=\"pd_reference_rate\"",
                "controller.max_torque=0.5",
                "robot.links=7",
            ],
            LaneTrig::Polynomial,
        ));
        assert_eq!(cases.iter().filter(|c| c.lane_rhs().is_ok()).count(), 3);
        let mut queue = cases.into_iter().enumerate();
        let mut results = Vec::with_capacity(8);
        let (count, stats) = allocations_in(|| {
            run_batch_with_width(
                4,
                18,
                &mut || queue.next(),
                &mut |_, r| results.push(r),
                None,
            )
        });
        assert!(results.iter().all(|r| r.outcome.is_ok()));
        assert!(stats.lane_rhs_evaluations > 0);
        count
    };
    assert_eq!(count(3.0), count(30.0));
}

/// `"auto"` moving to Rodas5P on cost (a trial after 512 quiet
/// Dormand–Prince steps, kp = 1000 at rtol 1e-6): no allocation in a
/// step, the trial and the switch included.
#[test]
fn an_auto_trial_on_cost_does_not_allocate() {
    let s = Scenario::paper()
        .with_overrides_str(
            &[
                "controller.kp=1000",
                "solver.rtol=1e-6",
                "solver.method=auto",
            ],
            "test",
        )
        .unwrap();
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let (count, _) = allocations_in(|| {
        for _ in 0..2000 {
            sim.step().unwrap();
        }
    });
    assert!(sim.stats().method_switches >= 1, "{:?}", sim.stats());
    assert_eq!(count, 0, "{count} allocations in 2000 auto steps");
}
