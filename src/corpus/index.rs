//! Parsing `index.csv`.

use std::collections::HashMap;
use std::path::Path;

use super::{ClipInfo, Problem, Split, INDEX_COLUMNS};

/// Stop listing problems in one file after this many; one more line says how many were left out.
pub(crate) const MAX_PROBLEMS_PER_FILE: usize = 50;

/// Collects problems for one file, capped at [`MAX_PROBLEMS_PER_FILE`].
pub(crate) struct ProblemLog<'a> {
    file: &'a Path,
    problems: Vec<Problem>,
    left_out: usize,
}

impl<'a> ProblemLog<'a> {
    pub(crate) fn new(file: &'a Path) -> Self {
        Self {
            file,
            problems: Vec::new(),
            left_out: 0,
        }
    }

    pub(crate) fn add(&mut self, line: Option<u64>, message: String) {
        if self.problems.len() < MAX_PROBLEMS_PER_FILE {
            self.problems.push(Problem::new(self.file, line, message));
        } else {
            self.left_out += 1;
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.problems.is_empty()
    }

    pub(crate) fn finish(mut self) -> Vec<Problem> {
        if self.left_out > 0 {
            let message = format!("{} more problems in this file not listed", self.left_out);
            self.problems.push(Problem::new(self.file, None, message));
        }
        self.problems
    }
}

/// The clips of an index whose rows are valid, and the problems of the others.
pub(crate) struct ParsedIndex {
    pub clips: Vec<ClipInfo>,
    /// Line of each clip's row, parallel to `clips`.
    pub lines: Vec<u64>,
    pub problems: Vec<Problem>,
}

/// Parses the bytes of `index.csv`; `file` is used in problem reports.
pub(crate) fn parse_index(file: &Path, bytes: &[u8]) -> ParsedIndex {
    let mut log = ProblemLog::new(file);
    let mut clips = Vec::new();
    let mut lines = Vec::new();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes);
    let header = match reader.headers() {
        Ok(h) => h.clone(),
        Err(e) => {
            log.add(Some(1), format!("unreadable header: {e}"));
            return ParsedIndex {
                clips,
                lines,
                problems: log.finish(),
            };
        }
    };
    let find = |name: &str| header.iter().position(|c| c.trim() == name);
    let (
        Some(c_id),
        Some(c_speaker),
        Some(c_language),
        Some(c_text),
        Some(c_seconds),
        Some(c_split),
    ) = (
        find("id"),
        find("speaker"),
        find("language"),
        find("text"),
        find("seconds"),
        find("split"),
    )
    else {
        let missing: Vec<&str> = INDEX_COLUMNS
            .iter()
            .copied()
            .filter(|name| find(name).is_none())
            .collect();
        log.add(
            Some(1),
            format!("header lacks column(s): {}", missing.join(", ")),
        );
        return ParsedIndex {
            clips,
            lines,
            problems: log.finish(),
        };
    };

    let mut first_line_of: HashMap<String, u64> = HashMap::new();
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map(|p| p.line());
                log.add(line, format!("unreadable row: {e}"));
                continue;
            }
        }
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let field = |i: usize| record.get(i).unwrap_or("").trim();
        let mut row_ok = true;

        let id = field(c_id);
        if let Some(why) = invalid_id(id) {
            log.add(Some(line), format!("invalid id {id:?}: {why}"));
            row_ok = false;
        } else if let Some(first) = first_line_of.get(id) {
            log.add(
                Some(line),
                format!("duplicate id {id:?} (first on line {first})"),
            );
            row_ok = false;
        }
        let speaker = field(c_speaker);
        if speaker.is_empty() {
            log.add(Some(line), "empty speaker".into());
            row_ok = false;
        }
        let language = field(c_language);
        if !is_language_code(language) {
            log.add(
                Some(line),
                format!("language {language:?} is not a code like en, de, fr, cmn, en-GB"),
            );
            row_ok = false;
        }
        let seconds_text = field(c_seconds);
        let seconds = match seconds_text.parse::<f32>() {
            Ok(s) if s.is_finite() && s > 0.0 => s,
            _ => {
                log.add(
                    Some(line),
                    format!("seconds {seconds_text:?} is not a positive number"),
                );
                row_ok = false;
                0.0
            }
        };
        let split_text = field(c_split);
        let split = Split::parse(split_text);
        if split.is_none() {
            log.add(
                Some(line),
                format!("split {split_text:?} is neither train nor test"),
            );
            row_ok = false;
        }
        if !id.is_empty() {
            first_line_of.entry(id.to_string()).or_insert(line);
        }
        if let (true, Some(split)) = (row_ok, split) {
            clips.push(ClipInfo {
                id: id.to_string(),
                speaker: speaker.to_string(),
                language: language.to_string(),
                text: record.get(c_text).unwrap_or("").to_string(),
                seconds,
                split,
            });
            lines.push(line);
        }
    }
    if clips.is_empty() && log.is_empty() {
        log.add(None, "the index lists no clips".into());
    }
    ParsedIndex {
        clips,
        lines,
        problems: log.finish(),
    }
}

/// Ids become file names, so they must not escape the corpus directory.
fn invalid_id(id: &str) -> Option<&'static str> {
    if id.is_empty() {
        Some("empty")
    } else if id.starts_with('.') {
        Some("starts with a dot")
    } else if id.contains(['/', '\\']) {
        Some("contains a path separator")
    } else if id.chars().any(char::is_control) {
        Some("contains a control character")
    } else {
        None
    }
}

/// Accepts BCP-47-style tags: a 2-3 letter language, then optional `-` subtags.
fn is_language_code(code: &str) -> bool {
    let mut parts = code.split('-');
    let primary_ok = parts
        .next()
        .is_some_and(|p| (2..=3).contains(&p.len()) && p.chars().all(|c| c.is_ascii_lowercase()));
    primary_ok
        && parts.all(|p| (1..=8).contains(&p.len()) && p.chars().all(|c| c.is_ascii_alphanumeric()))
}
