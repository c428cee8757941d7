//! OptiTrack Motive CSV exports (Motive 2.x–3.x, format versions 1.2x), as Motive writes
//! them:
//!
//! 1. one line of `key,value` pairs (`Format Version`, `Take Name`, `Capture Frame Rate`,
//!    `Export Frame Rate`, `Total Exported Frames`, `Rotation Type`, `Length Units`, ...),
//!    parsed by key since the keys vary between versions;
//! 2. a blank line;
//! 3. `,Type,` then `Rigid Body`, `Rigid Body Marker`, `Marker`, `Bone` or `Bone Marker` per
//!    column;
//! 4. `,Name,` then the asset name per column;
//! 5. `,ID,` then an id per column, and from format 1.24 on a `,Parent,` row;
//! 6. `,,` then `Rotation`, `Position`, `Mean Marker Error` or `Marker Quality` per column;
//! 7. `Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,...`;
//!
//! then one row per frame with as many cells as the `Frame,...` row, empty where a marker or
//! body was lost. Positions of rigid bodies and bones are read; rotations, errors and marker
//! columns are checked for shape only.

use super::{BodyKind, RawRecording, RawTrack, SourceFormat, Warning};
use crate::error::SceneError;
use crate::scene::UpAxis;

/// The header keys this reader uses.
const KEY_VERSION: &str = "Format Version";
const KEY_EXPORT_RATE: &str = "Export Frame Rate";
const KEY_CAPTURE_RATE: &str = "Capture Frame Rate";
const KEY_TOTAL: &str = "Total Exported Frames";
const KEY_UNITS: &str = "Length Units";
const KEY_TAKE: &str = "Take Name";
const KEY_ROTATION: &str = "Rotation Type";

struct Column {
    kind: String,
    name: String,
    id: String,
    quantity: String,
    axis: String,
}

/// Line numbers as an editor shows them: `\n`, `\r\n` and a lone `\r` each end a line.
/// Records are asked for in file order, so one pass over the text serves them all.
struct Lines<'a> {
    text: &'a [u8],
    /// Bytes counted so far.
    at: usize,
    /// The one-based line of byte `at`.
    line: usize,
}

impl<'a> Lines<'a> {
    fn new(text: &'a [u8]) -> Lines<'a> {
        Lines { text, at: 0, line: 1 }
    }

    /// Steps over one byte, or over `\r\n`.
    fn step(&mut self) {
        match self.text[self.at] {
            b'\r' if self.text.get(self.at + 1) == Some(&b'\n') => {
                self.at += 2;
                self.line += 1;
            }
            b'\r' | b'\n' => {
                self.at += 1;
                self.line += 1;
            }
            _ => self.at += 1,
        }
    }

    /// The last line of `text`: the one its last byte is on, or ends.
    fn last_of(text: &[u8]) -> usize {
        let mut lines = Lines::new(text);
        lines.advance_to(text.len());
        match text.last() {
            Some(b'\r' | b'\n') => lines.line - 1,
            _ => lines.line,
        }
    }

    /// Steps up to `byte` (or the end of the text).
    fn advance_to(&mut self, byte: usize) {
        let end = byte.min(self.text.len());
        while self.at < end {
            self.step();
        }
    }

    /// The line of a record the reader places at `byte`: the reader places a record that
    /// follows blank lines at the first of them, so these are stepped over too.
    fn of_record(&mut self, byte: usize) -> usize {
        self.advance_to(byte);
        while self.at < self.text.len() && matches!(self.text[self.at], b'\r' | b'\n') {
            self.step();
        }
        self.line
    }
}

/// Parses a Motive CSV export into raw tracks (capture frame, metres).
///
/// # Errors
/// [`SceneError::Header`] or [`SceneError::MissingKey`] for a malformed header,
/// [`SceneError::DuplicateBody`] for a body whose columns appear twice,
/// [`SceneError::Truncated`] / [`SceneError::MissingFrames`] for a cut file,
/// [`SceneError::ExtraFields`] for a frame row longer than the `Frame,...` row,
/// [`SceneError::BadNumber`] and [`SceneError::NonFinite`] naming line, frame, column and
/// body, [`SceneError::TimeBackwards`] naming line and frame.
pub fn parse_motive_csv(text: &str) -> Result<RawRecording, SceneError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = reader.records();
    let mut lines = Lines::new(text.as_bytes());
    let mut next = |expect: &str| -> Result<Option<(usize, csv::StringRecord)>, SceneError> {
        match records.next() {
            None => Ok(None),
            Some(Ok(r)) => Ok(Some((
                r.position().map_or(0, |p| lines.of_record(p.byte() as usize)),
                r,
            ))),
            Some(Err(e)) => Err(SceneError::Header {
                line: e.position().map_or(0, |p| lines.of_record(p.byte() as usize)),
                reason: format!("{expect}: {e}"),
            }),
        }
    };

    // 1. the key/value line
    let Some((line, first)) = next("the header line")? else {
        return Err(SceneError::Header {
            line: 1,
            reason: "empty file".into(),
        });
    };
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut i = 0;
    while i < first.len() {
        let key = first[i].trim().to_owned();
        let value = first.get(i + 1).unwrap_or("").trim().to_owned();
        if !key.is_empty() {
            keys.push((key, value));
        }
        i += 2;
    }
    let get = |k: &str| keys.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
    let version = get(KEY_VERSION)
        .ok_or(SceneError::MissingKey { key: KEY_VERSION })?
        .to_owned();
    let rate_text = get(KEY_EXPORT_RATE)
        .or_else(|| get(KEY_CAPTURE_RATE))
        .ok_or(SceneError::MissingKey { key: KEY_EXPORT_RATE })?;
    let rate_hz: f64 = rate_text.parse().map_err(|_| SceneError::Header {
        line,
        reason: format!("frame rate {rate_text:?} is not a number"),
    })?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(SceneError::Header {
            line,
            reason: format!("frame rate {rate_hz} must be positive"),
        });
    }
    let mut warnings = Vec::new();
    let scale = match get(KEY_UNITS) {
        None => {
            warnings.push(Warning::NoUnits { assumed: "metres" });
            1.0
        }
        Some(u) => match u.to_ascii_lowercase().as_str() {
            "meters" | "metres" | "m" => 1.0,
            "centimeters" | "centimetres" | "cm" => 0.01,
            "millimeters" | "millimetres" | "mm" => 0.001,
            other => {
                return Err(SceneError::Header {
                    line,
                    reason: format!("unknown length units {other:?} (expected Meters, Centimeters or Millimeters)"),
                });
            }
        },
    };
    let rotation = get(KEY_ROTATION).unwrap_or("Quaternion").to_owned();
    let declared: Option<usize> = get(KEY_TOTAL)
        .map(|t| {
            t.parse().map_err(|_| SceneError::Header {
                line,
                reason: format!("{KEY_TOTAL:?} is {t:?}, not a whole number of frames"),
            })
        })
        .transpose()?;
    let take = get(KEY_TAKE).map(str::to_owned);

    // 2.–7. the description rows, up to the `Frame,...` row
    let mut kinds: Option<(usize, csv::StringRecord)> = None;
    let mut names: Option<(usize, csv::StringRecord)> = None;
    let mut ids: Option<csv::StringRecord> = None;
    let mut quantities: Option<(usize, csv::StringRecord)> = None;
    let axes_line;
    let axes = loop {
        let Some((line, r)) = next("a description row")? else {
            return Err(SceneError::Header {
                line: Lines::last_of(text.as_bytes()),
                reason: "the file ends before the `Frame,Time (Seconds),...` row".into(),
            });
        };
        if r.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        let head = r.get(0).unwrap_or("").trim();
        let label = r.get(1).unwrap_or("").trim();
        if head.eq_ignore_ascii_case("Frame") {
            axes_line = line;
            break r;
        }
        if !head.is_empty() {
            return Err(SceneError::Header {
                line,
                reason: format!("unexpected row starting with {head:?} before the `Frame,...` row"),
            });
        }
        match label {
            "Type" => kinds = Some((line, r)),
            "Name" => names = Some((line, r)),
            "ID" => ids = Some(r),
            "Parent" => {}
            "" => quantities = Some((line, r)),
            other => {
                return Err(SceneError::Header {
                    line,
                    reason: format!("unexpected description row {other:?}"),
                });
            }
        }
    };
    let (names_line, names) = names.ok_or_else(|| SceneError::Header {
        line: axes_line,
        reason: "no `,Name,` row".into(),
    })?;
    let (kinds_line, kinds) = kinds.ok_or_else(|| SceneError::Header {
        line: axes_line,
        reason: "no `,Type,` row".into(),
    })?;
    let (quantities_line, quantities) = quantities.ok_or_else(|| SceneError::Header {
        line: axes_line,
        reason: "no `,,Rotation,Position,...` row".into(),
    })?;
    if !axes.get(1).unwrap_or("").trim().starts_with("Time") {
        return Err(SceneError::Header {
            line: axes_line,
            reason: "the second column must be `Time (Seconds)`".into(),
        });
    }
    let width = axes.len();
    let cell = |r: &csv::StringRecord, j: usize| r.get(j).unwrap_or("").trim().to_owned();
    let columns: Vec<Column> = (2..width)
        .map(|j| Column {
            kind: cell(&kinds, j),
            name: cell(&names, j),
            id: ids.as_ref().map(|r| cell(r, j)).unwrap_or_default(),
            quantity: cell(&quantities, j),
            axis: cell(&axes, j),
        })
        .collect();

    // group the position columns of rigid bodies and bones
    struct Group {
        kind: BodyKind,
        name: String,
        id: String,
        first: usize,
        last: usize,
        position: [Option<usize>; 3],
    }
    let mut groups: Vec<Group> = Vec::new();
    for (k, c) in columns.iter().enumerate() {
        let j = k + 2;
        let kind = match c.kind.as_str() {
            "Rigid Body" => BodyKind::RigidBody,
            "Bone" => BodyKind::Bone,
            "Rigid Body Marker" | "Marker" | "Bone Marker" | "" => continue,
            other => {
                return Err(SceneError::Header {
                    line: kinds_line,
                    reason: format!("column {}: unknown asset type {other:?}", j + 1),
                });
            }
        };
        if c.name.is_empty() {
            return Err(SceneError::Header {
                line: names_line,
                reason: format!("column {}: a {} without a name", j + 1, c.kind),
            });
        }
        let axis = match c.axis.as_str() {
            "X" => Some(0),
            "Y" => Some(1),
            "Z" => Some(2),
            "W" | "" => None,
            other => {
                return Err(SceneError::Header {
                    line: axes_line,
                    reason: format!("column {} ({}): unknown axis {other:?}", j + 1, c.name),
                });
            }
        };
        let g = match groups.iter().position(|g| g.kind == kind && g.name == c.name) {
            Some(gi) => {
                let g = &mut groups[gi];
                // the columns of one body are contiguous; a second run is a duplicate
                if g.last + 1 != j || g.id != c.id {
                    return Err(SceneError::DuplicateBody {
                        name: c.name.clone(),
                        first: g.first + 1,
                        second: j + 1,
                    });
                }
                g.last = j;
                g
            }
            None => {
                groups.push(Group {
                    kind,
                    name: c.name.clone(),
                    id: c.id.clone(),
                    first: j,
                    last: j,
                    position: [None; 3],
                });
                match groups.last_mut() {
                    Some(g) => g,
                    None => unreachable!("just pushed"),
                }
            }
        };
        match (c.quantity.as_str(), axis) {
            ("Position", Some(a)) => {
                if g.position[a].replace(j).is_some() {
                    return Err(SceneError::DuplicateBody {
                        name: c.name.clone(),
                        first: g.first + 1,
                        second: j + 1,
                    });
                }
            }
            ("Position", None) => {
                return Err(SceneError::Header {
                    line: axes_line,
                    reason: format!("column {} ({}): a position needs an X, Y or Z axis", j + 1, c.name),
                });
            }
            ("Rotation" | "Mean Marker Error" | "Marker Quality" | "", _) => {}
            (other, _) => {
                return Err(SceneError::Header {
                    line: quantities_line,
                    reason: format!("column {} ({}): unknown quantity {other:?}", j + 1, c.name),
                });
            }
        }
    }
    let mut tracks = Vec::with_capacity(groups.len());
    let mut position_columns = Vec::with_capacity(groups.len());
    for g in &groups {
        let [Some(x), Some(y), Some(z)] = g.position else {
            return Err(SceneError::Header {
                line: axes_line,
                reason: format!("{} {:?} has no X, Y and Z position columns", g.kind, g.name),
            });
        };
        position_columns.push([x, y, z]);
        tracks.push(RawTrack {
            name: g.name.clone(),
            kind: g.kind,
            column: g.first + 1,
            positions: Vec::new(),
        });
    }

    // the frames
    let mut times: Vec<f64> = Vec::new();
    let mut frame = 0usize;
    while let Some((line, r)) = next("a frame")? {
        if r.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        if r.len() < width {
            return Err(SceneError::Truncated {
                line,
                frame,
                expected: width,
                found: r.len(),
            });
        }
        if r.len() > width {
            return Err(SceneError::ExtraFields {
                line,
                frame,
                expected: width,
                found: r.len(),
            });
        }
        let number = |j: usize, body: &str| -> Result<Option<f64>, SceneError> {
            let t = r.get(j).unwrap_or("").trim();
            if t.is_empty() {
                return Ok(None);
            }
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                Ok(_) => Err(SceneError::NonFinite {
                    line,
                    frame,
                    column: j + 1,
                    body: body.to_owned(),
                    text: t.to_owned(),
                }),
                Err(_) => Err(SceneError::BadNumber {
                    line,
                    frame,
                    column: j + 1,
                    body: body.to_owned(),
                    text: t.to_owned(),
                }),
            }
        };
        if number(0, "Frame")?.is_none() {
            return Err(SceneError::BadNumber {
                line,
                frame,
                column: 1,
                body: "Frame".into(),
                text: String::new(),
            });
        }
        let time = number(1, "Time")?.ok_or_else(|| SceneError::BadNumber {
            line,
            frame,
            column: 2,
            body: "Time".into(),
            text: String::new(),
        })?;
        if let Some(&previous) = times.last()
            && time <= previous
        {
            return Err(SceneError::TimeBackwards {
                line,
                frame,
                time,
                previous,
            });
        }
        times.push(time);
        for (t, cols) in tracks.iter_mut().zip(&position_columns) {
            let v = [
                number(cols[0], &t.name)?,
                number(cols[1], &t.name)?,
                number(cols[2], &t.name)?,
            ];
            t.positions.push(match v {
                [Some(x), Some(y), Some(z)] => Some([x * scale, y * scale, z * scale]),
                _ => None,
            });
        }
        // every other cell must be a number or empty
        for (k, c) in columns.iter().enumerate() {
            let j = k + 2;
            if c.quantity != "Position" || !matches!(c.kind.as_str(), "Rigid Body" | "Bone") {
                number(j, &c.name)?;
            }
        }
        frame += 1;
    }
    // the rows' own rate, over the whole take, where it is off the header's by more than 1%
    // (a file whose header gives only the capture rate, exported at another)
    let mut rate_hz = rate_hz;
    if let (Some(&first), Some(&last)) = (times.first(), times.last())
        && times.len() >= 2
    {
        let measured = (times.len() - 1) as f64 / (last - first);
        if measured.is_finite() && (measured - rate_hz).abs() > 0.01 * rate_hz {
            warnings.push(Warning::RateFromTimes {
                stated: rate_hz,
                measured,
            });
            rate_hz = measured;
        }
    }
    if let Some(d) = declared {
        if times.len() < d {
            return Err(SceneError::MissingFrames {
                declared: d,
                found: times.len(),
            });
        }
        if times.len() > d {
            warnings.push(Warning::ExtraFrames {
                declared: d,
                found: times.len(),
            });
        }
    }
    Ok(RawRecording {
        format: SourceFormat::MotiveCsv { version, rotation },
        take: take.filter(|t| !t.is_empty()),
        rate_hz,
        up: UpAxis::Y,
        times,
        tracks,
        warnings,
    })
}
