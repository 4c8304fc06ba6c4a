//! Columnar buffers: per-tick values are kept in memory and sent with `send_columns`, a
//! few thousand rows per call, instead of one `log` call per row. On the seed mission this
//! is what keeps recording within its budget (`bikeloop bench` measures it).
//!
//! Every row is stamped on both sim timelines: `tick` (the physics tick) and `sim_time`.
//! Styles (colours, radii, names) are logged once, statically, by the role recorders.
//!
//! Series plotted together (a value and its bounds, front and rear axle) are one entity
//! with one scalar per series in each row: what a recording costs goes mostly by its
//! number of chunks, that is entities times flushes, not by its number of values.

use anyhow::Context;
use rerun::{
    Arrows2D, Color, LineStrips2D, Points2D, RecordingStream, Scalars, SerializationResult,
    SerializedComponentColumn, SeriesLines, TimeColumn,
};

/// Physics-tick timeline.
pub const TICK: &str = "tick";
/// Sim-time timeline.
pub const SIM_TIME: &str = "sim_time";

/// One row's value of a column.
pub trait RowValue: Sized {
    /// `rows` (one per time) as the entity's component columns.
    fn columns(rows: Vec<Self>) -> SerializationResult<Vec<SerializedComponentColumn>>;
}

/// `N` scalars per row: the series `0..N` of one plot entity (named by [`series`]); `[v]`
/// for a plot of one series.
impl<const N: usize> RowValue for [f64; N] {
    fn columns(rows: Vec<Self>) -> SerializationResult<Vec<SerializedComponentColumn>> {
        let lengths = vec![N; rows.len()];
        Ok(Scalars::new(rows.into_iter().flatten())
            .columns(lengths)?
            .collect())
    }
}

/// Names and colours the series of a plot entity (static, once): the k-th (name, colour)
/// is the k-th scalar of each row.
pub fn series<S: AsRef<str>>(
    rec: &RecordingStream,
    path: &str,
    styles: &[(S, [u8; 3])],
) -> anyhow::Result<()> {
    rec.log_static(
        path,
        &SeriesLines::new()
            .with_names(styles.iter().map(|(name, _)| name.as_ref()))
            .with_colors(
                styles
                    .iter()
                    .map(|(_, [r, g, b])| Color::from_rgb(*r, *g, *b)),
            ),
    )
    .with_context(|| format!("cannot record the style of {path}"))?;
    Ok(())
}

/// One point per row.
#[derive(Debug, Clone, Copy)]
pub struct Point(pub [f32; 2]);

impl RowValue for Point {
    fn columns(rows: Vec<Self>) -> SerializationResult<Vec<SerializedComponentColumn>> {
        Ok(Points2D::new(rows.into_iter().map(|p| p.0))
            .columns_of_unit_batches()?
            .collect())
    }
}

/// One arrow per row.
#[derive(Debug, Clone, Copy)]
pub struct Arrow {
    /// Tail.
    pub origin: [f32; 2],
    /// Tail to head.
    pub vector: [f32; 2],
}

impl RowValue for Arrow {
    fn columns(rows: Vec<Self>) -> SerializationResult<Vec<SerializedComponentColumn>> {
        Ok(Arrows2D::from_vectors(rows.iter().map(|a| a.vector))
            .with_origins(rows.iter().map(|a| a.origin))
            .columns_of_unit_batches()?
            .collect())
    }
}

/// Any number of line strips per row (zero clears what the previous row showed).
#[derive(Debug, Clone, Default)]
pub struct Strips(pub Vec<Vec<[f32; 2]>>);

impl RowValue for Strips {
    fn columns(rows: Vec<Self>) -> SerializationResult<Vec<SerializedComponentColumn>> {
        let lengths: Vec<usize> = rows.iter().map(|row| row.0.len()).collect();
        Ok(LineStrips2D::new(rows.into_iter().flat_map(|row| row.0))
            .columns(lengths)?
            .collect())
    }
}

/// A time-indexed column of one entity, flushed in bulk.
pub struct Column<V: RowValue> {
    path: String,
    ticks: Vec<i64>,
    times_s: Vec<f64>,
    rows: Vec<V>,
}

impl<V: RowValue> Column<V> {
    /// An empty column for the entity at `path`.
    pub fn new(path: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            ticks: Vec::new(),
            times_s: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// Appends the row of `tick` at `time_s`.
    pub fn push(&mut self, tick: u64, time_s: f64, value: V) {
        self.ticks.push(i64::try_from(tick).unwrap_or(i64::MAX));
        self.times_s.push(time_s);
        self.rows.push(value);
    }

    /// Sends what is buffered and empties the buffer.
    pub fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        if self.rows.is_empty() {
            return Ok(());
        }
        let index = [
            TimeColumn::new_sequence(TICK, std::mem::take(&mut self.ticks)),
            TimeColumn::new_duration_secs(SIM_TIME, std::mem::take(&mut self.times_s)),
        ];
        let columns = V::columns(std::mem::take(&mut self.rows))
            .with_context(|| format!("cannot record {}", self.path))?;
        rec.send_columns(self.path.as_str(), index, columns)
            .with_context(|| format!("cannot record {}", self.path))
    }
}

/// A world point as the recording stores it (f32).
pub fn point(x: f64, y: f64) -> [f32; 2] {
    [x as f32, y as f32]
}
