//! The Motive CSV writer: the layout each style asks for, positions that read back as the
//! true motion, flaws of the drawn sizes and lengths, and bad parameters named.

use hirl_demonstrator::{
    Demonstration, LengthUnit, NoiseParams, PersonTrack, RATE_HZ, RecordingStyle, demonstrate, initial_near_goal, rng,
    write_motive_csv,
};
use hirl_scene::recording::BodyKind;
use hirl_scene::{Object, Point3, RawRecording, ReadParams, Recording, Scene, Task, UpAxis};

fn short(scene: &Scene, seed: u64) -> Demonstration {
    let initial = initial_near_goal(scene, Task::TableForOne, 1, &mut rng(seed, 9));
    demonstrate(scene, Task::TableForOne, initial, seed).unwrap()
}

/// No noise, no jumps, no dropouts.
fn exact() -> NoiseParams {
    NoiseParams {
        position_sd: 0.0,
        rotation_sd_deg: 0.0,
        jitter_rate: 0.0,
        dropout_rate: 0.0,
        ..NoiseParams::default()
    }
}

fn style(scene: &Scene, version: &'static str, units: LengthUnit, person: PersonTrack) -> RecordingStyle {
    RecordingStyle {
        format_version: version,
        units,
        person,
        ..RecordingStyle::plain(scene, "take")
    }
}

fn bone(separator: char) -> PersonTrack {
    PersonTrack::Bone {
        skeleton: "Skeleton 001".into(),
        separator,
    }
}

fn assert_close(a: Point3, b: Point3, tol: f64, what: &str) {
    let d = a.distance(b);
    assert!(d <= tol, "{what}: {a:?} against {b:?}, {d:.2e} m apart");
}

/// A track of a raw recording by name, in the scene frame.
fn raw_track(scene: &Scene, raw: &RawRecording, name: &str) -> Vec<Option<Point3>> {
    let t = raw
        .tracks
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no track {name}"));
    t.positions
        .iter()
        .map(|p| p.map(|v| scene.capture().to_scene(v, raw.up)))
        .collect()
}

#[test]
fn a_noise_free_export_reads_back_as_the_true_motion_in_every_unit_version_and_person_track() {
    let scene = Scene::lab();
    let d = short(&scene, 11);
    let n = d.n_frames();
    for (version, sep) in [("1.23", '_'), ("1.24", ':'), ("1.25", ':')] {
        for units in [LengthUnit::Meters, LengthUnit::Centimeters, LengthUnit::Millimeters] {
            for person in [PersonTrack::RigidBody("Head".into()), bone(sep)] {
                let st = style(&scene, version, units, person.clone());
                let csv = d.motive_csv(&scene, &st, &exact()).unwrap();
                let what = format!("{version}, {units:?}, {person:?}");
                let raw = RawRecording::parse(csv.as_bytes()).unwrap();
                assert_eq!(raw.take.as_deref(), Some("take"), "{what}");
                assert_eq!(raw.rate_hz, RATE_HZ, "{what}");
                assert_eq!(raw.up, UpAxis::Y, "{what}");
                assert_eq!(raw.times.len(), n, "{what}");
                for (f, t) in raw.times.iter().enumerate() {
                    assert!((t - f as f64 / RATE_HZ).abs() < 1e-6, "{what}: frame {f} at {t} s");
                }
                assert!(raw.warnings.is_empty(), "{what}: {:?}", raw.warnings);
                // the ten objects and the person, nothing else
                assert_eq!(raw.tracks.len(), 11, "{what}");
                let kind = if matches!(person, PersonTrack::Bone { .. }) {
                    BodyKind::Bone
                } else {
                    BodyKind::RigidBody
                };
                assert_eq!(raw.tracks[10].kind, kind, "{what}");
                let rec = Recording::from_raw(&scene, raw, &ReadParams::default()).unwrap();
                assert!(rec.warnings().is_empty(), "{what}: {:?}", rec.warnings());
                // six decimals of the unit, rounded on each axis
                let tol = 0.5e-6 * 3f64.sqrt() / units_per_metre(units) + 1e-12;
                for f in 0..n {
                    assert_close(rec.person().positions()[f], d.motion.person[f], tol, &what);
                    for o in Object::ALL {
                        assert_close(
                            rec.object(o).positions()[f],
                            d.motion.objects[o.index()][f],
                            tol,
                            &format!("{what}, {o}"),
                        );
                    }
                }
            }
        }
    }
}

fn units_per_metre(u: LengthUnit) -> f64 {
    match u {
        LengthUnit::Meters => 1.0,
        LengthUnit::Centimeters => 100.0,
        LengthUnit::Millimeters => 1000.0,
    }
}

/// The rows of a CSV export as cells.
fn cells(csv: &str) -> Vec<Vec<&str>> {
    csv.lines().map(|l| l.split(',').collect()).collect()
}

/// The description row whose cells start with an empty one and `second`.
fn row<'a>(rows: &'a [Vec<&'a str>], second: &str) -> Option<&'a Vec<&'a str>> {
    rows.iter().find(|r| r.len() > 1 && r[0].is_empty() && r[1] == second)
}

#[test]
fn the_header_and_description_rows_follow_the_style() {
    let scene = Scene::lab();
    let d = short(&scene, 12);
    let n = d.n_frames();
    for version in ["1.23", "1.24", "1.25"] {
        let st = style(
            &scene,
            version,
            LengthUnit::Centimeters,
            PersonTrack::RigidBody("Hip".into()),
        );
        let csv = d.motive_csv(&scene, &st, &exact()).unwrap();
        let rows = cells(&csv);
        let header = &rows[0];
        let value = |key: &str| header[header.iter().position(|c| *c == key).unwrap() + 1];
        assert_eq!(value("Format Version"), version);
        assert_eq!(value("Take Name"), "take");
        assert_eq!(value("Capture Frame Rate"), "120.000000");
        assert_eq!(value("Export Frame Rate"), "120.000000");
        assert_eq!(value("Total Frames in Take"), n.to_string());
        assert_eq!(value("Total Exported Frames"), n.to_string());
        assert_eq!(value("Length Units"), "Centimeters");
        assert_eq!(value("Rotation Type"), "Quaternion");
        assert_eq!(rows[1], [""], "a blank line after the header");
        // Type, Name, ID, (Parent,) quantity, axis, then the frames
        let parent = version != "1.23";
        assert_eq!(row(&rows, "Parent").is_some(), parent, "{version}");
        let frames_from = if parent { 8 } else { 7 };
        assert_eq!(rows[frames_from - 1][0], "Frame", "{version}");
        assert_eq!(rows.len(), frames_from + n, "{version}");
        // a rigid body: four rotations, three positions and the marker error, each column
        // naming its body and ID
        let types = row(&rows, "Type").unwrap();
        let names = row(&rows, "Name").unwrap();
        let ids = row(&rows, "ID").unwrap();
        let quantities = &rows[frames_from - 2];
        let axes = &rows[frames_from - 1];
        assert_eq!(types.len(), 2 + 11 * 8, "{version}");
        for (b, name) in Object::ALL
            .map(|o| scene.object(o).body().to_owned())
            .iter()
            .chain([&"Hip".to_owned()])
            .enumerate()
        {
            let c = 2 + 8 * b;
            for k in c..c + 8 {
                assert_eq!(types[k], "Rigid Body");
                assert_eq!(names[k], name.as_str());
                assert_eq!(ids[k], (b + 1).to_string());
            }
            assert_eq!(
                &quantities[c..c + 8],
                [
                    "Rotation",
                    "Rotation",
                    "Rotation",
                    "Rotation",
                    "Position",
                    "Position",
                    "Position",
                    "Mean Marker Error"
                ]
            );
            assert_eq!(&axes[c..c + 8], ["X", "Y", "Z", "W", "X", "Y", "Z", ""]);
        }
        // each frame row: its number, its time, a cell per column
        for (f, r) in rows[frames_from..].iter().enumerate() {
            assert_eq!(r[0], f.to_string());
            assert_eq!(r[1], format!("{:.6}", f as f64 / RATE_HZ));
            assert_eq!(r.len(), types.len());
        }
    }
}

#[test]
fn exporting_every_kth_frame_thins_the_rows_and_states_the_lower_rate() {
    let scene = Scene::lab();
    let d = short(&scene, 13);
    let n = d.n_frames();
    for k in [2usize, 3, 7] {
        let st = RecordingStyle {
            export_every: k,
            ..RecordingStyle::plain(&scene, "thin")
        };
        let csv = d.motive_csv(&scene, &st, &exact()).unwrap();
        let rows = cells(&csv);
        let header = &rows[0];
        let value = |key: &str| header[header.iter().position(|c| *c == key).unwrap() + 1];
        assert_eq!(value("Capture Frame Rate"), "120.000000");
        assert_eq!(value("Export Frame Rate"), format!("{:.6}", RATE_HZ / k as f64));
        assert_eq!(value("Total Frames in Take"), n.to_string());
        assert_eq!(value("Total Exported Frames"), n.div_ceil(k).to_string());
        let raw = RawRecording::parse(csv.as_bytes()).unwrap();
        // the rate as the header writes it, to six decimals
        assert!(
            (raw.rate_hz - RATE_HZ / k as f64).abs() < 1e-6,
            "every {k}: {}",
            raw.rate_hz
        );
        assert_eq!(raw.times.len(), n.div_ceil(k), "every {k}");
        assert!(raw.warnings.is_empty(), "every {k}: {:?}", raw.warnings);
        // the rows are numbered from 0 in steps of one
        let first = rows.iter().position(|r| r[0] == "Frame").unwrap() + 1;
        for (i, r) in rows[first..].iter().enumerate() {
            assert_eq!(r[0], i.to_string(), "every {k}");
        }
        let hip = raw_track(&scene, &raw, "Hip");
        for (i, p) in hip.iter().enumerate() {
            assert!((raw.times[i] - (i * k) as f64 / RATE_HZ).abs() < 1e-6);
            assert_close(p.unwrap(), d.motion.person[i * k], 1e-6, &format!("every {k}, row {i}"));
        }
    }
}

#[test]
fn markers_and_furniture_add_their_bodies_where_they_are() {
    let scene = Scene::lab();
    let d = short(&scene, 14);
    let st = RecordingStyle {
        format_version: "1.25",
        markers: true,
        furniture: true,
        ..RecordingStyle::plain(&scene, "all")
    };
    let csv = d.motive_csv(&scene, &st, &exact()).unwrap();
    let rows = cells(&csv);
    let (types, names, ids, parents) = (
        row(&rows, "Type").unwrap(),
        row(&rows, "Name").unwrap(),
        row(&rows, "ID").unwrap(),
        row(&rows, "Parent").unwrap(),
    );
    let furniture: Vec<_> = scene.furniture().iter().filter(|f| f.body().is_some()).collect();
    assert!(!furniture.is_empty());
    let bodies = 11 + furniture.len();
    // per body 8 columns and 3 markers of 4
    assert_eq!(types.len(), 2 + bodies * (8 + 12));
    for b in 0..bodies {
        let c = 2 + b * 20;
        let body = names[c];
        assert_eq!(ids[c], (b + 1).to_string());
        for m in 0..3 {
            for k in 0..4 {
                let col = c + 8 + 4 * m + k;
                assert_eq!(types[col], "Rigid Body Marker");
                assert_eq!(names[col], format!("{body}:Marker{}", m + 1));
                assert_eq!(ids[col], ((b + 1) * 100 + m + 1).to_string());
                assert_eq!(parents[col], body);
            }
        }
    }
    let raw = RawRecording::parse(csv.as_bytes()).unwrap();
    // markers are not tracks; every furniture body is one, at its footprint's centre and
    // its height
    assert_eq!(raw.tracks.len(), bodies);
    for f in &furniture {
        let c = f.footprint().center();
        for p in raw_track(&scene, &raw, f.body().unwrap()) {
            assert_close(p.unwrap(), Point3::new(c.x, c.y, f.height()), 1e-6, f.name());
        }
    }
    // a marker turns with its body: the marker rows of the person, read by hand
    let hip = names.iter().position(|c| *c == "Hip").unwrap();
    let frames = &rows[rows.iter().position(|r| r[0] == "Frame").unwrap() + 1..];
    let offsets = [(0.12, 0.0, 0.05), (-0.08, 0.1, 0.0), (-0.08, -0.1, 0.02)];
    for (f, r) in frames.iter().enumerate().step_by(97) {
        let (s, c) = d.motion.heading[f].sin_cos();
        let truth = d.motion.person[f];
        for (m, (x, y, z)) in offsets.iter().enumerate() {
            let col = hip + 8 + 4 * m;
            let v: Vec<f64> = r[col..col + 3].iter().map(|x| x.parse().unwrap()).collect();
            let p = scene.capture().to_scene([v[0], v[1], v[2]], UpAxis::Y);
            let want = Point3::new(truth.x + c * x - s * y, truth.y + s * x + c * y, truth.z + z);
            assert_close(p, want, 1e-6, &format!("frame {f}, marker {}", m + 1));
            let quality: f64 = r[col + 3].parse().unwrap();
            assert!((0.9..=1.0).contains(&quality), "frame {f}: quality {quality}");
        }
    }
}

#[test]
fn a_rotation_is_the_heading_about_motives_vertical_and_the_marker_error_is_small() {
    let scene = Scene::lab();
    let d = short(&scene, 15);
    for units in [LengthUnit::Meters, LengthUnit::Millimeters] {
        let st = style(&scene, "1.23", units, PersonTrack::RigidBody("Hip".into()));
        let csv = d.motive_csv(&scene, &st, &exact()).unwrap();
        let rows = cells(&csv);
        let hip = row(&rows, "Name").unwrap().iter().position(|c| *c == "Hip").unwrap();
        let frames = &rows[7..];
        let mut errors = Vec::new();
        for (f, r) in frames.iter().enumerate() {
            let q: Vec<f64> = r[hip..hip + 4].iter().map(|x| x.parse().unwrap()).collect();
            let half = 0.5 * (d.motion.heading[f] - scene.capture().yaw());
            let want = [0.0, half.sin(), 0.0, half.cos()];
            for k in 0..4 {
                assert!((q[k] - want[k]).abs() < 1e-6, "frame {f}: {q:?} against {want:?}");
            }
            errors.push(r[hip + 7].parse::<f64>().unwrap() / units_per_metre(units));
        }
        // |0.3 mm + 0.1 mm · N(0, 1)|
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        assert!(errors.iter().all(|e| *e >= 0.0));
        assert!((mean - 0.0003).abs() < 0.00002, "{units:?}: mean marker error {mean}");
    }
    // with rotation noise the quaternion stays a unit one, near the noise-free one
    let noisy = NoiseParams {
        rotation_sd_deg: 1.0,
        ..exact()
    };
    let csv = d
        .motive_csv(&scene, &RecordingStyle::plain(&scene, "t"), &noisy)
        .unwrap();
    let rows = cells(&csv);
    let hip = row(&rows, "Name").unwrap().iter().position(|c| *c == "Hip").unwrap();
    let mut largest = 0.0f64;
    for (f, r) in rows[7..].iter().enumerate() {
        let q: Vec<f64> = r[hip..hip + 4].iter().map(|x| x.parse().unwrap()).collect();
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 4e-6, "frame {f}: |q| = {norm}");
        let half = 0.5 * (d.motion.heading[f] - scene.capture().yaw());
        // the angle between the two rotations
        let dot = (q[1] * half.sin() + q[3] * half.cos()).abs().min(1.0);
        largest = largest.max(2.0 * dot.acos());
    }
    // three axes of 1° each: far below 10°, but not nothing
    assert!(
        largest > 0.5f64.to_radians() && largest < 10f64.to_radians(),
        "{}",
        largest.to_degrees()
    );
}

/// Runs of `true` in `flags`, as (start, length).
fn runs(flags: impl IntoIterator<Item = bool>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    let mut n = 0;
    for (i, f) in flags.into_iter().enumerate() {
        match (f, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i - s));
                start = None;
            }
            _ => {}
        }
        n = i + 1;
    }
    if let Some(s) = start {
        out.push((s, n - s));
    }
    out
}

#[test]
fn dropouts_are_runs_of_empty_cells_of_the_drawn_lengths() {
    let scene = Scene::lab();
    let d = short(&scene, 16);
    let n = d.n_frames();
    for (lo, hi) in [(4usize, 4usize), (2, 9)] {
        let noise = NoiseParams {
            dropout_rate: 0.02,
            dropout_frames: (lo, hi),
            ..exact()
        };
        let csv = d
            .motive_csv(&scene, &RecordingStyle::plain(&scene, "t"), &noise)
            .unwrap();
        let raw = RawRecording::parse(csv.as_bytes()).unwrap();
        let mut lengths = Vec::new();
        for t in &raw.tracks {
            let rs = runs(t.positions.iter().map(Option::is_none));
            for &(s, len) in &rs {
                // only a run cut by the end of the take is shorter
                assert!(
                    (lo..=hi).contains(&len) || s + len == n && len < lo,
                    "{}: {len} frames lost at {s}, drawn from {lo}..={hi}",
                    t.name
                );
                lengths.push(len);
            }
            // every seen sample is the truth
            let truth: Vec<Point3> = if t.name == "Hip" {
                d.motion.person.clone()
            } else {
                let o = Object::ALL.iter().find(|o| scene.object(**o).body() == t.name).unwrap();
                d.motion.objects[o.index()].clone()
            };
            for (f, p) in t.positions.iter().enumerate() {
                if let Some(v) = p {
                    assert_close(scene.capture().to_scene(*v, raw.up), truth[f], 1e-6, &t.name);
                }
            }
        }
        // about rate × frames × bodies runs start (less the frames they cover)
        let expected = 0.02 * n as f64 * 11.0;
        assert!(
            lengths.len() as f64 > 0.4 * expected && (lengths.len() as f64) < 1.2 * expected,
            "{} runs against about {expected:.0}",
            lengths.len()
        );
        if lo < hi {
            let distinct: std::collections::BTreeSet<_> = lengths.iter().collect();
            assert!(distinct.len() >= 5, "lengths {distinct:?}");
        }
    }
}

#[test]
fn a_jump_moves_a_body_by_the_drawn_size_for_at_most_the_drawn_frames() {
    let scene = Scene::lab();
    let d = short(&scene, 17);
    let noise = NoiseParams {
        jitter_rate: 0.02,
        jitter_size: (0.04, 0.04),
        jitter_frames: 2,
        ..exact()
    };
    let csv = d
        .motive_csv(&scene, &RecordingStyle::plain(&scene, "t"), &noise)
        .unwrap();
    let raw = RawRecording::parse(csv.as_bytes()).unwrap();
    let hip = raw_track(&scene, &raw, "Hip");
    let mut jumps = 0;
    let mut long = 0;
    let mut highest = 0.0f64;
    let offsets: Vec<Point3> = hip
        .iter()
        .zip(&d.motion.person)
        .map(|(p, t)| {
            let p = p.unwrap();
            Point3::new(p.x - t.x, p.y - t.y, p.z - t.z)
        })
        .collect();
    let moved = offsets.iter().map(|o| o.x.abs() + o.y.abs() + o.z.abs() > 1e-5);
    for (s, len) in runs(moved) {
        assert!(len <= 2, "moved for {len} frames from {s}");
        long += usize::from(len == 2);
        jumps += 1;
        for o in &offsets[s..s + len] {
            // each offset is the difference of two positions rounded to 1e-6 m per axis
            assert_close(*o, offsets[s], 2e-6, "one offset per jump");
            let horizontal = o.x.hypot(o.y);
            assert!((horizontal - 0.04).abs() < 3e-6, "frame {s}: {horizontal} m across");
            assert!(o.z.abs() <= 0.02 + 1e-6, "frame {s}: {} m up", o.z);
            highest = highest.max(o.z.abs());
        }
    }
    let expected = 0.02 * d.n_frames() as f64;
    assert!(
        jumps as f64 > 0.5 * expected && (jumps as f64) < 1.2 * expected,
        "{jumps} jumps, about {expected:.0} expected"
    );
    assert!(long > 0 && long < jumps, "{long} of {jumps} jumps last two frames");
    // up or down by up to half the size
    assert!(highest > 0.016, "the highest jump {highest} m up or down");
}

#[test]
fn each_bad_noise_parameter_is_named_and_the_edges_of_the_ranges_are_kept() {
    let base = NoiseParams::default();
    assert!(base.check().is_ok());
    let bad: Vec<(NoiseParams, &str)> = vec![
        (
            NoiseParams {
                position_sd: -0.001,
                ..base.clone()
            },
            "position_sd = -0.001",
        ),
        (
            NoiseParams {
                position_sd: f64::NAN,
                ..base.clone()
            },
            "position_sd = NaN",
        ),
        (
            NoiseParams {
                rotation_sd_deg: f64::INFINITY,
                ..base.clone()
            },
            "rotation_sd_deg = inf",
        ),
        (
            NoiseParams {
                jitter_size: (-0.01, 0.2),
                ..base.clone()
            },
            "jitter_size.0 = -0.01",
        ),
        (
            NoiseParams {
                jitter_rate: 0.11,
                ..base.clone()
            },
            "jitter_rate = 0.11",
        ),
        (
            NoiseParams {
                jitter_rate: -1e-9,
                ..base.clone()
            },
            "jitter_rate = -0.000000001",
        ),
        (
            NoiseParams {
                dropout_rate: f64::NAN,
                ..base.clone()
            },
            "dropout_rate = NaN",
        ),
        (
            NoiseParams {
                jitter_size: (0.1, 0.09),
                ..base.clone()
            },
            "jitter_size.1 = 0.09",
        ),
        (
            NoiseParams {
                jitter_size: (0.1, f64::INFINITY),
                ..base.clone()
            },
            "jitter_size.1 = inf",
        ),
        (
            NoiseParams {
                jitter_frames: 0,
                ..base.clone()
            },
            "jitter_frames = 0",
        ),
        (
            NoiseParams {
                dropout_frames: (0, 3),
                ..base.clone()
            },
            "dropout_frames = 0",
        ),
        (
            NoiseParams {
                dropout_frames: (5, 4),
                ..base.clone()
            },
            "dropout_frames = 5",
        ),
    ];
    for (p, want) in bad {
        let e = p.check().unwrap_err().to_string();
        assert!(e.starts_with(&format!("parameter {want}:")), "{e}, wanted {want}");
    }
    let edges = [
        NoiseParams {
            position_sd: 0.0,
            rotation_sd_deg: 0.0,
            ..base.clone()
        },
        NoiseParams {
            jitter_rate: 0.1,
            dropout_rate: 0.1,
            ..base.clone()
        },
        NoiseParams {
            jitter_rate: 0.0,
            dropout_rate: 0.0,
            ..base.clone()
        },
        NoiseParams {
            jitter_size: (0.0, 0.0),
            jitter_frames: 1,
            ..base.clone()
        },
        NoiseParams {
            dropout_frames: (1, 1),
            ..base.clone()
        },
    ];
    for p in edges {
        assert!(p.check().is_ok(), "{p:?}");
    }
    // the writer checks them first
    let scene = Scene::lab();
    let d = short(&scene, 18);
    let e = d
        .motive_csv(
            &scene,
            &RecordingStyle::plain(&scene, "t"),
            &NoiseParams {
                jitter_frames: 0,
                ..base
            },
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("jitter_frames"), "{e}");
}

#[test]
fn a_person_track_the_scene_cannot_name_is_an_error() {
    let scene = Scene::lab();
    let d = short(&scene, 19);
    let mut st = RecordingStyle::plain(&scene, "t");
    st.person = PersonTrack::RigidBody("Torso".into());
    let e = d.motive_csv(&scene, &st, &exact()).unwrap_err().to_string();
    assert_eq!(
        e,
        "parameter style.person = 0: a person rigid body the scene does not name"
    );
    st.export_every = 0;
    let e = d.motive_csv(&scene, &st, &exact()).unwrap_err().to_string();
    assert_eq!(e, "parameter style.export_every = 0: must be at least 1");
    // a scene without a skeleton bone: a bone is refused, the plain style takes the body
    let boneless = Scene::from_ron(&Scene::lab_ron().replace("bone: Some(\"Hip\")", "bone: None")).unwrap();
    assert!(boneless.person().bone.is_none());
    let st = RecordingStyle {
        person: bone('_'),
        ..RecordingStyle::plain(&boneless, "t")
    };
    let e = write_motive_csv(&boneless, &d.motion, &st, &exact(), &mut rng(0, 1))
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "parameter style.person = 0: the scene names no skeleton bone for the person"
    );
    assert_eq!(
        RecordingStyle::plain(&boneless, "t").person,
        PersonTrack::RigidBody("Hip".into())
    );
}

#[test]
fn the_plain_style_and_the_random_styles() {
    let scene = Scene::lab();
    let plain = RecordingStyle::plain(&scene, "name");
    assert_eq!(
        plain,
        RecordingStyle {
            format_version: "1.23",
            units: LengthUnit::Meters,
            person: PersonTrack::RigidBody("Hip".into()),
            markers: false,
            furniture: false,
            take: "name".into(),
            export_every: 1,
        }
    );
    // a scene that tracks its person by a bone only
    let bone_only = Scene::from_ron(&Scene::lab_ron().replace("bodies: [\"Hip\", \"Head\"]", "bodies: []")).unwrap();
    assert_eq!(RecordingStyle::plain(&bone_only, "t").person, bone('_'));
    let mut r = rng(5, 2);
    let draws: Vec<RecordingStyle> = (0..600).map(|_| RecordingStyle::random(&scene, "x", &mut r)).collect();
    let share = |f: &dyn Fn(&RecordingStyle) -> bool| draws.iter().filter(|s| f(s)).count() as f64 / draws.len() as f64;
    for v in ["1.23", "1.24", "1.25"] {
        let s = share(&|s| s.format_version == v);
        assert!((s - 1.0 / 3.0).abs() < 0.07, "version {v}: {s}");
    }
    for u in [LengthUnit::Meters, LengthUnit::Centimeters, LengthUnit::Millimeters] {
        let s = share(&|s| s.units == u);
        assert!((s - 1.0 / 3.0).abs() < 0.07, "{u:?}: {s}");
    }
    let bones = share(&|s| matches!(s.person, PersonTrack::Bone { .. }));
    assert!((bones - 0.3).abs() < 0.06, "bones {bones}");
    for body in ["Hip", "Head"] {
        let s = share(&|s| s.person == PersonTrack::RigidBody(body.into()));
        assert!((s - 0.35).abs() < 0.07, "{body}: {s}");
    }
    let markers = share(&|s| s.markers);
    assert!((markers - 0.2).abs() < 0.05, "markers {markers}");
    let furniture = share(&|s| s.furniture);
    assert!((furniture - 0.3).abs() < 0.06, "furniture {furniture}");
    for s in &draws {
        assert_eq!(s.take, "x");
        assert_eq!(s.export_every, 1);
        if let PersonTrack::Bone { skeleton, separator } = &s.person {
            assert_eq!(skeleton, "Skeleton 001");
            assert_eq!(*separator, if s.format_version == "1.23" { '_' } else { ':' });
        }
    }
    // without person bodies every draw is the bone
    let mut r = rng(6, 2);
    for _ in 0..50 {
        assert!(matches!(
            RecordingStyle::random(&bone_only, "x", &mut r).person,
            PersonTrack::Bone { .. }
        ));
    }
}

#[test]
fn marker_noise_has_its_standard_deviation_and_a_jump_moves_the_markers_with_their_body() {
    let scene = Scene::lab();
    let d = short(&scene, 20);
    // 1 mm per axis, recorded in millimetres
    let noise = NoiseParams {
        position_sd: 0.001,
        ..exact()
    };
    let st = RecordingStyle {
        units: LengthUnit::Millimeters,
        ..RecordingStyle::plain(&scene, "t")
    };
    let raw = RawRecording::parse(d.motive_csv(&scene, &st, &noise).unwrap().as_bytes()).unwrap();
    let hip = raw_track(&scene, &raw, "Hip");
    let mut sq = [0.0; 3];
    for (p, t) in hip.iter().zip(&d.motion.person) {
        let p = p.unwrap();
        for (k, e) in [p.x - t.x, p.y - t.y, p.z - t.z].into_iter().enumerate() {
            sq[k] += e * e;
        }
    }
    for s in sq {
        let sd = (s / hip.len() as f64).sqrt();
        assert!((sd - 0.001).abs() < 0.0001, "{sd} m");
    }
    // the markers' noise too: the first marker, 12 cm ahead of the hip and 5 cm above it
    let csv = d
        .motive_csv(
            &scene,
            &RecordingStyle {
                markers: true,
                ..st.clone()
            },
            &noise,
        )
        .unwrap();
    let rows = cells(&csv);
    let col = row(&rows, "Name")
        .unwrap()
        .iter()
        .position(|c| *c == "Hip:Marker1")
        .unwrap();
    let first = rows.iter().position(|r| r[0] == "Frame").unwrap() + 1;
    let mut sq = [0.0; 3];
    for (f, r) in rows[first..].iter().enumerate() {
        let v: Vec<f64> = r[col..col + 3]
            .iter()
            .map(|x| x.parse::<f64>().unwrap() / 1000.0)
            .collect();
        let p = scene.capture().to_scene([v[0], v[1], v[2]], UpAxis::Y);
        let (h, (s, c)) = (d.motion.person[f], d.motion.heading[f].sin_cos());
        let want = [h.x + 0.12 * c, h.y + 0.12 * s, h.z + 0.05];
        for (k, (got, want)) in [p.x, p.y, p.z].into_iter().zip(want).enumerate() {
            sq[k] += (got - want).powi(2);
        }
    }
    for s in sq {
        let sd = (s / (rows.len() - first) as f64).sqrt();
        assert!((sd - 0.001).abs() < 0.0001, "markers: {sd} m");
    }
    // with jumps and markers, no noise: each marker keeps its place on its body, jumps and
    // all
    let noise = NoiseParams {
        jitter_rate: 0.05,
        ..exact()
    };
    let st = RecordingStyle {
        markers: true,
        ..RecordingStyle::plain(&scene, "t")
    };
    let csv = d.motive_csv(&scene, &st, &noise).unwrap();
    let rows = cells(&csv);
    let names = row(&rows, "Name").unwrap();
    let first = rows.iter().position(|r| r[0] == "Frame").unwrap() + 1;
    let offsets = [(0.12, 0.0, 0.05), (-0.08, 0.1, 0.0), (-0.08, -0.1, 0.02)];
    let hip = names.iter().position(|c| *c == "Hip").unwrap();
    let mut jumped = 0;
    for (f, r) in rows[first..].iter().enumerate() {
        let at = |c: usize| {
            let v: Vec<f64> = r[c..c + 3].iter().map(|x| x.parse().unwrap()).collect();
            scene.capture().to_scene([v[0], v[1], v[2]], UpAxis::Y)
        };
        let body = at(hip + 4);
        let truth = d.motion.person[f];
        jumped += usize::from(body.plane().distance(truth.plane()) > 0.004);
        let (s, c) = d.motion.heading[f].sin_cos();
        for (m, (x, y, z)) in offsets.iter().enumerate() {
            let want = Point3::new(body.x + c * x - s * y, body.y + s * x + c * y, body.z + z);
            assert_close(at(hip + 8 + 4 * m), want, 2e-6, &format!("frame {f}, marker {}", m + 1));
        }
    }
    assert!(jumped > 20, "{jumped} frames jumped");
}

#[test]
fn rotations_are_given_in_a_turned_capture_frame() {
    // Motive's axes turned by 30° in the scene: the quaternion turns by the heading less
    // the frame's yaw, and positions read back through the frame
    let scene = Scene::from_ron(&Scene::lab_ron().replace(
        "capture: (origin: (2.0, 2.0))",
        "capture: (origin: (2.0, 2.0), yaw_deg: 30.0)",
    ))
    .unwrap();
    assert!((scene.capture().yaw() - 30f64.to_radians()).abs() < 1e-12);
    let d = short(&scene, 21);
    let csv = d
        .motive_csv(&scene, &RecordingStyle::plain(&scene, "t"), &exact())
        .unwrap();
    let rows = cells(&csv);
    let hip = row(&rows, "Name").unwrap().iter().position(|c| *c == "Hip").unwrap();
    for (f, r) in rows[7..].iter().enumerate() {
        let q: Vec<f64> = r[hip..hip + 4].iter().map(|x| x.parse().unwrap()).collect();
        let half = 0.5 * (d.motion.heading[f] - 30f64.to_radians());
        assert!(
            (q[1] - half.sin()).abs() < 1e-6 && (q[3] - half.cos()).abs() < 1e-6,
            "frame {f}: {q:?}"
        );
    }
    let rec = Recording::parse(&scene, csv.as_bytes(), &ReadParams::default()).unwrap();
    for f in (0..d.n_frames()).step_by(50) {
        assert_close(
            rec.person().positions()[f],
            d.motion.person[f],
            2e-6,
            &format!("frame {f}"),
        );
    }
}
