//! Reading Motive CSV exports: the layouts of Motive 2 and 3, units, skeleton bones, gaps,
//! spikes, and every bad recording the issue names, on a small synthetic take (a person
//! carrying the blue cup from the big shelf to the table) written here frame by frame, and
//! on `fixtures/recordings/task1_short.csv` with one row or header value changed.

#[path = "support/hip_track.rs"]
mod hip_track;

use hip_track::{fixture_csv, hip_offsets_csv};
use hirl_scene::{
    BranchAction, EventKind, ExtractParams, Location, MacroAction, Object, Point3, RawRecording, ReadParams, Recording,
    Scene, SceneError, Sequences, UpAxis, Warning, Zone, extract,
};

const RATE: f64 = 120.0;
const FRAMES: usize = 450;

/// The take: the person stands at the big shelf, lifts the blue cup (frames 120–150),
/// walks to the table (150–300), puts the cup down (300–330) and stands.
#[derive(Clone)]
struct Take {
    person: Vec<Option<Point3>>,
    objects: Vec<Vec<Option<Point3>>>,
    extra: Vec<(String, Vec<Option<Point3>>)>,
}

fn lerp(a: Point3, b: Point3, t: f64) -> Point3 {
    a.lerp(b, t.clamp(0.0, 1.0))
}

fn take() -> Take {
    let start = Point3::new(0.85, 2.5, 1.0);
    let end = Point3::new(1.66, 2.5, 1.0);
    let person: Vec<Point3> = (0..FRAMES)
        .map(|f| lerp(start, end, (f as f64 - 150.0) / 150.0))
        .collect();
    let carry = |f: usize| {
        let p = person[f];
        Point3::new(p.x + 0.3, p.y, 0.95)
    };
    let rest = [
        Point3::new(0.28, 2.5, 0.75),
        Point3::new(3.0, 0.3, 0.4),
        Point3::new(3.2, 0.3, 0.4),
        Point3::new(3.4, 0.3, 0.8),
        Point3::new(0.28, 2.2, 0.35),
        Point3::new(0.28, 2.8, 0.35),
        Point3::new(0.28, 2.2, 1.15),
        Point3::new(0.28, 2.8, 1.15),
        Point3::new(2.9, 2.3, 0.75),
        Point3::new(0.28, 2.5, 1.55),
    ];
    let slot = Point3::new(2.1, 2.5, 0.75);
    let cup: Vec<Point3> = (0..FRAMES)
        .map(|f| match f {
            0..=120 => rest[0],
            121..=150 => lerp(rest[0], carry(150), (f - 120) as f64 / 30.0),
            151..=299 => carry(f),
            300..=330 => lerp(carry(300), slot, (f - 300) as f64 / 30.0),
            _ => slot,
        })
        .collect();
    let mut objects: Vec<Vec<Option<Point3>>> = rest.iter().map(|r| vec![Some(*r); FRAMES]).collect();
    objects[0] = cup.into_iter().map(Some).collect();
    Take {
        person: person.into_iter().map(Some).collect(),
        objects,
        extra: Vec::new(),
    }
}

struct Layout {
    version: &'static str,
    units: (&'static str, f64),
    person: &'static str,
    person_kind: &'static str,
}

const MOTIVE2: Layout = Layout {
    version: "1.23",
    units: ("Meters", 1.0),
    person: "Hip",
    person_kind: "Rigid Body",
};

/// Writes a take as Motive does: rigid bodies with rotation, position and mean marker
/// error; a bone with rotation and position.
fn motive(scene: &Scene, t: &Take, l: &Layout) -> String {
    let mut bodies: Vec<(&str, String, &Vec<Option<Point3>>)> = Vec::new();
    for (o, track) in scene.objects().iter().zip(&t.objects) {
        bodies.push(("Rigid Body", o.body().to_owned(), track));
    }
    bodies.push((l.person_kind, l.person.to_owned(), &t.person));
    for (name, track) in &t.extra {
        bodies.push(("Rigid Body", name.clone(), track));
    }
    let mut out = format!(
        "Format Version,{},Take Name,test,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,\
         Total Exported Frames,{FRAMES},Rotation Type,Quaternion,Length Units,{},Coordinate Space,Global\n\n",
        l.version, l.units.0
    );
    let mut rows = [
        String::from(",Type"),
        String::from(",Name"),
        String::from(",ID"),
        String::from(",Parent"),
        String::from(","),
        String::from("Frame,Time (Seconds)"),
    ];
    for (i, (kind, name, _)) in bodies.iter().enumerate() {
        let mut cols = vec![
            ("Rotation", "X"),
            ("Rotation", "Y"),
            ("Rotation", "Z"),
            ("Rotation", "W"),
            ("Position", "X"),
            ("Position", "Y"),
            ("Position", "Z"),
        ];
        if *kind == "Rigid Body" {
            cols.push(("Mean Marker Error", ""));
        }
        for (q, a) in cols {
            rows[0] += &format!(",{kind}");
            rows[1] += &format!(",{name}");
            rows[2] += &format!(",{}", i + 1);
            rows[3] += ",";
            rows[4] += &format!(",{q}");
            rows[5] += &format!(",{a}");
        }
    }
    for (i, r) in rows.iter().enumerate() {
        if i == 3 && l.version == "1.23" {
            continue;
        }
        out += r;
        out.push('\n');
    }
    for f in 0..FRAMES {
        out += &format!("{f},{:.6}", f as f64 / RATE);
        for (kind, _, track) in &bodies {
            let error = *kind == "Rigid Body";
            match track[f] {
                Some(p) => {
                    let v = scene.capture().from_scene(p, UpAxis::Y).map(|x| x * l.units.1);
                    out += &format!(",0,0,0,1,{:.6},{:.6},{:.6}", v[0], v[1], v[2]);
                    if error {
                        out += ",0.000300";
                    }
                }
                None => out += if error { ",,,,,,,," } else { ",,,,,,," },
            }
        }
        out.push('\n');
    }
    out
}

fn read(scene: &Scene, text: &str) -> Result<Sequences, SceneError> {
    let rec = Recording::parse(scene, text.as_bytes(), &ReadParams::default())?;
    extract(scene, &rec, &ExtractParams::default())
}

fn kinds(s: &Sequences) -> Vec<EventKind> {
    s.events.iter().map(|e| e.kind).collect()
}

fn expected_kinds() -> Vec<EventKind> {
    let cup = Object::ALL[0];
    vec![
        EventKind::Grasp {
            object: cup,
            from: Location::BigShelf,
        },
        EventKind::Zone {
            from: Zone::BigShelf,
            to: Zone::Away,
        },
        EventKind::Zone {
            from: Zone::Away,
            to: Zone::Table,
        },
        EventKind::Release {
            object: cup,
            to: Location::Table,
        },
    ]
}

#[test]
fn a_carry_is_read_as_one_macro_action_at_every_level() {
    let scene = Scene::lab();
    let s = read(&scene, &motive(&scene, &take(), &MOTIVE2)).unwrap();
    assert_eq!((s.frames, s.rate_hz), (FRAMES, RATE));
    assert_eq!(kinds(&s), expected_kinds());
    // the grasp starts at frame 121, the cup comes to rest at 330; the smoothing windows
    // (±3 and ±4 frames) bound how far the reader may place them
    assert!(s.events[0].frame.abs_diff(121) <= 7, "{:?}", s.events[0]);
    assert!(s.events[3].frame.abs_diff(330) <= 7, "{:?}", s.events[3]);
    assert_eq!(s.initial.to_string(), "1,2,2,2,1,1,1,1,0,1,1");
    let states: Vec<String> = s.world_states.iter().map(|w| w.value.to_string()).collect();
    assert_eq!(
        states,
        [
            "1,2,2,2,1,1,1,1,0,1,1",
            "3,2,2,2,1,1,1,1,0,1,1",
            "3,2,2,2,1,1,1,1,0,1,3",
            "3,2,2,2,1,1,1,1,0,1,0",
            "0,2,2,2,1,1,1,1,0,1,0"
        ]
    );
    let h1: Vec<String> = s.h1.iter().map(|h| h.value.to_string()).collect();
    assert_eq!(h1, ["[0,4,0,4,1,1]", "[1,3,0,4,1,1]"]);
    assert_eq!(s.segments.len(), 1);
    let seg = &s.segments[0];
    assert_eq!(seg.macro_action, Some(MacroAction::CupShelvesToTable));
    assert_eq!((seg.from, seg.to), (Some(Location::BigShelf), Location::Table));
    for w in seg.states.windows(2) {
        let a = BranchAction::between(MacroAction::CupShelvesToTable, &w[0].value, &w[1].value);
        assert!(a.is_some(), "{} -> {} is no branch action", w[0].value, w[1].value);
    }
    assert_eq!(s.paths.len(), 1);
    let p = &s.paths[0];
    assert_eq!((p.from, p.to), (Zone::BigShelf, Zone::Table));
    assert!(p.cells.windows(2).all(|w| w[0].is_adjacent8(w[1]) && w[0] != w[1]));
    assert_eq!(
        p.cells[0],
        scene.grid().cell_at(scene.way_point(Zone::BigShelf)).unwrap()
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

#[test]
fn motive3_layout_millimetres_and_a_skeleton_bone_read_the_same() {
    let scene = Scene::lab();
    for layout in [
        Layout {
            version: "1.25",
            units: ("Millimeters", 1000.0),
            person: "Skeleton 001:Hip",
            person_kind: "Bone",
        },
        Layout {
            version: "1.24",
            units: ("Centimeters", 100.0),
            person: "Skeleton 001_Hip",
            person_kind: "Bone",
        },
        Layout {
            version: "1.23",
            units: ("Meters", 1.0),
            person: "Head",
            person_kind: "Rigid Body",
        },
    ] {
        let s = read(&scene, &motive(&scene, &take(), &layout)).unwrap();
        assert_eq!(kinds(&s), expected_kinds(), "{}", layout.version);
    }
}

#[test]
fn gaps_are_interpolated_up_to_the_limit_and_flagged_beyond() {
    let scene = Scene::lab();
    let mut t = take();
    for f in 200..240 {
        t.objects[0][f] = None; // 0.33 s while carried
    }
    for f in 10..110 {
        t.objects[8][f] = None; // 0.83 s of the jug at rest
    }
    let s = read(&scene, &motive(&scene, &t, &MOTIVE2)).unwrap();
    assert_eq!(kinds(&s), expected_kinds());
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(matches!(&s.warnings[0], Warning::LongGap { body, start: 10, end: 109, .. } if body == "jug"));
}

#[test]
fn spikes_are_repaired_with_a_warning() {
    let scene = Scene::lab();
    let mut t = take();
    for f in 77..79 {
        t.objects[8][f] = Some(Point3::new(3.3, 2.6, 0.9));
    }
    t.person[260] = Some(Point3::new(1.0, 3.0, 1.0));
    let s = read(&scene, &motive(&scene, &t, &MOTIVE2)).unwrap();
    assert_eq!(kinds(&s), expected_kinds());
    let spikes: Vec<String> = s.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(spikes.len(), 2, "{spikes:?}");
    assert!(spikes[0].contains("frame 260, body Hip"), "{}", spikes[0]);
    assert!(spikes[1].contains("frame 77, body jug: 2 frame(s)"), "{}", spikes[1]);
}

#[test]
fn furniture_away_from_the_scene_is_flagged() {
    let scene = Scene::lab();
    let mut t = take();
    t.extra
        .push(("table".into(), vec![Some(Point3::new(2.6, 2.8, 0.75)); FRAMES]));
    t.extra
        .push(("big_shelf".into(), vec![Some(Point3::new(0.28, 2.5, 1.8)); FRAMES]));
    let s = read(&scene, &motive(&scene, &t, &MOTIVE2)).unwrap();
    assert_eq!(kinds(&s), expected_kinds());
    assert_eq!(s.warnings.len(), 1);
    assert!(
        s.warnings[0].to_string().contains("body table: 0.300 m"),
        "{}",
        s.warnings[0]
    );
}

/// Each bad recording gives one clear error naming what is wrong and where.
#[test]
fn bad_recordings_are_clear_errors() {
    let scene = Scene::lab();
    let good = motive(&scene, &take(), &MOTIVE2);
    let check = |text: &str, fragments: &[&str]| {
        let e = read(&scene, text).map(|_| ()).unwrap_err().to_string();
        for f in fragments {
            assert!(e.contains(f), "expected {f:?} in: {e}");
        }
    };
    // a file cut in the middle of a row
    let cut = good.len() - good.len() / 3;
    check(&good[..cut], &["truncated", "frame", "fields where the header has"]);
    // a file cut at the end of a row
    let row_end = good[..cut].rfind('\n').unwrap() + 1;
    check(&good[..row_end], &["truncated: the header announces 450 frames"]);
    // renames a body in the Name row
    let rename = |from: &str, to: &str| {
        good.lines()
            .map(|l| {
                if l.starts_with(",Name,") {
                    l.replace(&format!(",{from}"), &format!(",{to}"))
                } else {
                    l.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    check(&rename("cup_blue", "mug"), &["unknown rigid body \"mug\""]);
    check(
        &rename("cup_pink", "cup_blue"),
        &["duplicated rigid body \"cup_blue\" (columns 3 and 11)"],
    );
    check(&rename("Hip", "Pelvis"), &["unknown rigid body \"Pelvis\""]);
    let lines: Vec<&str> = good.lines().collect();
    let data = |f: usize| lines.iter().position(|l| l.starts_with(&format!("{f},"))).unwrap();
    let mut nan = lines.clone();
    let mut cells: Vec<String> = nan[data(50)].split(',').map(str::to_owned).collect();
    cells[2 + 8 * 3 + 5] = "NaN".into(); // cup_green, position Y
    let row = cells.join(",");
    nan[data(50)] = &row;
    check(
        &(nan.join("\n") + "\n"),
        &["frame 50, column 32 (cup_green)", "not finite"],
    );
    let mut back = lines.clone();
    let row = back[data(90)].replacen("0.750000", "0.500000", 1);
    back[data(90)] = &row;
    check(&(back.join("\n") + "\n"), &["frame 90", "time goes backwards"]);
    check(&good.replacen("Format Version,1.23,", "", 1), &["Format Version"]);
    check(
        &good.replacen("Meters", "Furlongs", 1),
        &["unknown length units \"furlongs\""],
    );
    let mut bad_number = lines.clone();
    let row = bad_number[data(7)].replacen(",0.000300", ",x0.3", 1);
    bad_number[data(7)] = &row;
    check(
        &(bad_number.join("\n") + "\n"),
        &["frame 7", "cup_blue", "\"x0.3\" is not a number"],
    );
    check("", &["empty file"]);
    check("Frame,Time\n", &["Format Version"]);

    let with = |edit: &dyn Fn(&mut Take)| {
        let mut t = take();
        edit(&mut t);
        motive(&scene, &t, &MOTIVE2)
    };
    // two objects in hand: the blue plate (on the big shelf) is lifted too and carried,
    // found at its lift (frames 130-160; the running mean of 9 frames starts a motion up
    // to 4 frames early)
    let two = with(&|t| {
        let rest = t.objects[4][0].unwrap();
        let hand = |f: usize| t.person[f].map(|p| Point3::new(p.x + 0.2, p.y - 0.2, 0.85)).unwrap();
        for f in 130..FRAMES {
            t.objects[4][f] = Some(if f < 160 {
                lerp(rest, hand(160), (f - 130) as f64 / 30.0)
            } else {
                hand(f)
            });
        }
    });
    let e = read(&scene, &two).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("cup_blue and plate_blue are both held"), "{e}");
    let frame: usize = e
        .split("frame ")
        .nth(1)
        .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame in: {e}"));
    assert!((126..=160).contains(&frame), "{e}");
    // the jug jumps a metre and stays
    check(
        &with(&|t| {
            for f in 200..FRAMES {
                t.objects[8][f] = Some(Point3::new(2.9, 1.3, 0.75));
            }
        }),
        &["frame 200, body jug: teleports 1.000 m"],
    );
    // the red cup slides along the small shelf with nobody near
    check(
        &with(&|t| {
            for f in 200..FRAMES {
                let d = ((f - 200) as f64 * 0.002).min(0.2);
                t.objects[2][f] = Some(Point3::new(3.2 - d, 0.3, 0.4));
            }
        }),
        &["body cup_red: moves while the person is", "m away"],
    );
    // the blue cup put on the floor, and the person walks off
    check(
        &with(&|t| {
            let floor = Point3::new(1.9, 2.1, 0.0);
            let hand = t.objects[0][300].unwrap();
            for f in 300..FRAMES {
                t.objects[0][f] = Some(lerp(hand, floor, (f - 300) as f64 / 30.0));
                t.person[f] = Some(lerp(
                    Point3::new(1.66, 2.5, 1.0),
                    Point3::new(3.5, 1.2, 1.0),
                    (f as f64 - 330.0) / 100.0,
                ));
            }
        }),
        &["body cup_blue: rests at (1.900, 2.100, 0.000) m, on no surface"],
    );
    // no person at all
    check(
        &motive(
            &scene,
            &take(),
            &Layout {
                person: "Skeleton 001_Knee",
                person_kind: "Bone",
                ..MOTIVE2
            },
        ),
        &["no rigid body \"Hip or Head\"", "the person"],
    );
    // an object never seen
    check(
        &with(&|t| t.objects[9] = vec![None; FRAMES]),
        &["body bowl: no valid sample"],
    );
}

/// The lines of `fixtures/recordings/task1_short.csv` (268 frames, frame `f` on line `f + 8`).
fn fixture_lines() -> Vec<String> {
    fixture_csv().lines().map(str::to_owned).collect()
}

fn parse_lines(lines: &[String]) -> Result<RawRecording, SceneError> {
    RawRecording::parse((lines.join("\n") + "\n").as_bytes())
}

#[test]
fn a_frame_row_longer_than_the_header_is_an_error() {
    let mut lines = fixture_lines();
    assert!(lines[107].starts_with("100,"));
    let mut cells: Vec<&str> = lines[107].split(',').collect();
    assert_eq!(cells.len(), 90);
    cells.insert(45, "0.5");
    lines[107] = cells.join(",");
    let e = parse_lines(&lines).unwrap_err().to_string();
    assert_eq!(e, "line 108, frame 100: 91 fields where the header has 90");
    // empty cells past the header are not data either
    let mut lines = fixture_lines();
    lines[107].push(',');
    let e = parse_lines(&lines).unwrap_err().to_string();
    assert_eq!(e, "line 108, frame 100: 91 fields where the header has 90");
}

#[test]
fn an_unreadable_frame_count_in_the_header_is_an_error() {
    // cut to 143 of the 268 frames: the count must not be dropped silently
    let lines: Vec<String> = fixture_lines()[..7 + 143].to_vec();
    let e = parse_lines(&lines).unwrap_err().to_string();
    assert_eq!(e, "truncated: the header announces 268 frames, the file holds 143");
    for value in ["268x", "-5", "", "2.68e2"] {
        let mut cut = lines.clone();
        cut[0] = cut[0].replacen(
            "Total Exported Frames,268,",
            &format!("Total Exported Frames,{value},"),
            1,
        );
        let e = parse_lines(&cut).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("line 1: \"Total Exported Frames\" is {value:?}, not a whole number of frames")
        );
    }
}

#[test]
fn a_value_that_is_not_finite_names_its_column() {
    // a position, a rotation and a rotation of the next body
    for (column, body, text) in [
        (7, "cup_blue", "NaN"),
        (3, "cup_blue", "inf"),
        (11, "cup_pink", "-Infinity"),
    ] {
        let mut lines = fixture_lines();
        assert!(lines[20].starts_with("13,"));
        let mut cells: Vec<&str> = lines[20].split(',').collect();
        cells[column - 1] = text;
        lines[20] = cells.join(",");
        let e = parse_lines(&lines).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("line 21, frame 13, column {column} ({body}): value {text:?} is not finite")
        );
    }
}

/// A Hip track of 19 samples at 120 Hz: a short piece, a long one with a spike-sized step at
/// each end, and another short piece. Both short pieces find a spike at an edge of the long
/// one; the two trims must not overlap.
#[test]
fn a_piece_with_spikes_at_both_ends_is_trimmed_without_overlapping() {
    let offsets = [
        0.0, 0.0, 0.0, 0.07, 0.1, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05, 0.0, 0.03, 0.03, 0.03, 0.03, 0.1, 0.1, 0.1,
    ];
    let text = hip_offsets_csv(&offsets);
    let scene = Scene::lab();
    let rec = Recording::parse(&scene, text.as_bytes(), &ReadParams::default()).unwrap();
    assert_eq!(rec.n_frames(), offsets.len());
    let spikes = rec
        .warnings()
        .iter()
        .filter(|w| matches!(w, Warning::Spike { body, .. } if body == "Hip"))
        .count();
    assert!(spikes >= 1, "{:?}", rec.warnings());
}

#[test]
fn without_the_export_rate_the_rows_times_give_the_rate() {
    let fixture = fixture_csv();
    // the header then gives only the capture rate, 120 Hz; the rows are 1/30 s apart
    let without = fixture.replacen("Export Frame Rate,30.000000,", "", 1);
    assert!(without != fixture);
    let scene = Scene::lab();
    let full = read(&scene, &fixture).unwrap();
    let s = read(&scene, &without).unwrap();
    assert_eq!(s.rate_hz, 30.0);
    assert_eq!(s.events, full.events);
    let rec = Recording::parse(&scene, without.as_bytes(), &ReadParams::default()).unwrap();
    assert!(
        rec.warnings()
            .iter()
            .any(|w| matches!(w, Warning::RateFromTimes { stated, measured } if *stated == 120.0 && (*measured - 30.0).abs() < 1e-9)),
        "{:?}",
        rec.warnings()
    );
}

#[test]
fn a_frame_rate_that_is_not_a_positive_number_is_an_error() {
    let lines = fixture_lines();
    assert!(lines[0].contains("Export Frame Rate,30.000000,"));
    let with_rate = |value: &str| {
        let mut bad = lines.clone();
        bad[0] = bad[0].replacen(
            "Export Frame Rate,30.000000,",
            &format!("Export Frame Rate,{value},"),
            1,
        );
        parse_lines(&bad).unwrap_err().to_string()
    };
    for value in ["-30", "0", "inf", "NaN"] {
        assert_eq!(with_rate(value), format!("line 1: frame rate {value} must be positive"));
    }
    assert_eq!(with_rate("thirty"), "line 1: frame rate \"thirty\" is not a number");
}

/// Sets cell `column` (one-based) of line `line` (one-based) to `value`.
fn set_cell(lines: &mut [String], line: usize, column: usize, value: &str) {
    let mut cells: Vec<&str> = lines[line - 1].split(',').collect();
    cells[column - 1] = value;
    lines[line - 1] = cells.join(",");
}

/// The fixture with cell `column` of line `line` set to `value`.
fn with_cell(line: usize, column: usize, value: &str) -> Vec<String> {
    let mut lines = fixture_lines();
    set_cell(&mut lines, line, column, value);
    lines
}

fn error_of(lines: &[String]) -> String {
    parse_lines(lines).map(|_| ()).unwrap_err().to_string()
}

/// Each malformed description row is named by its own line and the column at fault. The
/// fixture's header: line 1 the keys, 2 blank, 3 `,Type,`, 4 `,Name,`, 5 `,ID,`, 6 the
/// quantities, 7 `Frame,...`; cup_blue in columns 3–10 (rotation 3–6, position 7–9, mean
/// marker error 10), cup_pink from column 11.
#[test]
fn header_errors_name_the_line_and_column_at_fault() {
    for (line, column, value, expected) in [
        (3, 4, "Camera", "line 3: column 4: unknown asset type \"Camera\""),
        (4, 11, "", "line 4: column 11: a Rigid Body without a name"),
        (
            6,
            10,
            "Speed",
            "line 6: column 10 (cup_blue): unknown quantity \"Speed\"",
        ),
        (
            6,
            9,
            "Rotation",
            "line 7: rigid body \"cup_blue\" has no X, Y and Z position columns",
        ),
        (7, 5, "Q", "line 7: column 5 (cup_blue): unknown axis \"Q\""),
        (
            7,
            7,
            "W",
            "line 7: column 7 (cup_blue): a position needs an X, Y or Z axis",
        ),
        (7, 8, "X", "duplicated rigid body \"cup_blue\" (columns 3 and 8)"),
        (7, 2, "Seconds", "line 7: the second column must be `Time (Seconds)`"),
        (
            5,
            1,
            "X",
            "line 5: unexpected row starting with \"X\" before the `Frame,...` row",
        ),
        (5, 2, "Colour", "line 5: unexpected description row \"Colour\""),
    ] {
        assert_eq!(
            error_of(&with_cell(line, column, value)),
            expected,
            "line {line}, column {column}"
        );
    }
    // a missing row is reported at the `Frame,...` row, which moves up to line 6
    for (line, row) in [(3, "`,Type,`"), (4, "`,Name,`"), (6, "`,,Rotation,Position,...`")] {
        let mut lines = fixture_lines();
        lines.remove(line - 1);
        assert_eq!(error_of(&lines), format!("line 6: no {row} row"));
    }
    // a file that ends before its `Frame,...` row is reported at its last line
    for end in 1..=6 {
        assert_eq!(
            error_of(&fixture_lines()[..end]),
            format!("line {end}: the file ends before the `Frame,Time (Seconds),...` row"),
        );
    }
}

/// Frame 13 is on line 21; its cells are named by column and by the body whose column it
/// is, rotation and marker error included.
#[test]
fn a_cell_that_is_not_a_number_names_its_line_frame_column_and_body() {
    for (column, body) in [(3, "cup_blue"), (7, "cup_blue"), (10, "cup_blue"), (15, "cup_pink")] {
        assert_eq!(
            error_of(&with_cell(21, column, "x0.3")),
            format!("line 21, frame 13, column {column} ({body}): \"x0.3\" is not a number")
        );
    }
    assert_eq!(
        error_of(&with_cell(21, 1, "")),
        "line 21, frame 13, column 1 (Frame): \"\" is not a number"
    );
    assert_eq!(
        error_of(&with_cell(21, 2, "")),
        "line 21, frame 13, column 2 (Time): \"\" is not a number"
    );
}

/// Every track starts at its body's first column, eight columns apart, and keeps the
/// position of its X, Y and Z columns.
#[test]
fn the_tracks_start_at_their_bodies_first_columns() {
    let lines = fixture_lines();
    let raw = parse_lines(&lines).unwrap();
    let names: Vec<&str> = lines[3].split(',').collect();
    assert_eq!(raw.tracks.len(), 11);
    let first: Vec<f64> = lines[7].split(',').map(|c| c.parse().unwrap()).collect();
    for (i, t) in raw.tracks.iter().enumerate() {
        assert_eq!(t.column, 3 + 8 * i, "{}", t.name);
        assert_eq!(t.name, names[t.column - 1]);
        let p = t.positions[0].unwrap();
        for a in 0..3 {
            assert_eq!(p[a], first[t.column + 3 + a], "{} axis {a}", t.name);
        }
    }
}

/// A marker column is checked for shape like a rotation, and not read as a body.
#[test]
fn a_marker_position_is_checked_but_not_read() {
    // cup_blue's mean marker error (column 10) made a marker's X position
    let mut lines = fixture_lines();
    for (line, value) in [(3, "Marker"), (4, "cup_blue:Marker1"), (6, "Position"), (7, "X")] {
        set_cell(&mut lines, line, 10, value);
    }
    let raw = parse_lines(&lines).unwrap();
    assert_eq!(raw.tracks, parse_lines(&fixture_lines()).unwrap().tracks);
    set_cell(&mut lines, 21, 10, "x0.3");
    assert_eq!(
        error_of(&lines),
        "line 21, frame 13, column 10 (cup_blue:Marker1): \"x0.3\" is not a number"
    );
}

/// The first `frames` frames of the fixture, the header's export rate set to `rate` and the
/// rows' times spread evenly over `seconds` from `start`.
fn with_times(frames: usize, rate: &str, start: f64, seconds: f64) -> Vec<String> {
    let mut lines = fixture_lines();
    lines.truncate(7 + frames);
    lines[0] = lines[0]
        .replacen("Export Frame Rate,30.000000,", &format!("Export Frame Rate,{rate},"), 1)
        .replacen(
            "Total Exported Frames,268,",
            &format!("Total Exported Frames,{frames},"),
            1,
        );
    for f in 0..frames {
        let time = format!("{:.6}", start + seconds * f as f64 / (frames - 1) as f64);
        set_cell(&mut lines, 8 + f, 2, &time);
    }
    lines
}

/// The rows' own rate replaces the header's only where the two differ by more than 1%.
#[test]
fn the_rows_rate_is_used_only_more_than_one_percent_off_the_header() {
    let rate_from_times = |raw: &RawRecording| {
        raw.warnings
            .iter()
            .filter_map(|w| match w {
                Warning::RateFromTimes { stated, measured } => Some((*stated, *measured)),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    // 101 intervals over 1 s: 101 Hz, exactly 1% above 100 Hz
    let raw = parse_lines(&with_times(102, "100", 0.0, 1.0)).unwrap();
    assert_eq!((raw.rate_hz, rate_from_times(&raw)), (100.0, vec![]));
    // 0.5% above and below
    for seconds in [101.0 / 100.5, 101.0 / 99.5] {
        let raw = parse_lines(&with_times(102, "100", 0.0, seconds)).unwrap();
        assert_eq!((raw.rate_hz, rate_from_times(&raw)), (100.0, vec![]), "{seconds} s");
    }
    // 102 intervals over 1 s, 2% above; and 1.5% below
    let raw = parse_lines(&with_times(103, "100", 0.0, 1.0)).unwrap();
    assert_eq!((raw.rate_hz, rate_from_times(&raw)), (102.0, vec![(100.0, 102.0)]));
    let raw = parse_lines(&with_times(103, "100", 0.0, 102.0 / 98.5)).unwrap();
    assert!((raw.rate_hz - 98.5).abs() < 1e-4, "{}", raw.rate_hz);
    assert_eq!(rate_from_times(&raw).len(), 1);
    // the rate is of the time between the first row and the last, wherever they start
    let raw = parse_lines(&with_times(103, "100", 12.0, 1.0)).unwrap();
    assert!((raw.rate_hz - 102.0).abs() < 1e-9, "{}", raw.rate_hz);
}

/// More frames than the header announces are read, with a warning; as many read without one.
#[test]
fn frames_beyond_the_announced_count_are_kept_with_a_warning() {
    let mut lines = fixture_lines();
    let raw = parse_lines(&lines).unwrap();
    assert_eq!(raw.times.len(), 268);
    assert!(
        !raw.warnings.iter().any(|w| matches!(w, Warning::ExtraFrames { .. })),
        "{:?}",
        raw.warnings
    );
    lines[0] = lines[0].replacen("Total Exported Frames,268,", "Total Exported Frames,200,", 1);
    let raw = parse_lines(&lines).unwrap();
    assert_eq!(raw.times.len(), 268);
    assert!(
        raw.warnings.contains(&Warning::ExtraFrames {
            declared: 200,
            found: 268
        }),
        "{:?}",
        raw.warnings
    );
}

/// The take's name is read from the header; an empty one is no name.
#[test]
fn an_empty_take_name_is_none() {
    let mut lines = fixture_lines();
    assert_eq!(parse_lines(&lines).unwrap().take.as_deref(), Some("task1_short"));
    lines[0] = lines[0].replacen("Take Name,task1_short,", "Take Name,,", 1);
    assert_eq!(parse_lines(&lines).unwrap().take, None);
}

/// Blank lines, with `\n`, `\r\n` or `\r` endings, count as lines wherever they stand.
#[test]
fn lines_are_counted_across_blank_lines_and_crlf_endings() {
    let bad_type = with_cell(3, 4, "Camera");
    let bad_time = with_cell(21, 7, "x0.3");
    for ending in ["\n", "\r\n", "\r"] {
        let text = |lines: &[String]| lines.join(ending) + ending;
        let at = |text: String| {
            RawRecording::parse(text.as_bytes())
                .map(|_| ())
                .unwrap_err()
                .to_string()
        };
        assert!(at(text(&bad_type)).starts_with("line 3: column 4:"), "{ending:?}");
        // cut after line 5, with and without the line's ending
        let cut = &fixture_lines()[..5];
        for t in [text(cut), cut.join(ending)] {
            assert!(at(t).starts_with("line 5: the file ends"), "{ending:?}");
        }
        // two more blank lines before the `,Type,` row
        let mut lines = bad_type.clone();
        lines.insert(1, String::new());
        lines.insert(1, String::new());
        assert!(at(text(&lines)).starts_with("line 5: column 4:"), "{ending:?}");
        // a blank line before frame 13, and one after it
        let mut lines = bad_time.clone();
        lines.insert(21, String::new());
        lines.insert(20, String::new());
        assert!(
            at(text(&lines)).starts_with("line 22, frame 13, column 7"),
            "{ending:?}"
        );
    }
}

/// Furniture is placed by the median of its samples: the table off by 0.5 m in x and y in
/// 200 of 450 frames is where the scene puts it; off in 250 of them, it is 0.707 m away.
#[test]
fn furniture_is_placed_by_the_median_of_its_samples() {
    let scene = Scene::lab();
    let moved = |off: usize, tolerance: f64| {
        let mut t = take();
        let table: Vec<Option<Point3>> = (0..FRAMES)
            .map(|f| {
                Some(if f < off {
                    Point3::new(2.1, 2.0, 0.75)
                } else {
                    Point3::new(2.6, 2.5, 0.75)
                })
            })
            .collect();
        t.extra.push(("table".into(), table));
        let params = ReadParams {
            furniture_tolerance: tolerance,
            ..ReadParams::default()
        };
        let rec = Recording::parse(&scene, motive(&scene, &t, &MOTIVE2).as_bytes(), &params).unwrap();
        rec.warnings().iter().find_map(|w| match w {
            Warning::FurnitureMoved { body, distance } if body == "table" => Some(*distance),
            _ => None,
        })
    };
    // its median lies exactly at the scene's placement (the file's 6 decimals hold it): 0 m
    // off is not more than a tolerance of 0
    assert_eq!(moved(200, 0.0), None);
    let d = moved(250, 0.1).unwrap();
    assert!((d - 0.5f64.hypot(0.5)).abs() < 1e-6, "{d}");
}

/// The tracks keep their bodies' names and the recording its frames' times; text that
/// starts with a space and `P` is text, not C3D.
#[test]
fn tracks_keep_their_names_and_the_recording_its_times() {
    let scene = Scene::lab();
    let text = fixture_csv();
    let raw = RawRecording::parse(text.as_bytes()).unwrap();
    let rec = Recording::parse(&scene, text.as_bytes(), &ReadParams::default()).unwrap();
    assert_eq!(rec.times(), raw.times);
    assert_eq!(rec.n_frames(), 268);
    assert_eq!(rec.person().name(), "Hip");
    for o in scene.objects() {
        assert_eq!(rec.object(o.object()).name(), o.body());
    }
    let e = RawRecording::parse(b" P,1\n").map(|_| ()).unwrap_err().to_string();
    assert_eq!(e, "line 1: the header has no \"Format Version\"");
}
