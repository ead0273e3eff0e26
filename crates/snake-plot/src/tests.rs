//! Unit tests of the figures' private parts (ticks, panels, guidance).

use super::*;

#[test]
fn tick_labels_are_short_and_clean() {
    assert_eq!(tick(0.0), "0");
    assert_eq!(tick(0.1 + 0.2), "0.3");
    assert_eq!(tick(-0.005), "-0.005");
    assert_eq!(tick(12.5), "12.5");
    assert_eq!(tick(20.0), "20");
    assert_eq!(tick(1e-7), "1.0e-7");
}

/// A snake heading towards −x (θ = π) and one heading +x: each
/// snapshot's label starts at its body's left edge, not off past it.
#[test]
fn snapshot_labels_stay_by_their_bodies() {
    let scenario = Scenario::paper();
    let n = scenario.robot.links as usize;
    let l = scenario.robot.half_length;
    let body = |t: f64, x0: f64, theta: f64| {
        let mut o = Observation::new(n);
        o.t = t;
        for i in 0..n {
            o.theta[i] = theta;
            o.x[i] = x0 + (2.0 * i as f64 + 1.0) * l * theta.cos();
            o.y[i] = 0.0;
        }
        o
    };
    let data = RunData {
        scenario,
        obs: vec![body(0.0, 0.0, 0.0), body(1.0, 0.0, std::f64::consts::PI)],
        metrics: None,
        stopped_at: None,
    };
    let grid = snapshots(&data, 2);
    let labels = &grid.panels[0].labels;
    assert_eq!(labels.len(), 2);
    let width = 2.0 * l * n as f64;
    // Heading +x the body spans [0, width], heading −x [−width, 0].
    // Each label starts on its body and runs over it: from a point in
    // the left half rightwards, or to a point in the right half.
    for (label, (lo, hi)) in labels.iter().zip([(0.0, width), (-width, 0.0)]) {
        let (x, right) = (label.0, label.3);
        assert!(
            x >= lo - 1e-12 && x <= hi + 1e-12,
            "{label:?} off [{lo}, {hi}]"
        );
        assert_eq!(right, x > 0.5 * (lo + hi), "{label:?}");
    }
    // The old rule (start at the tail, text to the right) fails the
    // second: its text ran from 0 off the body into empty space.
    assert!(labels[1].3 || labels[1].0 < -0.5 * width, "{:?}", labels[1]);
}

#[test]
fn float_noise_at_zero_is_the_zero_tick() {
    assert_eq!(axis_tick(-2.8e-17, 0.4), "0");
    assert_eq!(axis_tick(2.0e-17, 1.0), "0");
    // A small value on an axis as small is a real tick, not noise.
    assert_eq!(axis_tick(2.0e-7, 1.0e-6), "2.0e-7");
    assert_eq!(axis_tick(0.1, 0.4), "0.1");
}

/// A synthetic guided run: the CM 0.4 m left of an L-shaped path
/// (0,0)→(2,0)→(2,1.5), e and the segment as the path gives them.
fn guided_run(kind: &str) -> RunData {
    let scenario = Scenario::paper()
        .with_overrides_str(
            &[
                "gait.applied_to=\"joints\"",
                &format!("guidance.kind=\"{kind}\""),
                "guidance.waypoints=[[0,0],[2,0],[2,1.5]]",
                "simulation.duration=20",
            ],
            "test",
        )
        .unwrap();
    scenario.validate("test").unwrap();
    let n = scenario.robot.links as usize;
    let obs = (0..=200)
        .map(|k| {
            let t = 0.1 * k as f64;
            let mut o = Observation::new(n);
            o.t = t;
            // Along y = 0.4 to x = 1.6, then up x = 1.6 (left of both).
            let (px, py, segment) = if t <= 8.0 {
                (0.2 * t, 0.4, 0)
            } else {
                (1.6, 0.4 + 0.1 * (t - 8.0), 1)
            };
            o.px = px;
            o.py = py;
            o.heading = if segment == 0 { 0.0 } else { 1.5 };
            for i in 0..n {
                o.x[i] = px;
                o.y[i] = py;
                o.theta[i] = o.heading;
            }
            o.guidance = Some(GuidanceOutput {
                offset: 0.1,
                heading_ref: o.heading - 0.2,
                cross_track_error: 0.4,
                segment,
            });
            o.guidance_path = kind == "path";
            o
        })
        .collect();
    RunData {
        scenario,
        obs,
        metrics: None,
        stopped_at: None,
    }
}

/// Draws one panel at 900×600 and returns its pixels and where its
/// data went.
fn render(panel: &Panel) -> (Vec<u8>, PanelMap, u32) {
    ensure_font().unwrap();
    let (w, h) = (900u32, 600u32);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    let map = {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        let map = draw_panel(&root, panel).unwrap();
        root.present().unwrap();
        map
    };
    (pixels, map, w)
}

/// Whether a pixel of `c` is within 2 px of (x, y).
fn near(pixels: &[u8], w: u32, (x, y): (i32, i32), c: RGBColor) -> bool {
    (-2..=2).any(|dy| {
        (-2..=2).any(|dx| {
            let (px, py) = (x + dx, y + dy);
            let i = 3 * (py as usize * w as usize + px as usize);
            px >= 0 && py >= 0 && pixels.get(i..i + 3) == Some(&[c.0, c.1, c.2][..])
        })
    })
}

fn count(pixels: &[u8], c: RGBColor) -> usize {
    pixels.chunks(3).filter(|p| *p == [c.0, c.1, c.2]).count()
}

/// The path is drawn in its colour along both segments (where the CM
/// trail, 0.4 m away, does not cover it) in Fig. 7 (d) and in the
/// guidance figure's plane; the unguided Fig. 7 (d) has none of it.
#[test]
fn the_path_is_drawn_along_its_segments_and_only_with_guidance() {
    let data = guided_run("path");
    let fig = guidance_figure(&data).expect("a guided run has the figure");
    let panels = [fig7(&data).panels[3].clone(), fig.plane.clone()];
    for panel in &panels {
        let (pixels, map, w) = render(panel);
        for f in [0.1, 0.3, 0.5, 0.7, 0.9] {
            for (x, y) in [(2.0 * f, 0.0), (2.0, 1.5 * f)] {
                let at = map.to_pixel(x, y);
                assert!(
                    near(&pixels, w, at, PATH),
                    "{}: no path colour near ({x}, {y}) = pixel {at:?}",
                    panel.title
                );
            }
        }
        // Off the path (the middle of the L's inside) it is not there.
        assert!(!near(&pixels, w, map.to_pixel(1.0, 0.75), PATH));
        // The waypoints are dots of their own colour.
        assert!(near(&pixels, w, map.to_pixel(2.0, 0.0), WAYPOINT));
    }
    let mut plain = guided_run("path");
    plain.scenario.guidance.kind = GuidanceKind::None;
    for o in &mut plain.obs {
        o.guidance = None;
    }
    let unguided = fig7(&plain);
    assert_eq!(unguided.panels.len(), 4);
    let (pixels, _, _) = render(&unguided.panels[3]);
    assert_eq!(count(&pixels, PATH), 0);
    assert_eq!(count(&pixels, WAYPOINT), 0);
    assert!(guidance_figure(&plain).is_none());
}

/// The extra panels: e(t) and the heading for a path, the heading and
/// φ0 for heading control; e(t) holds the samples' cross-track errors,
/// split where the segment changes, with the switch marked.
#[test]
fn guided_runs_have_the_cross_track_and_heading_panels() {
    let data = guided_run("path");
    let fig = fig7(&data);
    assert_eq!(fig.panels.len(), 6);
    assert_eq!(fig.rows, 3);
    assert!(fig.panels[4].title.contains("cross-track error"));
    assert!(fig.panels[5].title.contains("heading"));
    let e = &fig.panels[4];
    let solid: Vec<&Line> = e.lines.iter().filter(|l| !l.dashed).collect();
    assert_eq!(solid.len(), 2, "one line per segment");
    assert_eq!(
        solid.iter().map(|l| l.points.len()).sum::<usize>(),
        data.obs.len()
    );
    assert!(solid.iter().all(|l| l.points.iter().all(|p| p.1 == 0.4)));
    let switch = e.lines.iter().find(|l| l.dashed).expect("the switch");
    assert!((switch.points[0].0 - 8.1).abs() < 1e-9);
    // θ̄_ref on θ̄'s branch: a reference 2π away is drawn next to θ̄.
    assert!((reference_near(3.0, 3.1 - 2.0 * std::f64::consts::PI) - 3.1).abs() < 1e-12);
    let g = guidance_figure(&data).unwrap();
    assert_eq!(g.below.len(), 3);
    let heading = fig7(&guided_run("heading"));
    assert!(heading.panels[4].title.contains("heading"));
    assert!(heading.panels[5].title.contains("joint offset φ0"));
    assert_eq!(
        guidance_figure(&guided_run("heading")).unwrap().below.len(),
        2
    );
}

#[test]
fn viridis_runs_from_purple_to_yellow() {
    assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
    assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
}

/// A scenario with one peg, one wall and one patch, and a synthetic run
/// of the straight snake lying still at the origin, with Σ f_n columns.
fn world_run() -> RunData {
    let scenario = Scenario::from_toml_str(
        "[[obstacle]]\ncenter = [0.5, 0.3]\nradius = 0.05\n\
         [[wall]]\npoint = [0.0, -0.3]\nnormal = [0.0, 2.0]\n\
         [[terrain.patch]]\nshape = \"rectangle\"\nx = [-0.5, -0.2]\ny = [-0.1, 0.1]\nmodel = \"coulomb\"\nmu_n = 0.3\n",
        "w.toml",
    )
    .unwrap();
    let n = scenario.robot.links as usize;
    let l = scenario.robot.half_length;
    let still = |t: f64| {
        let mut o = Observation::new(n);
        o.t = t;
        for i in 0..n {
            o.x[i] = (2.0 * i as f64 + 1.0 - n as f64) * l;
        }
        o.contact_normal = (0..n).map(|i| t * i as f64).collect();
        o
    };
    RunData {
        scenario,
        obs: (0..20).map(|k| still(0.1 * k as f64)).collect(),
        metrics: None,
        stopped_at: None,
    }
}

/// The snapshots show the patch (tinted, with its friction in the note),
/// the wall (its solid side, the view grown to its edge 0.3 m beside the
/// body) and the peg to scale, in its fill colour at its centre and not
/// beyond its radius.
#[test]
fn pegs_walls_and_patches_are_drawn_under_the_snapshots() {
    let data = world_run();
    let grid = snapshots(&data, 2);
    let panel = &grid.panels[0];
    assert_eq!(panel.shapes.len(), 3, "patch, wall, peg");
    assert!(panel.extent.iter().any(|p| (p.1 + 0.3).abs() < 1e-9));
    let note = panel.note.as_deref().unwrap();
    assert!(
        note.contains("patch 0") && note.contains("coulomb") && note.contains("μn 0.3"),
        "{note}"
    );
    let (pixels, map, w) = render(panel);
    assert!(map.y.0 < -0.3, "the wall's edge is in view: {:?}", map.y);
    let peg = RGBColor(190, 190, 190);
    assert!(near(&pixels, w, map.to_pixel(0.5, 0.3), peg));
    assert!(!near(&pixels, w, map.to_pixel(0.5, 0.3 + 0.08), peg));
    let at = |x: f64, y: f64| {
        let (px, py) = map.to_pixel(x, y);
        let i = 3 * (py as usize * w as usize + px as usize);
        [pixels[i], pixels[i + 1], pixels[i + 2]]
    };
    // The wall's solid side is grey, the free side is not.
    let below = at(0.3, -0.32);
    assert!(below[0] < 200 && below[0] == below[2], "{below:?}");
    // The patch's orange tint: red above blue.
    let tint = at(-0.35, 0.05);
    assert!(tint[0] > tint[2] + 40, "{tint:?}");
    // Off every shape: white or a light grid line.
    assert!(at(0.3, 0.2).iter().all(|&c| c >= 200), "{:?}", at(0.3, 0.2));
}

/// The contact panels come with the contact columns, and a trajectory
/// CSV with them reads back into the same Σ f_n (and is refused with a
/// scenario without obstacles, naming the columns).
#[test]
fn contact_forces_get_their_panels_and_read_back_from_a_csv() {
    let data = world_run();
    let fig = fig7(&data);
    assert_eq!(fig.panels.len(), 6);
    assert_eq!(fig.rows, 3);
    let last = &fig.panels[4].lines[4].points;
    assert_eq!(last.len(), 20);
    assert!((last[19].1 - 1.9 * 4.0).abs() < 1e-12);
    let mut plain = world_run();
    for o in &mut plain.obs {
        o.contact_normal.clear();
    }
    assert_eq!(fig7(&plain).panels.len(), 4);

    let n = data.scenario.robot.links as usize;
    let dir = std::env::temp_dir().join(format!("snake-plot-contacts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.csv");
    {
        let columns = snake_io::record::ColumnSelection::all(n, GuidanceColumns::None)
            .with_contact_columns(n, true);
        let file = std::fs::File::create(&path).unwrap();
        let mut writer = snake_io::record::CsvWriter::with_columns(file, &columns).unwrap();
        for o in &data.obs {
            writer.write(o).unwrap();
        }
        writer.finish().unwrap();
    }
    let back = read_trajectory(&path, n, GuidanceColumns::None, true).unwrap();
    for (a, b) in back.iter().zip(&data.obs) {
        assert_eq!(a.contact_normal, b.contact_normal);
    }
    let e = read_trajectory(&path, n, GuidanceColumns::None, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("contact_fn_*"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
