//! The C3D reader on files written by two other writers (the Python packages `c3d` and
//! `ezc3d`, see `xtask/python/make_c3d_fixtures.py`), against the crate `c3dio`, and on
//! corrupted bytes.

use hirl_scene::recording::{BodyKind, SourceFormat, parse_c3d};
use hirl_scene::{EventKind, ExtractParams, RawRecording, ReadParams, Recording, Scene, UpAxis, extract};

fn fixture(name: &str) -> Vec<u8> {
    let path = format!("{}/../../fixtures/recordings/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

const C3D_FILES: [&str; 3] = ["task1_short.c3d", "task1_short_int.c3d", "task1_short_ezc3d.c3d"];

#[test]
fn c3d_files_of_two_writers_hold_the_csv_recording() {
    let scene = Scene::lab();
    let csv = RawRecording::parse(&fixture("task1_short.csv")).unwrap();
    for name in C3D_FILES {
        let raw = RawRecording::parse(&fixture(name)).unwrap();
        assert!(matches!(raw.format, SourceFormat::C3d { .. }), "{name}");
        assert_eq!(raw.rate_hz, 30.0, "{name}");
        assert_eq!(raw.up, UpAxis::Z, "{name}");
        assert_eq!(raw.times.len(), csv.times.len(), "{name}");
        assert_eq!(raw.tracks.len(), 11, "{name}");
        // integers hold 0.1 mm steps, truncated: at most 0.1 mm per axis
        let tolerance = if name.contains("_int") {
            0.1e-3 * 3f64.sqrt()
        } else {
            1e-6
        };
        for t in &raw.tracks {
            assert_eq!(t.kind, BodyKind::Point);
            let c = csv.tracks.iter().find(|c| c.name == t.name).unwrap();
            for (f, (a, b)) in t.positions.iter().zip(&c.positions).enumerate() {
                match (a, b) {
                    (Some(a), Some(b)) => {
                        let pa = scene.capture().to_scene(*a, UpAxis::Z);
                        let pb = scene.capture().to_scene(*b, UpAxis::Y);
                        assert!(
                            pa.distance(pb) < tolerance,
                            "{name} {} frame {f}: {pa:?} {pb:?}",
                            t.name
                        );
                    }
                    (None, None) => {}
                    _ => panic!("{name} {} frame {f}: seen in one file only", t.name),
                }
            }
        }
    }
}

#[test]
fn c3d_and_csv_give_the_same_sequences() {
    let scene = Scene::lab();
    let kinds = |bytes: &[u8]| -> Vec<EventKind> {
        let rec = Recording::parse(&scene, bytes, &ReadParams::default()).unwrap();
        let seq = extract(&scene, &rec, &ExtractParams::default()).unwrap();
        seq.events.iter().map(|e| e.kind).collect()
    };
    let expected = kinds(&fixture("task1_short.csv"));
    assert!(expected.len() >= 3);
    for name in C3D_FILES {
        assert_eq!(kinds(&fixture(name)), expected, "{name}");
    }
}

#[test]
fn the_reader_agrees_with_c3dio() {
    for name in C3D_FILES {
        let bytes = fixture(name);
        let ours = parse_c3d(&bytes).unwrap();
        let theirs = c3dio::C3d::from_bytes(&bytes).unwrap();
        let points = &theirs.points;
        assert_eq!(points.labels.len(), ours.tracks.len(), "{name}");
        assert_eq!(points.points.rows(), ours.times.len(), "{name}");
        assert!((f64::from(points.frame_rate) - ours.rate_hz).abs() < 1e-6);
        for (p, t) in ours.tracks.iter().enumerate() {
            assert_eq!(points.labels[p].trim(), t.name);
            for f in 0..ours.times.len() {
                let m = &points.points[(f, p)];
                let seen = m.residual >= 0.0 && m.point.iter().all(|v| v.is_finite());
                match t.positions[f] {
                    None => assert!(!seen, "{name} {} frame {f}: c3dio sees it", t.name),
                    Some(v) => {
                        assert!(seen, "{name} {} frame {f}: c3dio does not see it", t.name);
                        for k in 0..3 {
                            // ours in metres, c3dio in the file's millimetres
                            assert!((v[k] * 1000.0 - f64::from(m.point[k])).abs() < 1e-3, "{name} frame {f}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn truncated_and_corrupted_c3d_files_are_errors_not_panics() {
    let bytes = fixture("task1_short_int.c3d");
    let full = parse_c3d(&bytes).unwrap();
    let mut cut_errors = 0;
    for cut in (0..bytes.len()).step_by(97) {
        // a cut inside the final padding loses nothing; any other cut is an error
        match parse_c3d(&bytes[..cut]) {
            Ok(r) => assert!(r == full, "a cut at {cut} reads different data"),
            Err(e) => {
                assert!(e.to_string().contains("C3D, byte"), "{e}");
                cut_errors += 1;
            }
        }
    }
    assert!(cut_errors > 250, "{cut_errors}");
    let mut x: u64 = 0x2545_F491_4F6C_DD1D;
    let mut errors = 0;
    for _ in 0..3000 {
        let mut b = bytes.clone();
        for _ in 0..4 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let i = (x % b.len() as u64) as usize;
            b[i] = (x >> 40) as u8;
        }
        // only the outcome matters: an error or a recording, never a panic
        errors += usize::from(parse_c3d(&b).is_err());
    }
    assert!(errors > 0, "some corruptions must be caught");
}

#[test]
fn c3d_key_byte_and_processor_are_checked() {
    let mut bytes = fixture("task1_short.c3d");
    bytes[1] = 0x51;
    assert!(parse_c3d(&bytes).unwrap_err().to_string().contains("key byte"));
    let mut bytes = fixture("task1_short.c3d");
    let p = (usize::from(bytes[0]) - 1) * 512 + 3;
    bytes[p] = 99;
    assert!(parse_c3d(&bytes).unwrap_err().to_string().contains("processor type 99"));
}

/// Sets the int16 value of the scalar parameter `name` (the parameter's entry: name length,
/// group id, name, offset to the next entry, type, no dimensions, value) and returns the
/// entry's offset.
fn set_int_parameter(bytes: &mut [u8], name: &[u8], value: i16) -> usize {
    let at = bytes.windows(name.len()).position(|w| w == name).unwrap();
    let link = at + name.len();
    assert_eq!((bytes[link + 2], bytes[link + 3]), (2, 0), "an int16 scalar");
    bytes[link + 4..link + 6].copy_from_slice(&value.to_le_bytes());
    at - 2
}

#[test]
fn a_data_section_over_the_header_or_the_parameters_is_an_error() {
    // the parameter section is blocks 2 to 5, the data starts at block 6
    for data_start in [1, 2, 5] {
        let mut bytes = fixture("task1_short.c3d");
        let entry = set_int_parameter(&mut bytes, b"DATA_START", data_start);
        assert_eq!(
            parse_c3d(&bytes).unwrap_err().to_string(),
            format!(
                "C3D, byte {entry}: data section at block {data_start}, before the end of the parameter section (blocks 2 to 5)"
            )
        );
    }
    // without the parameter, the header's word at byte 16 gives the data start
    let mut bytes = fixture("task1_short.c3d");
    let at = bytes.windows(10).position(|w| w == b"DATA_START").unwrap();
    bytes[at + 9] = b'X';
    bytes[16..18].copy_from_slice(&1u16.to_le_bytes());
    assert_eq!(
        parse_c3d(&bytes).unwrap_err().to_string(),
        "C3D, byte 16: data section at block 1, before the end of the parameter section (blocks 2 to 5)"
    );
    // ezc3d writes a parameter section of two blocks: the data may start at block 4
    let mut bytes = fixture("task1_short_ezc3d.c3d");
    let entry = set_int_parameter(&mut bytes, b"DATA_START", 3);
    assert_eq!(
        parse_c3d(&bytes).unwrap_err().to_string(),
        format!("C3D, byte {entry}: data section at block 3, before the end of the parameter section (blocks 2 to 3)")
    );
    set_int_parameter(&mut bytes, b"DATA_START", 4);
    assert!(parse_c3d(&bytes).is_ok());
}

#[test]
fn parameters_or_frames_that_claim_more_than_the_file_holds_are_errors() {
    // no point data per frame: the frame count is not bounded by the file, so it is refused
    let mut bytes = fixture("task1_short.c3d");
    let at = bytes.windows(8).position(|w| w == b"USED\x1e\x00\x02\x00").unwrap();
    bytes[at + 8..at + 10].copy_from_slice(&0i16.to_le_bytes());
    let e = parse_c3d(&bytes).unwrap_err().to_string();
    assert!(
        e.contains("no point or analog data per frame (POINT:USED 0) for 268 frames"),
        "{e}"
    );
    // two character parameters whose values overlap what follows them, each within the
    // file, but together more than it has bytes: refused before they are decoded
    let mut bytes = fixture("task1_short.c3d");
    // an entry: name, offset to the next (2 bytes), type, number of dimensions, dimensions
    let dims = |at: usize, name: &[u8]| at + name.len() + 4;
    let labels = bytes.windows(6).position(|w| w == b"LABELS").unwrap();
    let descriptions = bytes.windows(12).rposition(|w| w == b"DESCRIPTIONS").unwrap();
    for (at, name) in [(labels, &b"LABELS"[..]), (descriptions, &b"DESCRIPTIONS"[..])] {
        let d = dims(at, name);
        bytes[d] = 255;
        bytes[d + 1] = 150;
    }
    let e = parse_c3d(&bytes).unwrap_err().to_string();
    assert!(
        e.contains("parameter DESCRIPTIONS: the parameters' values come to more than the file's 50176 bytes"),
        "{e}"
    );
}
