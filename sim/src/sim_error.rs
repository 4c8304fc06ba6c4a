//! [`SimError`]: why a built [`crate::SimWorld`] cannot step on. Its state became
//! non-finite (NaN or infinite), so the next stage would compute nonsense or panic (a clamp
//! with NaN bounds does). The error names the quantity, its value and the tick, so that a run
//! ends with a message instead of a panic.
//!
//! [`first_non_finite`] is the check: the world lists its state by name and calls it
//! between the stages of a step (see [`crate::world`]). It only reads, so a finite run
//! computes exactly what it did without it.

use thiserror::Error;

/// A world that cannot step on.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A quantity of the world's state is NaN or infinite.
    #[error(
        "the sim's state became non-finite at tick {tick} ({time_s} s of sim time): \
         {quantity} is {value}; the physics cannot go on"
    )]
    NonFinite {
        /// What it is, with its unit, e.g. `rear wheel spin [rad/s]`.
        quantity: &'static str,
        /// Its value (NaN or ±inf).
        value: f64,
        /// The physics tick at which the check found it.
        tick: u64,
        /// That tick's sim time [s].
        time_s: f64,
    },
}

/// The first of `quantities` (name, value) that is not finite, as a
/// [`SimError::NonFinite`] at `tick` and `time_s`.
pub(crate) fn first_non_finite(
    quantities: &[(&'static str, f64)],
    tick: u64,
    time_s: f64,
) -> Result<(), SimError> {
    match quantities.iter().find(|(_, value)| !value.is_finite()) {
        None => Ok(()),
        Some(&(quantity, value)) => Err(SimError::NonFinite {
            quantity,
            value,
            tick,
            time_s,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_first_non_finite_quantity() {
        let quantities = [
            ("a [m]", 1.0),
            ("b [m]", f64::INFINITY),
            ("c [m]", f64::NAN),
        ];
        let err = first_non_finite(&quantities, 7, 0.035).expect_err("b is infinite");
        assert!(
            matches!(
                err,
                SimError::NonFinite {
                    quantity: "b [m]",
                    tick: 7,
                    ..
                }
            ),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            "the sim's state became non-finite at tick 7 (0.035 s of sim time): b [m] is inf; \
             the physics cannot go on"
        );
        assert!(first_non_finite(&quantities[..1], 7, 0.035).is_ok());
    }
}
