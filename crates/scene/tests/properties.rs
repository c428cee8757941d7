//! Invariants of the reader under the flaws of motion capture: a still scene with any
//! jitter (runs of up to three displaced samples) and dropouts (up to 0.4 s) is read as
//! still — no grasp, no release, every object on its surface — and a still person as one
//! zone.
//!
//! The inputs this property failed on while the reader's rules for flaws at their thresholds
//! were written are kept in `flaws_at_the_thresholds_of_the_reader_are_read_as_still` and
//! `properties.proptest-regressions`. With 5 000 cases per run the property did not fail in
//! 30 runs (`PROPTEST_RNG_SEED` 3001–3030). Without the last rule (half a short piece off a
//! resting place makes it a spike) it failed in 1 of 60 (seeds 2001–2060); without that and
//! the one before it (the acceleration allowance from a long piece's last sample), in 1 of
//! 120 (60 unseeded, seeds 1001–1060); and before the rules for short pieces cut off by
//! gaps, short pieces between a gap and a jump, and the resting hold at the ends of a track,
//! in about one run of three. Those runs are the whole measure: inputs at the reader's
//! thresholds that they did not meet may still fail.

use hirl_scene::{ExtractParams, Point3, ReadParams, Recording, Scene, Zone, extract};
use proptest::prelude::*;

#[path = "support/lab.rs"]
mod lab;
use lab::{raw_recording, rest_positions};

const FRAMES: usize = 600;

#[derive(Debug, Clone)]
struct Flaw {
    body: usize,
    frame: usize,
    len: usize,
    offset: (f64, f64, f64),
    dropout: bool,
}

fn flaw() -> impl Strategy<Value = Flaw> {
    (
        0usize..11,
        0usize..FRAMES,
        1usize..=3,
        (-0.2f64..0.2, -0.2f64..0.2, -0.1f64..0.1),
        any::<bool>(),
        2usize..=48,
    )
        .prop_map(|(body, frame, len, offset, dropout, gap)| Flaw {
            body,
            frame,
            len: if dropout { gap } else { len },
            offset,
            dropout,
        })
}

/// The still scene of `zone` with 1 mm of noise from `noise_seed` and `flaws`, read and
/// extracted: no event, the initial zone and every object where it rests.
fn still_scene_is_read_as_still(flaws: &[Flaw], zone: usize, noise_seed: u64) -> Result<(), TestCaseError> {
    let scene = Scene::lab();
    let zone = Zone::ALL[zone];
    let person = scene.way_point(zone);
    let rest = rest_positions(&scene);
    let mut truth: Vec<Point3> = rest.iter().map(|r| r.2).collect();
    truth.push(Point3::new(person.x, person.y, 1.0));
    // 1 mm of deterministic noise
    let mut x = noise_seed | 1;
    let mut noise = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.0035
    };
    let mut tracks: Vec<Vec<Option<Point3>>> = truth
        .iter()
        .map(|p| {
            (0..FRAMES)
                .map(|_| Some(Point3::new(p.x + noise(), p.y + noise(), p.z + noise())))
                .collect()
        })
        .collect();
    for f in flaws {
        for k in f.frame..(f.frame + f.len).min(FRAMES) {
            let s = &mut tracks[f.body][k];
            *s = if f.dropout {
                None
            } else {
                s.map(|p| Point3::new(p.x + f.offset.0, p.y + f.offset.1, p.z + f.offset.2))
            };
        }
    }
    // a body must be seen at least once
    for t in tracks.iter_mut() {
        if t.iter().all(Option::is_none) {
            t[0] = Some(Point3::new(0.0, 0.0, 0.0));
        }
    }
    let raw = raw_recording(&scene, &tracks, 120.0);
    // an all-missing body was given one sample at the origin: skip those cases
    prop_assume!(tracks.iter().all(|t| t.iter().flatten().all(|p| p.z > 0.1)));
    let rec = Recording::from_raw(&scene, raw, &ReadParams::default()).unwrap();
    let seq = extract(&scene, &rec, &ExtractParams::default()).unwrap();
    prop_assert!(seq.events.is_empty(), "{:?}", seq.events);
    prop_assert_eq!(seq.initial.zone(), zone);
    for (o, l, _) in &rest {
        prop_assert_eq!(seq.initial.location(*o), *l);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn a_still_scene_with_jitter_and_dropouts_is_read_as_still(
        flaws in prop::collection::vec(flaw(), 0..12),
        zone in 0usize..4,
        noise_seed in any::<u64>(),
    ) {
        still_scene_is_read_as_still(&flaws, zone, noise_seed)?;
    }
}

/// Inputs the property failed on, each with one kind of flaw near the threshold of a rule.
#[test]
fn flaws_at_the_thresholds_of_the_reader_are_read_as_still() {
    let displaced = |body, frame, len, offset| Flaw {
        body,
        frame,
        len,
        offset,
        dropout: false,
    };
    let dropout = |body, frame, len| Flaw {
        body,
        frame,
        len,
        offset: (0.0, 0.0, 0.0),
        dropout: true,
    };
    let cases: [(&str, Vec<Flaw>, u64); 14] = [
        (
            // two samples 12 frames before the end moved by about as much as a sample may
            // move from the one before: the jump away passes, the jump back does not
            "two samples at the jump threshold before the end",
            vec![displaced(6, 587, 2, (0.033, -0.037, 0.037))],
            14704221916821970226,
        ),
        (
            "three samples at the jump threshold before the end",
            vec![displaced(
                2,
                587,
                3,
                (-0.023675747928947107, 0.04631766234997531, -0.03363122873502859),
            )],
            17677517759755395700,
        ),
        (
            "three samples at the jump threshold after the first",
            vec![displaced(6, 1, 3, (0.05556498534030948, 0.022722234295630313, 0.0))],
            2755809553012781728,
        ),
        (
            // the noise next to a long gap of a body at rest once bent the fill by 6 mm
            "a dropout of 0.37 s",
            vec![dropout(4, 21, 44)],
            15184271257703196404,
        ),
        (
            // after a gap, two displaced samples and then one in place: the pair is the spike
            "a displaced pair after a gap before the last sample",
            vec![
                displaced(0, 596, 3, (0.0, 0.0, -0.07554434966010551)),
                dropout(0, 560, 37),
            ],
            0,
        ),
        (
            // a body at rest, lost, and seen off its place for its last two samples
            "a displaced pair after a gap at the end",
            vec![
                dropout(5, 580, 18),
                displaced(5, 598, 2, (0.0, 0.0, 0.06897634459566507)),
            ],
            0,
        ),
        (
            // the jump to three displaced samples stays under the threshold, and a gap to
            // the end follows them: the track's end was held at the last of them
            "three samples under the jump threshold before a gap to the end",
            vec![
                displaced(9, 568, 3, (-0.03908458501079707, 0.0, 0.0)),
                dropout(9, 571, 29),
            ],
            0,
        ),
        (
            "three samples under the jump threshold before a short gap to the end",
            vec![
                displaced(5, 589, 3, (0.0, 0.04398931548289735, 0.0)),
                dropout(5, 592, 8),
            ],
            0,
        ),
        (
            // one displaced sample between two dropouts of 0.49 s in all, the body at rest at
            // one place on both sides
            "a displaced sample between two gaps",
            vec![
                dropout(9, 80, 38),
                dropout(9, 119, 20),
                displaced(9, 117, 2, (0.0, 0.0, -0.04621296834424045)),
            ],
            0,
        ),
        (
            // 12 samples in place (as many as a spike may have) between a displaced run and
            // one displaced sample entered by a jump and followed by a gap
            "a displaced sample after a jump before a gap",
            vec![
                displaced(6, 162, 3, (0.0, 0.08536758995700715, 0.0)),
                displaced(6, 177, 2, (-0.1255673410180121, -0.10357982690281971, 0.0)),
                dropout(6, 178, 12),
            ],
            0,
        ),
        (
            // gaps of 26 and 32 frames, each bridged by the filling, 0.52 s in all
            "two displaced samples and one in place between two gaps",
            vec![
                dropout(9, 366, 26),
                dropout(9, 395, 32),
                displaced(9, 392, 2, (0.0, 0.0, -0.054458319676881785)),
            ],
            0,
        ),
        (
            "two samples in place and three displaced between two gaps",
            vec![
                displaced(5, 280, 3, (0.0, -0.1586418592046684, 0.0)),
                dropout(5, 230, 48),
                dropout(5, 283, 11),
            ],
            0,
        ),
        (
            // the first three samples off by 3.3 cm, the fourth by 8.5 cm
            "a displaced run at the start and a spike after it",
            vec![
                displaced(6, 0, 3, (0.0, -0.03259758292246165, 0.0)),
                displaced(6, 3, 1, (-0.08463125749112808, 0.0, 0.0)),
            ],
            0,
        ),
        (
            // after a gap, one sample off and the last one in place, joined by a jump under
            // the threshold
            "a displaced sample after a gap and one in place at the end",
            vec![
                dropout(0, 588, 10),
                displaced(0, 598, 1, (0.0, 0.03651659296330881, 0.0)),
            ],
            0,
        ),
    ];
    for (what, flaws, noise_seed) in cases {
        if let Err(e) = still_scene_is_read_as_still(&flaws, 0, noise_seed) {
            panic!("{what}: {e}");
        }
    }
}
