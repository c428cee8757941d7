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
    assert_eq!(
        parse_c3d(&bytes).unwrap_err().to_string(),
        format!("C3D, byte {p}: unknown processor type 99")
    );
    // a header and nothing else: the parameter section it points to is missing
    let bytes = fixture("task1_short.c3d");
    assert_eq!(
        parse_c3d(&bytes[..512]).unwrap_err().to_string(),
        "C3D, byte 515: the file ends before 1 more byte (512 in all)"
    );
    assert_eq!(
        parse_c3d(&bytes[..511]).unwrap_err().to_string(),
        "C3D, byte 511: shorter than the 512-byte header"
    );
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

/// The byte at which the entry `name` of group `id` (−id for the group itself) starts.
fn entry(bytes: &[u8], id: i8, name: &[u8]) -> usize {
    let mut pattern = vec![name.len() as u8, id as u8];
    pattern.extend_from_slice(name);
    bytes.windows(pattern.len()).position(|w| w == pattern).unwrap()
}

/// The byte of the offset to the next entry in the entry `name` of group `id`: after it a
/// group's description, or a parameter's type, number of dimensions, dimensions and value.
fn next_offset_at(bytes: &[u8], id: i8, name: &[u8]) -> usize {
    entry(bytes, id, name) + 2 + name.len()
}

/// The first byte of the value of parameter `name` of group `id`.
fn value_at(bytes: &[u8], id: i8, name: &[u8]) -> usize {
    let link = next_offset_at(bytes, id, name);
    link + 4 + usize::from(bytes[link + 3])
}

/// `original` with `edit` applied, read.
fn read_edited(original: &[u8], edit: &dyn Fn(&mut Vec<u8>)) -> Result<RawRecording, String> {
    let mut bytes = original.to_vec();
    edit(&mut bytes);
    parse_c3d(&bytes).map_err(|e| e.to_string())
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
fn frames_of_no_bytes_are_an_error() {
    // no point data per frame: the frame count is not bounded by the file, so it is refused
    let mut bytes = fixture("task1_short.c3d");
    let at = bytes.windows(8).position(|w| w == b"USED\x1e\x00\x02\x00").unwrap();
    bytes[at + 8..at + 10].copy_from_slice(&0i16.to_le_bytes());
    let e = parse_c3d(&bytes).unwrap_err().to_string();
    assert!(
        e.contains("no point or analog data per frame (POINT:USED 0) for 268 frames"),
        "{e}"
    );
}

/// The processor types of a C3D parameter section.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Order {
    Dec,
    Mips,
}

/// `bytes`, an Intel file from the writer `c3d`, rewritten for another processor: every
/// 16-bit word and 32-bit float the reader looks at (the header's first 24 bytes, the
/// parameters and the point data) in that processor's order, its type in the parameter
/// section's fourth byte. DEC keeps Intel's integers; its floats are VAX F-floating, the
/// value times 4 with the two 16-bit words swapped; MIPS is big-endian.
fn reencode(bytes: &[u8], order: Order) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let word = |out: &mut Vec<u8>, at: usize| {
        if order == Order::Mips {
            out.swap(at, at + 1);
        }
    };
    let float = |out: &mut Vec<u8>, at: usize| {
        let x = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        let b = match order {
            Order::Mips => x.to_be_bytes(),
            Order::Dec => {
                let y = (x * 4.0).to_le_bytes();
                [y[2], y[3], y[0], y[1]]
            }
        };
        out[at..at + 4].copy_from_slice(&b);
    };
    let le16 = |at: usize| i16::from_le_bytes([bytes[at], bytes[at + 1]]);
    for at in [2, 4, 6, 8, 10, 16, 18] {
        word(&mut out, at);
    }
    float(&mut out, 12);
    float(&mut out, 20);
    let section = (usize::from(bytes[0]) - 1) * 512;
    assert_eq!(bytes[section + 3], 84, "an Intel file");
    out[section + 3] = if order == Order::Dec { 85 } else { 86 };
    let mut pos = section + 4;
    loop {
        let n = usize::from((bytes[pos] as i8).unsigned_abs());
        if n == 0 {
            break;
        }
        let link = pos + 2 + n;
        word(&mut out, link);
        if (bytes[pos + 1] as i8) > 0 {
            let kind = bytes[link + 2] as i8;
            let ndims = usize::from(bytes[link + 3]);
            let count: usize = bytes[link + 4..link + 4 + ndims]
                .iter()
                .map(|&d| usize::from(d))
                .product();
            let data = link + 4 + ndims;
            for k in 0..count {
                match kind {
                    2 => word(&mut out, data + 2 * k),
                    4 => float(&mut out, data + 4 * k),
                    _ => {}
                }
            }
        }
        let next = le16(link);
        if next == 0 {
            break;
        }
        pos = link + next as usize;
    }
    let (points, analog) = (le16(2) as usize, le16(4) as usize);
    let frames = (le16(8) - le16(6) + 1) as usize;
    let floats = f32::from_le_bytes(bytes[12..16].try_into().unwrap()) < 0.0;
    let start = (le16(16) as usize - 1) * 512;
    for k in 0..frames * (4 * points + analog) {
        if floats {
            float(&mut out, start + 4 * k);
        } else {
            word(&mut out, start + 2 * k);
        }
    }
    out
}

#[test]
fn dec_and_mips_files_read_as_the_intel_file_they_were_written_from() {
    for (name, float) in [("task1_short.c3d", true), ("task1_short_int.c3d", false)] {
        let bytes = fixture(name);
        let intel = parse_c3d(&bytes).unwrap();
        assert_eq!(
            intel.format,
            SourceFormat::C3d {
                float,
                processor: "Intel"
            }
        );
        let seen = intel
            .tracks
            .iter()
            .flat_map(|t| &t.positions)
            .filter(|p| p.is_some())
            .count();
        assert!(seen > 1000, "{name}: {seen} points seen");
        for (order, processor) in [(Order::Dec, "DEC"), (Order::Mips, "MIPS")] {
            let other = reencode(&bytes, order);
            assert_ne!(other, bytes);
            let read = parse_c3d(&other).unwrap_or_else(|e| panic!("{name} as {processor}: {e}"));
            assert_eq!(read.format, SourceFormat::C3d { float, processor }, "{name}");
            assert_eq!(
                RawRecording {
                    format: intel.format.clone(),
                    ..read
                },
                intel,
                "{name} as {processor}"
            );
        }
    }
}

#[test]
fn faults_of_the_parameter_section_are_named_at_their_byte() {
    let original = fixture("task1_short.c3d");
    let error = |edit: &dyn Fn(&mut Vec<u8>)| read_edited(&original, edit).unwrap_err();
    // POINT is group 2; an entry's offset to the next entry follows its name, then a
    // parameter's type, its number of dimensions and the dimensions
    let link = next_offset_at(&original, 2, b"UNITS");
    assert_eq!(
        error(&|b| b[link + 2] = 3),
        format!("C3D, byte {}: parameter UNITS: unknown data type 3", link + 2)
    );
    assert_eq!(
        error(&|b| b[link..link + 2].copy_from_slice(&(-4i16).to_le_bytes())),
        format!("C3D, byte {link}: negative offset -4 to the next parameter")
    );
    let labels = next_offset_at(&original, 2, b"LABELS");
    assert_eq!(
        error(&|b| b[labels + 4..labels + 6].copy_from_slice(&[255, 255])),
        format!(
            "C3D, byte {}: parameter LABELS: dimensions [255, 255] exceed the file",
            labels + 3
        )
    );
    // two character parameters whose values overlap what follows them, each within the
    // file, but together more than it has bytes: refused at the second's dimensions
    let descriptions = next_offset_at(&original, 2, b"DESCRIPTIONS");
    assert_eq!(
        error(&|b| {
            for d in [labels, descriptions] {
                b[d + 4..d + 6].copy_from_slice(&[255, 150]);
            }
        }),
        format!(
            "C3D, byte {}: parameter DESCRIPTIONS: the parameters' values come to more than the file's 50176 bytes (overlapping entries)",
            descriptions + 3
        )
    );
}

#[test]
fn an_entry_of_group_id_0_is_skipped() {
    // neither a group (negative id) nor a parameter (positive): the group TRIAL, whose
    // description length (11) would be read as a parameter's unknown type 11, is passed
    // over, and with it nothing the reader uses
    let original = fixture("task1_short.c3d");
    let trial = entry(&original, -3, b"TRIAL");
    assert_eq!(
        original[next_offset_at(&original, -3, b"TRIAL") + 2],
        11,
        "TRIAL's description length"
    );
    assert_eq!(
        read_edited(&original, &|b| b[trial + 1] = 0),
        Ok(parse_c3d(&original).unwrap())
    );
}

#[test]
fn the_frame_count_comes_from_point_frames_before_the_header() {
    let original = fixture("task1_short.c3d");
    let frames = |edit: &dyn Fn(&mut Vec<u8>)| read_edited(&original, edit).map(|r| r.times.len());
    // POINT:FRAMES, an int16 scalar: its type, number of dimensions and value follow the
    // offset to the next entry
    let link = next_offset_at(&original, 2, b"FRAMES");
    assert_eq!((original[link + 2], original[link + 3]), (2, 0));
    // the header's first and last frame (bytes 6 and 8) made 3 and 10
    let header = |b: &mut Vec<u8>| {
        b[6..8].copy_from_slice(&3u16.to_le_bytes());
        b[8..10].copy_from_slice(&10u16.to_le_bytes());
    };
    let empty = |b: &mut Vec<u8>| {
        b[link + 3] = 1;
        b[link + 4] = 0;
    };
    let float = |value: f32| {
        move |b: &mut Vec<u8>| {
            b[link + 2] = 4;
            b[link + 4..link + 8].copy_from_slice(&value.to_le_bytes());
        }
    };
    assert_eq!(frames(&|_| {}), Ok(268));
    assert_eq!(frames(&header), Ok(268));
    // an empty parameter or a negative float leaves the count to the header: 10 − 3 + 1
    assert_eq!(frames(&|b| (header(b), empty(b)).1), Ok(8));
    assert_eq!(frames(&|b| (header(b), float(-1.0)(b)).1), Ok(8));
    // a first frame of 0 counts as 1
    assert_eq!(
        frames(&|b| {
            empty(b);
            b[6..8].copy_from_slice(&0u16.to_le_bytes());
        }),
        Ok(268)
    );
    assert_eq!(frames(&|b| (header(b), float(100.0)(b)).1), Ok(100));
    // an int16 count is read unsigned: −1 is 65 535 frames, more than the file holds
    let e = frames(&|b| b[link + 4..link + 6].copy_from_slice(&(-1i16).to_le_bytes())).unwrap_err();
    assert!(e.contains("truncated: 65535 frames of"), "{e}");
}

#[test]
fn a_frame_rate_or_a_scale_out_of_range_is_an_error() {
    let original = fixture("task1_short.c3d");
    // POINT:RATE and POINT:SCALE, float scalars: the value after type and dimensions
    let set = |name: &'static [u8], v: f32| {
        let at = value_at(&original, 2, name);
        move |b: &mut Vec<u8>| b[at..at + 4].copy_from_slice(&v.to_le_bytes())
    };
    for (v, shown) in [(0.0, "0"), (-30.0, "-30"), (f32::INFINITY, "inf"), (f32::NAN, "NaN")] {
        assert_eq!(
            read_edited(&original, &set(b"RATE", v)).unwrap_err(),
            format!("C3D, byte 20: frame rate {shown} must be positive")
        );
    }
    for (v, shown) in [(0.0, "0"), (f32::INFINITY, "inf"), (f32::NAN, "NaN")] {
        assert_eq!(
            read_edited(&original, &set(b"SCALE", v)).unwrap_err(),
            format!("C3D, byte 12: scale factor {shown} must be finite and non-zero")
        );
    }
    assert_eq!(read_edited(&original, &set(b"RATE", 60.0)).unwrap().rate_hz, 60.0);
}

#[test]
fn points_without_labels_are_numbered() {
    let original = fixture("task1_short.c3d");
    let labels = next_offset_at(&original, 2, b"LABELS");
    // the name's last letter: LABELX
    let read = read_edited(&original, &|b| b[labels - 1] = b'X').unwrap();
    let full = parse_c3d(&original).unwrap();
    assert_eq!(read.tracks.len(), 11);
    for (i, (t, u)) in read.tracks.iter().zip(&full.tracks).enumerate() {
        assert_eq!(t.name, format!("point{}", i + 1));
        assert_eq!(t.positions, u.positions);
    }
}

#[test]
fn units_axes_and_labels_come_from_the_point_parameters() {
    let original = fixture("task1_short.c3d");
    let full = parse_c3d(&original).unwrap();
    assert!(full.warnings.is_empty(), "{:?}", full.warnings);
    // the values of POINT:UNITS (4 characters), POINT:Y_SCREEN (2) and POINT:LABELS
    // (11 × 11), after type and dimensions
    let units = value_at(&original, 2, b"UNITS");
    let with_units =
        |text: &'static [u8; 4]| read_edited(&original, &move |b| b[units..units + 4].copy_from_slice(text));
    let scaled = |r: &RawRecording, factor: f64| {
        r.tracks.iter().zip(&full.tracks).all(|(t, u)| {
            t.positions.iter().zip(&u.positions).all(|(p, q)| match (p, q) {
                (Some(p), Some(q)) => (0..3).all(|k| (p[k] - q[k] * factor).abs() <= 1e-12 * p[k].abs().max(1.0)),
                (None, None) => true,
                _ => false,
            })
        })
    };
    for (text, factor) in [(b"m\0\0\0", 1000.0), (b"  cm", 10.0), (b"MM\0 ", 1.0)] {
        let r = with_units(text).unwrap();
        assert!(scaled(&r, factor) && r.warnings.is_empty(), "{text:?}");
    }
    let r = with_units(b"\0   ").unwrap();
    assert!(scaled(&r, 1.0), "blank: millimetres");
    assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
    assert_eq!(
        with_units(b"ft  ").unwrap_err(),
        format!(
            "C3D, byte {}: unknown POINT:UNITS \"ft\"",
            entry(&original, 2, b"UNITS")
        )
    );

    let y = value_at(&original, 2, b"Y_SCREEN");
    assert_eq!(full.up, UpAxis::Z);
    for text in [b"+Y", b"+y"] {
        let r = read_edited(&original, &|b| b[y..y + 2].copy_from_slice(text)).unwrap();
        assert_eq!(r.up, UpAxis::Y);
    }
    assert_eq!(
        read_edited(&original, &|b| b[y..y + 2].copy_from_slice(b"-Y"))
            .unwrap()
            .up,
        UpAxis::Z
    );

    // the third label made the first's
    let labels = value_at(&original, 2, b"LABELS");
    assert_eq!(
        read_edited(&original, &|b| b.copy_within(labels..labels + 11, labels + 22)).unwrap_err(),
        "duplicated rigid body \"cup_blue\" (columns 1 and 3)"
    );
}

#[test]
fn the_frames_fill_the_data_section_exactly_and_are_timed_by_the_rate() {
    let bytes = fixture("task1_short.c3d");
    let word = |at: usize| usize::from(u16::from_le_bytes([bytes[at], bytes[at + 1]]));
    // 11 points of four floats, no analog samples, 268 frames from the header's block
    let (points, analog, frames) = (word(2), word(4), word(8) + 1 - word(6));
    assert_eq!((points, analog, frames), (11, 0, 268));
    let (start, stride) = ((word(16) - 1) * 512, 4 * 4 * points);
    let needed = start + stride * frames;
    assert!(needed < bytes.len(), "the last block is padded");
    let full = parse_c3d(&bytes).unwrap();
    assert_eq!(parse_c3d(&bytes[..needed]).unwrap(), full);
    assert_eq!(
        parse_c3d(&bytes[..needed - 1]).unwrap_err().to_string(),
        format!(
            "C3D, byte {}: truncated: 268 frames of {stride} bytes from byte {start} need {needed} bytes, the file has {}",
            needed - 1,
            needed - 1
        )
    );
    for (f, t) in full.times.iter().enumerate() {
        assert_eq!(*t, f as f64 / 30.0);
    }
    for (i, t) in full.tracks.iter().enumerate() {
        assert_eq!(t.column, i + 1);
    }
}

#[test]
fn a_numeric_array_that_runs_past_the_end_is_an_error_at_its_first_missing_entry() {
    // TRIAL:ACTUAL_END_FIELD, the last parameter (group 3), made an array of 196 × 125
    // int16 or 123 × 100 floats: within the file's size, but running past its end from
    // where it starts
    let original = fixture("task1_short.c3d");
    let link = next_offset_at(&original, 3, b"ACTUAL_END_FIELD");
    let len = original.len();
    for (kind, size, dims) in [(2u8, 2usize, [196u8, 125]), (4, 4, [123, 100])] {
        let mut bytes = original.clone();
        bytes[link + 2] = kind;
        bytes[link + 3..link + 6].copy_from_slice(&[2, dims[0], dims[1]]);
        let data = link + 6;
        let count = usize::from(dims[0]) * usize::from(dims[1]);
        assert!(count * size < len && data + count * size > len);
        let first_missing = data + (len - data) / size * size;
        assert_eq!(
            parse_c3d(&bytes).unwrap_err().to_string(),
            format!("C3D, byte {first_missing}: the file ends before {size} more bytes ({len} in all)"),
            "type {kind}"
        );
    }
}
