//! The Rerun recordings of `bikeloop run`, in-process and multi-process, checked from Python
//! (PyPI `rerun-sdk==0.36.3`) against each run's `summary.json`. The script
//! `tests/python/test_recording.sh` runs four missions (both modes, a stale-estimate fault,
//! a killed estimator) and `tests/python/check_recording.py` on their files;
//! `scripts/install.sh` sets up its virtual environment. This module does not look inside
//! the recordings itself.

#[test]
fn recordings_of_both_modes_pass_the_python_checks() {
    let script = crate::harness::script(
        "tests/python/test_recording.sh",
        &[],
        "the recording checks failed",
    );
    for mode in ["in-process", "multi-process", "stale-estimate", "killed"] {
        script.expect_stdout(&format!("test_recording: {mode}: "));
    }
    // The script reports all four runs checked.
    script.expect_stdout("ok (recording checks: 4 runs)");
}
