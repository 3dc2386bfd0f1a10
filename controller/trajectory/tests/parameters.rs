//! The components' parameter structs against the parameter table: every `Default` is the
//! table's default and every `validate()` accepts exactly the table's range (at its ends) and
//! refuses just outside with the table's error.

use walking_parameters::{gait, testing, Field};
use walking_trajectory::{
    FootstepPlannerParameters, StepAdaptationParameters, SwingParameters, TrajectoryError,
    WalkingPlannerParameters,
};

fn planner(p: &mut WalkingPlannerParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn footsteps(p: &mut FootstepPlannerParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn swing(p: &mut SwingParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn adaptation(p: &mut StepAdaptationParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

#[test]
fn defaults_are_the_table() {
    testing::assert_defaults(WalkingPlannerParameters::default(), planner);
    testing::assert_defaults(FootstepPlannerParameters::default(), footsteps);
    testing::assert_defaults(SwingParameters::default(), swing);
    testing::assert_defaults(StepAdaptationParameters::default(), adaptation);
}

#[test]
fn validation_is_the_table() {
    let n = testing::assert_validation_is_the_table(
        &WalkingPlannerParameters::default(),
        planner,
        WalkingPlannerParameters::validate,
    ) + testing::assert_validation_is_the_table(
        &FootstepPlannerParameters::default(),
        footsteps,
        FootstepPlannerParameters::validate,
    ) + testing::assert_validation_is_the_table(
        &SwingParameters::default(),
        swing,
        SwingParameters::validate,
    ) + testing::assert_validation_is_the_table(
        &StepAdaptationParameters::default(),
        adaptation,
        StepAdaptationParameters::validate,
    );
    // 3 real cases (ends, NaN) per real entry, 2 per integer.
    assert!(n >= 70, "{n}");
}

/// The planner validates its nested structs: a bad nested value is refused through it.
#[test]
fn the_planner_refuses_a_bad_nested_value_with_the_table_error() {
    let mut p = WalkingPlannerParameters::default();
    p.adaptation.region_front = 0.5;
    let e = p.validate().unwrap_err();
    assert!(matches!(e, TrajectoryError::Parameter(_)), "{e}");
    assert_eq!(
        e.to_string(),
        "adaptation.region_front must be in [0, 0.4] m (got 0.5)"
    );
    let p = WalkingPlannerParameters {
        step_duration: 0.2,
        ..Default::default()
    };
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        gait::STEP_DURATION.check(0.2).unwrap_err().to_string()
    );
}
