//! Parsing a clip's face track (`<id>.csv`).

use std::path::Path;

use super::index::ProblemLog;
use super::Problem;
use crate::face::{FaceShape, SHAPE_DIMS, SHAPE_POINT_IDS};

/// A plausible range for the median mouth width in eye-corner distances. Real faces sit near
/// 0.6; a track far outside was almost surely not divided by the eye distance.
const MOUTH_WIDTH_RANGE: (f32, f32) = (0.15, 2.5);

/// A face track as read, with the problems found in it.
pub(crate) struct ParsedTrack {
    /// False when the header was unusable, so no rows were read and the frame count means
    /// nothing.
    pub header_ok: bool,
    pub faces: Vec<FaceShape>,
    pub found: Vec<bool>,
    pub nose_tip: Option<Vec<(f32, f32)>>,
    pub problems: Vec<Problem>,
}

struct Columns {
    frame: usize,
    coords: [usize; SHAPE_DIMS],
    found: Option<usize>,
    nose_tip: Option<(usize, usize)>,
}

/// Names of the coordinate columns in [`FaceShape`] storage order: `x48, y48, ..., x11, y11`.
pub fn coordinate_columns() -> Vec<String> {
    SHAPE_POINT_IDS
        .iter()
        .flat_map(|id| [format!("x{id}"), format!("y{id}")])
        .collect()
}

fn find_columns(header: &csv::ByteRecord, log: &mut ProblemLog) -> Option<Columns> {
    let find = |name: &str| {
        header
            .iter()
            .position(|c| c.trim_ascii() == name.as_bytes())
    };
    let names = coordinate_columns();
    let mut missing: Vec<String> = Vec::new();
    let frame = find("frame");
    if frame.is_none() {
        missing.push("frame".into());
    }
    let mut coords = [0usize; SHAPE_DIMS];
    for (slot, name) in coords.iter_mut().zip(&names) {
        match find(name) {
            Some(i) => *slot = i,
            None => missing.push(name.clone()),
        }
    }
    let nose_tip = match (find("x30"), find("y30")) {
        (Some(x), Some(y)) => Some((x, y)),
        (None, None) => None,
        _ => {
            log.add(
                Some(1),
                "the nose tip needs both x30 and y30, or neither".into(),
            );
            None
        }
    };
    if !missing.is_empty() {
        log.add(
            Some(1),
            format!("header lacks column(s): {}", missing.join(", ")),
        );
        return None;
    }
    Some(Columns {
        frame: frame?,
        coords,
        found: find("found"),
        nose_tip,
    })
}

fn field_text(record: &csv::ByteRecord, index: usize) -> &str {
    record
        .get(index)
        .and_then(|b| std::str::from_utf8(b).ok())
        .map(str::trim)
        .unwrap_or("")
}

/// Parses a finite coordinate or says why it is not one.
fn coordinate(record: &csv::ByteRecord, index: usize) -> Result<f32, String> {
    let text = field_text(record, index);
    match text.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("{text:?} is not a finite number")),
        Err(_) if text.is_empty() => Err("is empty".into()),
        Err(_) => Err(format!("{text:?} is not a number")),
    }
}

/// Parses the bytes of a face track; `file` is used in problem reports.
pub(crate) fn parse_track(file: &Path, bytes: &[u8]) -> ParsedTrack {
    let mut log = ProblemLog::new(file);
    let mut faces = Vec::new();
    let mut found = Vec::new();
    let mut nose = Vec::new();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes);
    let header = match reader.byte_headers() {
        Ok(h) => h.clone(),
        Err(e) => {
            log.add(Some(1), format!("unreadable header: {e}"));
            return ParsedTrack {
                header_ok: false,
                faces,
                found,
                nose_tip: None,
                problems: log.finish(),
            };
        }
    };
    let Some(cols) = find_columns(&header, &mut log) else {
        return ParsedTrack {
            header_ok: false,
            faces,
            found,
            nose_tip: None,
            problems: log.finish(),
        };
    };
    let names = coordinate_columns();
    let mut record = csv::ByteRecord::new();
    let mut expected_frame: u64 = 0;
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map(|p| p.line());
                log.add(line, format!("unreadable row: {e}"));
                continue;
            }
        }
        let line = record.position().map(|p| p.line());
        let frame_text = field_text(&record, cols.frame);
        match frame_text.parse::<u64>() {
            Ok(k) if k == expected_frame => {}
            Ok(k) => {
                log.add(
                    line,
                    format!(
                        "frame {k} where frame {expected_frame} was expected \
                         (frames count up from 0 in steps of 1)"
                    ),
                );
                // Resynchronise so that one gap is one problem, not one per later row.
                expected_frame = k;
            }
            Err(_) => log.add(line, format!("frame {frame_text:?} is not a frame number")),
        }
        expected_frame += 1;

        let mut shape = FaceShape::default();
        for ((value, &col), name) in shape.xy.iter_mut().zip(&cols.coords).zip(&names) {
            match coordinate(&record, col) {
                Ok(v) => *value = v,
                Err(why) => {
                    *value = f32::NAN;
                    log.add(line, format!("{name} {why}"));
                }
            }
        }
        faces.push(shape);

        let is_found = match cols.found {
            None => true,
            Some(col) => match field_text(&record, col) {
                "1" => true,
                "0" => false,
                other => {
                    log.add(line, format!("found {other:?} is neither 0 nor 1"));
                    true
                }
            },
        };
        found.push(is_found);

        if let Some((cx, cy)) = cols.nose_tip {
            let mut point = (f32::NAN, f32::NAN);
            match coordinate(&record, cx) {
                Ok(v) => point.0 = v,
                Err(why) => log.add(line, format!("x30 {why}")),
            }
            match coordinate(&record, cy) {
                Ok(v) => point.1 = v,
                Err(why) => log.add(line, format!("y30 {why}")),
            }
            nose.push(point);
        }
    }
    if faces.is_empty() {
        log.add(None, "the track has no frames".into());
    } else if log.is_empty() {
        check_unit(&faces, &mut log);
    }
    ParsedTrack {
        header_ok: true,
        faces,
        found,
        nose_tip: cols.nose_tip.map(|_| nose),
        problems: log.finish(),
    }
}

fn check_unit(faces: &[FaceShape], log: &mut ProblemLog) {
    let mut widths: Vec<f32> = faces.iter().map(FaceShape::lip_width).collect();
    widths.sort_by(f32::total_cmp);
    let median = widths[widths.len() / 2];
    let (low, high) = MOUTH_WIDTH_RANGE;
    if !(low..=high).contains(&median) {
        log.add(
            None,
            format!(
                "median mouth width x54 - x48 is {median:.3} eye-corner distances \
                 (plausible: {low} to {high}); are the coordinates divided by the \
                 eye-corner distance, with x to the right?"
            ),
        );
    }
}
