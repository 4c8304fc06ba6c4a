//! A run whose state becomes non-finite ends with an error that names the quantity and the
//! tick (issue 27), through the same steps both run modes use.

use runtime::mission::run_in_process;
use runtime::scenario::Scenario;
use sim::SimError;

/// Friction of 1e308 makes the tyre force NaN the moment the ice starts. `preflight`
/// refuses such a fault; `run_in_process` is given it here, unchecked, so that the physics
/// really goes NaN. Before the guard the run went on with a NaN force and ended "Stuck",
/// as if nothing had happened.
#[test]
fn a_run_whose_physics_goes_non_finite_ends_with_an_error_naming_it() {
    let mut scenario = Scenario::seed().expect("the seed");
    let ice = faults::parse_spec("ice@0.5..2.5:mu=1e308").expect("it parses");
    scenario.faults.faults.push(ice);
    let err = match run_in_process(&scenario) {
        Ok(outcome) => panic!("the run ended {:?}, not with an error", outcome.end_reason),
        Err(err) => err,
    };
    let sim_error = err.downcast_ref::<SimError>().expect("a SimError");
    assert!(
        matches!(
            sim_error,
            SimError::NonFinite {
                quantity: "front tyre longitudinal force [N]",
                tick: 101,
                ..
            }
        ),
        "{sim_error:?}"
    );
    assert!(
        format!("{err:#}").contains("at tick 101 (0.505 s"),
        "{err:#}"
    );
}
