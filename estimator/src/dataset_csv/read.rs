//! Reading a `bikeloop dataset v1` CSV file ([`crate::dataset_csv`]):
//! [`read_dataset_csv`] and [`variables_from_csv`], which check what the text itself can
//! get wrong (the first line, the `#` metadata lines, the header row, the field counts
//! and numbers) and assemble the variables a `.mat` file would hold.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use super::{MAGIC, MAGIC_WORDS, PER_LANDMARK_KEYS, SCALAR_KEYS, SCAN_KEY, VECTOR_COLUMNS};
use crate::dataset::{Dataset, DatasetError};
use crate::mat5::MatVariable;

/// Reads a whole CSV dataset from `reader` and validates it; `file` names it in
/// messages. Equivalent to [`Dataset::load`] of a single `.csv` file.
pub fn read_dataset_csv<R: Read>(mut reader: R, file: &Path) -> Result<Dataset, DatasetError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|source| DatasetError::Io {
            file: file.to_path_buf(),
            source,
        })?;
    let variables = variables_from_csv_bytes(&bytes, file)?;
    Dataset::from_variables(&variables, &file.display().to_string())
}

/// The variables (the seed's names, see [`crate::dataset_csv`]) a CSV dataset holds;
/// `file` names it in [`DatasetError::Csv`] messages. Only layout, names and
/// numbers are checked here; [`Dataset::from_variables`] validates the rest.
pub fn variables_from_csv(text: &str, file: &Path) -> Result<Vec<MatVariable>, DatasetError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let error = |line: usize, column: Option<&str>, message: String| DatasetError::Csv {
        file: file.to_path_buf(),
        line,
        column: column.map(str::to_owned),
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, line)| (i + 1, line));

    let Some((_, first)) = lines.next() else {
        return Err(error(
            1,
            None,
            format!("the file is empty; a CSV dataset starts with `{MAGIC}`"),
        ));
    };
    check_magic(first).map_err(|message| error(1, None, message))?;

    let mut metadata = Metadata::default();
    let mut last_line = 1;
    let mut header = None;
    for (number, line) in lines.by_ref() {
        last_line = number;
        if line.trim().is_empty() {
            continue;
        }
        if line.trim_start().starts_with('#') {
            metadata
                .read_line(line, number)
                .map_err(|message| error(number, None, message))?;
            continue;
        }
        header = Some((number, line));
        break;
    }
    let Some((header_line, header_text)) = header else {
        return Err(error(
            last_line,
            None,
            "the file ends without a header row; after the `#` lines a row naming the \
             columns is needed, e.g. `t,v,om,r1,b1`"
                .to_owned(),
        ));
    };
    let header = Header::parse(header_text).map_err(|message| error(header_line, None, message))?;
    let n_landmarks = header
        .check_landmarks(&metadata)
        .map_err(|message| error(header_line, None, message))?;
    metadata.check_per_landmark(n_landmarks, file)?;

    let mut values: Vec<Vec<f64>> = vec![Vec::new(); header.columns.len()];
    for (number, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        if line.trim_start().starts_with('#') {
            return Err(error(
                number,
                None,
                format!(
                    "a `#` line after the header row (line {header_line}); metadata and \
                     comments must come before it"
                ),
            ));
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.columns.len() {
            return Err(error(
                number,
                None,
                format!(
                    "has {} fields but the header row (line {header_line}) has {} columns",
                    fields.len(),
                    header.columns.len()
                ),
            ));
        }
        for ((field, column), out) in fields.iter().zip(&header.columns).zip(&mut values) {
            let value = parse_number(field)
                .map_err(|message| error(number, Some(&column.name()), message))?;
            out.push(value);
        }
    }

    Ok(assemble(&header, values, &metadata))
}

/// [`variables_from_csv`] of raw bytes, which must be UTF-8.
pub(crate) fn variables_from_csv_bytes(
    bytes: &[u8],
    file: &Path,
) -> Result<Vec<MatVariable>, DatasetError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let valid = &bytes[..e.valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        DatasetError::Csv {
            file: file.to_path_buf(),
            line,
            column: None,
            message: format!(
                "is not UTF-8 text (invalid byte at offset {}); a CSV dataset is plain text",
                e.valid_up_to()
            ),
        }
    })?;
    variables_from_csv(text, file)
}

/// True when `bytes` start like a CSV dataset (its first line), whatever the file's name.
pub(crate) fn looks_like_csv(bytes: &[u8]) -> bool {
    let bytes = bytes.strip_prefix("\u{feff}".as_bytes()).unwrap_or(bytes);
    bytes.starts_with(b"# bikeloop dataset")
}

/// The words of a `#` line after the `#`, without the padding commas of spreadsheets.
fn metadata_words(line: &str) -> Vec<&str> {
    let line = line.trim().trim_end_matches([',', ' ', '\t']);
    line.strip_prefix('#')
        .unwrap_or(line)
        .split_whitespace()
        .collect()
}

/// Line 1: the format and its version.
fn check_magic(line: &str) -> Result<(), String> {
    let words = metadata_words(line);
    let is_hash = line.trim_start().starts_with('#');
    if is_hash && words == MAGIC_WORDS {
        return Ok(());
    }
    if is_hash && words.len() == 3 && words[..2] == MAGIC_WORDS[..2] {
        return Err(format!(
            "unsupported format version `{}`; this reader knows `{MAGIC}`",
            words[2]
        ));
    }
    let shown: String = line.chars().take(60).collect();
    let ellipsis = if line.chars().count() > 60 { "…" } else { "" };
    Err(format!(
        "not a bikeloop CSV dataset: line 1 must be `{MAGIC}` (got `{shown}{ellipsis}`)"
    ))
}

/// A field as a number, or what is wrong with it.
fn parse_number(field: &str) -> Result<f64, String> {
    let field = field.trim();
    if field.is_empty() {
        return Err("is empty; every field needs a number".to_owned());
    }
    field
        .parse::<f64>()
        .map_err(|_| format!("`{field}` is not a number"))
}

/// The `#` lines read so far.
#[derive(Debug, Default)]
struct Metadata {
    /// `(x_m, y_m)` of landmark 1, 2, …
    landmarks: Vec<(f64, f64)>,
    /// Each key's values and the line it was on.
    values: BTreeMap<&'static str, (usize, Vec<f64>)>,
    /// `# scan <sample> <landmark> <range_m> <bearing_rad>` lines, in order.
    scans: Vec<Vec<f64>>,
}

impl Metadata {
    fn read_line(&mut self, line: &str, number: usize) -> Result<(), String> {
        if line.trim_start().starts_with("##") {
            return Ok(());
        }
        let words = metadata_words(line);
        let Some((&key, args)) = words.split_first() else {
            return Err("an empty `#` line; write `##` for a comment".to_owned());
        };
        if key == "landmark" {
            return self.read_landmark(args);
        }
        if key == SCAN_KEY {
            if args.len() != 4 {
                return Err(format!(
                    "`# scan` needs 4 values, `# scan <sample> <landmark> <range_m> \
                     <bearing_rad>` (got {})",
                    args.len()
                ));
            }
            let row = args
                .iter()
                .map(|a| parse_number(a).map_err(|m| format!("`# scan`: {m}")))
                .collect::<Result<Vec<f64>, String>>()?;
            self.scans.push(row);
            return Ok(());
        }
        let Some(&key) = SCALAR_KEYS
            .iter()
            .chain(&PER_LANDMARK_KEYS)
            .find(|&&k| k == key)
        else {
            return Err(format!(
                "unknown metadata `# {key}`; the keys are landmark, d, v_var, om_var, r_var, \
                 b_var, x_init, y_init, th_init, scan (a free comment starts with `##`)"
            ));
        };
        if let Some((first, _)) = self.values.get(key) {
            return Err(format!("`# {key}` is given twice (first on line {first})"));
        }
        if SCALAR_KEYS.contains(&key) && args.len() != 1 {
            return Err(format!(
                "`# {key}` needs exactly one value (got {})",
                args.len()
            ));
        }
        if args.is_empty() {
            return Err(format!(
                "`# {key}` needs a value: one per landmark, or one for all"
            ));
        }
        let values = args
            .iter()
            .map(|a| parse_number(a).map_err(|m| format!("`# {key}`: {m}")))
            .collect::<Result<Vec<f64>, String>>()?;
        self.values.insert(key, (number, values));
        Ok(())
    }

    /// `# landmark <id> <x_m> <y_m>`.
    fn read_landmark(&mut self, args: &[&str]) -> Result<(), String> {
        let expected = self.landmarks.len() + 1;
        let [id, x, y] = args else {
            return Err(format!(
                "`# landmark` needs 3 values, `# landmark <id> <x_m> <y_m>` (got {})",
                args.len()
            ));
        };
        let id: usize = id.parse().map_err(|_| {
            format!("`# landmark`: the id `{id}` is not a whole number (expected {expected})")
        })?;
        if id != expected {
            return Err(format!(
                "`# landmark {id}`: landmark ids must count 1, 2, 3, ... in order; \
                 expected {expected}"
            ));
        }
        let coordinate =
            |text: &str| parse_number(text).map_err(|m| format!("`# landmark {id}`: {m}"));
        self.landmarks.push((coordinate(x)?, coordinate(y)?));
        Ok(())
    }

    /// `r_var`, `b_var` hold one value or one per landmark, when the landmark count is known.
    fn check_per_landmark(&self, n_landmarks: usize, file: &Path) -> Result<(), DatasetError> {
        if n_landmarks == 0 {
            return Ok(());
        }
        for key in PER_LANDMARK_KEYS {
            if let Some((line, values)) = self.values.get(key)
                && values.len() != 1
                && values.len() != n_landmarks
            {
                return Err(DatasetError::Csv {
                    file: file.to_path_buf(),
                    line: *line,
                    column: None,
                    message: format!(
                        "`# {key}` has {} values but there are {n_landmarks} landmarks; give \
                         one value, or one per landmark",
                        values.len()
                    ),
                });
            }
        }
        Ok(())
    }
}

/// One column of the header row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Column {
    /// One of [`VECTOR_COLUMNS`].
    Vector(&'static str),
    /// `r<j + 1>`.
    Range(usize),
    /// `b<j + 1>`.
    Bearing(usize),
}

impl Column {
    fn parse(name: &str) -> Option<Column> {
        if let Some(&vector) = VECTOR_COLUMNS.iter().find(|&&c| c == name) {
            return Some(Column::Vector(vector));
        }
        let landmark = |digits: &str| -> Option<usize> {
            let starts_well = digits.starts_with(|c: char| c.is_ascii_digit() && c != '0');
            let all_digits = digits.chars().all(|c| c.is_ascii_digit());
            (starts_well && all_digits)
                .then(|| digits.parse::<usize>().ok())
                .flatten()
                .map(|j| j - 1)
        };
        if let Some(digits) = name.strip_prefix('r') {
            return landmark(digits).map(Column::Range);
        }
        name.strip_prefix('b')
            .and_then(landmark)
            .map(Column::Bearing)
    }

    fn name(&self) -> String {
        match self {
            Column::Vector(name) => (*name).to_owned(),
            Column::Range(j) => format!("r{}", j + 1),
            Column::Bearing(j) => format!("b{}", j + 1),
        }
    }
}

/// The header row.
#[derive(Debug)]
struct Header {
    columns: Vec<Column>,
    /// L from the `r<j>`/`b<j>` columns (0 without them).
    n_landmarks: usize,
}

impl Header {
    fn parse(line: &str) -> Result<Header, String> {
        let names: Vec<&str> = line.split(',').map(str::trim).collect();
        if names.first().is_some_and(|n| n.parse::<f64>().is_ok()) {
            return Err(
                "the header row is missing: this looks like a data row; after the `#` lines \
                 a row naming the columns is needed, e.g. `t,v,om,r1,b1`"
                    .to_owned(),
            );
        }
        let mut columns = Vec::with_capacity(names.len());
        for (i, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(format!("column {} of the header row has no name", i + 1));
            }
            let column = Column::parse(name).ok_or_else(|| {
                format!(
                    "unknown column `{name}` (column {}); the columns are t, v, om, x_true, \
                     y_true, th_true, true_valid, odometry_held, r1, b1, r2, b2, ...",
                    i + 1
                )
            })?;
            if columns.contains(&column) {
                return Err(format!("column `{name}` appears twice in the header row"));
            }
            columns.push(column);
        }
        let count = |f: fn(&Column) -> Option<usize>| -> (usize, usize) {
            let indices: Vec<usize> = columns.iter().filter_map(f).collect();
            (indices.len(), indices.iter().max().map_or(0, |j| j + 1))
        };
        let range = |c: &Column| match c {
            Column::Range(j) => Some(*j),
            _ => None,
        };
        let bearing = |c: &Column| match c {
            Column::Bearing(j) => Some(*j),
            _ => None,
        };
        let (n_range, max_range) = count(range);
        let (n_bearing, max_bearing) = count(bearing);
        let n_landmarks = max_range.max(max_bearing);
        for j in 0..n_landmarks {
            for column in [Column::Range(j), Column::Bearing(j)] {
                if !columns.contains(&column) {
                    return Err(format!(
                        "column `{}` is missing: the header has {n_range} range and \
                         {n_bearing} bearing columns, but r1, b1 to r{n_landmarks}, \
                         b{n_landmarks} are needed, one pair per landmark",
                        column.name()
                    ));
                }
            }
        }
        Ok(Header {
            columns,
            n_landmarks,
        })
    }

    /// L: the `# landmark` lines and the `r<j>`/`b<j>` columns must agree when both are given.
    fn check_landmarks(&self, metadata: &Metadata) -> Result<usize, String> {
        let (columns, lines) = (self.n_landmarks, metadata.landmarks.len());
        if columns > 0 && lines > 0 && columns != lines {
            return Err(format!(
                "the range and bearing columns (r1, b1 to r{columns}, b{columns}) do not \
                 match the {lines} `# landmark` lines; give one pair per landmark"
            ));
        }
        Ok(columns.max(lines))
    }
}

/// The variables of the file, in the seed's order.
fn assemble(header: &Header, values: Vec<Vec<f64>>, metadata: &Metadata) -> Vec<MatVariable> {
    let n = values.first().map_or(0, Vec::len);
    let by_column: BTreeMap<String, Vec<f64>> = header
        .columns
        .iter()
        .map(Column::name)
        .zip(values)
        .collect();
    let mut variables = Vec::new();
    for name in &VECTOR_COLUMNS[..3] {
        if let Some(data) = by_column.get(*name) {
            variables.push(MatVariable::column(name, data.clone()));
        }
    }
    let l = header.n_landmarks;
    if l > 0 {
        for name in ["r", "b"] {
            let data = (0..l)
                .flat_map(|j| {
                    by_column
                        .get(&format!("{name}{}", j + 1))
                        .cloned()
                        .unwrap_or_default()
                })
                .collect();
            variables.push(MatVariable {
                name: name.to_owned(),
                rows: n,
                cols: l,
                data,
            });
        }
    }
    if !metadata.landmarks.is_empty() {
        let (xs, ys): (Vec<f64>, Vec<f64>) = metadata.landmarks.iter().copied().unzip();
        variables.push(MatVariable {
            name: "l".to_owned(),
            rows: metadata.landmarks.len(),
            cols: 2,
            data: xs.into_iter().chain(ys).collect(),
        });
    }
    for name in &VECTOR_COLUMNS[3..] {
        if let Some(data) = by_column.get(*name) {
            variables.push(MatVariable::column(name, data.clone()));
        }
    }
    for key in SCALAR_KEYS {
        if let Some((_, values)) = metadata.values.get(key) {
            variables.push(MatVariable::column(key, values.clone()));
        }
    }
    for key in PER_LANDMARK_KEYS {
        if let Some((_, values)) = metadata.values.get(key) {
            variables.push(MatVariable::column(key, values.clone()));
        }
    }
    if !metadata.scans.is_empty()
        && let Ok(scan) = MatVariable::from_rows(SCAN_KEY, 4, &metadata.scans)
    {
        variables.push(scan);
    }
    variables
}
