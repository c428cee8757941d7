//! C3D files, read from the specification (c3d.org, "The C3D File Format User Guide"):
//!
//! - the header block (512 bytes): byte 1 the first block of the parameter section, byte 2
//!   the key `0x50`; 16-bit words for the number of 3D points, analog values per frame,
//!   first and last frame, the scale factor (a float, negative for float data), the first
//!   block of the data, and the frame rate (a float);
//! - the parameter section: 4 bytes (the 3rd its number of blocks, the 4th the processor
//!   type: 84 Intel, 85 DEC, 86 MIPS), then groups and parameters, each with a signed name
//!   length, a signed group id (negative for a group), the name, a signed 16-bit offset to
//!   the next entry, and for a parameter its type (−1 char, 1 byte, 2 int16, 4 float),
//!   dimensions and data;
//! - the data, in the blocks after the parameter section: per frame, per point `X, Y, Z`
//!   and a residual word (negative: the point was not seen), as int16 times `POINT:SCALE` or
//!   as floats; then the frame's analog samples, which this reader skips.
//!
//! Parameters override the header where both give a value (`POINT:USED`, `POINT:SCALE`,
//! `POINT:RATE`, `POINT:DATA_START`, `POINT:FRAMES`). Units come from `POINT:UNITS`
//! (millimetres when absent, with a warning), the vertical axis from `POINT:Y_SCREEN`
//! (`+Y`: Y up, otherwise Z up). A point is missing where its residual is negative or a
//! coordinate is not finite (ezc3d writes NaN).
//!
//! The crate `c3dio` reads the same files (the tests check that both agree), but it panics
//! on some corrupted files, and a library of this workspace must not panic on input; this
//! reader checks every offset instead.

use super::{BodyKind, RawRecording, RawTrack, SourceFormat, Warning};
use crate::error::SceneError;
use crate::scene::UpAxis;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Processor {
    Intel,
    Dec,
    Mips,
}

struct Bytes<'a> {
    data: &'a [u8],
    processor: Processor,
}

fn err(offset: usize, reason: impl Into<String>) -> SceneError {
    SceneError::C3d {
        offset,
        reason: reason.into(),
    }
}

impl Bytes<'_> {
    fn slice(&self, at: usize, n: usize) -> Result<&[u8], SceneError> {
        at.checked_add(n).and_then(|end| self.data.get(at..end)).ok_or_else(|| {
            err(
                at,
                format!(
                    "the file ends before {n} more byte{} ({} in all)",
                    if n == 1 { "" } else { "s" },
                    self.data.len()
                ),
            )
        })
    }
    fn u8(&self, at: usize) -> Result<u8, SceneError> {
        Ok(self.slice(at, 1)?[0])
    }
    fn i8(&self, at: usize) -> Result<i8, SceneError> {
        Ok(self.u8(at)? as i8)
    }
    fn i16(&self, at: usize) -> Result<i16, SceneError> {
        let b = self.slice(at, 2)?;
        Ok(match self.processor {
            Processor::Mips => i16::from_be_bytes([b[0], b[1]]),
            _ => i16::from_le_bytes([b[0], b[1]]),
        })
    }
    fn u16(&self, at: usize) -> Result<u16, SceneError> {
        Ok(self.i16(at)? as u16)
    }
    fn f32(&self, at: usize) -> Result<f32, SceneError> {
        let b = self.slice(at, 4)?;
        Ok(decode_f32([b[0], b[1], b[2], b[3]], self.processor))
    }
}

/// A 32-bit float as the processor stores it. DEC (VAX F-floating) keeps the 16-bit words of
/// an IEEE-like layout swapped and its exponent biased by one more, so its value is the IEEE
/// reading of the swapped words divided by 4.
fn decode_f32(b: [u8; 4], processor: Processor) -> f32 {
    match processor {
        Processor::Intel => f32::from_le_bytes(b),
        Processor::Mips => f32::from_be_bytes(b),
        Processor::Dec => {
            if b[1] & 0x7F == 0 && b[0] & 0x80 == 0 {
                // exponent 0: VAX zero (or reserved); read as zero
                0.0
            } else {
                f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Value {
    Chars(Vec<String>),
    Ints(Vec<i64>),
    Floats(Vec<f64>),
}

impl Value {
    fn first_f64(&self) -> Option<f64> {
        match self {
            Value::Ints(v) => v.first().map(|x| *x as f64),
            Value::Floats(v) => v.first().copied(),
            Value::Chars(_) => None,
        }
    }
}

struct Param {
    group: String,
    name: String,
    value: Value,
    offset: usize,
}

fn parse_parameters(b: &Bytes<'_>, start: usize) -> Result<Vec<Param>, SceneError> {
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut raw: Vec<(i8, String, Value, usize)> = Vec::new();
    let mut pos = start + 4;
    let mut decoded = 0usize;
    for _ in 0..100_000 {
        let len = b.i8(pos)?;
        if len == 0 {
            break;
        }
        let n = usize::from(len.unsigned_abs());
        let id = b.i8(pos + 1)?;
        let name = String::from_utf8_lossy(b.slice(pos + 2, n)?)
            .trim()
            .to_ascii_uppercase();
        let link = pos + 2 + n;
        let next = b.i16(link)?;
        if id < 0 {
            groups.push((id.unsigned_abs() as i8, name));
        } else if id > 0 {
            let kind = b.i8(link + 2)?;
            let ndims = usize::from(b.u8(link + 3)?);
            let dims: Vec<usize> = (0..ndims)
                .map(|d| b.u8(link + 4 + d).map(usize::from))
                .collect::<Result<_, _>>()?;
            // 1 for a scalar (no dimensions)
            let count = dims
                .iter()
                .try_fold(1usize, |acc, d| acc.checked_mul(*d))
                .filter(|c| *c <= b.data.len())
                .ok_or_else(|| {
                    err(
                        link + 3,
                        format!("parameter {name}: dimensions {dims:?} exceed the file"),
                    )
                })?;
            let data_at = link + 4 + ndims;
            // parameters that do not overlap hold at most the file's bytes between them: a
            // section whose entries claim more is refused before it is decoded
            decoded = decoded.saturating_add(count.saturating_mul(usize::from(kind.unsigned_abs())));
            if decoded > b.data.len() {
                return Err(err(
                    link + 3,
                    format!(
                        "parameter {name}: the parameters' values come to more than the file's {} bytes (overlapping entries)",
                        b.data.len()
                    ),
                ));
            }
            let value = match kind {
                -1 => {
                    let bytes = b.slice(data_at, count)?;
                    let strings = if ndims <= 1 {
                        vec![String::from_utf8_lossy(bytes).to_string()]
                    } else {
                        let w = dims[0].max(1);
                        bytes
                            .chunks(w)
                            .map(|c| String::from_utf8_lossy(c).to_string())
                            .collect()
                    };
                    Value::Chars(strings)
                }
                1 => Value::Ints(b.slice(data_at, count)?.iter().map(|x| i64::from(*x)).collect()),
                2 => Value::Ints(
                    (0..count)
                        .map(|k| b.i16(data_at + 2 * k).map(i64::from))
                        .collect::<Result<_, _>>()?,
                ),
                4 => Value::Floats(
                    (0..count)
                        .map(|k| b.f32(data_at + 4 * k).map(f64::from))
                        .collect::<Result<_, _>>()?,
                ),
                other => return Err(err(link + 2, format!("parameter {name}: unknown data type {other}"))),
            };
            raw.push((id, name, value, pos));
        }
        if next == 0 {
            break;
        }
        if next < 0 {
            return Err(err(link, format!("negative offset {next} to the next parameter")));
        }
        pos = link + next as usize;
    }
    Ok(raw
        .into_iter()
        .map(|(id, name, value, offset)| Param {
            group: groups
                .iter()
                .find(|(g, _)| *g == id)
                .map(|(_, n)| n.clone())
                .unwrap_or_default(),
            name,
            value,
            offset,
        })
        .collect())
}

/// Parses a C3D file's 3D points into raw tracks (capture frame, metres), one per point
/// label.
///
/// # Errors
/// [`SceneError::C3d`] with the byte offset for any structural problem (bad key, unknown
/// processor, offsets beyond the file, a data section that starts before the end of the
/// parameter section, a file shorter than its frames need),
/// [`SceneError::DuplicateBody`] for a label used twice.
pub fn parse_c3d(data: &[u8]) -> Result<RawRecording, SceneError> {
    if data.len() < 512 {
        return Err(err(data.len(), "shorter than the 512-byte header"));
    }
    if data[1] != 0x50 {
        return Err(err(1, format!("key byte is {:#04x}, a C3D file has 0x50", data[1])));
    }
    let param_block = usize::from(data[0]);
    if param_block == 0 {
        return Err(err(0, "parameter section at block 0"));
    }
    let pstart = (param_block - 1) * 512;
    let probe = Bytes {
        data,
        processor: Processor::Intel,
    };
    let processor = match probe.u8(pstart + 3)? {
        84 => Processor::Intel,
        85 => Processor::Dec,
        86 => Processor::Mips,
        other => return Err(err(pstart + 3, format!("unknown processor type {other}"))),
    };
    let b = Bytes { data, processor };
    let header_points = usize::from(b.u16(2)?);
    let analog_per_frame = usize::from(b.u16(4)?);
    let first_frame = usize::from(b.u16(6)?);
    let last_frame = usize::from(b.u16(8)?);
    let header_scale = f64::from(b.f32(12)?);
    let header_data_start = usize::from(b.u16(16)?);
    let header_rate = f64::from(b.f32(20)?);

    let params = parse_parameters(&b, pstart)?;
    let find = |g: &str, n: &str| params.iter().find(|p| p.group == g && p.name == n);
    let number = |g: &str, n: &str| find(g, n).and_then(|p| p.value.first_f64());

    let n_points = number("POINT", "USED").map_or(header_points, |v| (v as i64 as u16) as usize);
    let scale = number("POINT", "SCALE").unwrap_or(header_scale);
    let rate_hz = number("POINT", "RATE").unwrap_or(header_rate);
    let (data_start, data_start_at) = match (number("POINT", "DATA_START"), find("POINT", "DATA_START")) {
        (Some(v), Some(p)) => ((v as i64 as u16) as usize, p.offset),
        _ => (header_data_start, 16),
    };
    let n_frames = match find("POINT", "FRAMES") {
        Some(Param {
            value: Value::Ints(v), ..
        }) if !v.is_empty() => (v[0] as u16) as usize,
        Some(Param {
            value: Value::Floats(v),
            ..
        }) if !v.is_empty() && v[0] >= 0.0 => v[0] as usize,
        _ => (last_frame + 1).saturating_sub(first_frame.max(1)),
    };
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(err(20, format!("frame rate {rate_hz} must be positive")));
    }
    if !scale.is_finite() || scale == 0.0 {
        return Err(err(12, format!("scale factor {scale} must be finite and non-zero")));
    }
    // the data follows the header (block 1) and the parameter section, whose third byte
    // gives its number of blocks (a count of 0 is read as 1)
    let param_last = param_block + usize::from(b.u8(pstart + 2)?).max(1) - 1;
    if data_start <= param_last {
        return Err(err(
            data_start_at,
            format!(
                "data section at block {data_start}, before the end of the parameter section (blocks {param_block} to {param_last})"
            ),
        ));
    }

    // labels
    let mut labels: Vec<String> = Vec::new();
    for name in ["LABELS", "LABELS2", "LABELS3", "LABELS4"] {
        if let Some(Param {
            value: Value::Chars(v), ..
        }) = find("POINT", name)
        {
            labels.extend(
                v.iter()
                    .map(|s| s.trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_owned()),
            );
        }
    }
    labels.truncate(n_points);
    while labels.len() < n_points {
        labels.push(format!("point{}", labels.len() + 1));
    }
    for (i, l) in labels.iter().enumerate() {
        if let Some(j) = labels[..i].iter().position(|m| m == l) {
            return Err(SceneError::DuplicateBody {
                name: l.clone(),
                first: j + 1,
                second: i + 1,
            });
        }
    }

    let mut warnings = Vec::new();
    let units = match find("POINT", "UNITS") {
        Some(Param {
            value: Value::Chars(v), ..
        }) => v
            .first()
            .map(|s| {
                s.trim_matches(|c: char| c == '\0' || c.is_whitespace())
                    .to_ascii_lowercase()
            })
            .unwrap_or_default(),
        _ => String::new(),
    };
    let unit = match units.as_str() {
        "mm" => 0.001,
        "cm" => 0.01,
        "m" => 1.0,
        "" => {
            warnings.push(Warning::NoUnits { assumed: "millimetres" });
            0.001
        }
        other => {
            let offset = find("POINT", "UNITS").map_or(0, |p| p.offset);
            return Err(err(offset, format!("unknown POINT:UNITS {other:?}")));
        }
    };
    let up = match find("POINT", "Y_SCREEN") {
        Some(Param {
            value: Value::Chars(v), ..
        }) if v.first().is_some_and(|s| s.trim().eq_ignore_ascii_case("+Y")) => UpAxis::Y,
        _ => UpAxis::Z,
    };

    let float = scale < 0.0;
    let word = if float { 4 } else { 2 };
    let stride = (4 * n_points + analog_per_frame) * word;
    if stride == 0 {
        // frames of no bytes: nothing bounds their count but the parameter, so refuse
        // the file rather than give its times memory
        return Err(err(
            2,
            format!("no point or analog data per frame (POINT:USED 0) for {n_frames} frames"),
        ));
    }
    let start = (data_start - 1) * 512;
    let needed = start
        .checked_add(
            stride
                .checked_mul(n_frames)
                .ok_or_else(|| err(16, "data size overflows"))?,
        )
        .ok_or_else(|| err(16, "data size overflows"))?;
    if needed > data.len() {
        return Err(err(
            data.len(),
            format!(
                "truncated: {n_frames} frames of {stride} bytes from byte {start} need {needed} bytes, the file has {}",
                data.len()
            ),
        ));
    }
    let mut tracks: Vec<RawTrack> = labels
        .iter()
        .enumerate()
        .map(|(i, l)| RawTrack {
            name: l.clone(),
            kind: BodyKind::Point,
            column: i + 1,
            positions: Vec::with_capacity(n_frames),
        })
        .collect();
    let point_scale = scale.abs();
    for f in 0..n_frames {
        let frame_at = start + f * stride;
        for (p, t) in tracks.iter_mut().enumerate() {
            let at = frame_at + p * 4 * word;
            let (xyz, residual) = if float {
                let v = [b.f32(at)?, b.f32(at + 4)?, b.f32(at + 8)?];
                let r = b.f32(at + 12)?;
                ([f64::from(v[0]), f64::from(v[1]), f64::from(v[2])], f64::from(r))
            } else {
                let v = [b.i16(at)?, b.i16(at + 2)?, b.i16(at + 4)?];
                let r = b.i16(at + 6)?;
                (v.map(|x| f64::from(x) * point_scale), f64::from(r))
            };
            let seen = residual >= 0.0 && xyz.iter().all(|v| v.is_finite());
            t.positions.push(seen.then(|| xyz.map(|v| v * unit)));
        }
    }
    let times = (0..n_frames).map(|f| f as f64 / rate_hz).collect();
    Ok(RawRecording {
        format: SourceFormat::C3d {
            float,
            processor: match processor {
                Processor::Intel => "Intel",
                Processor::Dec => "DEC",
                Processor::Mips => "MIPS",
            },
        },
        take: None,
        rate_hz,
        up,
        times,
        tracks,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dec_floats_decode() {
        // VAX F 1.0: exponent 129 (bias 128), fraction 0: words 0x4080, 0x0000
        assert_eq!(decode_f32([0x80, 0x40, 0x00, 0x00], Processor::Dec), 1.0);
        // −0.5: sign, exponent 128
        assert_eq!(decode_f32([0x00, 0xC0, 0x00, 0x00], Processor::Dec), -0.5);
        assert_eq!(decode_f32([0, 0, 0, 0], Processor::Dec), 0.0);
        // exponent 0 is zero whatever the fraction bits (the low bit of byte 0 and the
        // second word): never the tiny number their IEEE reading would give
        assert_eq!(decode_f32([0x01, 0x00, 0x34, 0x12], Processor::Dec).to_bits(), 0);
        assert_eq!(decode_f32([0x7F, 0x00, 0xFF, 0xFF], Processor::Dec).to_bits(), 0);
        // exponent 1, the smallest VAX number: 2⁻¹²⁸ (its high bit in byte 0, the sign
        // and the rest of the exponent in byte 1)
        assert_eq!(decode_f32([0x80, 0x00, 0x00, 0x00], Processor::Dec), 2f32.powi(-128));
        assert_eq!(decode_f32([0x80, 0x80, 0x00, 0x00], Processor::Dec), -(2f32.powi(-128)));
        // exponent 2 (its low bit in byte 1): 2⁻¹²⁷
        assert_eq!(decode_f32([0x00, 0x01, 0x00, 0x00], Processor::Dec), 2f32.powi(-127));
        assert_eq!(decode_f32(1.5f32.to_be_bytes(), Processor::Mips), 1.5);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(parse_c3d(&[]).is_err());
        assert!(parse_c3d(&[0u8; 600]).is_err());
        let mut b = vec![0u8; 1024];
        b[0] = 2;
        b[1] = 0x50;
        b[512 + 3] = 84;
        // an empty parameter section, 0 points, 0 frames: data start 0 is rejected
        assert!(parse_c3d(&b).unwrap_err().to_string().contains("byte"));
    }
}
