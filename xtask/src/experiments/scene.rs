//! `cargo xtask experiment scene`: the table-setting world of thesis §4.1–4.3.
//!
//! Draws the room with its zones and way points (thesis figures 4.2 and 4.7), the 25
//! feature maps (figure 4.4) and a few recorded walking paths; counts the state spaces of
//! every level; and runs the round trip demonstrator → Motive CSV → hirl-scene on full-length
//! recordings of all 16 tasks, reporting how exactly the reader recovers the demonstrator's
//! own log, how fast the demonstrator walks, how long its recordings are, and how fast they
//! are read.

use super::Context;
use crate::demos::{Planned, THESIS_INITIAL_STATES, read_back, recording_seed};
use crate::plot::{self, FONT_FAMILY, Figure, err};
use anyhow::Result;
use hirl_demonstrator::{NoiseParams, RecordingStyle, demonstrate, random_initial, rng};
use hirl_scene::{
    BranchState, Cell, Color as Colour, ExtractParams, FeatureMaps, FurnitureKind, H1State, Object, ObjectKind, Point,
    ReadParams, Recording, Scene, Task, WorldState, Zone, extract,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::time::Instant;

/// Recordings in the round trip.
const ROUND_TRIP: usize = 160;
/// Recordings whose walking paths are drawn.
const DRAWN: usize = 3;

#[derive(Serialize)]
struct Config {
    seed: u64,
    scene: String,
    round_trip_recordings: usize,
    round_trip_tasks: &'static str,
    noise: String,
    read_params: String,
    extract_params: String,
    drawn_recordings: usize,
}

struct Walk {
    color: RGBColor,
    cells: Vec<Cell>,
    label: String,
}

/// The room from above: walls, furniture, zones (the circle and the circle grown by the
/// hysteresis), way points, objects and optional walking paths.
struct Room<'a> {
    scene: &'a Scene,
    title: &'a str,
    objects: Vec<(Object, Point)>,
    walks: &'a [Walk],
}

fn object_color(o: Object) -> RGBColor {
    match o.color() {
        Some(Colour::Blue) => RGBColor(30, 90, 220),
        Some(Colour::Pink) => RGBColor(240, 120, 190),
        Some(Colour::Red) => RGBColor(210, 30, 30),
        Some(Colour::Green) => RGBColor(30, 160, 60),
        None if o == Object::Jug => RGBColor(90, 90, 90),
        None => RGBColor(150, 100, 50),
    }
}

impl Figure for Room<'_> {
    fn size(&self) -> (u32, u32) {
        (760, 800)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        let (w, d) = self.scene.size();
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FONT_FAMILY, 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..w, 0.0..d)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        let t = self.scene.wall_thickness();
        for r in [
            [(0.0, 0.0), (w, t)],
            [(0.0, d - t), (w, d)],
            [(0.0, 0.0), (t, d)],
            [(w - t, 0.0), (w, d)],
        ] {
            chart
                .draw_series(std::iter::once(Rectangle::new(r, RGBColor(60, 60, 60).filled())))
                .map_err(err)?;
        }
        // zones
        for z in [Zone::Table, Zone::BigShelf, Zone::SmallShelf] {
            let Some(c) = self.scene.zone_circle(z) else { continue };
            for (r, style) in [
                (c.radius, RGBColor(120, 120, 200).stroke_width(2)),
                (
                    c.radius + self.scene.zone_hysteresis(),
                    RGBColor(170, 170, 220).stroke_width(1),
                ),
            ] {
                let pts: Vec<(f64, f64)> = (0..=120)
                    .map(|k| {
                        let a = k as f64 / 120.0 * std::f64::consts::TAU;
                        (c.center.x + r * a.cos(), c.center.y + r * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(pts, style)))
                    .map_err(err)?;
            }
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("zone {} ({})", z.index(), z.name()),
                    (c.center.x - 0.3, c.center.y + c.radius - 0.12),
                    (FONT_FAMILY, 13).into_font().color(&RGBColor(80, 80, 170)),
                )))
                .map_err(err)?;
        }
        // furniture
        for f in self.scene.furniture() {
            let color = match f.kind() {
                FurnitureKind::Table => RGBColor(205, 170, 125),
                FurnitureKind::Chair => RGBColor(160, 130, 100),
                FurnitureKind::SmallShelf => RGBColor(150, 180, 150),
                FurnitureKind::BigShelf => RGBColor(120, 160, 120),
            };
            let corners: Vec<(f64, f64)> = f.footprint().corners().iter().map(|p| (p.x, p.y)).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(corners.clone(), color.filled())))
                .map_err(err)?;
            let mut outline = corners.clone();
            outline.push(corners[0]);
            chart
                .draw_series(std::iter::once(PathElement::new(outline, BLACK.stroke_width(1))))
                .map_err(err)?;
            let c = f.footprint().center();
            chart
                .draw_series(std::iter::once(Text::new(
                    f.name().to_owned(),
                    (c.x - 0.18, c.y + 0.02),
                    (FONT_FAMILY, 11).into_font(),
                )))
                .map_err(err)?;
        }
        // walking paths
        let grid = self.scene.grid();
        for walk in self.walks {
            let pts: Vec<(f64, f64)> = walk
                .cells
                .iter()
                .map(|c| {
                    let p = grid.center(*c);
                    (p.x, p.y)
                })
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    walk.color.stroke_width(2),
                )))
                .map_err(err)?
                .label(walk.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], walk.color.stroke_width(2)));
            if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
                chart
                    .draw_series([
                        Circle::new(*a, 3, walk.color.filled()),
                        Circle::new(*b, 5, walk.color.stroke_width(2)),
                    ])
                    .map_err(err)?;
            }
        }
        // objects
        for (o, p) in &self.objects {
            chart
                .draw_series(std::iter::once(Circle::new((p.x, p.y), 4, object_color(*o).filled())))
                .map_err(err)?;
        }
        // way points
        for z in Zone::ALL {
            let p = self.scene.way_point(z);
            chart
                .draw_series([Cross::new((p.x, p.y), 6, BLACK.stroke_width(2))])
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("way point {}", z.name()),
                    (p.x + 0.05, p.y - 0.05),
                    (FONT_FAMILY, 11).into_font(),
                )))
                .map_err(err)?;
        }
        if !self.walks.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT_FAMILY, 11))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}

/// The 25 feature maps in a 5 × 5 grid, each on `[−1, 0]`, rows of equal colour merged
/// into one rectangle.
struct Features<'a> {
    maps: &'a FeatureMaps,
    scale: u32,
}

const PANEL_TITLE: u32 = 18;

impl Figure for Features<'_> {
    fn size(&self) -> (u32, u32) {
        let g = self.maps.grid();
        let pw = g.nx() as u32 * self.scale + 12;
        let ph = g.ny() as u32 * self.scale + PANEL_TITLE + 12;
        (5 * pw + 80, 5 * ph + 40)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(err)?;
        let g = self.maps.grid();
        let (nx, ny) = (g.nx(), g.ny());
        let s = self.scale as i32;
        let pw = nx as i32 * s + 12;
        let ph = ny as i32 * s + PANEL_TITLE as i32 + 12;
        root.draw(&Text::new(
            "the 25 feature maps (presence and exp(-d²/σ²), σ² = 3, 5, 10 cells²; constant), all on [-1, 0]",
            (8, 8),
            (FONT_FAMILY, 15).into_font(),
        ))
        .map_err(err)?;
        let levels = 48;
        let color = |v: f64| ViridisRGB::get_color_normalized(v, -1.0, 0.0);
        for k in 0..self.maps.n_features() {
            let map = self.maps.map(k);
            let (px, py) = ((k % 5) as i32 * pw + 8, (k / 5) as i32 * ph + 30);
            root.draw(&Text::new(
                self.maps.names()[k].clone(),
                (px, py),
                (FONT_FAMILY, 12).into_font(),
            ))
            .map_err(err)?;
            let top = py + PANEL_TITLE as i32;
            for iy in 0..ny {
                // row iy = 0 is y = 0: drawn at the bottom
                let y = top + (ny - 1 - iy) as i32 * s;
                let mut ix = 0;
                while ix < nx {
                    let q = ((-map[iy * nx + ix]) * levels as f64).round() as i32;
                    let mut end = ix + 1;
                    while end < nx && ((-map[iy * nx + end]) * levels as f64).round() as i32 == q {
                        end += 1;
                    }
                    let v = -(q as f64) / levels as f64;
                    root.draw(&Rectangle::new(
                        [(px + ix as i32 * s, y), (px + end as i32 * s, y + s)],
                        color(v).filled(),
                    ))
                    .map_err(err)?;
                    ix = end;
                }
            }
        }
        // colour bar
        let (bx, by) = (5 * pw + 20, 40);
        for i in 0..100 {
            let v = -(i as f64) / 99.0;
            root.draw(&Rectangle::new(
                [(bx, by + i * 4), (bx + 18, by + i * 4 + 4)],
                color(v).filled(),
            ))
            .map_err(err)?;
        }
        for (label, at) in [("0", by), ("-0.5", by + 198), ("-1", by + 396)] {
            root.draw(&Text::new(label, (bx + 22, at), (FONT_FAMILY, 12).into_font()))
                .map_err(err)?;
        }
        Ok(())
    }
}

#[derive(Default, Serialize)]
struct TaskStats {
    recordings: usize,
    mean_seconds: f64,
    mean_carries: f64,
}

pub(crate) fn run(ctx: &Context) -> Result<()> {
    let scene = Scene::lab();
    let read = ReadParams::default();
    let params = ExtractParams::default();
    ctx.write_json(
        "config.json",
        &Config {
            seed: ctx.seed,
            scene: scene.name().to_owned(),
            round_trip_recordings: ROUND_TRIP,
            round_trip_tasks: "task (i mod 16) + 1 for recording i; task 1 from the thesis's three initial states first, \
                               then random initial states; RecordingStyle::random per recording",
            noise: format!("{:?}", NoiseParams::default()),
            read_params: format!("{read:?}"),
            extract_params: format!("{params:?}"),
            drawn_recordings: DRAWN,
        },
    )?;

    // the room with the objects as in the thesis's first example
    let example: WorldState = THESIS_INITIAL_STATES[0].parse()?;
    let demo = demonstrate(&scene, Task::TableForOne, example, recording_seed(ctx.seed, 0))?;
    let objects: Vec<(Object, Point)> = Object::ALL
        .iter()
        .map(|o| (*o, demo.motion.objects[o.index()][0].plane()))
        .collect();
    plot::save(
        ctx.dir(),
        "room",
        &Room {
            scene: &scene,
            title: "the lab: furniture, zones (with hysteresis), way points; objects as in thesis table 5.1",
            objects: objects.clone(),
            walks: &[],
        },
    )?;

    let t0 = Instant::now();
    let maps = FeatureMaps::new(&scene);
    let feature_s = t0.elapsed().as_secs_f64();
    plot::save(ctx.dir(), "features", &Features { maps: &maps, scale: 2 })?;

    // the round trip over full-length recordings of all 16 tasks
    let planned: Vec<Planned> = (0..ROUND_TRIP)
        .map(|i| {
            let task = Task::ALL[i % 16];
            let seed = recording_seed(ctx.seed ^ 0x5CE7E, i as u64);
            let initial = match (task, THESIS_INITIAL_STATES.get(i / 16)) {
                (Task::TableForOne, Some(t)) => t
                    .parse()
                    .unwrap_or_else(|_| random_initial(&scene, task, &mut rng(seed, 9))),
                _ => random_initial(&scene, task, &mut rng(seed, 9)),
            };
            Planned {
                file: format!("r{i:03}"),
                task,
                initial,
                seed,
            }
        })
        .collect();
    struct One {
        task: Task,
        frames: usize,
        bytes: usize,
        read_s: f64,
        carries: usize,
        check: crate::demos::Check,
        walked_m: f64,
        walking_s: f64,
        peak_speed: f64,
    }
    let results: Vec<One> = planned
        .par_iter()
        .map(|p| -> Result<One> {
            let demo = demonstrate(&scene, p.task, p.initial, p.seed)?;
            let style = RecordingStyle::random(&scene, &p.file, &mut rng(p.seed, 2));
            let csv = demo.motive_csv(&scene, &style, &NoiseParams::default())?;
            let t = Instant::now();
            let check = read_back(&scene, &demo, csv.as_bytes())?;
            let read_s = t.elapsed().as_secs_f64();
            // walking speed of the true hip: frames moving faster than 0.2 m/s
            let hip = &demo.motion.person;
            let mut walked = 0.0;
            let mut walking = 0.0;
            let mut peak: f64 = 0.0;
            let dt = 1.0 / demo.motion.rate_hz;
            // speed over 0.1 s, so that the hip's sway does not count
            for w in hip.windows(13).step_by(12) {
                let v = w[0].plane().distance(w[12].plane()) / (12.0 * dt);
                peak = peak.max(v);
                if v > 0.2 {
                    walked += v * 12.0 * dt;
                    walking += 12.0 * dt;
                }
            }
            let carries = demo
                .events
                .iter()
                .filter(|e| matches!(e.kind, hirl_scene::EventKind::Release { .. }))
                .count();
            Ok(One {
                task: p.task,
                frames: demo.n_frames(),
                bytes: csv.len(),
                read_s,
                carries,
                check,
                walked_m: walked,
                walking_s: walking,
                peak_speed: peak,
            })
        })
        .collect::<Result<_>>()?;
    let n = results.len();
    let exact_events = results.iter().filter(|r| r.check.events_equal).count();
    let exact_states = results.iter().filter(|r| r.check.states_equal).count();
    let mut diffs: Vec<usize> = results.iter().filter_map(|r| r.check.max_frame_difference).collect();
    diffs.sort_unstable();
    let q = |f: f64| {
        diffs
            .get(((diffs.len() as f64 - 1.0) * f).round() as usize)
            .copied()
            .unwrap_or(0)
    };
    let frames: usize = results.iter().map(|r| r.frames).sum();
    let bytes: usize = results.iter().map(|r| r.bytes).sum();
    let read_s: f64 = results.iter().map(|r| r.read_s).sum();
    let speed = results.iter().map(|r| r.walked_m).sum::<f64>() / results.iter().map(|r| r.walking_s).sum::<f64>();
    let peak = results.iter().map(|r| r.peak_speed).fold(0.0, f64::max);
    let warnings: usize = results.iter().map(|r| r.check.warnings).sum();
    let errors: Vec<String> = results.iter().filter_map(|r| r.check.error.clone()).collect();
    let mut per_task: BTreeMap<u8, TaskStats> = BTreeMap::new();
    for r in &results {
        let e = per_task.entry(r.task.number()).or_default();
        e.recordings += 1;
        e.mean_seconds += r.frames as f64 / hirl_demonstrator::RATE_HZ;
        e.mean_carries += r.carries as f64;
    }
    for e in per_task.values_mut() {
        e.mean_seconds = (e.mean_seconds / e.recordings as f64 * 10.0).round() / 10.0;
        e.mean_carries = (e.mean_carries / e.recordings as f64 * 100.0).round() / 100.0;
    }

    // a few recorded paths, as the reader extracts them
    let palette = [
        RGBColor(200, 40, 40),
        RGBColor(40, 120, 200),
        RGBColor(30, 150, 60),
        RGBColor(200, 120, 20),
        RGBColor(140, 60, 180),
        RGBColor(20, 150, 150),
        RGBColor(90, 90, 90),
        RGBColor(220, 60, 150),
    ];
    let first = &planned[0];
    let demo = demonstrate(&scene, first.task, first.initial, first.seed)?;
    let style = RecordingStyle::random(&scene, &first.file, &mut rng(first.seed, 2));
    let csv = demo.motive_csv(&scene, &style, &NoiseParams::default())?;
    let rec = Recording::parse(&scene, csv.as_bytes(), &read)?;
    let seq = extract(&scene, &rec, &params)?;
    // one recording read on one thread, median of five
    let (one_s, _) = crate::util::median_time(5, || {
        let r = Recording::parse(&scene, csv.as_bytes(), &read).map(|r| extract(&scene, &r, &params).is_ok());
        r.is_ok()
    });
    let one_mb = csv.len() as f64 / 1e6;
    let walks: Vec<Walk> = seq
        .paths
        .iter()
        .enumerate()
        .take(palette.len())
        .map(|(i, p)| Walk {
            color: palette[i],
            cells: p.cells.clone(),
            label: format!("{} → {} (frames {}–{})", p.from.name(), p.to.name(), p.start, p.end),
        })
        .collect();
    let objects0: Vec<(Object, Point)> = Object::ALL
        .iter()
        .map(|o| (*o, rec.object(*o).positions()[0].plane()))
        .collect();
    plot::save(
        ctx.dir(),
        "paths",
        &Room {
            scene: &scene,
            title: &format!(
                "walking paths read from a recording of task 1 from {} (thesis table 5.1)",
                first.initial
            ),
            objects: objects0,
            walks: &walks,
        },
    )?;
    let mut more = Vec::new();
    for (k, p) in planned.iter().skip(1).take(DRAWN - 1).enumerate() {
        let demo = demonstrate(&scene, p.task, p.initial, p.seed)?;
        let style = RecordingStyle::random(&scene, &p.file, &mut rng(p.seed, 2));
        let csv = demo.motive_csv(&scene, &style, &NoiseParams::default())?;
        let rec = Recording::parse(&scene, csv.as_bytes(), &read)?;
        let seq = extract(&scene, &rec, &params)?;
        for (i, w) in seq.paths.iter().enumerate().take(3) {
            more.push(Walk {
                color: palette[(3 * k + i + 3) % palette.len()],
                cells: w.cells.clone(),
                label: format!("task {}: {} → {}", p.task, w.from.name(), w.to.name()),
            });
        }
    }
    plot::save(
        ctx.dir(),
        "paths_more",
        &Room {
            scene: &scene,
            title: "walking paths read from recordings of tasks 2 and 3",
            objects: Vec::new(),
            walks: &more,
        },
    )?;

    let goals: Vec<serde_json::Value> = Task::ALL
        .iter()
        .map(|t| {
            let g = t.goal();
            json!({
                "task": t.number(),
                "description": t.description(),
                "h1_terminal_states": g.h1_states().len(),
                "exact_at_h1": g.is_exact_at_h1(),
                "exact_at_h2": ObjectKind::ALL.iter().all(|k| g.is_exact_at_branch(*k)),
            })
        })
        .collect();
    let metrics = json!({
        "world_states": WorldState::N_STATES,
        "h1_states": H1State::N_STATES,
        "branch_states": {
            "cup": BranchState::n_states(ObjectKind::Cup),
            "plate": BranchState::n_states(ObjectKind::Plate),
            "jug_bowl": BranchState::n_states(ObjectKind::JugBowl),
        },
        "grid": {"nx": scene.grid().nx(), "ny": scene.grid().ny(), "cell_m": scene.grid().cell_size()},
        "features": maps.n_features(),
        "feature_names": maps.names(),
        "zones": Zone::ALL[..3].iter().map(|z| {
            let c = scene.zone_circle(*z).map(|c| (c.center.x, c.center.y, c.radius));
            json!({"zone": z.name(), "circle": c})
        }).collect::<Vec<_>>(),
        "zone_hysteresis_m": scene.zone_hysteresis(),
        "task_goals": goals,
        "round_trip": {
            "recordings": n,
            "frames": frames,
            "minutes": (frames as f64 / hirl_demonstrator::RATE_HZ / 60.0 * 10.0).round() / 10.0,
            "events_equal": exact_events,
            "world_states_equal": exact_states,
            "reader_errors": errors,
            "max_frame_difference": diffs.last().copied().unwrap_or(0),
            "median_of_max_frame_difference": q(0.5),
            "p95_of_max_frame_difference": q(0.95),
            "reader_warnings": warnings,
        },
        "demonstrator": {
            "mean_walking_speed_mps": (speed * 1000.0).round() / 1000.0,
            "peak_speed_mps": (peak * 1000.0).round() / 1000.0,
            "per_task": per_task,
        },
        "wall_times": {
            "feature_maps_s": feature_s,
            "read_and_extract_s": read_s,
            "csv_megabytes": bytes as f64 / 1e6,
            "read_megabytes_per_s": bytes as f64 / 1e6 / read_s,
            "one_recording_megabytes": one_mb,
            "one_recording_frames": rec.n_frames(),
            "one_recording_read_and_extract_s": one_s,
            "one_thread_megabytes_per_s": one_mb / one_s,
        },
    });
    ctx.write_json("metrics.json", &metrics)?;

    let rt = &metrics["round_trip"];
    let dm = &metrics["demonstrator"];
    let mut per_task_rows = String::new();
    for (t, s) in &per_task {
        per_task_rows += &format!(
            "| {t} | {} | {} | {:.1} | {:.2} |\n",
            Task::from_number(*t)?.description(),
            s.recordings,
            s.mean_seconds,
            s.mean_carries
        );
    }
    let report = format!(
        "# The table-setting world (experiment `scene`, seed {seed})\n\n\
         Figures: `room.svg` (thesis figures 4.2, 4.7), `features.svg` (figure 4.4), `paths.svg` and \
         `paths_more.svg` (walking paths read back from synthetic recordings). All from `cargo xtask experiment \
         scene --seed {seed}`.\n\n\
         ## State spaces\n\n\
         | quantity | here | thesis |\n|---|---|---|\n\
         | world state values | 11 | 11 (§4.3.1) |\n\
         | world states | {ws} | not given |\n\
         | H1 states | {h1} | 75 (§4.3.2) |\n\
         | branch states, cups / plates | {bc} / {bp} | 100 (§4.3.3) |\n\
         | branch states, jug and bowl | {bj} | 36 (§4.3.3) |\n\
         | grid | {nx} × {ny} cells of {cell} m | 100 × 100 (§4.2.1) |\n\
         | feature maps | {nf} | 25 (§4.2.1) |\n\
         | zones | 4 (3 circles + away), hysteresis {hy} m | 4 (figure 4.7) |\n\n\
         ## Round trip: demonstrator → Motive CSV → hirl-scene\n\n\
         {n} full-length recordings of all 16 tasks ({minutes} minutes at 120 Hz, 1 mm marker noise, jitter, \
         dropouts, random export styles).\n\n\
         | measure | value |\n|---|---|\n\
         | event sequences recovered exactly | {ee} of {n} |\n\
         | world-state sequences recovered exactly | {es} of {n} |\n\
         | largest frame difference of an event | {mx} frames ({mxs:.3} s) |\n\
         | median / 95th percentile of the per-recording largest difference | {md} / {p95} frames |\n\
         | reader warnings (spikes repaired, long gaps) | {wn} |\n\
         | reader errors | {errs} |\n\n\
         The thesis had 21 recordings of task 1 from its OptiTrack system (§5.2) and reports no reading \
         figures; these are the synthetic dataset's own.\n\n\
         ## The demonstrator\n\n\
         Mean walking speed {spd} m/s while moving (true hip, over 0.1 s windows), peak {pk} m/s.\n\n\
         | task | description | recordings | mean seconds | mean carries |\n|---|---|---|---|---|\n\
         {per_task_rows}\n\
         ## Wall times (the exception to the same-bytes rule of metrics.json)\n\n\
         Feature maps {fs:.3} s; reading and extracting {mb:.1} MB of CSV took {rs:.2} s in all, \
         {mbs:.1} MB/s summed over the worker threads. One recording ({omb:.1} MB, {ofr} frames) is read \
         and extracted in {os:.3} s on one thread (median of 5): {ombs:.1} MB/s, {ofps:.0} frames/s.\n",
        seed = ctx.seed,
        ws = WorldState::N_STATES,
        h1 = H1State::N_STATES,
        bc = BranchState::n_states(ObjectKind::Cup),
        bp = BranchState::n_states(ObjectKind::Plate),
        bj = BranchState::n_states(ObjectKind::JugBowl),
        nx = scene.grid().nx(),
        ny = scene.grid().ny(),
        cell = scene.grid().cell_size(),
        nf = maps.n_features(),
        hy = scene.zone_hysteresis(),
        minutes = rt["minutes"],
        ee = exact_events,
        es = exact_states,
        mx = diffs.last().copied().unwrap_or(0),
        mxs = diffs.last().copied().unwrap_or(0) as f64 / hirl_demonstrator::RATE_HZ,
        md = q(0.5),
        p95 = q(0.95),
        wn = warnings,
        errs = if errors.is_empty() {
            "none".to_owned()
        } else {
            errors.join("; ")
        },
        spd = dm["mean_walking_speed_mps"],
        pk = dm["peak_speed_mps"],
        fs = feature_s,
        mb = bytes as f64 / 1e6,
        rs = read_s,
        mbs = bytes as f64 / 1e6 / read_s,
        omb = one_mb,
        ofr = rec.n_frames(),
        os = one_s,
        ombs = one_mb / one_s,
        ofps = rec.n_frames() as f64 / one_s,
    );
    ctx.write_text("report.md", &report)?;
    Ok(())
}
