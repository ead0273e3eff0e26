//! The world in the run figures: pegs and walls drawn to scale under the
//! CM path and the body snapshots, friction patches tinted (with their
//! friction in the panel's note), and the contact-force panels of a run
//! with obstacles or walls (its `contact_fn_*` columns).

use super::*;

/// Pegs: light grey, outlined.
pub(crate) const PEG_FILL: RGBColor = RGBColor(190, 190, 190);
const PEG_EDGE: RGBColor = RGBColor(90, 90, 90);
/// The solid side of a wall: hatched-looking grey.
const WALL_FILL: RGBColor = RGBColor(120, 120, 120);
/// Patch tints, in list order (light, so the body stays visible).
const PATCH_TINTS: [RGBColor; 4] = [
    RGBColor(255, 200, 120),
    RGBColor(140, 200, 255),
    RGBColor(170, 230, 150),
    RGBColor(230, 160, 220),
];
/// Half of the side of the square a half plane is cut from (m): far
/// beyond any view, so that only the view's clip shows.
const FAR: f64 = 1e5;
/// Vertices of a circle.
const CIRCLE_VERTICES: usize = 40;

fn circle(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..CIRCLE_VERTICES)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / CIRCLE_VERTICES as f64;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// The half plane (q − point)·normal ≥ 0 as a (huge) convex polygon.
fn half_plane(point: [f64; 2], normal: [f64; 2]) -> Vec<(f64, f64)> {
    let square = [(-FAR, -FAR), (FAR, -FAR), (FAR, FAR), (-FAR, FAR)]
        .map(|(x, y)| (point[0] + x, point[1] + y));
    clip_by(&square, |p| {
        (p.0 - point[0]) * normal[0] + (p.1 - point[1]) * normal[1]
    })
}

/// A patch's region as a polygon (m; a half plane cut from a huge square).
fn region_outline(region: &snake_core::world::Region) -> Vec<(f64, f64)> {
    use snake_core::world::Region;
    match *region {
        Region::Rectangle { x, y } => {
            vec![(x[0], y[0]), (x[1], y[0]), (x[1], y[1]), (x[0], y[1])]
        }
        Region::Circle { center, radius } => circle(center, radius),
        Region::HalfPlane { point, normal } => half_plane(point, normal),
    }
}

/// A patch's friction keys, as the note shows them ("coulomb, μt 0.02").
fn patch_keys(p: &snake_scenario::PatchEntry) -> String {
    let mut parts = Vec::new();
    use snake_scenario::FrictionModel;
    if let Some(m) = p.model {
        parts.push(
            match m {
                FrictionModel::Viscous => "viscous",
                FrictionModel::Coulomb => "coulomb",
                FrictionModel::ViscousCoulomb => "viscous + coulomb",
            }
            .to_string(),
        );
    }
    for (name, v) in [
        ("ct", p.ct),
        ("cn", p.cn),
        ("μt", p.mu_t),
        ("μn", p.mu_n),
        ("ε", p.smoothing_velocity),
    ] {
        if let Some(v) = v {
            parts.push(format!("{name} {}", tick(v)));
        }
    }
    if parts.is_empty() {
        "as [friction]".into()
    } else {
        parts.join(", ")
    }
}

/// Draws the scenario's world under `panel`'s data: patches tinted, walls
/// (their solid side grey), pegs to scale. The axes grow to show a wall
/// whose edge passes within 0.3 m of the data (a corridor's walls just
/// beside the body). The note gains the patches' legend and the slope.
pub(crate) fn put_world_under(panel: &mut Panel, s: &Scenario) {
    let Some(world) = s.world_spec() else {
        return;
    };
    let mut shapes = Vec::new();
    let mut legend = Vec::new();
    for (k, (p, entry)) in world.patches.iter().zip(&s.terrain.patch).enumerate() {
        let tint = PATCH_TINTS[k % PATCH_TINTS.len()];
        let points = region_outline(&p.region);
        shapes.push(Shape {
            points,
            fill: tint.mix(0.45),
            outline: Some(tint),
        });
        legend.push(format!(
            "patch {k} ({}): {}",
            tint_name(k),
            patch_keys(entry)
        ));
    }
    // The data's box, for the walls beside it.
    let (dx, dy) = (
        data_range(
            panel
                .lines
                .iter()
                .flat_map(|l| l.points.iter().map(|q| q.0)),
        ),
        data_range(
            panel
                .lines
                .iter()
                .flat_map(|l| l.points.iter().map(|q| q.1)),
        ),
    );
    for w in &world.walls {
        let len = w.normal[0].hypot(w.normal[1]);
        let n = [w.normal[0] / len, w.normal[1] / len];
        // The solid side is where the normal points away from.
        shapes.push(Shape {
            points: half_plane(w.point, [-n[0], -n[1]]),
            fill: WALL_FILL.mix(0.55),
            outline: Some(BLACK),
        });
        // The edge's stretch inside the box widened by 0.3 m: the
        // vertices of the clipped half plane that lie on its edge.
        let on_edge =
            |q: &(f64, f64)| ((q.0 - w.point[0]) * n[0] + (q.1 - w.point[1]) * n[1]).abs() < 1e-6;
        let near = clip_to_box(
            &half_plane(w.point, n),
            dx.0 - 0.3,
            dx.1 + 0.3,
            dy.0 - 0.3,
            dy.1 + 0.3,
        );
        panel.extent.extend(near.iter().filter(|q| on_edge(q)));
    }
    for o in &world.obstacles {
        shapes.push(Shape {
            points: circle(o.center, o.radius),
            fill: PEG_FILL.mix(1.0),
            outline: Some(PEG_EDGE),
        });
    }
    let mut notes = Vec::new();
    if !world.obstacles.is_empty() {
        notes.push("grey discs: pegs".to_string());
    }
    if !world.walls.is_empty() {
        notes.push("dark grey: walls".to_string());
    }
    notes.extend(legend);
    if world.slope.angle > 0.0 {
        notes.push(format!(
            "slope {}° downhill towards {}°",
            tick(s.terrain.slope_deg),
            tick(s.terrain.downhill_deg)
        ));
    }
    shapes.append(&mut panel.shapes);
    panel.shapes = shapes;
    if !notes.is_empty() {
        let extra = notes.join("; ");
        panel.note = Some(match panel.note.take() {
            Some(n) => format!("{n}; {extra}"),
            None => extra,
        });
    }
}

/// Draws `world` into an animation frame ([`crate::animate::draw_frame`])
/// as the run figures show it ([`put_world_under`]): patches tinted, the
/// solid side of each wall grey, pegs to scale; only what the view's box
/// `[x0, x1] × [y0, y1]` (m) shows. `px` maps metres to pixels and
/// `scale` is pixels per metre.
pub(crate) fn draw_world_in_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    world: &snake_core::world::WorldSpec,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    px: &impl Fn(f64, f64) -> (i32, i32),
    scale: f64,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let polygon = |points: Vec<(f64, f64)>| -> Vec<(i32, i32)> {
        // A little beyond the view, so that no edge of the clip shows.
        let (mx, my) = (0.05 * (x1 - x0), 0.05 * (y1 - y0));
        clip_to_box(&points, x0 - mx, x1 + mx, y0 - my, y1 + my)
            .into_iter()
            .map(|(x, y)| px(x, y))
            .collect()
    };
    // A filled polygon with its outline (nothing if clipped away).
    let outlined = |shape: Vec<(i32, i32)>, fill: RGBAColor, edge: RGBColor| {
        if shape.len() < 3 {
            return Ok::<(), PlotError>(());
        }
        root.draw(&Polygon::new(shape.clone(), fill.filled()))?;
        let mut ring = shape;
        ring.push(ring[0]);
        root.draw(&PathElement::new(
            ring,
            ShapeStyle::from(&edge).stroke_width(1),
        ))?;
        Ok(())
    };
    for (k, p) in world.patches.iter().enumerate() {
        let tint = PATCH_TINTS[k % PATCH_TINTS.len()];
        outlined(polygon(region_outline(&p.region)), tint.mix(0.45), tint)?;
    }
    for w in &world.walls {
        let len = w.normal[0].hypot(w.normal[1]);
        // The solid side is where the normal points away from.
        let solid = half_plane(w.point, [-w.normal[0] / len, -w.normal[1] / len]);
        outlined(polygon(solid), WALL_FILL.mix(0.55), BLACK)?;
    }
    for o in &world.obstacles {
        let (c, r) = (o.center, o.radius);
        if c[0] + r < x0 || c[0] - r > x1 || c[1] + r < y0 || c[1] - r > y1 {
            continue;
        }
        let radius = (r * scale).round().max(1.0) as u32;
        root.draw(&Circle::new(px(c[0], c[1]), radius, PEG_FILL.filled()))?;
        root.draw(&Circle::new(
            px(c[0], c[1]),
            radius,
            ShapeStyle::from(&PEG_EDGE).stroke_width(1),
        ))?;
    }
    Ok(())
}

fn tint_name(k: usize) -> &'static str {
    ["orange", "blue", "green", "pink"][k % PATCH_TINTS.len()]
}

/// With obstacles or walls: two panels of Σ f_n per link (N) against
/// time, the whole run and its last three gait periods (where single
/// pushes can be told apart), with the metrics' contact impulse and
/// contact-time fraction in the note. None otherwise.
pub(crate) fn contact_panels(d: &RunData, letters: [char; 2]) -> Option<[Panel; 2]> {
    let o = &d.obs;
    let n = o.first()?.contact_normal.len();
    if n == 0 {
        return None;
    }
    let lines_over = |from: f64| -> Vec<Line> {
        (0..n)
            .map(|i| {
                let pts = o
                    .iter()
                    .filter(|x| x.t >= from)
                    .map(|x| (x.t, x.contact_normal[i]))
                    .collect();
                Line::new(format!("link {}", i + 1), color(i), pts).width(1)
            })
            .collect()
    };
    let note = d.metrics.as_ref().and_then(|m| m.world).map(|w| {
        format!(
            "window: impulse {} N·s, {:.0} % in contact; max δ {} mm",
            tick(w.contact_impulse),
            100.0 * w.contact_time_fraction,
            tick(1e3 * w.max_penetration)
        )
    });
    let end = o[o.len() - 1].t;
    let from = (end - 3.0 * d.scenario.serpenoid().period()).max(o[0].t);
    Some([
        Panel {
            title: format!("({}) contact forces Σ fn on each link", letters[0]),
            x_desc: "time t (s)".into(),
            y_desc: "Σ fn (N)".into(),
            lines: lines_over(f64::NEG_INFINITY),
            legend: Some(SeriesLabelPosition::UpperRight),
            room_right: 0.2,
            note,
            ..Panel::default()
        },
        Panel {
            title: format!("({}) contact forces, last three gait periods", letters[1]),
            x_desc: "time t (s)".into(),
            y_desc: "Σ fn (N)".into(),
            lines: lines_over(from),
            legend: Some(SeriesLabelPosition::UpperRight),
            room_right: 0.12,
            ..Panel::default()
        },
    ])
}
