//! Scalar metric columns: each run reduced to one number per metric, per-step, per-event and
//! per-move metrics to their worst case over the run (the columns of a sweep's `runs.csv`).
//!
//! A [`Columns`] selection is chosen once (per sweep, per tuning objective) and handed to
//! [`MetricsSink::for_columns`](crate::MetricsSink::for_columns): the sink then runs only the
//! accumulators those columns need, and [`MetricsSink::finish_columns`](crate::MetricsSink::finish_columns)
//! returns their values, equal bit for bit to [`Column::of`] of the full [`Metrics`].

use crate::metrics::Metrics;

/// One scalar metric column (definitions: [`crate::metrics`]; units rad, s, A, J).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Column {
    /// ∫|e| dt over the run, rad·s ([`Metrics::iae`]).
    Iae,
    /// ∫e² dt, rad²·s.
    Ise,
    /// ∫t|e| dt, rad·s².
    Itae,
    /// max |e|, rad.
    MaxAbsError,
    /// Mean |e| over the final window, rad.
    FinalError,
    /// Max over steps of the 2 % settling time, s; `None` if a step never settles or there
    /// is no step.
    SettlingTime,
    /// Max over steps of the 10–90 % rise time, s; `None` if a step never reaches 90 %.
    RiseTime,
    /// Max over steps of the overshoot, % (0 without steps).
    Overshoot,
    /// Max over events of the peak deviation max |e − e(t_event⁻)|, rad; `None` without
    /// events.
    PeakDeviation,
    /// Max over events of the recovery time, s; `None` if one never recovers or there is
    /// no event.
    RecoveryTime,
    /// Max over planned moves of the peak |e| while the reference moves, rad; `None`
    /// without moves.
    MovePeakError,
    /// Max over planned moves of the settling time after the move ends, s; `None` if one
    /// never settles or there is no move.
    MoveSettlingTime,
    /// max |i_q*|, A.
    PeakCommand,
    /// RMS of i_q*, A.
    RmsCommand,
    /// ∫1.5 R (i_d² + i_q²) dt, J.
    CopperLoss,
    /// Total variation of i_q* per second over the run, A/s.
    TvPerS,
    /// The same over quiet rows, A/s.
    TvPerSSteady,
    /// RMS of the high-passed i_q*, A.
    HfRms,
    /// The same over quiet rows, A.
    HfRmsSteady,
    /// Ê at the end, A.
    EHatEnd,
    /// max Ê, A.
    EHatMax,
    /// Ê drift rate, A/s.
    EHatDrift,
    /// Fraction of rows with the command clipped.
    SaturatedFraction,
    /// 1 if Ê stopped growing ([`Metrics::e_hat_settled`]), 0 if it still grows.
    EHatSettled,
}

impl Column {
    /// Number of columns.
    pub const COUNT: usize = 24;

    /// Every column, in `runs.csv` order (new columns are appended, so a column keeps its
    /// position across versions).
    pub const ALL: [Column; Column::COUNT] = [
        Column::Iae,
        Column::Ise,
        Column::Itae,
        Column::MaxAbsError,
        Column::FinalError,
        Column::SettlingTime,
        Column::RiseTime,
        Column::Overshoot,
        Column::PeakDeviation,
        Column::RecoveryTime,
        Column::MovePeakError,
        Column::MoveSettlingTime,
        Column::PeakCommand,
        Column::RmsCommand,
        Column::CopperLoss,
        Column::TvPerS,
        Column::TvPerSSteady,
        Column::HfRms,
        Column::HfRmsSteady,
        Column::EHatEnd,
        Column::EHatMax,
        Column::EHatDrift,
        Column::SaturatedFraction,
        Column::EHatSettled,
    ];

    /// The column's name in `runs.csv`, summaries and specs.
    pub const fn name(self) -> &'static str {
        match self {
            Column::Iae => "iae",
            Column::Ise => "ise",
            Column::Itae => "itae",
            Column::MaxAbsError => "max_abs_error",
            Column::FinalError => "final_error",
            Column::SettlingTime => "settling_time",
            Column::RiseTime => "rise_time",
            Column::Overshoot => "overshoot",
            Column::PeakDeviation => "peak_deviation",
            Column::RecoveryTime => "recovery_time",
            Column::MovePeakError => "move_peak_error",
            Column::MoveSettlingTime => "move_settling_time",
            Column::PeakCommand => "peak_command",
            Column::RmsCommand => "rms_command",
            Column::CopperLoss => "copper_loss",
            Column::TvPerS => "tv_per_s",
            Column::TvPerSSteady => "tv_per_s_steady",
            Column::HfRms => "hf_rms",
            Column::HfRmsSteady => "hf_rms_steady",
            Column::EHatEnd => "e_hat_end",
            Column::EHatMax => "e_hat_max",
            Column::EHatDrift => "e_hat_drift",
            Column::SaturatedFraction => "saturated_fraction",
            Column::EHatSettled => "e_hat_settled",
        }
    }

    /// The column named `name`.
    pub fn from_name(name: &str) -> Option<Column> {
        Column::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Position in [`Column::ALL`] (and in a [`ColumnValues`]).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The column's value for the metrics `m` of a run; `None` where the column is empty
    /// (see each variant) or not finite.
    pub fn of(self, m: &Metrics) -> Option<f64> {
        let v = match self {
            Column::Iae => Some(m.iae),
            Column::Ise => Some(m.ise),
            Column::Itae => Some(m.itae),
            Column::MaxAbsError => Some(m.max_abs_error),
            Column::FinalError => Some(m.final_error),
            Column::SettlingTime => worst(m.steps.iter().map(|s| s.settling_time)),
            Column::RiseTime => worst(m.steps.iter().map(|s| s.rise_time)),
            Column::Overshoot => Some(m.steps.iter().map(|s| s.overshoot).fold(0.0, f64::max)),
            Column::PeakDeviation => max_or_none(m.events.iter().map(|e| e.peak_deviation)),
            Column::RecoveryTime => worst(m.events.iter().map(|e| e.recovery_time)),
            Column::MovePeakError => max_or_none(m.moves.iter().map(|v| v.peak_error)),
            Column::MoveSettlingTime => worst(m.moves.iter().map(|v| v.settling_after_end)),
            Column::PeakCommand => Some(m.peak_command),
            Column::RmsCommand => Some(m.rms_command),
            Column::CopperLoss => Some(m.copper_loss),
            Column::TvPerS => Some(m.tv_per_s),
            Column::TvPerSSteady => m.tv_per_s_steady,
            Column::HfRms => Some(m.hf_rms),
            Column::HfRmsSteady => m.hf_rms_steady,
            Column::EHatEnd => m.e_hat_end,
            Column::EHatMax => m.e_hat_max,
            Column::EHatDrift => m.e_hat_drift,
            Column::SaturatedFraction => Some(m.saturated_fraction),
            Column::EHatSettled => m.e_hat_settled.map(|b| if b { 1.0 } else { 0.0 }),
        };
        v.filter(|x| x.is_finite())
    }
}

/// The values of the columns, indexed by [`Column::index`]; `None` for an empty column or
/// one not selected.
pub type ColumnValues = [Option<f64>; Column::COUNT];

/// Max of an iterator of options: `None` if empty or if any element is `None`.
fn worst(it: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let mut out: Option<f64> = None;
    for x in it {
        let x = x?;
        out = Some(out.map_or(x, |o| o.max(x)));
    }
    out
}

/// Max of an iterator, `None` if it is empty.
fn max_or_none(it: impl Iterator<Item = f64>) -> Option<f64> {
    it.fold(None, |a: Option<f64>, x| Some(a.map_or(x, |a| a.max(x))))
}

/// A set of [`Column`]s, chosen once before the runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Columns(u32);

impl Columns {
    /// No column.
    pub const NONE: Columns = Columns(0);
    /// Every column.
    pub const ALL: Columns = Columns((1u32 << Column::COUNT) - 1);

    /// This set with `c` added.
    #[must_use]
    pub const fn with(self, c: Column) -> Columns {
        Columns(self.0 | 1 << c as u32)
    }

    /// Whether `c` is in the set.
    pub const fn contains(self, c: Column) -> bool {
        self.0 & (1 << c as u32) != 0
    }

    /// Whether any of `cs` is in the set.
    pub fn any(self, cs: &[Column]) -> bool {
        cs.iter().any(|&c| self.contains(c))
    }

    /// The values of the selected columns of `m` (the others `None`).
    pub fn values(self, m: &Metrics) -> ColumnValues {
        Column::ALL.map(|c| if self.contains(c) { c.of(m) } else { None })
    }
}

impl FromIterator<Column> for Columns {
    fn from_iter<I: IntoIterator<Item = Column>>(it: I) -> Self {
        it.into_iter().fold(Columns::NONE, Columns::with)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_is_in_index_order_and_names_are_unique() {
        for (i, c) in Column::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(Column::from_name(c.name()), Some(c));
            assert!(Columns::ALL.contains(c));
            assert!(!Columns::NONE.contains(c));
        }
        let set: Columns = [Column::Iae, Column::EHatSettled].into_iter().collect();
        assert!(set.contains(Column::Iae) && set.contains(Column::EHatSettled));
        assert!(!set.contains(Column::Ise));
        assert_eq!(Column::ALL.into_iter().collect::<Columns>(), Columns::ALL);
    }
}
